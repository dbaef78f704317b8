"""Start-up against a vehicle that never answers parameters (PX4 has no RCMAP_*, a lossy radio
drops replies): gpsnav asks for every parameter at once, steers on ArduPilot's defaults
(logged as such) and does not read parameters again before its first override.

The vehicle here is a bare pymavlink endpoint on real UDP: heartbeats and GPS_RAW_INT out,
everything gpsnav sends recorded, nothing answered but COMMAND_LONG.
"""

from __future__ import annotations

import asyncio
import json
import logging
import threading
import time
from typing import Any

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav2

from gpsnav.config import Config
from gpsnav.guidance.geodesy import destination
from gpsnav.guidance.mission import Mission, Waypoint
from gpsnav.service.runner import Service

HOME = (15.5, 32.53)


class MuteVehicle(threading.Thread):
    """An ArduPilot Rover's heartbeat and GPS that answers commands but no PARAM_REQUEST_READ."""

    def __init__(self) -> None:
        super().__init__(daemon=True)
        self.conn: Any = None  # opened by _start() once the service has bound its port
        self.heard: list[tuple[float, Any]] = []  # (perf_counter s, message) from gpsnav
        self.first_sent_s: float | None = None
        self.stop = threading.Event()

    def run(self) -> None:
        t0 = time.perf_counter()
        next_hb = next_gps = t0
        armed_manual = mav2.MAV_MODE_FLAG_SAFETY_ARMED | mav2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        while not self.stop.is_set():
            now = time.perf_counter()
            if now >= next_hb:
                self.conn.mav.heartbeat_send(
                    mav2.MAV_TYPE_GROUND_ROVER, mav2.MAV_AUTOPILOT_ARDUPILOTMEGA,
                    armed_manual, 0, mav2.MAV_STATE_ACTIVE,
                )  # fmt: skip
                self.first_sent_s = self.first_sent_s or now
                next_hb += 1.0
            if now >= next_gps:
                boot_us = int((now - t0) * 1e6)
                self.conn.mav.gps_raw_int_send(
                    boot_us, 3, int(HOME[0] * 1e7), int(HOME[1] * 1e7), 381000,
                    100, 100, 500, 9000, 10,
                )  # fmt: skip
                next_gps += 0.2
            msg = self.conn.recv_match(blocking=True, timeout=0.01)
            if msg is None:
                continue
            self.heard.append((time.perf_counter(), msg))
            if msg.get_type() == "COMMAND_LONG":
                self.conn.mav.command_ack_send(msg.command, mav2.MAV_RESULT_ACCEPTED)


@pytest.mark.timeout(60)
def test_no_parameter_answers_steer_on_defaults_after_one_round_of_asking(
    caplog: pytest.LogCaptureFixture,
) -> None:
    mission = Mission((Waypoint(*destination(*HOME, 90.0, 300.0)),), home=Waypoint(*HOME))
    service = Service(Config(connect="udpin:127.0.0.1:0", heartbeat_timeout_s=10), mission)
    vehicle = MuteVehicle()

    async def run() -> None:
        task = asyncio.create_task(service.run(on_listening=_start(vehicle, service)))
        deadline = time.monotonic() + 30
        while not any(m.get_type() == "RC_CHANNELS_OVERRIDE" for _, m in vehicle.heard):
            assert time.monotonic() < deadline, "no override"
            await asyncio.sleep(0.01)  # polling interval, not synchronisation
        service.stop("test over")
        await task

    with caplog.at_level(logging.INFO, logger="gpsnav"):
        asyncio.run(run())
    vehicle.stop.set()
    vehicle.join(2)
    heard = vehicle.heard
    first_override = next(
        i for i, (_, m) in enumerate(heard) if m.get_type() == "RC_CHANNELS_OVERRIDE"
    )
    asked = [m.param_id for _, m in heard if m.get_type() == "PARAM_REQUEST_READ"]
    asked_before = [
        m.param_id for _, m in heard[:first_override] if m.get_type() == "PARAM_REQUEST_READ"
    ]
    # one round: every name asked before the first override, the limits with the RC map
    assert {"RCMAP_ROLL", "RCMAP_THROTTLE", "RC1_MIN", "RC1_TRIM", "MAV_GCS_SYSID"} <= set(
        asked_before
    )
    assert asked == asked_before  # nothing is asked again after steering began
    assert max(asked_before.count(n) for n in set(asked_before)) <= 3  # its attempts, once
    text = caplog.text
    assert "RCMAP_ROLL not read, ArduPilot's default 1" in text
    assert "RC1_MIN/TRIM/MAX not read, default 1100/1500/1900 µs" in text
    assert vehicle.first_sent_s is not None
    start_s = heard[first_override][0] - vehicle.first_sent_s
    print(json.dumps({"first_override_after_first_message_s": round(start_s, 3)}))


def _start(vehicle: MuteVehicle, service: Service) -> Any:
    async def on_listening() -> None:
        # the service bound port 0: the vehicle sends to the port it got
        assert service.link is not None and service.link.local_address is not None
        vehicle.conn = mavutil.mavlink_connection(
            f"udpout:127.0.0.1:{service.link.local_address[1]}", source_system=1, source_component=1
        )
        vehicle.start()

    return on_listening
