"""``--speed`` on the real autopilots: ArduPilot Rover SITL and PX4 SIH rover hold 3 m/s
±10 % on the straight legs, measured from an independent observer's track (its
GLOBAL_POSITION_INT, the autopilot's own position estimate), not from gpsnav's log.

PX4's SIH rover (airframe 10045) tops out at 2.7 m/s at full throttle in MANUAL with its
linear drag SIH_KDV = 50 N/(m/s) (measured), so the PX4 test boots it with SIH_KDV = 20: a
rover that can go faster than the demand, as a real one set up for 3 m/s would.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from px4_sitl import MANUAL, ROVER, Px4, needs_px4, px4_mode
from sitl import (
    MISSION,
    PILOT_US,
    WATCH,
    Sitl,
    assert_released_at_once,
    needs_sitl,
    take_off_plane,
    track,
)
from speed_legs import straight_leg_speeds, worst_error

from gpsnav.guidance.geodesy import destination
from gpsnav.link.missions import load_mission

pytestmark = pytest.mark.sitl

SPEED_MPS = 3.0
TOLERANCE = 0.10
"""±10 % of the demand, every window of every straight leg."""
DATA = Path(__file__).parent / "data" / "missions"
PX4_HOME = (15.5, 32.53)
PX4_PARAMS = {"SIH_KDV": 20.0}
"""SIH's linear drag (N per m/s) for a rover whose full throttle is above 3 m/s."""


def report(name: str, legs: list[dict[str, Any]], demand: Any, tmp_path: Path) -> float:
    """Print and keep the per-leg numbers; the worst |speed − demand| (m/s)."""
    worst = worst_error(legs, demand)
    means = [leg["mean_mps"] for leg in legs]
    out = {"vehicle": name, "demand_mps": demand, "legs": legs, "worst_error_mps": worst}
    out["mean_of_legs_mps"] = round(sum(means) / len(means), 3)
    print(f"speed {name}: {json.dumps(out)}")
    (tmp_path / f"{name}-speed.json").write_text(json.dumps(out, indent=2))
    return worst


@pytest.mark.timeout(400)
@needs_sitl("ardurover")
@pytest.mark.parametrize("model", ["rover", "motorboat"])
def test_ardupilot_rover_holds_3_mps_on_the_straight_legs(tmp_path: Path, model: str) -> None:
    mission = load_mission(MISSION)
    assert mission.home is not None
    with Sitl("ardurover", model, tmp_path) as sitl:
        run = sitl.gpsnav(
            "--mission", str(MISSION), "--mode", "MANUAL", "--arm", "--speed", f"{SPEED_MPS:g}"
        )
        obs = sitl.observer()
        obs.streams(WATCH)
        summary = run.wait(300)
        log = run.log.text()
        # steering and throttle back to the pilot's at once, as with --throttle-pwm
        assert_released_at_once(obs, PILOT_US)
    assert summary["all_reached"], log[-2000:]
    assert "held as ground speed by PI on the throttle" in log
    assert "CRUISE_THROTTLE 30 % / CRUISE_SPEED 5 m/s" in log  # rover.parm's
    wps = [(w.lat_deg, w.lon_deg) for w in mission.waypoints]
    legs = straight_leg_speeds(track(obs), (mission.home.lat_deg, mission.home.lon_deg), wps)
    assert len(legs) == len(wps), legs
    assert report(f"ardupilot-{model}", legs, SPEED_MPS, tmp_path) <= TOLERANCE * SPEED_MPS, legs


@pytest.mark.timeout(400)
@needs_sitl("ardurover")
def test_ardupilot_rover_flies_do_change_speed_item_by_item(tmp_path: Path) -> None:
    path = DATA / "do_change_speed.waypoints"
    mission = load_mission(path)
    assert mission.home is not None
    demand = [w.speed_mps or SPEED_MPS for w in mission.waypoints]
    with Sitl("ardurover", "rover", tmp_path) as sitl:
        run = sitl.gpsnav(
            "--mission", str(path), "--mode", "MANUAL", "--arm", "--speed", f"{SPEED_MPS:g}"
        )
        obs = sitl.observer()
        obs.streams(WATCH)
        summary = run.wait(300)
    assert summary["all_reached"], run.log.text()[-2000:]
    wps = [(w.lat_deg, w.lon_deg) for w in mission.waypoints]
    legs = straight_leg_speeds(track(obs), (mission.home.lat_deg, mission.home.lon_deg), wps)
    assert [leg["leg"] for leg in legs] == list(range(1, len(wps) + 1)), legs
    worst = report("ardupilot-rover-do-change-speed", legs, demand, tmp_path)
    assert worst <= TOLERANCE * max(demand), legs
    for leg, d in zip(legs, demand, strict=True):
        assert abs(leg["mean_mps"] - d) <= TOLERANCE * d, (leg, d)


@pytest.mark.timeout(400)
@needs_px4
def test_px4_rover_holds_3_mps_on_the_straight_legs(tmp_path: Path) -> None:
    legs_m = [(0, 120), (90, 120), (180, 120), (270, 100)]
    points, here = [], PX4_HOME
    for bearing, dist in legs_m:
        here = destination(*here, bearing, dist)
        points.append(here)
    csv = tmp_path / "mission.csv"
    csv.write_text("lat,lon\n" + "".join(f"{a:.7f},{b:.7f}\n" for a, b in points))
    with Px4(ROVER, tmp_path, PX4_HOME, params=PX4_PARAMS) as px4:
        obs = px4.observer()
        since = obs.mark()
        run = px4.gpsnav(
            "--mission", str(csv), "--mode", "MANUAL", "--arm", "--speed", f"{SPEED_MPS:g}"
        )
        obs.heartbeat(
            lambda m: m.base_mode & 128 and px4_mode(m.custom_mode) == (MANUAL, 0), 30, "armed"
        )
        summary = run.wait(300)
        log = run.log.text()
        rows = obs.history("GLOBAL_POSITION_INT", since)
    assert summary["all_reached"], log[-2000:]
    assert "output MANUAL_CONTROL" in log and "held as ground speed by PI" in log
    points_t = [(m.time_boot_ms * 1e-3, m.lat * 1e-7, m.lon * 1e-7) for _, m in rows]
    legs = straight_leg_speeds(points_t, PX4_HOME, points)
    assert len(legs) == len(points), legs
    assert report("px4-rover", legs, SPEED_MPS, tmp_path) <= TOLERANCE * SPEED_MPS, legs


PLANE_MISSION = Path(__file__).parent / "data" / "sitl" / "plane_loop.waypoints"
PLANE_SPEED_MPS = 16.0
"""Between plane.parm's AIRSPEED_MIN 10 and AIRSPEED_MAX 30, well off its cruise 22; on
ArduPlane's 0.2 m/s grid of stick percent, so the stick asks for exactly this."""
AIRSPEED_TOLERANCE_MPS = 0.3
"""|mean VFR_HUD airspeed − demand| (m/s): TECS's own hold, the loop's turns included. A
stick mapped from 1000 µs instead of RC3_MIN + RC3_DZ asked for 15.4 m/s here."""


@pytest.mark.timeout(300)
@needs_sitl("arduplane")
def test_ardupilot_plane_in_fbwb_holds_the_airspeed_the_stick_asks(tmp_path: Path) -> None:
    mission = load_mission(PLANE_MISSION)
    assert mission.home is not None
    with Sitl("arduplane", "plane", tmp_path) as sitl:
        obs = sitl.observer(serial=0)
        obs.streams({"RC_CHANNELS": 10.0, "GLOBAL_POSITION_INT": 10.0, "VFR_HUD": 10.0})
        take_off_plane(obs, sitl, "FBWB")
        since = obs.mark()
        run = sitl.gpsnav("--mission", str(PLANE_MISSION), "--speed", f"{PLANE_SPEED_MPS:g}",
                          serial=1)  # fmt: skip
        summary = run.wait(200)
        log = run.log.text()
        huds = [m for _, m in obs.history("VFR_HUD", since)]
    assert summary["all_reached"], log[-2000:]
    # plane.parm's RC3_MIN 1000, MAX 2000 and Plane's RC3_DZ 30: the stick reads from 1030
    assert "held as airspeed 16 m/s" in log and "10…30 m/s on 1030…2000 µs" in log
    wps = [(w.lat_deg, w.lon_deg) for w in mission.waypoints]
    home = (mission.home.lat_deg, mission.home.lon_deg)
    # the plane needs a few hundred metres to slow from 22 to 16 m/s: legs 2 on
    legs = straight_leg_speeds(track(obs), home, wps, margin_m=150.0, window_s=5.0)
    settled = [leg for leg in legs if leg["leg"] >= 2]
    # held from when it first reaches the demand (the slow-down from cruise, longer in vehicle
    # time when the stick comes late on a loaded machine, is not the hold), in the first third
    speeds = [m.airspeed for m in huds]
    settle = next(
        i for i, v in enumerate(speeds) if abs(v - PLANE_SPEED_MPS) <= AIRSPEED_TOLERANCE_MPS
    )
    assert settle <= len(speeds) // 3, (settle, len(speeds))
    air = speeds[settle:]
    air_mean = sum(air) / len(air)
    report("ardupilot-plane-fbwb", legs, PLANE_SPEED_MPS, tmp_path)
    print(f"speed ardupilot-plane-fbwb: VFR_HUD airspeed mean {air_mean:.2f} m/s (once settled)")
    assert len(settled) >= 2, legs
    assert worst_error(settled, PLANE_SPEED_MPS) <= TOLERANCE * PLANE_SPEED_MPS, legs
    assert abs(air_mean - PLANE_SPEED_MPS) <= AIRSPEED_TOLERANCE_MPS, air_mean
