"""Helpers shared by the test modules (one place: test modules import only this, never each
other or conftest). Real sockets and processes; every wait is a deadline loop.
"""

from __future__ import annotations

import asyncio
import json
import os
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TypeVar

os.environ["MAVLINK20"] = "1"

from pymavlink import mavutil  # noqa: E402

from fake_vehicle.vehicle import FakeVehicle, VehicleConfig  # noqa: E402
from gpsnav.config import Config  # noqa: E402
from gpsnav.guidance.geodesy import destination  # noqa: E402
from gpsnav.guidance.mission import Waypoint  # noqa: E402
from gpsnav.link.missions import load_mission  # noqa: E402
from gpsnav.service.clock import VehicleClock  # noqa: E402
from gpsnav.service.runner import Service  # noqa: E402
from gpsnav.sim import SimPacing  # noqa: E402

# --- waiting, ports, a ground-station client --------------------


T = TypeVar("T")


GCS_SYSID = 255
"""The ground-station id the fake vehicle accepts overrides from by default."""


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    """A port on 127.0.0.1 free right now (UDP by default; ``socket.SOCK_STREAM`` for TCP).

    Only for a program that must bind the port itself (gpsd, a ``gpsnav`` subprocess): another
    process may take it before that. Anything in this process binds port 0 and passes the
    bound port on instead (``udpin:127.0.0.1:0``, ``local_address``, ``mavlink_addresses``)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_until(predicate: Callable[[], T | None], timeout_s: float, what: str) -> T:
    """Poll ``predicate`` until it returns something truthy; AssertionError after timeout_s."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.002)  # polling interval, not synchronisation


async def until(
    predicate: Callable[[], T | None], timeout_s: float = 3.0, what: str = "the condition"
) -> T:
    """Await ``predicate()`` truthy, polled between event-loop turns; AssertionError naming
    ``what`` after timeout_s. The asyncio twin of ``wait_until``."""
    deadline = time.monotonic() + timeout_s
    while not (value := predicate()):
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        await asyncio.sleep(0.002)  # polling interval, not synchronisation
    return value


def udp_client(sysid: int = GCS_SYSID, compid: int = 191) -> tuple[Any, int]:
    """A pymavlink ``udpin`` client on a free port of 127.0.0.1: (connection, port)."""
    conn = mavutil.mavlink_connection(
        "udpin:127.0.0.1:0", source_system=sysid, source_component=compid
    )
    conn.mav.robust_parsing = True
    return conn, int(conn.port.getsockname()[1])


def recv(conn: Any, msg_type: str | list[str], timeout_s: float = 3.0, **fields: Any) -> Any:
    """Next message of ``msg_type`` whose attributes equal ``fields``; AssertionError on timeout."""
    deadline = time.monotonic() + timeout_s
    types = [msg_type] if isinstance(msg_type, str) else msg_type
    while (left := deadline - time.monotonic()) > 0:
        msg = conn.recv_match(type=types, blocking=True, timeout=min(left, 0.2))
        if msg is not None and all(getattr(msg, k) == v for k, v in fields.items()):
            return msg
    raise AssertionError(f"no {msg_type} {fields or ''} within {timeout_s} s")


def recv_until(conn: Any, msg_type: str, predicate: Callable[[Any], bool], timeout_s: float) -> Any:
    """First ``msg_type`` message for which ``predicate`` holds; AssertionError on timeout."""
    deadline = time.monotonic() + timeout_s
    while (left := deadline - time.monotonic()) > 0:
        msg = conn.recv_match(type=msg_type, blocking=True, timeout=min(left, 0.2))
        if msg is not None and predicate(msg):
            return msg
    raise AssertionError(f"no {msg_type} satisfying the condition within {timeout_s} s")


@dataclass
class VehicleLink:
    """A started fake vehicle and a ground-station client that hears it."""

    vehicle: FakeVehicle
    client: Any
    port: int

    def override(self, *channels: int, target_system: int = 1) -> None:
        """RC_CHANNELS_OVERRIDE with channels 1.. as given; the rest "unchanged" (65535 / 0)."""
        values = list(channels) + [65535] * max(0, 8 - len(channels))
        values += [0] * (18 - len(values))
        self.client.mav.rc_channels_override_send(target_system, 1, *values)


# --- gpsnav sim as a subprocess, mission files --------------------


HOME = (15.5, 32.53)
"""Home of the bundled Khartoum mission (deg): the generated missions start there too."""


SIM_WALL_TIMEOUT_S = 60.0
"""Longest wall time (s) one ``gpsnav sim`` subprocess may take before the test fails."""


def gpsnav_cmd(*args: str) -> list[str]:
    """The ``gpsnav`` command line of this interpreter's environment."""
    return [sys.executable, "-m", "gpsnav.cli", *args]


def run_sim(tmp_path: Path, *args: str, expect_rc: int = 0, name: str = "run") -> dict[str, Any]:
    """``gpsnav sim --json OUT ARGS``; the summary. Fails on another exit status."""
    out = tmp_path / f"{name}.json"
    proc = subprocess.run(
        gpsnav_cmd("sim", "-q", "--json", str(out), *args),
        capture_output=True,
        text=True,
        timeout=SIM_WALL_TIMEOUT_S,
        env={**os.environ, "MAVLINK20": "1"},
    )
    assert proc.returncode == expect_rc, f"exit {proc.returncode}\n{proc.stderr[-3000:]}"
    summary: dict[str, Any] = json.loads(out.read_text(encoding="utf-8"))
    summary["_stderr"] = proc.stderr
    return summary


def write_wpl(
    path: Path, points: list[tuple[float, float]], home: tuple[float, float] = HOME
) -> Path:
    """A QGC WPL 110 file: row 0 home, then one NAV_WAYPOINT per (lat, lon) in degrees."""
    rows = ["QGC WPL 110", f"0\t1\t0\t16\t0\t0\t0\t0\t{home[0]:.8f}\t{home[1]:.8f}\t381\t1"]
    for i, (lat, lon) in enumerate(points, 1):
        rows.append(f"{i}\t0\t3\t16\t0\t0\t0\t0\t{lat:.8f}\t{lon:.8f}\t0\t1")
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


def offsets(start: tuple[float, float], *legs: tuple[float, float]) -> list[tuple[float, float]]:
    """Waypoints reached from ``start`` by successive (bearing deg, distance m) legs."""
    points, here = [], start
    for bearing_deg, dist_m in legs:
        here = destination(here[0], here[1], bearing_deg, dist_m)
        points.append(here)
    return points


def events_to(summary: dict[str, Any], state: str) -> list[dict[str, Any]]:
    """The transitions into ``state``, in order."""
    return [e for e in summary["events"] if e["to"] == state]


def assert_completes(summary: dict[str, Any]) -> None:
    """Every waypoint reached, in order, and the run ended because the mission was complete."""
    assert summary["all_reached"] is True, summary["_stderr"][-2000:]
    assert [r["index"] for r in summary["reached"]] == list(range(summary["waypoints"]))
    times = [r["time_s"] for r in summary["reached"]]
    assert times == sorted(times)
    assert "mission complete" in summary["stopped_because"]
    assert events_to(summary, "done")[-1]["reason"] == "mission complete"


# --- vehicle messages --------------------


def collect(conn: Any, msg_type: str, until_s: float, timeout_s: float = 5.0) -> list[Any]:
    """Every ``msg_type`` (a type with time_usec or time_boot_ms) until vehicle time until_s."""
    out: list[Any] = []
    recv_until(conn, msg_type, lambda m: out.append(m) or msg_time_s(m) >= until_s, timeout_s)
    return out


def msg_time_s(msg: Any) -> float:
    """Vehicle boot time (s) a message carries."""
    if hasattr(msg, "time_usec"):
        return float(msg.time_usec) / 1e6
    return float(msg.time_boot_ms) / 1e3


# --- a lock-step flight of the service in this process --------------------


PILOT_STEER_US = 1600
"""The pilot's steering stick (µs): off trim, so "released" and "neutral" differ on the servo."""


TRIM_US = 1500


STEER_CH = 1


@dataclass
class Sample:
    """What the service and the vehicle had at one fix the service handled."""

    time_s: float
    state: str
    override_us: int | None
    """The vehicle's live override on the steering channel (None = the pilot has it)."""
    servo_us: int


@dataclass
class Flight:
    summary: dict[str, Any]
    samples: list[Sample] = field(default_factory=list)
    vehicle: FakeVehicle | None = None
    service: Service | None = None

    def between(self, t0_s: float, t1_s: float) -> list[Sample]:
        return [s for s in self.samples if t0_s <= s.time_s < t1_s]


def short_mission(tmp_path: Path) -> Path:
    """Two legs from the Khartoum home, about 50 s for the rover."""
    return write_wpl(tmp_path / "short.waypoints", offsets(HOME, (0.0, 250.0), (90.0, 150.0)))


def fly(
    tmp_path: Path,
    *,
    vehicle: dict[str, Any] | None = None,
    config: dict[str, Any] | None = None,
    at_fix: Callable[[Service, FakeVehicle, float], None] | None = None,
    params: dict[str, float] | None = None,
    time_limit_s: float = 200.0,
    wall_timeout_s: float = 30.0,
) -> Flight:
    """Fly the short mission in lock-step; ``at_fix(service, vehicle, now_s)`` runs at every fix;
    ``params`` are set on the vehicle before it starts.

    The service binds port 0; the vehicle is made, pointed at the bound port, once the
    service listens (no free-port race)."""
    mission = load_mission(short_mission(tmp_path))
    cfg = replace(Config(), connect="udpin:127.0.0.1:0", **(config or {}))
    clock = VehicleClock(idle_speedup=50.0)
    flight = Flight(summary={})

    def progress(service: Service, now_s: float) -> None:
        fake = flight.vehicle
        assert fake is not None
        snap = fake.snapshot()
        ov = snap.overrides.get(STEER_CH)
        flight.samples.append(
            Sample(now_s, service.nav.state, ov[0] if ov else None, snap.servo_us[STEER_CH])
        )
        if at_fix is not None:
            at_fix(service, fake, now_s)
        if now_s > time_limit_s:
            service.stop("test time limit")

    service = Service(
        cfg, mission, pacing=SimPacing(clock), start=Waypoint(*HOME), progress=progress
    )
    flight.service = service

    async def start_vehicle() -> None:
        assert service.link is not None and service.link.local_address is not None
        vcfg = VehicleConfig(
            outs=(f"udpout:127.0.0.1:{service.link.local_address[1]}",),
            home_lat_deg=HOME[0],
            home_lon_deg=HOME[1],
            seed=2,
            lockstep=True,
        )
        flight.vehicle = fake = FakeVehicle(replace(vcfg, **(vehicle or {})))
        fake.set_rc(STEER_CH, PILOT_STEER_US)
        for name, value in (params or {}).items():
            assert fake.set_param(name, value), name
        fake.start()

    try:
        flight.summary = asyncio.run(asyncio.wait_for(service.run(start_vehicle), wall_timeout_s))
    finally:
        if flight.vehicle is not None:
            flight.vehicle.stop()
    return flight
