"""A safe end on real ArduPilot SITL: the mode gpsnav leaves the vehicle in (--on-complete).

Rover: the README's example; after the last waypoint gpsnav sets HOLD, sees it in the
heartbeat, then releases: the rover stops and stays. Plane: the 1 km loop in FBWB at cruise;
after it gpsnav sets LOITER and the plane circles the spot where the mission ended (the last
waypoint) instead of flying on with centred sticks. Each test prints its numbers (JSON) for
docs/safe-end.md.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import pytest
from px4_sitl import AUTO as PX4_AUTO
from px4_sitl import AUTO_LOITER as PX4_AUTO_LOITER
from px4_sitl import AUTO_RTL as PX4_AUTO_RTL
from px4_sitl import ROVER as PX4_ROVER
from px4_sitl import Px4, needs_px4, px4_mode
from sitl import (
    MISSION,
    PILOT_US,
    README_ROVER,
    REPO,
    WATCH,
    Observer,
    Sitl,
    assert_released_at_once,
    is_autopilot,
    needs_sitl,
    take_off_plane,
)

from gpsnav.guidance.geodesy import destination, distance_m
from gpsnav.link.missions import load_mission

PLANE_LOOP = REPO / "tests" / "data" / "sitl" / "plane_loop.waypoints"
"""Four legs of 900–1000 m from home (as test_sitl_plane.py)."""
ROVER_HOLD_LIMIT_S = 3.0
"""Vehicle seconds from the last waypoint reached to HOLD in the heartbeat (issue 20: "within
a few seconds")."""
ROVER_STOP_S = 10.0
"""Vehicle seconds from HOLD to standing still: HOLD cuts the throttle and the SITL rover
coasts down from its 5 m/s cruise (measured 8.5 s, 7 m)."""
ROVER_STAY_M = 15.0
"""How far (m) from the last waypoint the rover may end up (the coast)."""
STILL_MPS = 0.1
"""Ground speed (m/s) below which the rover counts as standing still."""
PLANE_WATCH_S = 120.0
"""Vehicle seconds the plane is watched after gpsnav's end (the issue's 120 s)."""
PLANE_NEAR_M = 400.0
"""The plane stays within this (m) of the last waypoint: LOITER's circle (WP_LOITER_RAD 80 m
in plane.parm) around where it entered it, plus the turn into the circle at 22 m/s."""


def mode_of(m: Any) -> str:
    """The ArduPilot mode name of heartbeat ``m``."""
    from pymavlink import mavutil

    return str(mavutil.mode_mapping_bynumber(m.type).get(m.custom_mode))


def positions(obs: Observer, since_s: float = 0.0) -> list[tuple[float, float, float]]:
    """(vehicle s, lat, lon) of every GLOBAL_POSITION_INT from vehicle second ``since_s``."""
    return [
        (m.time_boot_ms * 1e-3, m.lat * 1e-7, m.lon * 1e-7)
        for _, m in obs.history("GLOBAL_POSITION_INT")
        if m.time_boot_ms * 1e-3 >= since_s
    ]


def vehicle_s_at(obs: Observer, wall_s: float) -> float:
    """Vehicle seconds of the first GLOBAL_POSITION_INT that arrived at or after ``wall_s``."""
    for t, m in obs.history("GLOBAL_POSITION_INT"):
        if t >= wall_s:
            return float(m.time_boot_ms) * 1e-3
    raise AssertionError("no position after that time")


def first_in_mode(obs: Observer, name: str) -> float:
    """Wall arrival (s) of the first vehicle heartbeat in mode ``name``."""
    for t, m in obs.history("HEARTBEAT"):
        if is_autopilot(m) and mode_of(m) == name:
            return t
    raise AssertionError(f"no heartbeat in {name}")


@pytest.mark.timeout(300)
@needs_sitl("ardurover")
@pytest.mark.parametrize(
    ("model", "mode", "creep_m"), [("rover", "HOLD", 0.5), ("motorboat", "LOITER", 3.0)]
)
def test_the_rover_stops_in_hold_within_seconds_of_the_last_waypoint(
    tmp_path: Path, model: str, mode: str, creep_m: float
) -> None:
    """A rover stops in HOLD and stays; a boat (wind 3 m/s, tide 0.5 m/s in motorboat.parm)
    LOITERs, HOLD would let it drift: it drifts to LOIT_RADIUS (2 m) and is driven back
    (measured: 1.97 m moved once it first stood still)."""
    mission = load_mission(str(MISSION))
    last = mission.waypoints[-1]
    with Sitl("ardurover", model, tmp_path) as sitl:
        run = sitl.gpsnav(*README_ROVER)
        obs = sitl.observer()
        obs.streams({**WATCH, "VFR_HUD": 10.0})
        summary = run.wait(240)
        assert summary["all_reached"], summary["reached"]
        end = summary["on_complete"]
        assert end["mode"] == mode and end["confirmed"], end
        assert "set and confirmed" in run.log.text()
        assert_released_at_once(obs, PILOT_US)
        hold_s = vehicle_s_at(obs, first_in_mode(obs, mode))
        # the last waypoint reached: the first position within the reach radius of it (+1 m)
        track = positions(obs)
        near = [p for p in track if distance_m(p[1], p[2], last.lat_deg, last.lon_deg) <= 4.0]
        assert near, "the rover never came within 4 m of the last waypoint"
        before = [p[0] for p in near if p[0] <= hold_s]
        reached_s = min(before) if before else near[0][0]
        # watch 30 s of vehicle time in HOLD: stopped, staying where it stopped
        obs.wait(
            "GLOBAL_POSITION_INT", lambda m: m.time_boot_ms * 1e-3 >= hold_s + 30.0, 60,
            what="30 s after HOLD",
        )  # fmt: skip
        after = positions(obs, hold_s)
        dists = [distance_m(p[1], p[2], last.lat_deg, last.lon_deg) for p in after]
        speeds = [
            (m.time_boot_ms * 1e-3, (m.vx**2 + m.vy**2) ** 0.5 / 100.0)
            for _, m in obs.history("GLOBAL_POSITION_INT")
            if m.time_boot_ms * 1e-3 >= hold_s
        ]
        stopped = [t for t, v in speeds if v < STILL_MPS]
        assert stopped, speeds[-5:]
        still = [p for p in after if p[0] >= stopped[0]]
        crept_m = max(distance_m(p[1], p[2], still[0][1], still[0][2]) for p in still)
        numbers = {
            "hold_after_last_waypoint_s": round(hold_s - reached_s, 2),
            "stopped_after_hold_s": round(stopped[0] - hold_s, 2),
            "dist_at_hold_m": round(dists[0], 2),
            "dist_max_30s_m": round(max(dists), 2),
            "dist_end_m": round(dists[-1], 2),
            "moved_once_stopped_m": round(crept_m, 2),
            "on_complete": end,
            "mode_after_30s": obs.mode(),
        }
        print(json.dumps({"rover_end": numbers, "model": model}))
        assert obs.mode() == mode
        assert hold_s - reached_s <= ROVER_HOLD_LIMIT_S, numbers
        assert stopped[0] - hold_s <= ROVER_STOP_S, numbers
        assert max(dists) <= ROVER_STAY_M, numbers
        assert crept_m <= creep_m, numbers


@pytest.mark.timeout(420)
@needs_sitl("arduplane")
@pytest.mark.parametrize("on_complete", ["auto", "release"])
def test_the_plane_circles_near_the_last_waypoint_after_the_mission(
    tmp_path: Path, on_complete: str
) -> None:
    """auto: LOITER, near; release (the old end, for comparison): FBWB flies on, far."""
    mission = load_mission(str(PLANE_LOOP))
    last = mission.waypoints[-1]
    with Sitl("arduplane", "plane", tmp_path) as sitl:
        obs = sitl.observer(serial=0)
        obs.streams({"RC_CHANNELS": 10.0, "GLOBAL_POSITION_INT": 2.0, "VFR_HUD": 2.0})
        take_off_plane(obs, sitl, "FBWB")
        run = sitl.gpsnav(
            "--mission", str(PLANE_LOOP), "--on-complete", on_complete, serial=1
        )  # fmt: skip
        summary = run.wait(240)
        ended = time.monotonic()
        assert summary["all_reached"], summary["reached"]
        end = summary.get("on_complete")
        if on_complete == "auto":
            assert end is not None and end["mode"] == "LOITER" and end["confirmed"], end
        assert_released_at_once(obs, {1: 1500})
        obs.wait("GLOBAL_POSITION_INT", None, 10)  # one after the end
        end_s = vehicle_s_at(obs, ended)
        obs.wait(
            "GLOBAL_POSITION_INT", lambda m: m.time_boot_ms * 1e-3 >= end_s + PLANE_WATCH_S,
            PLANE_WATCH_S, what=f"{PLANE_WATCH_S:g} s after the end",
        )  # fmt: skip
        after = positions(obs, end_s)
        dists = [(p[0] - end_s, distance_m(p[1], p[2], last.lat_deg, last.lon_deg)) for p in after]
        every_10s = [round(d) for t, d in dists if abs(t - round(t / 10) * 10) < 0.26][::1]
        # the circle's centre: the mean of the positions over whole turns (≈ 120 s)
        centre = (sum(p[1] for p in after) / len(after), sum(p[2] for p in after) / len(after))
        numbers = {
            "centre_from_last_waypoint_m": round(distance_m(*centre, last.lat_deg, last.lon_deg)),
            "dist_at_end_m": round(dists[0][1], 1),
            "dist_max_m": round(max(d for _, d in dists), 1),
            "dist_at_120s_m": round(dists[-1][1], 1),
            "dist_every_10s_m": every_10s,
            "on_complete": end,
            "mode_at_120s": obs.mode(),
        }
        print(json.dumps({"plane_end": numbers, "on_complete": on_complete}))
        if on_complete == "release":
            assert obs.mode() == "FBWB"
            assert dists[-1][1] > PLANE_NEAR_M, numbers  # flying on, as issue 20 found
            return
        assert obs.mode() == "LOITER"
        assert max(d for _, d in dists) <= PLANE_NEAR_M, numbers


@pytest.mark.timeout(300)
@pytest.mark.sitl
@needs_px4
@pytest.mark.parametrize("except_hold", [False, True])
def test_the_px4_rover_ends_in_auto_loiter(tmp_path: Path, except_hold: bool) -> None:
    """PX4 SIH rover: gpsnav drives two legs by MANUAL_CONTROL, sets AUTO.LOITER (PX4's
    Hold), sees it in the heartbeat and stops its stick. PX4's defaults count that as manual
    control lost in Hold too: Hold for COM_FAIL_ACT_T, then Return (NAV_RCL_ACT 2), as gpsnav
    warns. With COM_RCL_EXCEPT's Hold bit PX4 stays in AUTO.LOITER where it ended."""
    home = (15.5, 32.53)
    a = destination(*home, 0.0, 30.0)
    last = destination(*a, 90.0, 30.0)
    csv = tmp_path / "mission.csv"
    csv.write_text("lat,lon\n" + "".join(f"{p[0]:.7f},{p[1]:.7f}\n" for p in (a, last)))
    params = {"COM_RCL_EXCEPT": 2} if except_hold else {}
    with Px4(PX4_ROVER, tmp_path, home, params) as px4:
        obs = px4.observer()
        run = px4.gpsnav(
            "--mission", str(csv), "--mode", "MANUAL", "--arm", "--throttle-pwm", "2000",
            "--turn-throttle-pwm", "1800",
        )  # fmt: skip
        summary = run.wait(180)
        ended = obs.mark()
        assert summary["all_reached"], run.log.text()[-2000:]
        end = summary["on_complete"]
        assert (end["mode"], end["confirmed"]) == ("AUTO.LOITER", True), end
        loiter = (PX4_AUTO, PX4_AUTO_LOITER)
        # 20 s of PX4's heartbeats after gpsnav's stick stopped: still in AUTO.LOITER
        first = obs.wait("HEARTBEAT", None, 10, ended)
        t0 = time.monotonic()
        modes = {px4_mode(first.custom_mode)}
        while time.monotonic() - t0 < 20.0:
            modes.add(px4_mode(obs.wait("HEARTBEAT", None, 5).custom_mode))
        track = obs.positions(ended)
        dists = [distance_m(lat, lon, *last) for lat, lon, _ in track]
        numbers = {
            "on_complete": end,
            "modes_after": sorted(modes),
            "dist_at_end_m": round(dists[0], 2),
            "dist_max_20s_m": round(max(dists), 2),
            "dist_end_m": round(dists[-1], 2),
            "texts": obs.statustext()[-6:],
        }
        print(json.dumps({"px4_rover_end": numbers, "COM_RCL_EXCEPT": params}))
        if not except_hold:
            assert "set COM_RCL_EXCEPT bit 1" in end["warning"], end
            assert modes == {loiter, (PX4_AUTO, PX4_AUTO_RTL)}, numbers  # its failsafe
            return
        assert "warning" not in end, end
        assert modes == {loiter}, numbers
        assert max(dists) <= ROVER_STAY_M, numbers
