"""``--speed`` closed loop against the fake vehicle over real UDP (``gpsnav sim``): the straight
legs' speed from the fixes the vehicle sent (the telemetry CSV), item by item for a mission
with DO_CHANGE_SPEED, and the throttle left alone when no speed or throttle is given."""

from __future__ import annotations

import csv
import json
import os
import subprocess
from pathlib import Path
from typing import Any

import pytest
from helpers import SIM_WALL_TIMEOUT_S, assert_completes, gpsnav_cmd
from speed_legs import straight_leg_speeds, worst_error

from gpsnav.link.missions import load_mission

DATA = Path(__file__).parent / "data" / "missions"
BUNDLED = Path(__file__).parents[1] / "gpsnav" / "data" / "khartoum.waypoints"
TOLERANCE = 0.10
EXACT_GPS = "--vehicle-arg=--gps-noise=0"
"""Positions without noise, so a 2 s window's speed is the vehicle's (the controller holds
the GPS's Doppler speed, which the position noise does not touch)."""


def fixes(path: Path) -> list[tuple[float, float, float]]:
    """(s, lat, lon) of every fix in a telemetry CSV."""
    with path.open(encoding="utf-8") as f:
        return [
            (float(r["time_s"]), float(r["lat_deg"]), float(r["lon_deg"]))
            for r in csv.DictReader(f)
        ]


def run_sim(tmp_path: Path, *args: str) -> dict[str, Any]:
    """``gpsnav sim --json OUT ARGS`` with the INFO log (the speed hold's choice, the
    demand per leg) kept in ``_stderr``."""
    out = tmp_path / "run.json"
    proc = subprocess.run(
        gpsnav_cmd("sim", "--json", str(out), *args),
        capture_output=True,
        text=True,
        timeout=SIM_WALL_TIMEOUT_S,
        env={**os.environ, "MAVLINK20": "1"},
    )
    assert proc.returncode == 0, f"exit {proc.returncode}\n{proc.stderr[-3000:]}"
    summary: dict[str, Any] = json.loads(out.read_text(encoding="utf-8"))
    summary["_stderr"] = proc.stderr
    return summary


def legs_of(
    tmp_path: Path, mission_path: Path, *args: str, window_s: float = 2.0
) -> tuple[list[dict], list[float], str]:
    """Fly ``mission_path`` in ``gpsnav sim`` with ``args``; (straight legs measured over
    ``window_s``, speed per leg from the mission with --speed's where it has none, stderr)."""
    tel = tmp_path / "run.csv"
    summary = run_sim(tmp_path, "--mission", str(mission_path), "--telemetry", str(tel), *args)
    assert_completes(summary)
    mission = load_mission(mission_path)
    assert mission.home is not None
    wps = [(w.lat_deg, w.lon_deg) for w in mission.waypoints]
    home = (mission.home.lat_deg, mission.home.lon_deg)
    legs = straight_leg_speeds(fixes(tel), home, wps, window_s=window_s, heading_tol_deg=20.0)
    speed = float(args[args.index("--speed") + 1]) if "--speed" in args else 0.0
    print(f"speed fake {mission.name} {' '.join(args)}: {json.dumps(legs)}")
    return legs, [w.speed_mps or speed for w in mission.waypoints], summary["_stderr"]


@pytest.mark.timeout(120)
@pytest.mark.parametrize(("profile", "speed"), [("rover", 5.0), ("rover", 3.0), ("boat", 1.5)])
def test_sim_holds_the_speed_on_the_straight_legs(
    tmp_path: Path, profile: str, speed: float
) -> None:
    args = ("--profile", profile, "--speed", f"{speed:g}", EXACT_GPS)
    legs, demand, log = legs_of(tmp_path, BUNDLED, *args)
    assert len(legs) == len(demand), legs
    assert worst_error(legs, speed) <= TOLERANCE * speed, legs
    assert "held as ground speed by PI on the throttle" in log
    assert "CRUISE_THROTTLE" in log  # the fake vehicle's feed-forward pair, as SITL's


@pytest.mark.timeout(120)
def test_sim_flies_do_change_speed_item_by_item(tmp_path: Path) -> None:
    path = DATA / "do_change_speed.waypoints"
    legs, demand, log = legs_of(tmp_path, path, "--speed", "3", EXACT_GPS)
    assert demand == [3.0, 2.0, 2.0, 4.0]  # #1 --speed; #3, #5 DO_CHANGE_SPEED 2; #7 4
    assert [leg["leg"] for leg in legs] == [1, 2, 3, 4], legs
    for leg, d in zip(legs, demand, strict=True):
        assert abs(leg["mean_mps"] - d) <= TOLERANCE * d, (leg, d)
        assert leg["min_mps"] >= (1 - TOLERANCE) * d and leg["max_mps"] <= (1 + TOLERANCE) * d
    for line in ("speed 3 m/s on the leg to #1", "speed 2 m/s on the leg to #3",
                 "speed 4 m/s on the leg to #7"):  # fmt: skip
        assert line in log, log[-3000:]
    assert "speed 2 m/s on the leg to #5" not in log  # unchanged: not logged again


@pytest.mark.timeout(120)
def test_sim_throttle_pwm_with_speed_is_the_first_guess(tmp_path: Path) -> None:
    legs, _, log = legs_of(tmp_path, BUNDLED, "--speed", "5", "--throttle-pwm", "1700", EXACT_GPS)
    assert "--throttle-pwm 1700 µs taken for 5 m/s" in log
    assert worst_error(legs, 5.0) <= TOLERANCE * 5.0, legs


@pytest.mark.timeout(120)
def test_sim_holds_the_speed_with_gps_noise(tmp_path: Path) -> None:
    # the fake's default GPS: 1.5 m white noise per axis; the speed over 10 s windows
    legs, _, _ = legs_of(tmp_path, BUNDLED, "--speed", "4", "--seed", "2", window_s=10.0)
    assert len(legs) == 6, legs
    for leg in legs:
        assert abs(leg["mean_mps"] - 4.0) <= TOLERANCE * 4.0, leg


@pytest.mark.timeout(120)
def test_sim_without_speed_leaves_the_throttle_and_warns_of_the_mission_speeds(
    tmp_path: Path,
) -> None:
    # the pilot's stick holds the fake's cruise (8 m/s): DO_CHANGE_SPEED alone changes nothing
    legs, _, log = legs_of(tmp_path, DATA / "do_change_speed.waypoints")
    assert "not held without --speed (the throttle stays the pilot's)" in log
    assert "no throttle configured" in log
    assert all(abs(leg["mean_mps"] - 8.0) < 0.8 for leg in legs), legs


@pytest.mark.timeout(120)
def test_sim_says_when_the_vehicle_cannot_go_that_fast(tmp_path: Path) -> None:
    # the fake boat's top speed is 3 m/s: full throttle, a warning once, the mission flown
    legs, _, log = legs_of(tmp_path, BUNDLED, "--profile", "boat", "--speed", "4", EXACT_GPS)
    assert log.count("short of the 4 m/s asked: the vehicle cannot go that fast") == 1, log
    assert all(leg["max_mps"] < 3.1 for leg in legs), legs
