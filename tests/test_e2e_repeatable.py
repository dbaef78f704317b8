"""End to end: a seeded ``gpsnav sim`` of the track law is the same run twice, fix by fix.

The lock-step vehicle waits for the answer to each fix, so the only way wall time can leak
into a run is through what the service learns beside steering. The steering parameters
(RCn_DZ, TURN_RADIUS: the track law's dead zone and prior radius) are read before the first
fix is answered in lock-step; read in the background they reached the law at the second
fix in one run and the third in another, and ``error_deg`` parted from t = 0.4 s on.

A packet-loss fault is repeatable once the start-up is done (from 0 s it also drops the
start-up's parameter replies, which the service waits for on the wall clock).
"""

from __future__ import annotations

from itertools import pairwise
from pathlib import Path
from typing import Any

import pytest
from helpers import run_sim

WALL_DEPENDENT = ("wall_time_s", "speedup", "latency_ms", "_stderr")
"""Summary fields that measure the machine, not the run."""
BOAT_IN_WIND = ("--profile", "boat", "--law", "track", "--wind", "3@270", "--seed", "7")
TIME_LIMIT_S = "60"
"""Simulated seconds: the runs parted within the first second."""


def _run(tmp_path: Path, name: str) -> tuple[dict[str, Any], list[str]]:
    csv = tmp_path / f"{name}.csv"
    summary = run_sim(
        tmp_path, *BOAT_IN_WIND, "--time-limit", TIME_LIMIT_S, "--telemetry", str(csv),
        expect_rc=1, name=name,
    )  # fmt: skip
    machine_free = {k: v for k, v in summary.items() if k not in WALL_DEPENDENT}
    return machine_free, csv.read_text(encoding="utf-8").splitlines()


@pytest.mark.timeout(180)
def test_seeded_track_law_sim_in_wind_is_the_same_run_twice(tmp_path: Path) -> None:
    first, first_rows = _run(tmp_path, "first")
    second, second_rows = _run(tmp_path, "second")
    assert len(first_rows) > 250  # a row per fix at 5 Hz
    # every fix's row (time, position, error_deg, duty) and the summary, to the digit
    for a, b in zip(first_rows, second_rows, strict=True):
        assert a == b
    assert first == second


@pytest.mark.timeout(180)
def test_packet_loss_after_the_start_up_is_the_same_run_twice(tmp_path: Path) -> None:
    runs = []
    for name in ("first", "second"):
        csv = tmp_path / f"{name}.csv"
        summary = run_sim(
            tmp_path, "--seed", "7", "--vehicle-arg=--fault", "--vehicle-arg=packet-loss@30=10",
            "--telemetry", str(csv), name=name,
        )  # fmt: skip
        assert summary["all_reached"]
        machine_free = {k: v for k, v in summary.items() if k not in WALL_DEPENDENT}
        machine_free.pop("on_complete")  # the end mode is set and confirmed in wall time
        runs.append((machine_free, csv.read_text(encoding="utf-8")))
    assert runs[0][1].count("\n") < 0.95 * 5 * runs[0][0]["sim_time_s"]  # fixes were lost
    assert runs[0] == runs[1]


@pytest.mark.timeout(180)
def test_nmea_sim_is_the_same_run_twice_each_fix_at_its_gps_tick(tmp_path: Path) -> None:
    # NMEA on the vehicle's pty, MAVLink on UDP: two channels. The vehicle sends a tick's
    # datagram before its sentences, so each NMEA fix is stamped with the tick's vehicle time
    # (read before the datagram it was a GPS period early in some runs, not in others)
    runs = []
    for name in ("first", "second"):
        csv = tmp_path / f"{name}.csv"
        summary = run_sim(tmp_path, "--gps", "nmea", "--telemetry", str(csv), name=name)
        assert summary["all_reached"] and summary["gps"] == "nmea"
        machine_free = {k: v for k, v in summary.items() if k not in WALL_DEPENDENT}
        machine_free.pop("on_complete")  # the end mode is set and confirmed in wall time
        # the reader runs on until the source closes: the tick after the end is read in some
        # runs, not in others (1115 or 1114 sentences, 1 in 6 runs), so only steered fixes count
        counts = machine_free.pop("nmea_counts")
        assert 0 <= counts["fix"] - machine_free["fixes"] <= 1
        runs.append((machine_free, csv.read_text(encoding="utf-8").splitlines()))
    rows = runs[0][1][1:]
    times_s = [float(row.split(",", 1)[0]) for row in rows]
    assert times_s[0] == 0.2  # the first fix the vehicle sends is read and steered on
    assert all(abs(b - a - 0.2) < 1e-6 for a, b in pairwise(times_s))  # 5 Hz grid
    assert runs[0] == runs[1]
