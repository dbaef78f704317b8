"""End to end: ``gpsnav sim`` as a subprocess flies missions against the fake vehicle.

Real processes, real UDP on 127.0.0.1 (and the vehicle's pseudo-terminal for NMEA), lock-step
so every run is deterministic and takes about a second (``run_sim`` and the mission writers
are in tests/helpers.py).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gpxpy
import pytest
from helpers import HOME, assert_completes, events_to, offsets, run_sim, write_wpl

SUMMARY_FIELDS = (
    "mission", "waypoints", "reached", "all_reached", "sim_time_s", "wall_time_s", "speedup",
    "path_length_m", "ideal_length_m", "path_ratio", "xtrack_rms_m", "xtrack_max_m",
    "steering_reversals", "overrides_sent", "fixes", "latency_ms",
)  # fmt: skip
WALL_DEPENDENT = ("wall_time_s", "speedup", "latency_ms")
"""Summary fields that measure the machine, not the run."""


@pytest.fixture(scope="module")
def bundled(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    """One run of the bundled mission with every record asked for: (directory, summary)."""
    d = tmp_path_factory.mktemp("bundled")
    summary = run_sim(
        d, "--seed", "3", "--plot", str(d / "run.png"), "--gpx", str(d / "run.gpx"),
        "--telemetry", str(d / "run.csv"),
    )  # fmt: skip
    return d, summary


@pytest.mark.timeout(90)
def test_bundled_mission_completes_with_every_summary_field(
    bundled: tuple[Path, dict[str, Any]],
) -> None:
    _, s = bundled
    assert_completes(s)
    for name in SUMMARY_FIELDS:
        assert name in s, name
    assert s["mission"] == "khartoum.waypoints" and s["waypoints"] == 6
    assert all(r["how"] in ("area", "passed") for r in s["reached"])
    assert s["reached"][-1]["time_s"] <= s["sim_time_s"] < 600.0
    # the ideal is the sum of the great-circle legs from home: a real track is a bit longer
    assert 1500.0 < s["ideal_length_m"] < s["path_length_m"] < 1.3 * s["ideal_length_m"]
    assert s["path_ratio"] == pytest.approx(s["path_length_m"] / s["ideal_length_m"], abs=1e-3)
    assert 0.0 < s["xtrack_rms_m"] <= s["xtrack_max_m"] < 100.0
    assert s["steering_reversals"] > 0
    # lock-step: every fix is answered at once, and refreshes only repeat the answer
    assert s["fixes"] > 0.9 * 5.0 * s["sim_time_s"]
    assert s["overrides_sent"] >= s["fixes"]
    lat = s["latency_ms"]
    assert 0.0 < lat["p50"] <= lat["p99"] <= lat["max"]  # (wall time: measured, not bounded)
    assert s["speedup"] > 0.0 and s["wall_time_s"] > 0.0


@pytest.mark.timeout(90)
def test_same_seed_gives_the_same_summary(
    bundled: tuple[Path, dict[str, Any]], tmp_path: Path
) -> None:
    _, first = bundled
    second = run_sim(tmp_path, "--seed", "3")

    def machine_free(s: dict[str, Any]) -> dict[str, Any]:
        out = {k: v for k, v in s.items() if k not in (*WALL_DEPENDENT, "_stderr")}
        # start-up: the vehicle is configured (parameters read) in wall time, so whether a
        # "waiting" transition shows between standby and the first fix depends on the machine;
        # from the first fix on, every transition is at the same simulated time
        first_fix = next(i for i, e in enumerate(s["events"]) if e["to"] in ("holding", "steering"))
        out["events"] = [(e["time_s"], e["to"], e["reason"]) for e in s["events"][first_fix:]]
        # the end mode is set and confirmed in wall time
        out["on_complete"] = {k: v for k, v in s["on_complete"].items() if k != "time_s"}
        return out

    assert machine_free(first) == machine_free(second)
    other_seed = run_sim(tmp_path, "--seed", "4", name="other")
    assert other_seed["path_length_m"] != first["path_length_m"]  # the seed does matter


def test_plot_is_a_png_and_gpx_reads_back(bundled: tuple[Path, dict[str, Any]]) -> None:
    d, s = bundled
    png = (d / "run.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    gpx = gpxpy.parse((d / "run.gpx").read_text(encoding="utf-8"))
    points = [p for t in gpx.tracks for seg in t.segments for p in seg.points]
    assert len(points) > 100
    assert len(gpx.waypoints) == s["waypoints"]
    # the track starts at home and ends within the last waypoint's reach of it
    assert math.dist((points[0].latitude, points[0].longitude), HOME) < 1e-4
    last = gpx.waypoints[-1]
    dist_m = points[-1].distance_2d(last)
    assert dist_m is not None and dist_m < 20.0


def test_telemetry_csv_has_a_row_per_fix(bundled: tuple[Path, dict[str, Any]]) -> None:
    d, s = bundled
    lines = (d / "run.csv").read_text(encoding="utf-8").splitlines()
    assert len(lines) - 1 == s["fixes"]


@pytest.mark.timeout(60)
def test_u_turn_mission_first_waypoint_behind_the_start(tmp_path: Path) -> None:
    # the vehicle starts heading north; the first waypoint is 150 m south of it
    mission = write_wpl(tmp_path / "uturn.waypoints", offsets(HOME, (180.0, 150.0), (270.0, 100.0)))
    s = run_sim(tmp_path, "--mission", str(mission), "--time-limit", "300")
    assert_completes(s)
    assert s["waypoints"] == 2
    # a U-turn and two short legs: no orbit, no wandering
    assert s["sim_time_s"] < 120.0 and s["path_length_m"] < 2.0 * s["ideal_length_m"]


@pytest.mark.timeout(60)
def test_the_papers_bearing_completes(tmp_path: Path) -> None:
    s = run_sim(tmp_path, "--bearing", "paper")
    assert_completes(s)
    assert s["path_ratio"] < 1.3


@pytest.mark.timeout(60)
def test_nmea_through_the_vehicles_pty_completes_the_same_mission(tmp_path: Path) -> None:
    s = run_sim(tmp_path, "--gps", "nmea")
    assert_completes(s)
    assert s["gps"] == "nmea" and s["waypoints"] == 6
    counts = s["nmea_counts"]
    assert counts["fix"] >= s["fixes"] - 5 > 0  # the fixes came from the NMEA reader
    # the first fix is steered on at once (no stale backlog, the clock started with the vehicle)
    steering = events_to(s, "steering")[0]
    assert steering["time_s"] < 2.0
    assert s["reached"][0]["time_s"] > 20.0  # the first waypoint is 350 m away at 8 m/s
    # the same law on the same vehicle: the NMEA track is the MAVLink one within a few metres
    assert s["path_ratio"] < 1.3 and s["sim_time_s"] < 300.0


@pytest.mark.timeout(60)
def test_waypoints_inside_the_turn_circle_are_passed_not_orbited(tmp_path: Path) -> None:
    # rover turn radius ≈ 27 m at the deflection limit: a waypoint 10 m abeam, then a 15 m
    # square, cannot be driven through; each is reached by passing it
    points = offsets(HOME, (90.0, 10.0), (0.0, 15.0), (270.0, 15.0), (180.0, 15.0))
    mission = write_wpl(tmp_path / "tight.waypoints", points)
    s = run_sim(tmp_path, "--mission", str(mission), "--time-limit", "300")
    assert_completes(s)
    hows = [r["how"] for r in s["reached"]]
    assert "passed" in hows
    # bounded: an orbit would run into the time limit; 4 tight waypoints take well under 2 min
    assert s["sim_time_s"] < 120.0
    assert s["path_length_m"] < 1000.0
