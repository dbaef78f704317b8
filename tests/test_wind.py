"""The wind / current estimate (gpsnav.guidance.wind): the circle fit against the fake
vehicle's own model (eq. M4) and against made-up velocities, the ground-radius factor
against its closed forms, and the track law flying the square in it (no loop back)."""

from __future__ import annotations

import math
import random

import pytest
from test_track import chain, fly, true_radius_m

from fake_vehicle.model import PROFILES, Wind
from gpsnav.guidance.track import TrackParams
from gpsnav.guidance.wind import CALM, WindEstimate, WindFit

HOME = (15.5, 32.53)


def circle(estimate: WindEstimate, wind: tuple[float, float], va: float, headings: list[float],
           sigma: float = 0.035, seed: int = 1) -> None:  # fmt: skip
    """Feed ground velocities u = V_a (sin ψ, cos ψ) + w + noise (m/s) at 5 Hz, one per ψ."""
    rng = random.Random(seed)
    for i, h in enumerate(headings):
        ue = va * math.sin(math.radians(h)) + wind[0] + rng.gauss(0.0, sigma)
        un = va * math.cos(math.radians(h)) + wind[1] + rng.gauss(0.0, sigma)
        course = math.degrees(math.atan2(ue, un)) % 360.0
        estimate.update(0.2 * i, course, math.hypot(ue, un))


def test_the_fit_finds_the_wind_and_air_speed_after_a_turn() -> None:
    est = WindEstimate()
    straight = [0.0] * 150  # 30 s on one heading: only one point of the circle
    circle(est, (4.5, 0.0), 15.0, straight)
    assert est.fits == 0 and est.fit is CALM
    turn = [i * 14.2 / 5.0 for i in range(1, 60)]  # then a 170° turn at the plane's rate
    circle(est, (4.5, 0.0), 15.0, straight + turn)
    w = est.fit
    assert w.east_mps == pytest.approx(4.5, abs=0.15)
    assert w.north_mps == pytest.approx(0.0, abs=0.15)
    assert w.air_speed_mps == pytest.approx(15.0, abs=0.1)
    assert w.from_deg == pytest.approx(270.0, abs=2.0)
    assert w.fraction == pytest.approx(0.3, abs=0.01)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_calm_stays_calm(seed: int) -> None:
    # no wind, GPS noise only: the fit is under its dead band / significance, so CALM
    est = WindEstimate()
    headings = [0.0] * 100 + [i * 5.5 / 5.0 for i in range(1, 300)]  # the boat's rate
    circle(est, (0.0, 0.0), 2.0, headings, seed=seed)
    assert est.fits > 0
    assert est.fit is CALM


def test_a_start_from_rest_does_not_bias_the_fit() -> None:
    # the boat accelerating from rest (τ 3 s) then turning: the first seconds are not fitted
    est = WindEstimate()
    rng = random.Random(4)
    for i in range(600):
        t = 0.2 * i
        v = 2.0 * (1.0 - math.exp(-t / 3.0))
        h = 0.0 if t < 60.0 else min(180.0, (t - 60.0) * 5.5)
        ue, un = (
            v * math.sin(math.radians(h)) + rng.gauss(0, 0.035),
            v * math.cos(math.radians(h)) + rng.gauss(0, 0.035),
        )
        if math.hypot(ue, un) > 0.0:
            est.update(t, math.degrees(math.atan2(ue, un)) % 360.0, math.hypot(ue, un))
    assert est.fits > 0 and est.fit is CALM


def test_ground_radius_factor_closed_forms() -> None:
    w = WindFit(4.5, 0.0, 15.0)  # 30 % from the west: blowing east
    assert w.radius_factor(90.0) == pytest.approx(1.3**2)  # downwind
    assert w.radius_factor(270.0) == pytest.approx(0.7**2)  # upwind
    assert w.radius_factor(0.0) == pytest.approx(math.sqrt(1 - 0.3**2))  # across
    assert w.max_radius_factor() == pytest.approx(1.69)
    assert w.arc_factor(0.0, 180.0) == pytest.approx(1.69)  # an arc through downwind
    assert w.arc_factor(180.0, 90.0) == pytest.approx(math.sqrt(1 - 0.3**2))  # S → W
    assert CALM.radius_factor(123.0) == 1.0 and CALM.arc_factor(0.0, 270.0) == 1.0
    heading, air = w.air(90.0, 19.5)  # downwind at 19.5 m/s over ground: 15 m/s air, east
    assert heading == pytest.approx(90.0) and air == pytest.approx(15.0)


def test_ground_radius_factor_matches_the_model() -> None:
    # the fake vehicle's plane at the limit in the wind: its ground track's radius where its
    # course is east (downwind) is f(90°) · r (curvature from three true positions)
    r = true_radius_m("plane")
    w = WindFit(4.5, 0.0, 15.0)
    from fake_vehicle.model import VehicleModel
    from gpsnav.guidance.geodesy import enu_offset_m
    from gpsnav.pwm.duty import NEUTRAL_BYTE
    from gpsnav.pwm.servo import ServoChannel

    m = VehicleModel(PROFILES["plane"], *HOME, heading_deg=0.0, wind=Wind(4.5, 270.0), seed=1)
    us = ServoChannel().byte_to_us(NEUTRAL_BYTE - 20)
    states = []
    for _ in range(4000):
        m.advance(0.005, us, 1500)
        states.append(m.state)
    east = [s for s in states if abs(((s.course_deg - 90.0) + 180.0) % 360.0 - 180.0) < 3.0][-3:]
    assert len(east) == 3
    a, b, c = (enu_offset_m(*HOME, s.lat_deg, s.lon_deg) for s in east)
    ab, bc, ca = math.dist(a, b), math.dist(b, c), math.dist(c, a)
    area2 = abs((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
    rho = ab * bc * ca / (2.0 * area2)  # circumradius of the three points
    assert rho == pytest.approx(w.radius_factor(90.0) * r, rel=0.02)


@pytest.mark.parametrize("profile", ["plane", "boat"])
def test_the_square_in_30_percent_wind_is_flown_without_a_loop_back(profile: str) -> None:
    r = true_radius_m(profile)
    square = chain(HOME, [(0.0, 10 * r), (90.0, 10 * r), (180.0, 10 * r), (270.0, 10 * r)])
    v = PROFILES[profile].cruise_speed_mps
    flight = fly(square, profile, wind=Wind(0.3 * v, 270.0), time_limit_s=3000.0)
    assert flight.law.done
    assert [x.how for x in flight.law.reached] == ["area"] * 4
    assert flight.law.loop_backs == 0  # every waypoint on its first path
    for wp in square:
        assert flight.closest_m(wp) < 3.0
    assert flight.path_m < 1.05 * 40 * r
    assert flight.law.wind.fraction == pytest.approx(0.3, abs=0.02)
    assert flight.law.turn_radius_m == pytest.approx(r, rel=0.05)  # the AIR radius
    if profile == "boat":
        return
    # and without the wind estimate the plane does loop back (what the test is for)
    still = fly(square, profile, wind=Wind(0.3 * v, 270.0), time_limit_s=3000.0,
                track=TrackParams(estimate_wind=False))  # fmt: skip
    assert still.law.loop_backs > 0 and still.path_m > 1.15 * 40 * r


@pytest.mark.parametrize(("mav_type", "fitted"), [(10, False), (11, True)])
def test_no_wind_is_fitted_for_a_ground_rover(mav_type: int, fitted: bool) -> None:
    # the same ground velocities, a circle centred 0.6 m/s off zero (SITL's Rover slowing in
    # its turns looks like that): a boat (11) takes it for a current, a rover (10) never
    from gpsnav.guidance.geodesy import destination
    from gpsnav.guidance.law import GuidanceParams
    from gpsnav.guidance.mission import Waypoint
    from gpsnav.guidance.track import TrackLaw

    law = TrackLaw([Waypoint(15.6, 32.53)], GuidanceParams(), start=Waypoint(*HOME))
    law.set_vehicle_type(mav_type)
    lat, lon = HOME
    for i in range(1500):  # 300 s at 5 Hz: 60 s straight north, then turning at 5.5 °/s
        h = 0.0 if i < 300 else (i - 300) * 5.5 / 5.0
        ue, un = 2.0 * math.sin(math.radians(h)) + 0.6, 2.0 * math.cos(math.radians(h))
        lat, lon = destination(lat, lon, math.degrees(math.atan2(ue, un)), 0.2 * math.hypot(ue, un))
        law.update(lat, lon, math.degrees(math.atan2(ue, un)) % 360.0, math.hypot(ue, un), 0.2 * i)
    assert (law.wind.fraction > 0.2) is fitted, law.wind
