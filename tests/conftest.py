"""Shared fixtures: free ports, a pymavlink ground-station client, a started fake vehicle.

``vehicle_link`` (fixture) starts a FakeVehicle whose ``udpout`` points at a pymavlink
``udpin`` client bound first on a free port, so the client hears the very first message.
Every wait is a deadline loop; nothing sleeps to synchronise.
"""

from __future__ import annotations

import asyncio
import os
import socket
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, TypeVar

os.environ["MAVLINK20"] = "1"

import hypothesis.configuration  # noqa: E402
import pytest  # noqa: E402
from pymavlink import mavutil  # noqa: E402

from fake_vehicle.vehicle import FakeVehicle, VehicleConfig  # noqa: E402

# Hypothesis keeps its example database and caches in the system's temp directory, not in
# a .hypothesis/ of the working tree (a test run leaves the checkout as it found it).
hypothesis.configuration.set_hypothesis_home_dir(Path(tempfile.gettempdir()) / "gpsnav-hypothesis")

T = TypeVar("T")

GCS_SYSID = 255
"""The ground-station id the fake vehicle accepts overrides from by default."""


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    """A port on 127.0.0.1 free right now (UDP by default; ``socket.SOCK_STREAM`` for TCP)."""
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


def udp_client(sysid: int = GCS_SYSID, compid: int = 190) -> tuple[Any, int]:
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


@pytest.fixture
def vehicle_factory() -> Iterator[Callable[..., VehicleLink]]:
    """Start vehicles: ``make(**VehicleConfig fields)`` → VehicleLink; all stopped at teardown."""
    started: list[VehicleLink] = []

    def make(**changes: Any) -> VehicleLink:
        client, port = udp_client()
        extra_outs = tuple(changes.pop("outs", ()))
        cfg = replace(VehicleConfig(), outs=(f"udpout:127.0.0.1:{port}", *extra_outs), speedup=20.0)
        link = VehicleLink(FakeVehicle(replace(cfg, **changes)).start(), client, port)
        started.append(link)
        recv(client, "HEARTBEAT")  # a udpin client answers whoever it heard last
        return link

    yield make
    for link in started:
        link.vehicle.stop()
        link.client.close()


@pytest.fixture
def vehicle_link(vehicle_factory: Callable[..., VehicleLink]) -> VehicleLink:
    """A rover at 20× real time, armed, MANUAL, seed 0, talking to a udpin client (sysid 255)."""
    return vehicle_factory()
