"""The track law: closed cases through the fake vehicle's model, the L1 signs, the ±180° guard,
cut corners, and the online turn-radius estimate against the model's geometry."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np
import pytest

from fake_vehicle.model import PROFILES, VehicleModel, Wind
from gpsnav.guidance.dubins import dubins_length_m, dubins_mission_optimum_m
from gpsnav.guidance.geodesy import destination, distance_m, enu_offset_m
from gpsnav.guidance.law import GuidanceParams, Step
from gpsnav.guidance.mission import Waypoint
from gpsnav.guidance.reach import cross_track_m
from gpsnav.guidance.track import ROLL_STICK_RADIUS_PRIOR_M, TrackLaw, TrackParams
from gpsnav.guidance.turn_radius import TurnRadiusEstimate
from gpsnav.pwm.duty import NEUTRAL_BYTE
from gpsnav.pwm.servo import ServoChannel

HOME = (15.5, 32.53)
SERVO = ServoChannel()


def true_radius_m(profile: str, limit: int = 20) -> float:
    """The model's turn radius (m) at byte 127 − limit, from its own equations (eq. M3):
    bicycle r = L / tan(d δ_max), coordinated turn r = v / (d ω_max)."""
    d = SERVO.us_to_deflection(SERVO.byte_to_us(NEUTRAL_BYTE - limit))
    p = PROFILES[profile]
    if p.wheelbase_m is not None and p.max_steer_deg is not None:
        return p.wheelbase_m / math.tan(math.radians(d * p.max_steer_deg))
    assert p.max_yaw_rate_dps is not None
    return p.cruise_speed_mps / math.radians(d * p.max_yaw_rate_dps)


def chain(start: tuple[float, float], legs: list[tuple[float, float]]) -> list[Waypoint]:
    """Waypoints from ``start`` by (course_deg, dist_m) legs."""
    out, point = [], start
    for course, dist in legs:
        point = destination(*point, course, dist)
        out.append(Waypoint(*point))
    return out


@dataclass
class Flight:
    law: TrackLaw
    track: list[tuple[float, float]] = field(default_factory=list)
    """True positions, one per fix."""
    index: list[int] = field(default_factory=list)
    """Active waypoint at each fix."""
    duties: list[int] = field(default_factory=list)
    time_s: float = 0.0

    @property
    def path_m(self) -> float:
        return sum(distance_m(*a, *b) for a, b in pairwise(self.track))

    def closest_m(self, wp: Waypoint) -> float:
        return min(distance_m(wp.lat_deg, wp.lon_deg, *p) for p in self.track)


def fix_step(
    model: VehicleModel, law: TrackLaw, steer_us: int, throttle_us: int, t: float
) -> tuple[Step, int]:
    """One 5 Hz fix of a closed loop: the model 0.2 s on at ``steer_us`` / ``throttle_us``
    (µs, ten 0.02 s steps), the law's step on its fix at ``t`` (s) and the duty it steers."""
    for _ in range(10):
        model.advance(0.02, steer_us, throttle_us)
    fix = model.gps_fix()
    step = law.update(fix.lat_deg, fix.lon_deg, fix.course_deg, fix.speed_mps, t)
    return step, step.duty if step.status in ("steer", "dead-band") else NEUTRAL_BYTE


def fly(
    waypoints: list[Waypoint],
    profile: str = "rover",
    start: tuple[float, float] = HOME,
    heading_deg: float = 0.0,
    track: TrackParams | None = None,
    wind: Wind | None = None,
    seed: int = 1,
    time_limit_s: float = 400.0,
    leg_start: tuple[float, float] | None = None,
    from_fix: bool = False,
) -> Flight:
    """The law in a closed loop with fake_vehicle.model at 5 Hz fixes, cruise throttle; the
    first leg starts at ``leg_start`` (default: where the vehicle starts), or with
    ``from_fix`` where the law's fixes put it, as in the service (which knows no start)."""
    prof = PROFILES[profile]
    model = VehicleModel(prof, *start, heading_deg=heading_deg, seed=seed, wind=wind or Wind())
    first = None if from_fix else Waypoint(*(leg_start or start))
    law = TrackLaw(waypoints, GuidanceParams(), track, start=first)
    law.set_vehicle_type(prof.mav_type)
    throttle_us = model.throttle_us_for_speed(prof.cruise_speed_mps)
    steer_us = SERVO.trim_us
    flight = Flight(law)
    t = 0.0
    while t < time_limit_s and not law.done:
        t += 0.2
        _, duty = fix_step(model, law, steer_us, throttle_us, t)
        steer_us = SERVO.byte_to_us(duty)
        state = model.state
        flight.track.append((state.lat_deg, state.lon_deg))
        flight.index.append(law.index)
        flight.duties.append(duty)
    flight.time_s = t
    return flight


# -- closed cases ---------------------------------------------------------------------------


@pytest.mark.parametrize("profile", ["rover", "plane", "boat"])
def test_straight_line_cross_track_converges_and_stays(profile: str) -> None:
    # the vehicle starts 20 m right of the leg line, heading along it
    leg_from = HOME
    leg_to = destination(*HOME, 0.0, 1500.0)
    start = destination(*HOME, 90.0, 20.0)
    flight = fly([Waypoint(*leg_to)], profile, start=start, time_limit_s=1000.0, leg_start=HOME)
    assert flight.law.done
    assert [r.how for r in flight.law.reached] == ["area"]
    xt = [cross_track_m(*leg_from, *leg_to, *p) for p in flight.track]
    r = true_radius_m(profile)
    # converged within 8 turn radii of travel and held within 1.5 m to the end
    settled = [x for x, p in zip(xt, flight.track, strict=True) if distance_m(*start, *p) > 8.0 * r]
    assert settled and max(abs(x) for x in settled) < 1.5
    rms = math.sqrt(sum(x * x for x in settled) / len(settled))
    assert rms < 1.0


def _reversals(duties: list[int]) -> int:
    sides = [(d < NEUTRAL_BYTE) - (d > NEUTRAL_BYTE) for d in duties]
    sides = [x for x in sides if x]
    return sum(a != b for a, b in pairwise(sides))


def test_gps_noise_does_not_flip_the_rudder_on_a_straight() -> None:
    # the hysteresis (reverse_steps): fewer reversals than with rounding only, the line held
    # (by L1 all along the line: held, line_hold, the rudder is neutral between trims)
    leg_to = destination(*HOME, 0.0, 1500.0)
    runs = {
        rev: [fly([Waypoint(*leg_to)], "rover", seed=s,
                  track=TrackParams(reverse_steps=rev, line_hold=False))
              for s in (1, 2, 3)]
        for rev in (TrackParams().dead_band_steps, TrackParams().reverse_steps)
    }  # fmt: skip
    rounding, hysteresis = (sum(_reversals(f.duties) for f in fs) for fs in runs.values())
    assert hysteresis < 0.75 * rounding
    for f in runs[TrackParams().reverse_steps]:
        xt = [cross_track_m(*HOME, *leg_to, *p) for p in f.track[100:]]
        assert math.sqrt(sum(x * x for x in xt) / len(xt)) < 1.0


def test_a_waypoint_behind_is_reached_on_the_shortest_turn() -> None:
    behind = Waypoint(*destination(*HOME, 180.0, 200.0))
    flight = fly([behind], "rover")
    assert [r.how for r in flight.law.reached] == ["area"]
    assert flight.closest_m(behind) < 3.0
    e, n = enu_offset_m(*HOME, behind.lat_deg, behind.lon_deg)
    bound = dubins_length_m(0.0, 0.0, 0.0, e, n, None, true_radius_m("rover"))
    assert flight.path_m < 1.05 * bound


@pytest.mark.parametrize("profile", ["rover", "plane"])
def test_points_inside_the_turn_circle_are_reached_within_r_not_passed(profile: str) -> None:
    r = true_radius_m(profile)
    square = chain(HOME, [(0.0, 4 * r), (90.0, 0.8 * r), (180.0, 0.8 * r), (270.0, 0.8 * r)])
    flight = fly(square, profile)
    assert flight.law.done
    assert [x.how for x in flight.law.reached] == ["area"] * 4
    for wp in square:
        assert flight.closest_m(wp) < 3.0
    # the loops the vehicle can fly, not more: within 8 % of the shortest through-point path
    opt = dubins_mission_optimum_m((*HOME, 0.0), [(w.lat_deg, w.lon_deg) for w in square], r)
    assert flight.path_m < 1.08 * opt


@pytest.mark.parametrize("profile", ["rover", "plane"])
def test_points_inside_the_turn_circle_within_2_percent_of_the_shortest_path(
    profile: str,
) -> None:
    # issue 12's goal on its "inside" mission over seeds: the loops planned nearly at r
    # (short_margin), the arrival courses chosen for the whole mission (track_mission),
    # arc ends commanded for their part of a fix: no loop back, every point inside R
    r = true_radius_m(profile)
    square = chain(HOME, [(0.0, 4 * r), (90.0, 0.8 * r), (180.0, 0.8 * r), (270.0, 0.8 * r)])
    opt = dubins_mission_optimum_m((*HOME, 0.0), [(w.lat_deg, w.lon_deg) for w in square], r)
    for seed in range(1, 9):
        flight = fly(square, profile, seed=seed)
        assert [x.how for x in flight.law.reached] == ["area"] * 4, seed
        assert flight.law.loop_backs == 0, seed
        assert max(flight.closest_m(wp) for wp in square) < 3.0, seed
        assert flight.path_m <= 1.02 * opt, seed


def test_duplicate_and_collinear_waypoints() -> None:
    a = Waypoint(*destination(*HOME, 0.0, 150.0))
    b = Waypoint(*destination(*HOME, 0.0, 300.0))
    c = Waypoint(*destination(*HOME, 0.0, 450.0))
    flight = fly([a, a, b, c, c], "rover")
    assert [r.index for r in flight.law.reached] == [0, 1, 2, 3, 4]
    assert {r.how for r in flight.law.reached} == {"area"}
    # a straight run: no loop for the duplicates, no swing for the collinear points
    assert flight.path_m < 1.01 * 450.0
    assert max(abs(cross_track_m(*HOME, c.lat_deg, c.lon_deg, *p)) for p in flight.track) < 2.0


def test_across_the_antimeridian() -> None:
    start = (0.5, 179.997)
    wps = chain(start, [(90.0, 600.0), (45.0, 300.0)])
    assert wps[0].lon_deg < 0.0  # the first leg crosses 180°
    flight = fly(wps, "rover", start=start, heading_deg=90.0)
    assert [r.how for r in flight.law.reached] == ["area", "area"]
    assert flight.path_m < 1.03 * 900.0
    xt = [cross_track_m(*start, wps[0].lat_deg, wps[0].lon_deg, *p) for p in flight.track[:200]]
    assert max(abs(x) for x in xt) < 2.0


def _leg_reversals(flight: Flight) -> list[int]:
    """Rudder reversals while each waypoint was active (benchmarks/quality.py's per leg)."""
    legs = max(flight.index) + 1
    return [_reversals([d for d, i in zip(flight.duties, flight.index, strict=True) if i == k])
            for k in range(legs)]  # fmt: skip


def _square(profile: str) -> list[Waypoint]:
    r = true_radius_m(profile)
    return chain(HOME, [(0.0, 10 * r), (90.0, 10 * r), (180.0, 10 * r), (270.0, 10 * r)])


def test_an_arc_that_ends_within_a_fix_is_commanded_for_its_part_of_it() -> None:
    # the byte is held a fix (0.2 s, 3 m on the plane): the join's arc commanded for the whole
    # fix it ends in left the vehicle over-rotated, corrected the other way (4 reversals a leg
    # on every joined leg of the plane's square, seeds 1-3); now the 2 by design: onto the
    # line after the corner, off it into the next
    for seed in (1, 2, 3):
        flight = fly(_square("plane"), "plane", seed=seed)
        assert [x.how for x in flight.law.reached] == ["area"] * 4
        assert max(_leg_reversals(flight)[1:]) <= 2


@pytest.mark.parametrize("profile", ["rover", "boat"])
def test_a_settled_line_is_held_by_trims_within_two_reversals_a_leg(profile: str) -> None:
    # line_hold against L1 all along the line, on the square's joined legs (2 reversals by
    # design: onto the line after the corner, off it into the next) and a straight, seeds 1-3
    r = true_radius_m(profile)
    leg_to = destination(*HOME, 0.0, 15 * r)
    limit_s = 60.0 + 60.0 * r / PROFILES[profile].cruise_speed_mps
    legs: dict[bool, list[int]] = {}
    for hold in (False, True):
        track = TrackParams(line_hold=hold)
        legs[hold] = []
        for seed in (1, 2, 3):
            square = fly(_square(profile), profile, track=track, seed=seed, time_limit_s=limit_s)
            assert [x.how for x in square.law.reached] == ["area"] * 4
            straight = fly(
                [Waypoint(*leg_to)], profile, track=track, seed=seed, time_limit_s=limit_s
            )
            legs[hold] += [*_leg_reversals(square)[1:4], _reversals(straight.duties)]
            xt = [cross_track_m(*HOME, *leg_to, *p) for p in straight.track[150:]]
            assert math.sqrt(sum(x * x for x in xt) / len(xt)) < 1.0
    # (measured, legs over 2 reversals of 12: rover 7 → 0, boat 12 → 1, the boat's seed-1
    # third leg: 4, a join 3° off that the hold waited 25 fixes on, then a replan)
    over = {hold: sum(n > TrackParams().leg_reversals for n in v) for hold, v in legs.items()}
    assert over[True] <= 1 and over[False] >= 6
    assert sum(legs[True]) < sum(legs[False])


@pytest.mark.parametrize("profile", ["rover", "boat"])
def test_a_start_on_the_line_is_no_s_turn_onto_it(profile: str) -> None:
    # from rest on the leg line: no plan from the first noisy fixes (start_fixes) and no
    # Dubins S-turn onto a line the pose is within replan_m of (ON_LINE_DEG); before, the
    # first 8 s had a full-lock (±19) S-turn in 5 of 5 seeds on the rover, 4 of 5 on the boat
    leg_to = Waypoint(*destination(*HOME, 0.0, 15 * true_radius_m(profile)))
    for seed in (1, 2, 3, 4, 5):
        flight = fly([leg_to], profile, seed=seed, time_limit_s=60.0)
        assert max(abs(d - NEUTRAL_BYTE) for d in flight.duties[:40]) <= 5


def test_square_holds_the_leg_lines_and_reaches_every_corner() -> None:
    r = true_radius_m("rover")
    square = chain(HOME, [(0.0, 10 * r), (90.0, 10 * r), (180.0, 10 * r), (270.0, 10 * r)])
    flight = fly(square, "rover")
    assert [x.how for x in flight.law.reached] == ["area"] * 4
    assert max(flight.closest_m(wp) for wp in square) < 2.0
    points = [HOME, *((w.lat_deg, w.lon_deg) for w in square)]
    # the middle of every leg is on its line
    for k in range(4):
        mid = [
            p
            for p, i in zip(flight.track, flight.index, strict=True)
            if i == k and min(distance_m(*p, *points[k]), distance_m(*p, *points[k + 1])) > 3 * r
        ]
        assert mid and max(abs(cross_track_m(*points[k], *points[k + 1], *p)) for p in mid) < 2.0
    opt = dubins_mission_optimum_m((*HOME, 0.0), points[1:], r)
    assert flight.path_m < 1.02 * opt


def test_cut_corners_reaches_where_the_turn_begins() -> None:
    r = true_radius_m("rover")
    square = chain(HOME, [(0.0, 10 * r), (90.0, 10 * r), (180.0, 10 * r), (270.0, 10 * r)])
    through = fly(square, "rover")
    cut = fly(square, "rover", track=TrackParams(cut_corners=True))
    hows = [x.how for x in cut.law.reached]
    assert hows == ["cut", "cut", "cut", "area"]
    r_p = 1.05 * cut.law.turn_radius_m
    for x in cut.law.reached[:3]:
        # a 90° corner cut by an arc of r_p tangent to both legs misses it by r_p (√2 − 1)
        # (r_p as estimated when the corner was planned: within a few % of the final one)
        assert x.miss_m == pytest.approx(r_p * (math.sqrt(2.0) - 1.0), rel=0.08)
        wp = square[x.index]
        # reached where the turn begins: r_p · tan 45° before the corner
        assert distance_m(x.lat_deg, x.lon_deg, wp.lat_deg, wp.lon_deg) == pytest.approx(
            r_p, abs=4.0
        )
    assert cut.path_m < through.path_m - 2 * r
    assert cut.time_s < through.time_s


# -- the law's signs and guards, open loop ---------------------------------------------------


def test_right_of_the_line_steers_left_and_on_it_is_neutral() -> None:
    target = Waypoint(*destination(*HOME, 0.0, 1000.0))
    law = TrackLaw([target], start=Waypoint(*HOME))
    on = law.update(*destination(*HOME, 0.0, 100.0), 0.0, 8.0, 0.0)
    assert on.duty == NEUTRAL_BYTE
    law = TrackLaw([target], start=Waypoint(*HOME))
    right = law.update(*destination(*destination(*HOME, 0.0, 100.0), 90.0, 15.0), 0.0, 8.0, 0.0)
    assert right.duty > NEUTRAL_BYTE  # above 127 = turn left, back to the line
    law = TrackLaw([target], start=Waypoint(*HOME))
    left = law.update(*destination(*destination(*HOME, 0.0, 100.0), 270.0, 15.0), 0.0, 8.0, 0.0)
    assert left.duty < NEUTRAL_BYTE
    assert left.duty - NEUTRAL_BYTE == -(right.duty - NEUTRAL_BYTE)


def test_limits_and_slow_and_no_course() -> None:
    target = Waypoint(*destination(*HOME, 90.0, 1000.0))
    law = TrackLaw([target], start=Waypoint(*HOME))
    assert law.update(*HOME, None, 8.0, 0.0).status == "no-course"
    assert law.update(*HOME, 0.0, 0.5, 0.2).duty == NEUTRAL_BYTE
    step = law.update(*HOME, 0.0, 8.0, 0.4)  # heading north, the line runs east: turn right
    # on the planned arc of (1 + margin) r: that curvature's share of the limit
    assert step.duty == NEUTRAL_BYTE - round(20 / (1.0 + TrackParams().radius_margin))
    limited = TrackLaw([target], GuidanceParams(limit=7), start=Waypoint(*HOME))
    assert limited.update(*HOME, 270.0, 8.0, 0.0).duty in (NEUTRAL_BYTE - 7, NEUTRAL_BYTE + 7)


def test_near_180_the_turn_side_is_kept() -> None:
    # the path straight behind: GPS noise flips the course across the line of the path;
    # the turn chosen on the first fix is kept
    target = Waypoint(*destination(*HOME, 0.0, 2000.0))
    law = TrackLaw([target], start=Waypoint(*HOME))
    first = law.update(*HOME, 181.0, 8.0, 0.0)
    for i, course in enumerate((179.0, 181.5, 178.5, 180.5)):
        step = law.update(*HOME, course, 8.0, 0.2 * (i + 1))
        assert (step.duty < NEUTRAL_BYTE) == (first.duty < NEUTRAL_BYTE)


def test_params_are_validated() -> None:
    with pytest.raises(ValueError):
        TrackParams(period_s=0.0)
    with pytest.raises(ValueError):
        TrackParams(damping=5.0)
    with pytest.raises(ValueError):
        TrackParams(turn_radius_m=-1.0)
    with pytest.raises(ValueError):
        TrackLaw([])


# -- the turn radius, online -----------------------------------------------------------------


@pytest.mark.parametrize("profile", ["rover", "plane", "boat"])
@pytest.mark.parametrize("prior_factor", [1.0, 1.5, 0.7])
def test_turn_radius_estimate_within_5_percent_after_two_turns(
    profile: str, prior_factor: float
) -> None:
    r = true_radius_m(profile)
    # two 90° turns, legs long enough to settle in between
    wps = chain(HOME, [(0.0, 6 * r), (90.0, 8 * r), (180.0, 8 * r)])
    law_params = TrackParams(turn_radius_m=prior_factor * r)
    flight = fly(wps, profile, track=law_params, time_limit_s=2000.0)
    assert flight.law.done
    assert flight.law.turn_radius_m == pytest.approx(r, rel=0.05)


def test_turn_radius_estimate_ignores_straight_flight_and_gaps() -> None:
    est = TurnRadiusEstimate(30.0, 20)
    for i in range(50):  # straight: commands neutral, nothing learned
        est.update(0.2 * i, 0.0, 8.0, NEUTRAL_BYTE)
    assert est.radius_m == pytest.approx(30.0) and est.samples == 0
    # steady full right at 8 m/s on a 20 m circle: 22.9°/s; a 5 s gap is skipped
    course = 0.0
    for i in range(60):
        t = 10.0 + 0.2 * i + (5.0 if i == 30 else 0.0)
        course += math.degrees(8.0 * 0.2 / 20.0)
        est.update(t, course % 360.0, 8.0, NEUTRAL_BYTE - 20)
    assert est.radius_m == pytest.approx(20.0, rel=0.03)


def test_turn_radius_estimate_ignores_turns_too_short_to_measure() -> None:
    # 10 short corrections at the limit, 2 fixes each, on a course noisy by ±1°: ~9° in all,
    # too little to tell 20 m from 30 m; the prior stays until min_turned_deg is measured
    est = TurnRadiusEstimate(30.0, 20)
    t, course = 0.0, 0.0
    for k in range(10):
        for _ in range(3):  # neutral: the commands are not steady at the limit
            t += 0.2
            est.update(t, course, 2.0, NEUTRAL_BYTE)
        for i in range(5):
            t += 0.2
            course += math.degrees(2.0 * 0.2 / 20.0)
            noise = 1.0 if (k + i) % 2 else -1.0
            est.update(t, (course + noise) % 360.0, 2.0, NEUTRAL_BYTE - 20)
    assert 0.0 < est.turned_deg < est.min_turned_deg
    assert est.radius_m == 30.0
    for _ in range(150):  # then a real turn (170°): measured
        t += 0.2
        course += math.degrees(2.0 * 0.2 / 20.0)
        est.update(t, course % 360.0, 2.0, NEUTRAL_BYTE - 20)
    assert est.radius_m == pytest.approx(20.0, rel=0.1)


def test_turn_radius_estimate_reads_a_turn_through_the_course_noise() -> None:
    # one steady 90° turn of the fake boat (2 m/s, 20.7 m, 5 Hz: 81 fixes) on a course white-
    # noisy by σ = 1° (its Doppler at 2 m/s), 40 seeds: the slope over the turn's fixes reads
    # it to ~0.4 %; its last course minus its first (the endpoints' noise) read it to ~1.4 %
    rng = np.random.default_rng(12)
    errors = []
    for _ in range(40):
        est = TurnRadiusEstimate(20.7, 20, prior_weight_deg=0.0, min_turned_deg=0.0)
        n = round(math.radians(90.0) * 20.7 / (2.0 * 0.2))
        for i in range(n + 4):  # the first 3 make the commands steady
            course = math.degrees(2.0 * 0.2 * i / 20.7) + rng.normal(0.0, 1.0)
            est.update(0.2 * i, course % 360.0, 2.0, NEUTRAL_BYTE - 20)
        errors.append(est.radius_m / 20.7 - 1.0)
    rms = math.sqrt(sum(e * e for e in errors) / len(errors))
    assert rms < 0.008


def test_skip_target_moves_on_from_where_the_vehicle_is() -> None:
    # the navigator's orbit guard gives a waypoint up: the next leg starts here
    a = Waypoint(*destination(*HOME, 0.0, 300.0))
    b = Waypoint(*destination(*HOME, 90.0, 300.0))
    law = TrackLaw([a, b], start=Waypoint(*HOME))
    law.update(*HOME, 0.0, 8.0, 0.0)
    here = destination(*HOME, 0.0, 50.0)
    assert law.skip_target(*here) == 0
    assert law.index == 1 and law.leg_start == here and law.reached == []
    step = law.update(*here, 0.0, 8.0, 0.2)
    assert step.wp_index == 1 and step.status == "steer"
    assert law.origin == HOME


def test_a_plane_on_the_roll_stick_starts_from_a_banked_turns_prior() -> None:
    """On the rudder (MANUAL) a plane's prior is the fake's 61 m; on the roll stick (FBWA,
    FBWB, CRUISE: ±20 of the byte ≈ a 7–10° bank) hundreds of metres (SITL: 390 m)."""
    wps = [Waypoint(*destination(15.5, 32.53, 0.0, 1000.0))]
    rudder, roll = TrackLaw(wps), TrackLaw(wps)
    rudder.set_vehicle_type(1, "rudder")
    roll.set_vehicle_type(1, "roll")
    assert rudder.turn_radius_m == pytest.approx(61.0)
    assert roll.turn_radius_m == pytest.approx(ROLL_STICK_RADIUS_PRIOR_M)


def test_the_position_filter_starts_as_the_mean_of_the_fixes_so_far() -> None:
    """From a start the filtered position is the mean of the fixes so far (its error σ/√n),
    not the first fix's error decaying with τ = 8 s (≈ σ after 5 fixes)."""
    rng = np.random.default_rng(5)
    sigma_m, speed_mps, errors = 1.5, 15.0, []
    for _ in range(200):
        law = TrackLaw([Waypoint(*destination(*HOME, 0.0, 1000.0))])
        for i in range(5):
            true = destination(*HOME, 0.0, speed_mps * 0.2 * i)
            e, n = rng.normal(0.0, sigma_m, 2)
            fix = destination(*destination(*true, 90.0, e), 0.0, n)
            est = law._fixes.position(*fix, 0.0, speed_mps, 0.2 * i)  # noqa: SLF001 - the filter
        errors.append(math.hypot(*enu_offset_m(*true, *est)))
    rms_m = math.sqrt(sum(x * x for x in errors) / len(errors))
    assert rms_m < 0.6 * math.sqrt(2.0) * sigma_m  # √(1/5) = 0.45 of the raw fix's DRMS


@pytest.mark.parametrize("profile", ["rover", "plane"])
def test_a_leg_started_from_the_fixes_holds_the_true_line(profile: str) -> None:
    """With no start given (the service's case) the first leg runs from where the filter puts
    the vehicle once it plans, not from the raw first fix: a first fix 2-3 m off put the whole
    first leg's line that far from the true one."""
    r = true_radius_m(profile)
    wp = Waypoint(*destination(*HOME, 0.0, 15.0 * r))
    worst_m = 0.0
    for seed in range(1, 9):
        flight = fly([wp], profile, seed=seed, from_fix=True, time_limit_s=1000.0)
        xts = [cross_track_m(*HOME, wp.lat_deg, wp.lon_deg, *p) for p in flight.track]
        settled = xts[len(xts) // 5 :]  # after the start
        worst_m = max(worst_m, math.sqrt(sum(x * x for x in settled) / len(settled)))
    assert worst_m < 1.0
