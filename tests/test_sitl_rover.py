"""gpsnav against real ArduPilot Rover SITL (ground rover and boat): the README's example.

Each test starts its own SITL (tests/sitl.py), runs ``gpsnav run`` against SERIAL0 over TCP
exactly as the README says, and watches the vehicle with an independent observer on SERIAL1.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from sitl import (
    MISSION,
    PILOT_US,
    REACH_RADIUS_M,
    README_ROVER,
    WATCH,
    Observer,
    Sitl,
    assert_released_at_once,
    driven_window,
    mission_numbers,
    needs_sitl,
    track,
)

from gpsnav.link.missions import load_mission


def assert_mission_flown(summary: dict[str, Any], obs: Observer) -> dict[str, Any]:
    """gpsnav reached every waypoint, and the observer's track went through each: within the
    reach radius where gpsnav says "area", within 2 R where it says "passed" (the line through
    the waypoint was crossed outside the circle). Returns the track's numbers."""
    mission = load_mission(str(MISSION))
    assert summary["all_reached"], summary["reached"]
    assert mission.home is not None
    wps = [(w.lat_deg, w.lon_deg) for w in mission.waypoints]
    window = driven_window(obs, PILOT_US)
    numbers = mission_numbers(track(obs, window), wps, (mission.home.lat_deg, mission.home.lon_deg))
    for r, miss_m in zip(summary["reached"], numbers["misses_m"], strict=True):
        limit_m = REACH_RADIUS_M if r["how"] == "area" else 2 * REACH_RADIUS_M
        assert miss_m <= limit_m, (r, numbers)
    print(json.dumps({"gpsnav": numbers}))
    return numbers


def fly_readme_example(tmp_path: Path, model: str) -> tuple[dict[str, Any], Observer]:
    """The README's Rover example on a fresh SITL of ``model``: gpsnav's summary, observer."""
    with Sitl("ardurover", model, tmp_path) as sitl:
        run = sitl.gpsnav(*README_ROVER, "--telemetry", str(tmp_path / "run.csv"))
        obs = sitl.observer()
        obs.streams(WATCH)
        start = obs.last_vehicle_heartbeat()
        assert not start.base_mode & 128, "SITL started armed"
        summary = run.wait(240)
        assert_released_at_once(obs, PILOT_US)
        assert "pilot took over" not in run.log.text()
    return summary, obs


@pytest.mark.timeout(300)
@needs_sitl("ardurover")
@pytest.mark.parametrize("model", ["rover", "motorboat"])
def test_readme_rover_example_completes_the_mission(tmp_path: Path, model: str) -> None:
    summary, obs = fly_readme_example(tmp_path, model)
    assert_mission_flown(summary, obs)
