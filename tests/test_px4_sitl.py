"""gpsnav against real PX4 SITL (SIH): rover and airplane, seen by an independent observer.

Each test boots its own PX4 at a home of its choosing (SIH_LOC_LAT0/LON0), lets gpsnav set
the mode and arm (``--mode``, ``--arm``), drives a mission, and checks from the observer's
GLOBAL_POSITION_INT (PX4's own estimate, on its ground-station link) that every waypoint was
passed within the reach radius (rover) or 60 m (airplane), and that the vehicle was handed
back at the end and on SIGTERM: with MANUAL_CONTROL, the stick stops, which PX4 itself
reports by leaving the stick mode for its manual-control-loss failsafe.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from px4_sitl import (
    AIRPLANE,
    ALTCTL,
    AUTO,
    AUTO_TAKEOFF,
    MANUAL,
    ROVER,
    Observer,
    Px4,
    needs_px4,
    px4_mode,
)
from sitl import closest_approach_m, path_length_m

from gpsnav.guidance.geodesy import destination

pytestmark = [pytest.mark.sitl, needs_px4]

HOME = (15.5, 32.53)
"""Khartoum, the paper's test area (the default SIH home is Zurich)."""
ROVER_RADIUS_M = 3.0
"""gpsnav's default reach radius: the rover must pass every waypoint within it."""
PLANE_MISS_M = 60.0
"""The airplane must pass every waypoint within this (its turn is tens of metres wide)."""


def mission(
    tmp_path: Path, legs: list[tuple[float, float]]
) -> tuple[Path, list[tuple[float, float]]]:
    """A CSV mission of ``legs`` (bearing °, length m) from HOME; the file and the points."""
    points, here = [], HOME
    for bearing_deg, length_m in legs:
        here = destination(*here, bearing_deg, length_m)
        points.append(here)
    path = tmp_path / "mission.csv"
    path.write_text("lat,lon\n" + "".join(f"{a:.7f},{b:.7f}\n" for a, b in points))
    return path, points


def in_mode(main: int, sub: int = 0) -> object:
    return lambda m: px4_mode(m.custom_mode) == (main, sub)


def handed_back(obs: Observer, since: int, mode: tuple[int, int]) -> None:
    """PX4 left the stick ``mode`` after ``since``: it no longer gets gpsnav's stick."""
    obs.wait(
        "HEARTBEAT",
        lambda m: px4_mode(m.custom_mode) != mode,
        10,
        since,
        what=f"out of mode {mode} (manual control lost)",
    )


def take_off(obs: Observer) -> None:
    """The airplane up to 20 m: PX4 takes off on its own in AUTO.TAKEOFF, then loiters."""
    obs.ready()
    obs.set_mode(AUTO, AUTO_TAKEOFF)
    obs.arm()
    obs.wait("GLOBAL_POSITION_INT", lambda m: m.relative_alt > 20_000, 90, what="at 20 m")


def report(name: str, summary: dict, points: list, track: list, tmp_path: Path) -> dict:
    """The numbers a closing note compares with ArduPilot's; printed and written as JSON."""
    points_t = [(0.0, lat, lon) for lat, lon, _ in track]  # sitl's (time, lat, lon) track
    misses = [closest_approach_m(points_t, *p) for p in points]
    out = {
        "vehicle": name,
        "reached": len(summary["reached"]),
        "waypoints": summary["waypoints"],
        "worst_miss_m": round(max(misses), 2),
        "misses_m": [round(m, 2) for m in misses],
        "path_ratio": summary["path_ratio"],
        "observer_path_m": round(path_length_m(points_t), 1),
        "ideal_length_m": summary["ideal_length_m"],
        "time_s": round(summary["reached"][-1]["time_s"] - summary["events"][0]["time_s"], 1)
        if summary["reached"]
        else None,
    }
    print(f"PX4 {name}: {json.dumps(out)}")
    (tmp_path / f"{name}-report.json").write_text(json.dumps(out, indent=2))
    return out


@pytest.mark.timeout(300)
def test_rover_drives_a_mission_by_manual_control_and_is_handed_back(tmp_path: Path) -> None:
    csv, points = mission(tmp_path, [(0, 30), (90, 30), (200, 40)])
    with Px4(ROVER, tmp_path, HOME) as px4:
        obs = px4.observer()
        since = obs.mark()
        run = px4.gpsnav(
            "--mission", str(csv), "--mode", "MANUAL", "--arm",
            "--throttle-pwm", "2000", "--turn-throttle-pwm", "1800",
        )  # fmt: skip
        obs.heartbeat(lambda m: m.base_mode & 128 and in_mode(MANUAL)(m), 30, "armed in MANUAL")
        summary = run.wait(180)
        end = obs.mark()
        handed_back(obs, end, (MANUAL, 0))  # at the end of the mission
        log = run.log.text()
        assert "output MANUAL_CONTROL" in log
        assert summary["all_reached"], log[-2000:]
        out = report("rover", summary, points, obs.positions(since), tmp_path)
        assert out["worst_miss_m"] <= ROVER_RADIUS_M, out

        # on SIGTERM: gpsnav takes the rover back into MANUAL, drives, and is stopped
        csv2, _ = mission(tmp_path, [(0, 500)])
        again = px4.gpsnav("--mission", str(csv2), "--mode", "MANUAL", "--arm",
                           "--throttle-pwm", "2000", name="sigterm")  # fmt: skip
        obs.heartbeat(in_mode(MANUAL), 20, "back in MANUAL")
        again.log.wait_for("→ steering", 20)
        stopped = obs.mark()
        summary2 = again.stop()
        assert again.proc.returncode == 0 and summary2 is not None
        assert summary2["stopped_because"] == "signal SIGTERM"
        handed_back(obs, stopped, (MANUAL, 0))


@pytest.mark.timeout(300)
def test_airplane_takes_off_then_flies_a_mission_in_altctl(tmp_path: Path) -> None:
    csv, points = mission(tmp_path, [(0, 250), (90, 250), (225, 250)])
    with Px4(AIRPLANE, tmp_path, HOME) as px4:
        obs = px4.observer()
        take_off(obs)
        since = obs.mark()
        args = ("--mission", str(csv), "--mode", "ALTCTL", "--arm",
                "--radius", "30", "--limit", "60", "--gain", "1.5")  # fmt: skip
        run = px4.gpsnav(*args)
        obs.heartbeat(in_mode(ALTCTL), 20, "in ALTCTL")
        summary = run.wait(200)
        end = obs.mark()
        handed_back(obs, end, (ALTCTL, 0))
        assert "output MANUAL_CONTROL" in run.log.text()
        assert summary["all_reached"], run.log.text()[-2000:]
        track = obs.positions(since)
        assert min(alt for _, _, alt in track) > 5.0  # it flew the whole way
        out = report("airplane", summary, points, track, tmp_path)
        assert out["worst_miss_m"] <= PLANE_MISS_M, out

        again = px4.gpsnav(*args, name="sigterm")
        obs.heartbeat(in_mode(ALTCTL), 20, "back in ALTCTL")
        again.log.wait_for("→ steering", 20)
        stopped = obs.mark()
        summary2 = again.stop()
        assert again.proc.returncode == 0 and summary2 is not None
        assert summary2["stopped_because"] == "signal SIGTERM"
        handed_back(obs, stopped, (ALTCTL, 0))


@pytest.mark.timeout(120)
def test_neither_output_works_says_which_parameter_to_set(tmp_path: Path) -> None:
    """COM_RC_IN_MODE 0 (RC only) without an RC map: PX4 would ignore both outputs."""
    csv, _ = mission(tmp_path, [(0, 30)])
    with Px4(ROVER, tmp_path, HOME, {"COM_RC_IN_MODE": 0}) as px4:
        px4.observer()
        run = px4.gpsnav("--mission", str(csv), "--mode", "MANUAL", "--arm")
        assert run.proc.wait(60) == 2
        log = run.log.text()
        assert "set COM_RC_IN_MODE = 1" in log and "RC_MAP_ROLL" in log, log
        assert "armed" not in log  # nothing was sent that PX4 would ignore


RC_SET_UP = {"COM_RC_IN_MODE": 0, "RC_CHAN_CNT": 4, "RC_MAP_ROLL": 1, "RC_MAP_PITCH": 2,
             "RC_MAP_THROTTLE": 3, "RC_MAP_YAW": 4}  # fmt: skip
"""A PX4 set up for RC (as after an RC calibration): it then steers by RC_CHANNELS_OVERRIDE."""


@pytest.mark.timeout(240)
def test_rover_set_up_for_rc_is_driven_by_rc_override(tmp_path: Path) -> None:
    csv, points = mission(tmp_path, [(45, 30), (180, 25)])
    with Px4(ROVER, tmp_path, HOME, RC_SET_UP) as px4:
        obs = px4.observer()
        since = obs.mark()
        run = px4.gpsnav("--mission", str(csv), "--mode", "MANUAL", "--arm",
                         "--throttle-pwm", "2000", "--turn-throttle-pwm", "1800")  # fmt: skip
        # the override is PX4's RC input: the observer sees gpsnav's pulses in RC_CHANNELS
        obs.wait("RC_CHANNELS", lambda m: m.chancount >= 4 and m.chan3_raw == 2000, 30,
                 what="with gpsnav's throttle")  # fmt: skip
        summary = run.wait(120)
        end = obs.mark()
        handed_back(obs, end, (MANUAL, 0))
        assert "output RC_CHANNELS_OVERRIDE" in run.log.text()
        assert summary["all_reached"], run.log.text()[-2000:]
        out = report("rover-rc", summary, points, obs.positions(since), tmp_path)
        assert out["worst_miss_m"] <= ROVER_RADIUS_M, out
