"""The plausibility gate judges a fix on the law's time (the fixes' own stamps, FixClock), not
on when the service read it: a vehicle simulated 20× faster than the wall, or fixes read in a
burst on a loaded machine, lose no honest fix to it.

Real parts: the fake vehicle paced at a speedup (MAVLink GPS_RAW_INT and NMEA RMC on a pty)
and a bare pymavlink vehicle that sends its fixes in one burst, both over real sockets, the
service on the wall clock as ``gpsnav run``.
"""

from __future__ import annotations

import asyncio
import threading
import time
from dataclasses import replace
from typing import Any

import pytest
from helpers import HOME, until
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav2

from fake_vehicle.model import GpsConfig
from fake_vehicle.vehicle import FakeVehicle, VehicleConfig
from gpsnav.config import Config
from gpsnav.guidance.geodesy import destination
from gpsnav.guidance.mission import Mission, Waypoint
from gpsnav.service.runner import Service

FAR = Mission((Waypoint(*destination(*HOME, 0.0, 5000.0)),), home=Waypoint(*HOME))
"""One waypoint 5 km ahead: the vehicle flies on while fixes are counted."""


def _start_vehicle(service: Service, vcfg: VehicleConfig, box: list[FakeVehicle]) -> Any:
    async def on_listening() -> str | None:
        assert service.link is not None and service.link.local_address is not None
        port = service.link.local_address[1]
        vehicle = FakeVehicle(replace(vcfg, outs=(f"udpout:127.0.0.1:{port}",)))
        box.append(vehicle.start())
        if not vcfg.nmea_outs:
            return None
        return vehicle.nmea_addresses[0].removeprefix("pty:")

    return on_listening


@pytest.mark.timeout(60)
@pytest.mark.parametrize("gps", ["mavlink", "nmea"])
def test_a_plane_simulated_twenty_times_faster_loses_no_fix_to_the_gate(gps: str) -> None:
    # 15 m/s, a fix every 2 s of vehicle time = 30 m apart, but only 0.1 s of wall apart:
    # on the wall clock the gate allows 100 m/s x 0.1 s + 10 m = 20 m and refuses them
    vcfg = VehicleConfig(
        home_lat_deg=HOME[0], home_lon_deg=HOME[1], profile="plane", seed=3, speedup=20.0,
        gps=replace(GpsConfig(), rate_hz=0.5), nmea_outs=("pty",) if gps == "nmea" else (),
    )  # fmt: skip
    cfg = Config(connect="udpin:127.0.0.1:0", heartbeat_timeout_s=10)
    service = Service(cfg, FAR)
    box: list[FakeVehicle] = []

    async def run() -> None:
        task = asyncio.create_task(service.run(on_listening=_start_vehicle(service, vcfg, box)))
        await until(lambda: service.record.fixes >= 12 or task.done(), 40.0, "12 fixes")
        service.stop("test over")
        await task

    try:
        asyncio.run(run())
    finally:
        for vehicle in box:
            vehicle.stop()
    nav = service.nav
    assert service.record.fixes >= 12
    assert nav.gate.rejected == 0
    assert nav.law.index == 0 and nav.last_step is not None  # flying on, steered


class BurstVehicle(threading.Thread):
    """An ArduPilot Rover heartbeat that, once gpsnav steers, sends BURST fixes at once,
    stamped 1 s apart (GPS_RAW_INT time_usec, boot time) and 50 m apart (50 m/s)."""

    BURST = 10

    def __init__(self) -> None:
        super().__init__(daemon=True)
        self.conn: Any = None  # opened once the service has bound its port
        self.stop = threading.Event()

    def _fix(self, boot_s: float, dist_m: float) -> None:
        lat, lon = destination(*HOME, 0.0, dist_m)
        self.conn.mav.gps_raw_int_send(
            round(boot_s * 1e6), 3, round(lat * 1e7), round(lon * 1e7), 381000,
            100, 100, 5000, 0, 10,
        )  # fmt: skip

    def run(self) -> None:
        armed_manual = mav2.MAV_MODE_FLAG_SAFETY_ARMED | mav2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        boot_s, next_hb, burst_sent = 10.0, 0.0, False
        while not self.stop.is_set():
            if time.monotonic() >= next_hb:
                self.conn.mav.heartbeat_send(
                    mav2.MAV_TYPE_GROUND_ROVER, mav2.MAV_AUTOPILOT_ARDUPILOTMEGA,
                    armed_manual, 0, mav2.MAV_STATE_ACTIVE,
                )  # fmt: skip
                next_hb = time.monotonic() + 0.5
                if not burst_sent:
                    self._fix(boot_s, 0.0)  # until gpsnav steers: standing at home
            msg = self.conn.recv_match(type="RC_CHANNELS_OVERRIDE", blocking=True, timeout=0.01)
            if msg is not None and not burst_sent:
                burst_sent = True
                for i in range(1, self.BURST + 1):
                    self._fix(boot_s + i, 50.0 * i)


@pytest.mark.timeout(60)
def test_fixes_read_in_a_burst_are_as_far_apart_in_time_as_their_stamps() -> None:
    service = Service(Config(connect="udpin:127.0.0.1:0", heartbeat_timeout_s=10), FAR)
    vehicle = BurstVehicle()

    async def on_listening() -> None:
        assert service.link is not None and service.link.local_address is not None
        vehicle.conn = mavutil.mavlink_connection(
            f"udpout:127.0.0.1:{service.link.local_address[1]}", source_system=1, source_component=1
        )
        vehicle.start()

    async def run() -> None:
        task = asyncio.create_task(service.run(on_listening=on_listening))
        end_m = 5000.0 - 50.0 * BurstVehicle.BURST

        def burst_judged() -> bool:
            step = service.nav.last_step
            at_end = step is not None and step.dist_m is not None and step.dist_m < end_m + 1.0
            return at_end or service.nav.gate.rejected > 0 or task.done()

        await until(burst_judged, 30.0, "the burst's last fix (or a refused one)")
        service.stop("test over")
        await task

    try:
        asyncio.run(run())
    finally:
        vehicle.stop.set()
        vehicle.join(2)
    assert service.nav.gate.rejected == 0
    last = service.nav.last_step
    assert last is not None and last.dist_m is not None
    assert last.dist_m == pytest.approx(5000.0 - 50.0 * BurstVehicle.BURST, abs=1.0)
