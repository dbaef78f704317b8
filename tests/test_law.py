"""The paper's law: reaching rules, the ±180° guard, eq. 5 output, and a closed loop."""

from __future__ import annotations

import pytest

from gpsnav.guidance.geodesy import destination, distance_m, reach_box_deg, wrap360
from gpsnav.guidance.law import GuidanceLaw, GuidanceParams
from gpsnav.guidance.mission import Waypoint
from gpsnav.guidance.reach import in_reach_box, passed_waypoint
from gpsnav.pwm.duty import NEUTRAL_BYTE

HOME = (15.5, 32.53)  # Khartoum, the paper's test area


def wp_at(bearing: float, dist: float, origin: tuple[float, float] = HOME) -> Waypoint:
    lat, lon = destination(origin[0], origin[1], bearing, dist)
    return Waypoint(lat, lon)


def test_reach_circle_and_box() -> None:
    t = wp_at(0.0, 100.0)
    # the circle, as the law tests it (haversine distance < R, eq. 4): 2.9 m in, 3.1 m out
    params = GuidanceParams(reach_radius_m=3.0, reach_by_passing=False)
    for dist_m, reached in ((2.9, True), (3.1, False)):
        law = GuidanceLaw([t], params)
        lat, lon = destination(t.lat_deg, t.lon_deg, 45.0, dist_m)
        step = law.update(lat, lon, 0.0, 5.0, 0.0)
        assert [r.how for r in step.reached] == (["area"] if reached else []), dist_m
    # the box: 2.9 m north is inside; on the diagonal 3.5 m away is inside the box (corner)
    # but outside the circle
    x = reach_box_deg(3.0)
    assert in_reach_box(t.lat_deg + 0.9 * x, t.lon_deg + 0.9 * x, t.lat_deg, t.lon_deg, 3.0)
    assert not in_reach_box(t.lat_deg + 1.1 * x, t.lon_deg, t.lat_deg, t.lon_deg, 3.0)
    assert not in_reach_box(t.lat_deg, t.lon_deg - 1.1 * x, t.lat_deg, t.lon_deg, 3.0)
    # the box across the antimeridian
    assert in_reach_box(0.0, 180.0, 0.0, -180.0 + 0.5 * x, 3.0)


def test_passed_waypoint_line() -> None:
    start = HOME
    t = wp_at(90.0, 200.0)  # an eastbound leg
    before = destination(t.lat_deg, t.lon_deg, 270.0 + 30.0, 20.0)  # west-north-west of it
    after = destination(t.lat_deg, t.lon_deg, 90.0 - 30.0, 20.0)  # east-north-east, 20 m off
    assert not passed_waypoint(*start, t.lat_deg, t.lon_deg, *before)
    assert passed_waypoint(*start, t.lat_deg, t.lon_deg, *after)


def test_straight_ahead_is_neutral() -> None:
    law = GuidanceLaw([wp_at(0.0, 300.0)])
    step = law.update(*HOME, course_deg=0.0, speed_mps=8.0, time_s=0.0)
    assert step.status == "dead-band"
    assert step.duty == NEUTRAL_BYTE
    assert step.target_deg == pytest.approx(0.0, abs=1e-6)
    assert step.dist_m == pytest.approx(300.0, rel=1e-6)


def test_turn_right_and_left() -> None:
    law = GuidanceLaw([wp_at(90.0, 300.0)])
    right = law.update(*HOME, course_deg=0.0, speed_mps=8.0, time_s=0.0)
    assert right.error_deg == pytest.approx(90.0, abs=0.01)
    assert right.duty == 107  # full right at the deflection limit
    left = law.update(*HOME, course_deg=180.0, speed_mps=8.0, time_s=0.1)
    assert left.error_deg == pytest.approx(-90.0, abs=0.01)
    assert left.duty == 147
    small = law.update(*HOME, course_deg=80.0, speed_mps=8.0, time_s=0.2)
    assert small.status == "steer"
    assert small.duty == 127 - round(0.5 * 10.0)  # proportional inside the limit


def test_no_course_and_slow_hold_neutral() -> None:
    law = GuidanceLaw([wp_at(90.0, 300.0)])
    assert law.update(*HOME, None, 8.0, 0.0).status == "no-course"
    slow = law.update(*HOME, 0.0, 0.5, 0.1)
    assert slow.status == "slow"
    assert slow.duty == NEUTRAL_BYTE
    assert slow.error_deg == pytest.approx(90.0, abs=0.01)


def test_indecision_near_180_keeps_turning_the_same_way() -> None:
    # the target sits almost exactly behind; GPS noise flips the course by ±2°
    law = GuidanceLaw([wp_at(180.0, 300.0)])
    first = law.update(*HOME, course_deg=-2.0, speed_mps=8.0, time_s=0.0)
    assert first.error_deg == pytest.approx(-178.0, abs=0.01)  # left is shorter
    assert first.duty == 147
    for i, course in enumerate([2.0, -2.0, 3.0, 1.0, -1.0]):
        step = law.update(*HOME, course_deg=course, speed_mps=8.0, time_s=0.1 * (i + 1))
        assert step.duty == 147, f"turn flipped at course {course}"
    # once the error is clearly on the other side (below the 160° threshold), it follows it
    step = law.update(*HOME, course_deg=30.0, speed_mps=8.0, time_s=1.0)
    assert step.error_deg == pytest.approx(150.0, abs=0.01)
    assert step.duty == 107


def test_without_history_a_bare_wrap_would_flip() -> None:
    # the same noise with a fresh law each time: the guard is what keeps the sign
    duties = {
        GuidanceLaw([wp_at(180.0, 300.0)]).update(*HOME, c, 8.0, 0.0).duty for c in (-2.0, 2.0)
    }
    assert duties == {107, 147}


def test_reached_by_area_then_next() -> None:
    a, b = wp_at(0.0, 100.0), wp_at(0.0, 200.0)
    law = GuidanceLaw([a, b])
    near_a = destination(a.lat_deg, a.lon_deg, 180.0, 2.0)
    step = law.update(*near_a, 0.0, 8.0, 12.5)
    assert [(r.index, r.how, r.time_s) for r in step.reached] == [(0, "area", 12.5)]
    assert step.wp_index == 1
    assert step.dist_m == pytest.approx(102.0, abs=0.01)


def test_reached_by_passing_never_orbits() -> None:
    a = wp_at(0.0, 100.0)
    law = GuidanceLaw([a, wp_at(90.0, 300.0, (a.lat_deg, a.lon_deg))], start=Waypoint(*HOME))
    beside = destination(a.lat_deg, a.lon_deg, 80.0, 15.0)  # 15 m off, just past the line
    step = law.update(*beside, 0.0, 8.0, 3.0)
    assert [(r.index, r.how) for r in step.reached] == [(0, "passed")]
    off = GuidanceLaw([a], GuidanceParams(reach_by_passing=False), start=Waypoint(*HOME))
    assert off.update(*beside, 0.0, 8.0, 3.0).reached == ()


def test_several_targets_in_one_fix_and_done() -> None:
    a = wp_at(0.0, 1.0)
    b = wp_at(0.0, 2.0)
    law = GuidanceLaw([a, b])
    step = law.update(*HOME, 0.0, 8.0, 0.0)
    assert [r.index for r in step.reached] == [0, 1]
    assert step.status == "done"
    assert step.duty == NEUTRAL_BYTE
    assert law.done
    assert law.update(*HOME, 0.0, 8.0, 1.0).status == "done"


def test_params_are_validated() -> None:
    with pytest.raises(ValueError):
        GuidanceParams(bearing="flat")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        GuidanceParams(reach_radius_m=0.0)
    with pytest.raises(ValueError):
        GuidanceParams(limit=200)
    with pytest.raises(ValueError):
        GuidanceLaw([])


def fly(
    law: GuidanceLaw,
    start: tuple[float, float],
    course: float,
    speed_mps: float,
    yaw_rate_dps_per_byte: float,
    time_limit_s: float,
) -> tuple[float, list[tuple[float, float]]]:
    """A unicycle driven by the byte: yaw rate ∝ (127 − byte). Returns (time_s, track)."""
    lat, lon = start
    t, dt = 0.0, 0.2
    track = [(lat, lon)]
    while t < time_limit_s and not law.done:
        step = law.update(lat, lon, course, speed_mps, t)
        course = wrap360(course + (NEUTRAL_BYTE - step.duty) * yaw_rate_dps_per_byte * dt)
        lat, lon = destination(lat, lon, course, speed_mps * dt)
        track.append((lat, lon))
        t += dt
    return t, track


@pytest.mark.parametrize("bearing", ["great-circle", "equirect", "paper"])
def test_closed_loop_square_completes(bearing: str) -> None:
    square = [wp_at(0.0, 150.0)]
    for brg in (90.0, 180.0, 270.0):
        square.append(wp_at(brg, 150.0, (square[-1].lat_deg, square[-1].lon_deg)))
    law = GuidanceLaw(square, GuidanceParams(bearing=bearing), start=Waypoint(*HOME))  # type: ignore[arg-type]
    # 8 m/s, 1 °/s per byte step: 20 °/s at the limit → a 23 m turn radius
    t, track = fly(law, HOME, 0.0, 8.0, 1.0, 600.0)
    assert law.done, f"stuck at waypoint {law.index}"
    assert t < 2 * 600.0 / 8.0
    path = sum(distance_m(*p, *q) for p, q in zip(track, track[1:], strict=False))
    assert path < 1.3 * 600.0


def test_closed_loop_u_turn_and_tight_waypoints_complete() -> None:
    # first waypoint behind the start; then two waypoints inside the turn circle
    behind = wp_at(180.0, 120.0)
    t1 = wp_at(90.0, 15.0, (behind.lat_deg, behind.lon_deg))
    t2 = wp_at(0.0, 15.0, (t1.lat_deg, t1.lon_deg))
    law = GuidanceLaw([behind, t1, t2], start=Waypoint(*HOME))
    t, track = fly(law, HOME, 0.0, 8.0, 1.0, 300.0)
    assert law.done
    hows = [r.how for r in law.reached]
    assert "passed" in hows  # 15 m legs with a 23 m turn radius: reached by passing
    # never orbits: 150 m of legs plus the U-turn (flown: 320 m in 40 s); one more loop of
    # the 23 m turn circle (145 m) would break both bounds
    path = sum(distance_m(*p, *q) for p, q in zip(track, track[1:], strict=False))
    assert path < 400.0
    assert t < 60.0


def test_a_repeated_waypoint_is_passed_across_the_leg_before() -> None:
    # ArduPilot's sprayer mission repeats a point: once the first is passed outside the
    # radius, the second leg has zero length; its passed line is the leg before's
    a = wp_at(0.0, 100.0)
    law = GuidanceLaw([a, a, wp_at(90.0, 100.0, (a.lat_deg, a.lon_deg))], start=Waypoint(*HOME))
    beside = destination(a.lat_deg, a.lon_deg, 80.0, 15.0)  # 15 m off, just past the line
    step = law.update(*beside, 0.0, 8.0, 3.0)
    assert [(r.index, r.how) for r in step.reached] == [(0, "passed"), (1, "passed")]
    assert step.wp_index == 2


def test_a_zero_length_first_leg_is_passed_across_the_course() -> None:
    a = wp_at(0.0, 10.0)
    law = GuidanceLaw([a], GuidanceParams(reach_radius_m=1.0), start=a)
    before = destination(a.lat_deg, a.lon_deg, 180.0, 5.0)  # 5 m short, heading north
    assert law.update(*before, 0.0, 8.0, 0.0).reached == ()
    after = destination(a.lat_deg, a.lon_deg, 10.0, 5.0)  # 5 m past it
    assert [r.how for r in law.update(*after, 0.0, 8.0, 1.0).reached] == ["passed"]


def test_the_duplicated_waypoint_mission_completes_in_closed_loop() -> None:
    # the repro: rows 2 and 3 are the same point; home 47 m east of the first
    home = (40.071375, -105.229789)
    wps = [Waypoint(40.071364, -105.230440), Waypoint(40.071319, -105.230331)]
    law = GuidanceLaw([wps[0], wps[1], wps[1]], start=Waypoint(*home))
    t, track = fly(law, home, 0.0, 8.0, 1.0, 300.0)
    assert law.done, f"stuck at waypoint {law.index}"
    path = sum(distance_m(*p, *q) for p, q in zip(track, track[1:], strict=False))
    assert path < 300.0  # 66 m of legs and the turns; circling flew 2482 m


def test_skip_target_moves_on_from_where_the_vehicle_is() -> None:
    a, b = wp_at(0.0, 100.0), wp_at(0.0, 200.0)
    law = GuidanceLaw([a, b], start=Waypoint(*HOME))
    law.update(*HOME, 0.0, 8.0, 0.0)
    here = destination(*HOME, 90.0, 30.0)
    assert law.skip_target(*here) == 0
    assert law.index == 1 and law.reached == [] and law.leg_start == here
