"""The fake vehicle's process started ahead of its command line (gpsnav.sim_vehicle): what
``gpsnav sim`` does so that the vehicle's start-up runs beside its own.

Real processes and real UDP on 127.0.0.1: the test listens where the vehicle is told to send.
"""

from __future__ import annotations

import asyncio
import os
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import recv, run_sim, udp_client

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


@pytest.mark.timeout(30)
def test_lockstep_shares_this_process_cpu_with_the_vehicle_until_it_is_told_to_go() -> None:
    if not hasattr(os, "sched_getaffinity") or len(os.sched_getaffinity(0)) < 2:
        pytest.skip("needs Linux CPU affinity and at least two CPUs")
    before = os.sched_getaffinity(0)

    async def scenario() -> tuple[bool, set[int], set[int], set[int]]:
        vehicle = await SimVehicle.spawn()
        try:
            shared = vehicle.share_core()
            mine, theirs = os.sched_getaffinity(0), os.sched_getaffinity(vehicle.pid)
            vehicle.terminate()
            return shared, mine, theirs, os.sched_getaffinity(0)
        finally:
            await vehicle.stop()

    shared, mine, theirs, after = asyncio.run(scenario())
    assert shared
    assert len(mine) == 1 and theirs == mine  # one CPU, the same for both
    assert after == before  # given back when the vehicle is told to go


def test_the_telemetry_is_the_same_on_one_core_as_on_two(tmp_path: Path) -> None:
    """Lock-step: where the processes run changes the wall time only."""
    csv = {}
    for name, extra in (("one", ()), ("two", ("--two-cores",))):
        csv[name] = tmp_path / f"{name}.csv"
        run_sim(tmp_path, "--telemetry", str(csv[name]), *extra, name=name)
    assert csv["one"].read_bytes() == csv["two"].read_bytes()


_SPAWN_PROBE = """
import sys
loaded = []
def hook(event, args):
    if event == "subprocess.Popen" and not loaded:
        loaded.append(sorted(m for m in sys.modules if m.startswith("pymavlink")))
sys.addaudithook(hook)
from gpsnav.cli import main
main(["sim", "-q", "--time-limit", "1"])
print(loaded[0])
"""


@pytest.mark.timeout(60)
def test_gpsnav_sim_spawns_its_vehicle_before_it_loads_pymavlink() -> None:
    """``gpsnav sim`` starts the vehicle's interpreter before it loads pymavlink (a fifth of
    a second), so that the two start-ups overlap: what was loaded at the spawn."""
    out = subprocess.run(
        [sys.executable, "-c", _SPAWN_PROBE], capture_output=True, text=True, timeout=50
    )
    assert out.stdout.strip().splitlines()[-1] == "[]", out.stderr[-2000:]
