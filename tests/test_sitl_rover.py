"""gpsnav against real ArduPilot Rover SITL (ground rover and boat): the README's example.

Each test starts its own SITL (tests/sitl.py), runs ``gpsnav run`` against SERIAL0 over TCP
exactly as the README says, and watches the vehicle with an independent observer on SERIAL1.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from sitl import REPO, Observer, Sitl, driven_window, mission_numbers, needs_sitl, track

from gpsnav.link.missions import load_mission

MISSION = REPO / "gpsnav" / "data" / "khartoum.waypoints"
README_ROVER = (
    "--mission", str(MISSION), "--mode", "MANUAL", "--arm",
    "--throttle-pwm", "1650", "--turn-throttle-pwm", "1600",
)  # fmt: skip
"""The README's Rover SITL example's flags after --connect (telemetry and JSON aside)."""
REACH_RADIUS_M = 3.0
"""gpsnav's default reach radius."""
RC_OVERRIDE_TIME_MS = 3000
"""ArduPilot's RC_OVERRIDE_TIME default, in the vehicle's milliseconds."""
PILOT_US = {1: 1500, 3: 1500}
"""The pilot's steering and throttle in SITL (sticks centred): what a release returns to."""
WATCH = {"RC_CHANNELS": 10.0, "GLOBAL_POSITION_INT": 10.0}
"""What the observer watches (Hz of vehicle time)."""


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


def assert_released_at_once(obs: Observer, pilot_us: dict[int, int]) -> None:
    """Once gpsnav has gone, RC_CHANNELS is back to the pilot's values, and it went back well
    before the override would have lapsed by itself (RC_OVERRIDE_TIME of vehicle time)."""
    obs.wait("RC_CHANNELS", None, 10)  # one more, sent after gpsnav exited
    rows = [m for _, m in obs.history("RC_CHANNELS")]

    def pilots(m: Any) -> bool:
        return all(getattr(m, f"chan{c}_raw") == us for c, us in pilot_us.items())

    driven = [i for i, m in enumerate(rows) if not pilots(m)]
    assert driven, "the observer never saw the override"
    assert pilots(rows[-1]), rows[-1]
    last, back = rows[driven[-1]], rows[driven[-1] + 1]
    assert back.time_boot_ms - last.time_boot_ms < RC_OVERRIDE_TIME_MS / 3, (back, last)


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
