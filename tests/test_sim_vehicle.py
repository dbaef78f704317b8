"""The fake vehicle's process started ahead of its command line (gpsnav.sim_vehicle): what
``gpsnav sim`` does so that the vehicle's start-up runs beside its own.

Real processes and real UDP on 127.0.0.1: the test listens where the vehicle is told to send.
"""

from __future__ import annotations

import asyncio
import subprocess
import sys

import pytest
from helpers import recv, udp_client

from gpsnav.link.mavlink import mavlink2
from gpsnav.sim_vehicle import SimVehicle


@pytest.mark.timeout(30)
def test_a_vehicle_spawned_ahead_runs_the_command_line_it_is_given_later() -> None:
    conn, port = udp_client()

    async def scenario() -> tuple[str | None, int | None]:
        vehicle = await SimVehicle.spawn()
        try:
            argv = ["--profile", "boat", "--seed", "2", "--out", f"udpout:127.0.0.1:{port}"]
            nmea_path, _ = await vehicle.start(argv, want_nmea=False, want_mcu=False)
            hb = await asyncio.to_thread(recv, conn, "HEARTBEAT", 10.0)
            return nmea_path, hb.type
        finally:
            await vehicle.stop()

    try:
        nmea_path, mav_type = asyncio.run(scenario())
    finally:
        conn.close()
    assert nmea_path is None
    assert mav_type == mavlink2.MAV_TYPE_SURFACE_BOAT  # the profile it was told, not the default


@pytest.mark.timeout(30)
def test_a_vehicle_spawned_ahead_and_never_told_exits_cleanly() -> None:
    async def scenario() -> int | None:
        vehicle = await SimVehicle.spawn()  # the run failed before the vehicle was needed
        await vehicle.stop()
        return vehicle.returncode

    assert asyncio.run(scenario()) in (0, -15)  # closed stdin (0) or SIGTERM first


@pytest.mark.timeout(30)
def test_a_command_line_that_is_not_a_json_list_of_strings_is_refused() -> None:
    for line in ('{"out": 1}\n', '["--seed", 2]\n'):
        proc = subprocess.run(
            [sys.executable, "-m", "fake_vehicle", "--args-from-stdin"],
            input=line, capture_output=True, text=True, timeout=20,
        )  # fmt: skip
        assert proc.returncode == 2, proc.stderr
        assert "expected a JSON list of strings" in proc.stderr
