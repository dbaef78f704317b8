"""The fake vehicle's kinematic model against closed forms (fake_vehicle/model.py)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from fake_vehicle.model import (
    PROFILES,
    GpsConfig,
    GpsFix,
    Profile,
    VehicleModel,
    Wind,
)
from gpsnav.guidance.geodesy import bearing_deg, destination, distance_m, enu_offset_m, wrap180
from gpsnav.pwm.servo import ServoChannel

HOME = (15.5007, 32.5599)  # Khartoum, the paper's road test
TRIM_US = 1500
QUIET = GpsConfig(noise_m=0.0, alt_noise_m=0.0, course_noise_deg_at_1mps=0.0)
LIMIT_RIGHT_US = ServoChannel().byte_to_us(107)  # gpsnav's deflection limit, 127 − 20
LIMIT_LEFT_US = ServoChannel().byte_to_us(147)  # 127 + 20


def run(
    model: VehicleModel, time_s: float, steer_us: int, throttle_us: int, dt_s: float = 0.02
) -> np.ndarray:
    """Step the model for time_s (s); returns the positions (east_m, north_m) from HOME."""
    points = []
    for _ in range(round(time_s / dt_s)):
        s = model.step(dt_s, steer_us, throttle_us)
        points.append(enu_offset_m(*HOME, s.lat_deg, s.lon_deg))
    return np.array(points)


def fit_circle(points: np.ndarray) -> tuple[float, float, float]:
    """Least-squares circle (Kåsa) through points (m): (east_m, north_m, radius_m)."""
    x, y = points[:, 0], points[:, 1]
    a = np.column_stack([x, y, np.ones_like(x)])
    (d, e, f), *_ = np.linalg.lstsq(a, -(x * x + y * y), rcond=None)
    cx, cy = -d / 2.0, -e / 2.0
    return cx, cy, math.sqrt(cx * cx + cy * cy - f)


def cruiser(speed_mps: float) -> Profile:
    """A plane-like profile that holds speed_mps whatever the throttle (for GPS tests)."""
    return dataclasses.replace(
        PROFILES["plane"],
        name="test",
        cruise_speed_mps=speed_mps,
        max_speed_mps=max(speed_mps, 1.0),
    )


# -- motion -------------------------------------------------------------------------------


@pytest.mark.parametrize("dt_s", [0.01, 0.02, 0.1])
def test_straight_line_distance_is_speed_times_time(dt_s: float) -> None:
    plane = VehicleModel(PROFILES["plane"], *HOME, heading_deg=37.0)
    run(plane, 100.0, TRIM_US, TRIM_US, dt_s)
    s = plane.state
    dist = distance_m(*HOME, s.lat_deg, s.lon_deg)
    assert dist == pytest.approx(15.0 * 100.0, rel=0.005)
    assert dist == pytest.approx(1500.0, abs=0.05)  # much better than asked
    assert bearing_deg(*HOME, s.lat_deg, s.lon_deg) == pytest.approx(37.0, abs=0.01)
    assert s.heading_deg == pytest.approx(37.0, abs=0.01)  # + the meridians' convergence
    assert s.time_s == pytest.approx(100.0, abs=1e-9)


@pytest.mark.parametrize("lat_deg", [60.0, -70.0])
def test_straight_flight_follows_the_great_circle(lat_deg: float) -> None:
    """20 km north-east at high latitude: a rhumb line would end ~40 m off the great circle."""
    plane = VehicleModel(PROFILES["plane"], lat_deg, 10.0, heading_deg=45.0)
    for _ in range(10_000):
        s = plane.step(0.1, TRIM_US, TRIM_US)
    assert distance_m(*destination(lat_deg, 10.0, 45.0, 15_000.0), s.lat_deg, s.lon_deg) < 0.01
    arrival_deg = bearing_deg(s.lat_deg, s.lon_deg, lat_deg, 10.0) + 180.0
    assert wrap180(s.heading_deg - arrival_deg) == pytest.approx(0.0, abs=0.01)


def test_rover_at_full_throttle_drives_max_speed_times_time() -> None:
    rover = VehicleModel(PROFILES["rover"], *HOME, heading_deg=200.0, speed_mps=12.0)
    run(rover, 50.0, TRIM_US, 1900)
    s = rover.state
    assert s.speed_mps == pytest.approx(12.0, abs=1e-9)
    assert distance_m(*HOME, s.lat_deg, s.lon_deg) == pytest.approx(600.0, rel=0.005)


@pytest.mark.parametrize("name", ["rover", "plane", "boat"])
@pytest.mark.parametrize("steer_us", [LIMIT_RIGHT_US, LIMIT_LEFT_US, 1800])
def test_steady_turn_radius_matches_closed_form(name: str, steer_us: int) -> None:
    p = PROFILES[name]
    v = p.max_speed_mps
    model = VehicleModel(p, *HOME, speed_mps=v, gps=QUIET)
    run(model, 3.0, steer_us, 1900)  # servo settles (τ ≤ 0.15 s)
    d = (steer_us - 1500) / 400.0  # default channel: 400 µs either side of trim
    omega = model.state.yaw_rate_dps
    points = run(model, 360.0 / abs(omega) * 1.25, steer_us, 1900)
    cx, cy, radius = fit_circle(points)
    assert radius == pytest.approx(v / math.radians(abs(omega)), rel=0.02)
    # position and heading agree: the heading is the circle's tangent (right turn: radial + 90°)
    radial_deg = math.degrees(math.atan2(points[-1, 0] - cx, points[-1, 1] - cy))
    tangent_deg = radial_deg + math.copysign(90.0, d)
    assert wrap180(model.state.heading_deg - tangent_deg) == pytest.approx(0.0, abs=0.01)
    if p.bicycle:
        assert p.wheelbase_m is not None and p.max_steer_deg is not None
        closed = p.wheelbase_m / math.tan(math.radians(abs(d) * p.max_steer_deg))
    else:
        assert p.max_yaw_rate_dps is not None
        closed = v / math.radians(abs(d) * p.max_yaw_rate_dps)
    assert radius == pytest.approx(closed, rel=0.02)
    assert math.copysign(1.0, omega) == math.copysign(1.0, d)  # above trim turns right


@pytest.mark.parametrize(("name", "max_diameter_m"), [("rover", 60.0), ("plane", 200.0)])
def test_turns_around_within_the_mission_scale_at_the_navigator_limit(
    name: str, max_diameter_m: float
) -> None:
    """gpsnav limits the byte to 127 ± 20: missions with legs of 100–300 m must still fly."""
    p = PROFILES[name]
    model = VehicleModel(p, *HOME, speed_mps=p.cruise_speed_mps)
    for steer_us in (LIMIT_RIGHT_US, LIMIT_LEFT_US):
        run(model, 2.0, steer_us, model.throttle_us_for_speed(p.cruise_speed_mps))
        s = model.state
        diameter = 2.0 * s.ground_speed_mps / math.radians(abs(s.yaw_rate_dps))
        assert 10.0 < diameter < max_diameter_m


def test_heading_after_a_timed_turn_includes_the_servo_lag() -> None:
    """Plane from neutral, rudder step to d: ψ(T) = ω_max · d · (T − τ (1 − e^(−T/τ)))."""
    p = PROFILES["plane"]
    plane = VehicleModel(p, *HOME, heading_deg=10.0)
    run(plane, 10.0, 1700, TRIM_US)
    assert p.max_yaw_rate_dps is not None
    tau = p.servo_tau_s
    turned = p.max_yaw_rate_dps * 0.5 * (10.0 - tau * (1.0 - math.exp(-10.0 / tau)))
    assert wrap180(plane.state.heading_deg - (10.0 + turned)) == pytest.approx(0.0, abs=0.01)


def test_rover_heading_after_a_timed_turn_left() -> None:
    p = PROFILES["rover"]
    rover = VehicleModel(p, *HOME, heading_deg=90.0, speed_mps=12.0)
    run(rover, 2.0, 1300, 1900)  # settle the servo at d = −0.5
    start = rover.state.heading_deg
    run(rover, 5.0, 1300, 1900)
    assert p.wheelbase_m is not None and p.max_steer_deg is not None
    omega_dps = math.degrees(12.0 * math.tan(math.radians(-0.5 * p.max_steer_deg)) / p.wheelbase_m)
    turned = wrap180(rover.state.heading_deg - start)
    assert turned == pytest.approx(wrap180(omega_dps * 5.0), abs=0.01)
    assert omega_dps < 0.0  # below trim turns left


def test_reversed_steering_channel_turns_the_other_way() -> None:
    rev = VehicleModel(
        PROFILES["rover"], *HOME, speed_mps=12.0, steer_servo=ServoChannel(reversed=True)
    )
    run(rev, 2.0, 1700, 1900)
    assert rev.state.yaw_rate_dps < 0.0


def test_wind_drift_of_a_plane_in_a_crosswind() -> None:
    """Heading north at 15 m/s, 5 m/s from the west: drifts 5 m/s east, course ≠ heading."""
    plane = VehicleModel(
        PROFILES["plane"], *HOME, wind=Wind(speed_mps=5.0, from_deg=270.0), gps=QUIET
    )
    points = run(plane, 60.0, TRIM_US, TRIM_US)
    east, north = points[-1]
    assert east == pytest.approx(5.0 * 60.0, rel=0.005)
    assert north == pytest.approx(15.0 * 60.0, rel=0.005)
    s = plane.state
    assert s.heading_deg == pytest.approx(0.0, abs=0.01)  # the meridians converge a little
    assert s.course_deg == pytest.approx(math.degrees(math.atan2(5.0, 15.0)), abs=0.01)
    assert s.ground_speed_mps == pytest.approx(math.hypot(5.0, 15.0), rel=1e-5)
    fix = plane.gps_fix()
    assert fix.course_deg == pytest.approx(s.course_deg, abs=1e-6)  # GPS sees the course


def test_current_carries_a_stopped_boat_but_wind_does_not_move_a_rover() -> None:
    current = Wind(speed_mps=0.5, from_deg=0.0)  # flows south
    boat = VehicleModel(PROFILES["boat"], *HOME, wind=current)
    east, north = run(boat, 60.0, TRIM_US, TRIM_US)[-1]
    assert (east, north) == pytest.approx((0.0, -30.0), abs=0.01)
    rover = VehicleModel(PROFILES["rover"], *HOME, wind=current)
    assert np.abs(run(rover, 60.0, TRIM_US, TRIM_US)).max() == 0.0


def test_gusts_have_the_configured_sigma_and_follow_the_seed() -> None:
    wind = Wind(speed_mps=3.0, from_deg=90.0, gust_mps=2.0, gust_tau_s=2.0)
    tracks = []
    for seed in (1, 1, 2):
        plane = VehicleModel(PROFILES["plane"], *HOME, wind=wind, seed=seed)
        gusts = []
        for _ in range(20_000):
            s = plane.step(0.1, TRIM_US, TRIM_US)
            psi = math.radians(s.course_deg)
            ve = s.ground_speed_mps * math.sin(psi) - s.speed_mps * math.sin(
                math.radians(s.heading_deg)
            )
            vn = s.ground_speed_mps * math.cos(psi) - s.speed_mps * math.cos(
                math.radians(s.heading_deg)
            )
            gusts.append((ve, vn))
        tracks.append((s.lat_deg, s.lon_deg))
        g = np.array(gusts)
    assert tracks[0] == tracks[1] != tracks[2]
    assert g.mean(axis=0) == pytest.approx([-3.0, 0.0], abs=0.25)  # mean wind blows west
    assert g.std(axis=0) == pytest.approx([2.0, 2.0], rel=0.1)


# -- servo and throttle -------------------------------------------------------------------


def test_servo_lag_is_first_order_with_its_time_constant() -> None:
    p = PROFILES["rover"]
    rover = VehicleModel(p, *HOME)
    tau = p.servo_tau_s
    run(rover, tau, 1900, TRIM_US, dt_s=0.01)
    assert rover.state.deflection == pytest.approx(1.0 - math.exp(-1.0), abs=1e-9)
    run(rover, 2.0 * tau, 1900, TRIM_US, dt_s=0.005)
    assert rover.state.deflection == pytest.approx(1.0 - math.exp(-3.0), abs=1e-9)
    run(rover, 10.0 * tau, TRIM_US, TRIM_US, dt_s=0.03)  # back to neutral
    assert rover.state.deflection == pytest.approx(0.0, abs=1e-4)


@pytest.mark.parametrize("throttle_us", [1470, 1485, 1500, 1515, 1530])
def test_throttle_dead_zone_stops_the_rover(throttle_us: int) -> None:
    rover = VehicleModel(PROFILES["rover"], *HOME, speed_mps=8.0)
    run(rover, 30.0, TRIM_US, throttle_us)  # 20 speed time constants
    before = rover.state
    run(rover, 5.0, TRIM_US, throttle_us)
    after = rover.state
    assert abs(after.speed_mps) < 1e-6
    assert distance_m(before.lat_deg, before.lon_deg, after.lat_deg, after.lon_deg) < 1e-4


def test_speed_follows_the_throttle_with_its_lag_up_to_max_and_in_reverse() -> None:
    p = PROFILES["rover"]
    rover = VehicleModel(p, *HOME)
    run(rover, p.speed_tau_s, TRIM_US, 1900)
    assert rover.state.speed_mps == pytest.approx(12.0 * (1.0 - math.exp(-1.0)), rel=1e-6)
    run(rover, 20.0 * p.speed_tau_s, TRIM_US, 1900)
    assert rover.state.speed_mps == pytest.approx(12.0, rel=1e-6)
    run(rover, 30.0 * p.speed_tau_s, TRIM_US, 1100)
    assert rover.state.speed_mps == pytest.approx(-12.0, rel=1e-6)
    assert wrap180(rover.state.course_deg - rover.state.heading_deg) == pytest.approx(
        180.0, abs=1e-6
    )
    # just outside the dead zone: (1531 − 1530) / (1900 − 1530) of max
    run(rover, 30.0 * p.speed_tau_s, TRIM_US, 1531)
    assert rover.state.speed_mps == pytest.approx(12.0 / 370.0, rel=1e-6)


def test_cruise_throttle_gives_about_the_cruise_speed_and_the_plane_ignores_throttle() -> None:
    for name in ("rover", "boat"):
        p = PROFILES[name]
        model = VehicleModel(p, *HOME)
        us = model.throttle_us_for_speed(p.cruise_speed_mps)
        assert model.throttle_us_for_speed(0.0) == TRIM_US
        run(model, 20.0 * p.speed_tau_s, TRIM_US, us)
        assert model.state.speed_mps == pytest.approx(
            p.cruise_speed_mps, abs=p.max_speed_mps / 370.0
        )
    plane = VehicleModel(PROFILES["plane"], *HOME)
    run(plane, 10.0, TRIM_US, 1100)
    assert plane.state.speed_mps == 15.0


def test_unarmed_vehicle_does_not_move_and_moves_again_when_armed() -> None:
    for name in ("rover", "plane", "boat"):
        model = VehicleModel(PROFILES[name], *HOME, speed_mps=2.0, wind=Wind(speed_mps=4.0))
        model.armed = False
        assert model.state.speed_mps == 0.0
        points = run(model, 10.0, 1900, 1900)
        s = model.state
        assert np.abs(points).max() == 0.0
        assert (s.speed_mps, s.ground_speed_mps, s.yaw_rate_dps, s.armed) == (0.0, 0.0, 0.0, False)
        assert s.heading_deg == 0.0
        model.armed = True
        run(model, 5.0, 1900, 1900)
        assert distance_m(*HOME, model.state.lat_deg, model.state.lon_deg) > 1.0


# -- GPS ----------------------------------------------------------------------------------


def fixes(seed: int, n: int = 200) -> list[GpsFix]:
    model = VehicleModel(PROFILES["rover"], *HOME, seed=seed, wind=Wind(3.0, 45.0, 1.0))
    out = []
    for _ in range(n):
        for _ in range(10):
            model.step(0.02, 1600, 1800)
        out.append(model.gps_fix())
    return out


def test_same_seed_same_fixes_and_a_different_seed_different_fixes() -> None:
    a, b, c = fixes(42), fixes(42), fixes(43)
    assert a == b
    assert all(x.lat_deg != y.lat_deg for x, y in zip(a, c, strict=True))


def test_fix_fields() -> None:
    fix = VehicleModel(PROFILES["rover"], *HOME, alt_m=381.0).gps_fix()
    assert (fix.fix_type, fix.satellites, fix.hdop) == (3, 12, 0.8)
    assert fix.eph_m == pytest.approx(math.sqrt(2.0) * 1.5)
    assert fix.alt_m == pytest.approx(381.0, abs=20.0)
    custom = GpsConfig(fix_type=2, satellites=5, eph_m=7.0)
    fix = VehicleModel(PROFILES["rover"], *HOME, gps=custom).gps_fix()
    assert (fix.fix_type, fix.satellites, fix.eph_m) == (2, 5, 7.0)


def test_white_gps_noise_has_the_configured_sigma() -> None:
    model = VehicleModel(PROFILES["rover"], *HOME, seed=5)
    err = []
    for _ in range(4000):
        model.step(0.2, TRIM_US, TRIM_US)
        f = model.gps_fix()
        err.append((*enu_offset_m(*HOME, f.lat_deg, f.lon_deg), f.alt_m))
    e = np.array(err)
    assert e.mean(axis=0) == pytest.approx([0.0, 0.0, 0.0], abs=0.15)
    assert e.std(axis=0) == pytest.approx([1.5, 1.5, 3.0], rel=0.05)
    assert abs(np.corrcoef(e[:-1, 0], e[1:, 0])[0, 1]) < 0.06  # white: no memory
    horiz = np.hypot(e[:, 0], e[:, 1])
    assert np.percentile(horiz, 95) == pytest.approx(
        1.5 * math.sqrt(-2.0 * math.log(0.05)), rel=0.05
    )


def test_gauss_markov_gps_noise_wanders_with_its_correlation_time() -> None:
    gps = GpsConfig(noise_m=1.5, noise_tau_s=2.0)
    model = VehicleModel(PROFILES["rover"], *HOME, seed=9, gps=gps)
    east = []
    for _ in range(20_000):
        model.step(0.2, TRIM_US, TRIM_US)
        f = model.gps_fix()
        east.append(enu_offset_m(*HOME, f.lat_deg, f.lon_deg)[0])
    e = np.array(east)
    assert e.std() == pytest.approx(1.5, rel=0.1)
    assert np.corrcoef(e[:-1], e[1:])[0, 1] == pytest.approx(math.exp(-0.2 / 2.0), abs=0.02)


@pytest.mark.parametrize("speed_mps", [1.0, 2.0, 8.0])
def test_course_noise_grows_as_speed_falls(speed_mps: float) -> None:
    model = VehicleModel(cruiser(speed_mps), *HOME, heading_deg=90.0, seed=3)
    courses, speeds = [], []
    for _ in range(3000):
        model.step(0.2, TRIM_US, TRIM_US)
        f = model.gps_fix()
        assert f.course_deg is not None
        courses.append(wrap180(f.course_deg - 90.0))
        speeds.append(f.speed_mps)
    assert np.std(courses) == pytest.approx(2.0 / speed_mps, rel=0.07)
    assert np.mean(speeds) == pytest.approx(speed_mps, abs=0.01)


def test_course_is_none_below_the_minimum_speed() -> None:
    parked = VehicleModel(PROFILES["rover"], *HOME)
    slow = VehicleModel(cruiser(0.3), *HOME)
    moving = VehicleModel(cruiser(1.0), *HOME)
    for _ in range(500):
        for m in (parked, slow, moving):
            m.step(0.2, TRIM_US, TRIM_US)
        assert parked.gps_fix().course_deg is None
        assert slow.gps_fix().course_deg is None
        assert moving.gps_fix().course_deg is not None


def test_fix_reports_the_position_latency_ago_even_across_reanchoring() -> None:
    """15 m/s, latency 0.1 s: the fix is 1.5 m behind, for 3 km (many ENU anchors)."""
    gps = dataclasses.replace(QUIET, latency_s=0.1)
    plane = VehicleModel(PROFILES["plane"], *HOME, heading_deg=45.0, gps=gps)
    for _ in range(1000):
        for _ in range(10):
            s = plane.step(0.02, TRIM_US, TRIM_US)
        f = plane.gps_fix()
        assert f.position_time_s == pytest.approx(s.time_s - 0.1)
        assert distance_m(f.lat_deg, f.lon_deg, s.lat_deg, s.lon_deg) == pytest.approx(
            1.5, abs=0.005
        )
        assert f.speed_mps == pytest.approx(15.0, abs=1e-9)
        assert f.course_deg == pytest.approx(s.course_deg, abs=0.01)
    end = destination(*HOME, 45.0, 15.0 * 200.0)
    assert distance_m(*end, s.lat_deg, s.lon_deg) < 0.5


def test_latency_on_a_turn_matches_the_recorded_state() -> None:
    gps = dataclasses.replace(QUIET, latency_s=0.2)
    rover = VehicleModel(PROFILES["rover"], *HOME, speed_mps=12.0, gps=gps)
    past = []
    for _ in range(200):
        past.append(rover.step(0.02, LIMIT_RIGHT_US, 1900))
    f = rover.gps_fix()
    then = past[-11]  # 10 steps of 0.02 s before the last
    assert distance_m(f.lat_deg, f.lon_deg, then.lat_deg, then.lon_deg) < 1e-3
    assert f.course_deg == pytest.approx(then.course_deg, abs=1e-6)


# -- edges --------------------------------------------------------------------------------


def test_crosses_the_antimeridian() -> None:
    plane = VehicleModel(PROFILES["plane"], 10.0, 179.999, heading_deg=90.0, gps=QUIET)
    for _ in range(3000):
        s = plane.step(0.02, TRIM_US, TRIM_US)
    assert s.lon_deg < -179.0
    assert distance_m(10.0, 179.999, s.lat_deg, s.lon_deg) == pytest.approx(900.0, rel=1e-4)
    f = plane.gps_fix()
    assert distance_m(f.lat_deg, f.lon_deg, s.lat_deg, s.lon_deg) == pytest.approx(1.5, abs=0.01)


def test_model_time_is_exact_and_bad_input_is_refused() -> None:
    rover = VehicleModel(PROFILES["rover"], *HOME)
    for _ in range(5000):
        rover.step(0.02, TRIM_US, TRIM_US)
    assert rover.state.time_s == 100.0
    with pytest.raises(ValueError):
        rover.step(-0.01, TRIM_US, TRIM_US)
    with pytest.raises(ValueError):
        rover.step(math.nan, TRIM_US, TRIM_US)
    for sentinel_us in (0, 65535):  # MAVLink override values, not pulses
        with pytest.raises(ValueError, match="servo pulse"):
            rover.step(0.02, sentinel_us, TRIM_US)
        with pytest.raises(ValueError, match="servo pulse"):
            rover.step(0.02, TRIM_US, sentinel_us)
    assert rover.state.time_s == 100.0  # refused steps did not advance
    with pytest.raises(ValueError):
        dataclasses.replace(PROFILES["rover"], max_yaw_rate_dps=30.0)  # two turn models
    with pytest.raises(ValueError):
        Wind(speed_mps=-1.0)
    with pytest.raises(ValueError):
        GpsConfig(rate_hz=0.0)
    with pytest.raises(ValueError):
        VehicleModel(PROFILES["rover"], 91.0, 0.0)


def test_model_imports_nothing_from_the_navigator() -> None:
    import fake_vehicle.model as model

    with open(model.__file__, encoding="utf-8") as f:
        source = f.read()
    for forbidden in ("gpsnav.guidance.law", "gpsnav.service", "gpsnav.cli"):
        assert forbidden not in source


def test_a_plane_on_the_roll_stick_banks_and_turns_as_arduplane_sitl() -> None:
    """FBWA/FBWB/CRUISE (``bank_steering``): the stick is a bank demand, ±0.158 of it (gpsnav's
    ±20 byte limit) banks 10.2° of ROLL_LIMIT_DEG 65, and the plane turns at SITL's 72 % of
    the coordinated rate: r = v² / (0.72 · g · tan 10.2°) ≈ 175 m at 15 m/s (SITL at 22.5 m/s
    measured 3.25 °/s, 396 m)."""
    plane = VehicleModel(PROFILES["plane"], *HOME, gps=QUIET)
    plane.bank_steering = True
    limit_us = TRIM_US + round(0.158 * 400)  # the fake's RC 1100/1500/1900
    points = run(plane, 120.0, limit_us, TRIM_US)
    _, _, r = fit_circle(points[len(points) // 2 :])
    bank = math.radians(plane.steer_deflection(limit_us) * 65.0)
    assert r == pytest.approx(15.0**2 / (0.72 * 9.80665 * math.tan(bank)), rel=0.01)
    assert 150.0 < r < 200.0
    rudder = VehicleModel(PROFILES["plane"], *HOME, gps=QUIET)  # MANUAL: the rudder plane
    _, _, r_rudder = fit_circle(run(rudder, 60.0, limit_us, TRIM_US)[1500:])
    assert r_rudder == pytest.approx(61.0, rel=0.05)


def bank_step_times(samples: list[tuple[float, float]], demand_deg: float) -> tuple[float, float]:
    """(time to 50 %, time to 90 %) (s) of a bank step from 0 to ``demand_deg`` (deg), from
    (s after the step, bank deg) samples."""
    t50 = next(t for t, b in samples if b >= 0.5 * demand_deg)
    t90 = next(t for t, b in samples if b >= 0.9 * demand_deg)
    return t50, t90


def test_a_plane_on_the_roll_stick_rolls_as_arduplanes_roll_controller() -> None:
    """The bank follows the stick's demand 0.16 s late, at RLL2SRV_RMAX 90 °/s, then with
    0.125 s: a step of the stick to 60° is at 50 % after 0.50 s and 90 % after 0.78 s (SITL:
    0.52 and 0.80 s, tests/test_sitl_plane_roll.py), and the plane turns at the bank it has
    reached, not at the stick's."""
    plane = VehicleModel(PROFILES["plane"], *HOME, gps=QUIET)
    plane.bank_steering = True
    demand = 60.0
    stick_us = TRIM_US + round(demand / 65.0 * 400)  # the fake's RC 1100/1500/1900
    samples, rates = [], []
    for i in range(1, 151):
        s = plane.step(0.02, stick_us, TRIM_US)
        assert s.bank_deg is not None
        samples.append((i * 0.02, s.bank_deg))
        rates.append(s.yaw_rate_dps)
    t50, t90 = bank_step_times(samples, demand)
    assert t50 == pytest.approx(0.50, abs=0.03) and t90 == pytest.approx(0.78, abs=0.03)
    banks = [b for _, b in samples]
    assert max(b2 - b1 for b1, b2 in zip(banks, banks[1:], strict=False)) <= 90.0 * 0.02 + 1e-9
    assert banks[-1] == pytest.approx(plane.steer_deflection(stick_us) * 65.0, abs=0.05)
    steady = 0.72 * 9.80665 * math.tan(math.radians(banks[-1])) / s.speed_mps  # (it swings)
    assert rates[-1] == pytest.approx(math.degrees(steady), rel=1e-3)
    assert rates[10] < 0.2 * rates[-1]  # 0.2 s in: a bank of ~10°, not the stick's 60°
    rudder = VehicleModel(PROFILES["plane"], *HOME, gps=QUIET)  # MANUAL: no bank state
    assert rudder.step(0.02, stick_us, TRIM_US).bank_deg is None
