"""The track law's prior turn radius from the vehicle's own TURN_RADIUS (ArduPilot Rover's
radius at 100 % steering), scaled to gpsnav's deflection limit: the closed forms, the law's
rules for taking it, and the fake vehicle's parameter against its own geometry (as SITL's
0.9 m is its model's full-lock radius: tests/test_sitl_track.py flies from it)."""

from __future__ import annotations

import math
import subprocess

import pytest
from helpers import SIM_WALL_TIMEOUT_S, gpsnav_cmd

from fake_vehicle.model import PROFILES
from gpsnav.guidance.law import GuidanceParams
from gpsnav.guidance.mission import Waypoint
from gpsnav.guidance.track import TURN_RADIUS_PRIOR_M, TrackLaw, TrackParams
from gpsnav.guidance.turn_radius import FULL_LOCK_STEER_DEG, radius_at_limit_m
from gpsnav.pwm.duty import NEUTRAL_BYTE
from gpsnav.pwm.servo import ServoChannel

SITL_FRACTION = (1579 - 1500 - 30) / (2000 - 1500 - 30)
"""Rover SITL in MANUAL: RC1 1579 µs (byte 107) beyond RC1_DZ 30 µs of RC1 1000…2000: 10.4 %
of full steering (SERVO1 1552 µs, measured)."""


def test_at_full_steering_it_is_the_full_lock_radius() -> None:
    assert radius_at_limit_m(0.9, 1.0) == pytest.approx(0.9)


def test_a_bicycle_at_a_fraction_of_its_lock() -> None:
    wheelbase_m, fraction = 2.6, 0.157
    full_m = wheelbase_m / math.tan(math.radians(FULL_LOCK_STEER_DEG))
    expected = wheelbase_m / math.tan(math.radians(fraction * FULL_LOCK_STEER_DEG))
    assert radius_at_limit_m(full_m, fraction) == pytest.approx(expected, rel=1e-9)


def test_for_sitls_rover_model_the_prior_errs_wide_not_narrow() -> None:
    # SIM_Rover: turn circle 1.8 m · sin 35° / sin(s · 35°) (diameter), 8.1 m radius measured
    sitl_m = 0.9 * math.sin(math.radians(35.0)) / math.sin(math.radians(SITL_FRACTION * 35.0))
    assert sitl_m == pytest.approx(8.1, abs=0.1)
    assert sitl_m < radius_at_limit_m(0.9, SITL_FRACTION) < 1.3 * sitl_m


@pytest.mark.parametrize("full_m, fraction", [(0.0, 0.5), (-1.0, 0.5), (1.0, 0.0), (1.0, 1.5)])
def test_bad_numbers_are_refused(full_m: float, fraction: float) -> None:
    with pytest.raises(ValueError):
        radius_at_limit_m(full_m, fraction)


def law(track: TrackParams | None = None) -> TrackLaw:
    wps = [Waypoint(15.501, 32.53), Waypoint(15.501, 32.531)]
    return TrackLaw(wps, GuidanceParams(), track, start=Waypoint(15.5, 32.53))


def test_the_vehicles_radius_replaces_the_types_and_stays() -> None:
    tl = law()
    tl.set_vehicle_type(10)
    assert tl.turn_radius_m == TURN_RADIUS_PRIOR_M[10]
    tl.set_vehicle_radius(10.0)
    assert tl.turn_radius_m == 10.0
    tl.set_vehicle_type(10)  # a heartbeat again (a reconnect) keeps the vehicle's own
    assert tl.turn_radius_m == 10.0


def test_a_configured_radius_is_not_replaced() -> None:
    tl = law(TrackParams(turn_radius_m=9.0))
    tl.set_vehicle_radius(20.0)
    assert tl.turn_radius_m == 9.0


def test_a_plan_made_with_the_types_prior_is_made_again() -> None:
    tl = law()
    tl.set_vehicle_type(10)
    n = TrackParams().start_fixes + 1  # on the leg line: planned once the filter has these
    for i in range(n):  # moving north from the start: the first plan, at 27 m
        step = tl.update(15.5 + i * 1e-5, 32.53, 0.0, 5.0, 0.2 * i)
        assert step.duty is not None
    plans = len(tl.plans)
    assert plans
    tl.set_vehicle_radius(20.0)  # within REPLAN_RADIUS_CHANGE of 27 m: planned again all the same
    tl.update(15.5 + n * 1e-5, 32.53, 0.0, 5.0, 0.2 * n)
    assert len(tl.plans) == plans + 1


def test_the_fake_rover_reports_its_full_lock_radius_and_gpsnav_takes_it() -> None:
    p = PROFILES["rover"]
    assert p.wheelbase_m is not None and p.max_steer_deg is not None
    full_m = p.wheelbase_m / math.tan(math.radians(p.max_steer_deg))
    servo = ServoChannel(1100, 1500, 1900)  # the fake's RC1_MIN/TRIM/MAX
    d = servo.us_to_deflection(servo.byte_to_us(NEUTRAL_BYTE - 20))
    true_m = p.wheelbase_m / math.tan(math.radians(d * p.max_steer_deg))  # at the ±20 limit
    proc = subprocess.run(
        gpsnav_cmd("sim", "--law", "track"),
        capture_output=True,
        text=True,
        timeout=SIM_WALL_TIMEOUT_S,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    line = next(x for x in proc.stderr.splitlines() if "TURN_RADIUS" in x)
    assert f"TURN_RADIUS {full_m:.2f} m at full steering" in line
    prior_m = float(line.split("prior is ")[1].split(" m")[0])
    assert prior_m == pytest.approx(true_m, rel=0.01)


def test_with_a_configured_radius_the_vehicles_is_not_taken() -> None:
    proc = subprocess.run(
        gpsnav_cmd("sim", "--law", "track", "--turn-radius", "30"),
        capture_output=True,
        text=True,
        timeout=SIM_WALL_TIMEOUT_S,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "turn radius 30.0 m at the deflection limit (prior)" in proc.stderr
    assert "TURN_RADIUS" not in proc.stderr
