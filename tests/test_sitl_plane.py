"""gpsnav flies real ArduPilot Plane SITL: the test takes off, gpsnav steers the roll stick.

The test's own ground station (the observer, on SERIAL0) arms the plane in FBWA, takes off
with ArduPlane's TAKEOFF mode and switches to CRUISE (roll stick = bank angle, altitude and
speed held); then ``gpsnav run`` on SERIAL1 flies a plane-sized loop (legs 900–1000 m)
through every waypoint and hands the roll stick back.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from sitl import (
    REPO,
    Sitl,
    assert_released_at_once,
    driven_window,
    mission_numbers,
    needs_sitl,
    track,
)

from gpsnav.link.missions import load_mission

PLANE_MISSION = REPO / "tests" / "data" / "sitl" / "plane_loop.waypoints"
"""Four legs of 900–1000 m from home, turns of 70°, 90° and 90°."""
HOME_ALT_M = 381.0
CLIMB_M = 40.0
"""Height above home (m) that counts as taken off (TKOFF_ALT is 50 m)."""
PILOT_US = {1: 1500}
"""The pilot's roll stick, centred."""
PASS_LIMIT_M = 150.0
"""A plane turning at the deflection limit (about 10° of bank in CRUISE, a 270 m radius)
passes a waypoint off to the side; the closest approach must stay within this (m)."""


@pytest.mark.timeout(240)
@needs_sitl("arduplane")
@pytest.mark.parametrize("mode", ["CRUISE", "FBWB"])
def test_gpsnav_flies_a_plane_through_every_waypoint_on_the_roll_stick(
    tmp_path: Path, mode: str
) -> None:
    with Sitl("arduplane", "plane", tmp_path) as sitl:
        obs = sitl.observer(serial=0)
        obs.streams({"RC_CHANNELS": 10.0, "GLOBAL_POSITION_INT": 10.0, "VFR_HUD": 2.0})
        obs.set_mode("FBWA")
        obs.arm()
        obs.set_mode("TAKEOFF")
        obs.wait("VFR_HUD", lambda m: m.alt >= HOME_ALT_M + CLIMB_M, 60, what="climbed out")
        obs.set_mode(mode)
        run = sitl.gpsnav("--mission", str(PLANE_MISSION), serial=1)
        summary = run.wait(180)
        assert_released_at_once(obs, PILOT_US)
        log = run.log.text()
        assert f"roll channel 1: MAV_TYPE 1 in {mode}" in log
        assert "deflection limit on that stick: duty 127 ± 20 = 1422…1579 µs" in log
        mission = load_mission(str(PLANE_MISSION))
        assert summary["all_reached"], summary["reached"]
        assert mission.home is not None
        wps = [(w.lat_deg, w.lon_deg) for w in mission.waypoints]
        home = (mission.home.lat_deg, mission.home.lon_deg)
        numbers = mission_numbers(track(obs, driven_window(obs, PILOT_US)), wps, home)
        assert numbers["worst_miss_m"] <= PASS_LIMIT_M, numbers
        print(json.dumps({"gpsnav": numbers, "mode": mode}))
