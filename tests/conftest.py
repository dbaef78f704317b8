"""Fixtures only (the helpers are in tests/helpers.py): a started fake vehicle.

``vehicle_link`` (fixture) starts a FakeVehicle whose ``udpout`` points at a pymavlink
``udpin`` client bound first on port 0, so the client hears the very first message.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

os.environ["MAVLINK20"] = "1"

import hypothesis.configuration  # noqa: E402
import pytest  # noqa: E402
from helpers import VehicleLink, recv, udp_client  # noqa: E402

from fake_vehicle.vehicle import FakeVehicle, VehicleConfig  # noqa: E402

# Hypothesis keeps its example database and caches in the system's temp directory, not in
# a .hypothesis/ of the working tree (a test run leaves the checkout as it found it).
hypothesis.configuration.set_hypothesis_home_dir(Path(tempfile.gettempdir()) / "gpsnav-hypothesis")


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
