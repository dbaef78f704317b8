"""Dubins shortest paths: closed forms, symmetry, bounds, and brute-force sampled searches."""

from __future__ import annotations

import math
import random

import pytest
from hypothesis import assume, given, seed, settings
from hypothesis import strategies as st

from gpsnav.guidance.dubins import (
    dubins_length_m,
    dubins_mission_legs_m,
    dubins_mission_length_m,
    dubins_mission_optimum_m,
    dubins_path_free_course,
)
from gpsnav.guidance.geodesy import destination

R_M = 27.0  # the rover's turn radius at the deflection limit


def _u(course_deg: float) -> tuple[float, float]:
    c = math.radians(course_deg)
    return math.sin(c), math.cos(c)


def _arc_end(e: float, n: float, course_deg: float, turn: int, angle_rad: float, r: float):
    """Pose after turning ``turn`` (+1 right) by angle_rad on radius r, by rotating about the
    centre: written out here independently of the module's helpers."""
    ce, cn = e + r * _u(course_deg + 90 * turn)[0], n + r * _u(course_deg + 90 * turn)[1]
    new_course = course_deg + turn * math.degrees(angle_rad)
    oe, on = _u(new_course - 90 * turn)
    return ce + r * oe, cn + r * on, new_course


# -- closed forms ------------------------------------------------------------------------


@pytest.mark.parametrize("course_deg", [0.0, 37.0, 180.0, 271.5])
@pytest.mark.parametrize("dist_m", [1.0, 50.0, 1234.5])
def test_straight_ahead_is_the_distance(course_deg: float, dist_m: float) -> None:
    ue, un = _u(course_deg)
    goal = (10.0 + dist_m * ue, -5.0 + dist_m * un)
    assert dubins_length_m(10.0, -5.0, course_deg, *goal, course_deg, R_M) == pytest.approx(dist_m)
    assert dubins_length_m(10.0, -5.0, course_deg, *goal, None, R_M) == pytest.approx(dist_m)


@pytest.mark.parametrize("course_deg", [0.0, 90.0, 213.0])
@pytest.mark.parametrize("turn", [1, -1])
def test_u_turn_to_the_reverse_course_is_half_a_circle(course_deg: float, turn: int) -> None:
    # goal 2r abeam on the turn side, reverse course: one half circle, π r
    ae, an = _u(course_deg + 90 * turn)
    length = dubins_length_m(0, 0, course_deg, 2 * R_M * ae, 2 * R_M * an, course_deg + 180, R_M)
    assert length == pytest.approx(math.pi * R_M)


@pytest.mark.parametrize("dist_m", [2 * R_M, 3 * R_M, 100.0, 1000.0])
def test_point_behind_with_free_course(dist_m: float) -> None:
    # Start at 0,0 heading north, goal (0, −d). Right circle centre C = (r, 0): |CG|² = r² + d²,
    # so the tangent is L = √(|CG|² − r²) = d. Its course is bearing(C→G) + atan(r/L) =
    # −180° + 2 atan(r/d), reached after a right turn of 180° + 2 atan(r/d): the length is
    # d + r (π + 2 atan(r/d)); by symmetry the left turn is the same.
    expected = dist_m + R_M * (math.pi + 2 * math.atan(R_M / dist_m))
    length, arrival_deg = dubins_path_free_course(0, 0, 0, 0, -dist_m, R_M)
    assert length == pytest.approx(expected)
    assert math.cos(math.radians(arrival_deg)) < 0  # flying south at the goal


@pytest.mark.parametrize("dist_m", [2.5 * R_M, 100.0, 400.0])
def test_point_abeam_with_free_course(dist_m: float) -> None:
    # Goal (a, 0) abeam to the right: C = (r, 0), |CG| = a − r, L = √((a − r)² − r²), turn
    # 90° + atan(r/L) then fly L.
    straight = math.sqrt((dist_m - R_M) ** 2 - R_M**2)
    expected = straight + R_M * (math.pi / 2 + math.atan(R_M / straight))
    assert dubins_length_m(0, 0, 0, dist_m, 0, None, R_M) == pytest.approx(expected)


def test_point_inside_the_turn_circle_takes_the_cc_path() -> None:
    # 10 m abeam to the right is inside the right circle: neither a right turn then straight
    # (impossible) nor the full left loop (≈ 2πr) but a CC path, shorter than that loop.
    length, _ = dubins_path_free_course(0, 0, 0, 10, 0, R_M)
    left_loop = dubins_path_free_course(0, 0, 0, -10, 0, R_M)[0]  # mirror: same by symmetry
    assert length == pytest.approx(left_loop)
    assert math.pi * R_M < length < 2 * math.pi * R_M


def test_bad_radius_is_refused() -> None:
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="radius"):
            dubins_length_m(0, 0, 0, 10, 10, None, bad)


# -- symmetry and bounds (hypothesis, seeded) ----------------------------------------------

coord = st.floats(-400.0, 400.0, allow_nan=False)
course = st.floats(0.0, 360.0, allow_nan=False)
radius = st.floats(5.0, 80.0)


@seed(20260514)
@settings(max_examples=300, deadline=None)
@given(coord, coord, course, st.one_of(st.none(), course), radius)
def test_mirror_symmetry_left_right(e: float, n: float, c0: float, c1: float | None, r: float):
    # mirror across the north axis: east → −east, course → −course (a right turn is a left)
    a = dubins_length_m(0, 0, c0, e, n, c1, r)
    b = dubins_length_m(0, 0, -c0, -e, n, None if c1 is None else -c1, r)
    assert a == pytest.approx(b, rel=1e-9, abs=1e-6)


@seed(20260514)
@settings(max_examples=300, deadline=None)
@given(coord, coord, course, course, radius)
def test_never_shorter_than_the_straight_line(e: float, n: float, c0: float, c1: float, r: float):
    fixed = dubins_length_m(0, 0, c0, e, n, c1, r)
    free, arrival = dubins_path_free_course(0, 0, c0, e, n, r)
    assert fixed >= math.hypot(e, n) - 1e-6
    assert free >= math.hypot(e, n) - 1e-6
    assert free <= fixed + 1e-6  # a free final course can only help
    # the free path's arrival course, imposed, gives the same path back
    # (two formula chains for one path: a 3 m path on a 52 m circle agrees to ~1 ppm)
    assert dubins_length_m(0, 0, c0, e, n, arrival, r) == pytest.approx(free, rel=1e-5, abs=1e-4)


@seed(20260514)
@settings(max_examples=200, deadline=None)
@given(coord, coord, course, course, radius)
def test_translation_and_rotation_invariance(e: float, n: float, c0: float, c1: float, r: float):
    # a goal within rounding of the start is ahead or behind by chance (0 m or a full loop)
    assume(math.hypot(e, n) > 1e-3)
    rot_deg = 73.0
    c, s = math.cos(math.radians(rot_deg)), math.sin(math.radians(rot_deg))
    # rotating the frame clockwise by rot_deg adds rot_deg to every course
    e2, n2 = c * e + s * n, -s * e + c * n
    base = dubins_length_m(0, 0, c0, e, n, c1, r)
    moved = dubins_length_m(500, -300, c0 + rot_deg, 500 + e2, -300 + n2, c1 + rot_deg, r)
    # 0.1 mm: at degenerate poses (a goal dead ahead with the same course) the length has a
    # square-root sensitivity, and 1e-14 m of rounding from the rotation shows as ~5e-5 m
    assert moved == pytest.approx(base, rel=1e-9, abs=1e-4)


# -- brute force -------------------------------------------------------------------------


def _brute_csc(p0, c0: float, p1, c1: float, r: float, samples: int = 20000) -> float:
    """Shortest CSC path by sampling the first arc's angle: for each angle the course of the
    straight is known, so is the last arc (it must end on course c1); the straight joins the
    two when the cross-track of the last arc's start from the straight changes sign."""
    best = math.inf
    for s1 in (1, -1):
        for s2 in (1, -1):
            prev = None
            for k in range(samples + 1):
                t = 2 * math.pi * k / samples
                e1, n1, psi = _arc_end(*p0, c0, s1, t, r)
                q = math.radians((s2 * (c1 - psi)) % 360.0)
                # the last arc run backwards from the goal: turning −s2 by q, reversed course
                e2, n2, _ = _arc_end(p1[0], p1[1], c1 + 180, -s2, q, r)
                ue, un = _u(psi)
                cross = (e2 - e1) * un - (n2 - n1) * ue
                along = (e2 - e1) * ue + (n2 - n1) * un
                length = r * (t + q) + along
                if prev is not None and prev[0] * cross <= 0 and along >= 0 and prev[1] >= 0:
                    w = prev[0] / (prev[0] - cross) if prev[0] != cross else 0.0
                    best = min(best, prev[2] + w * (length - prev[2]))
                prev = (cross, along, length)
    return best


def test_fixed_course_matches_a_sampled_search() -> None:
    rng = random.Random(7)
    for _ in range(6):
        # goal beyond 4r + 2r from the start, so the end circles are > 4r apart and the
        # shortest path is a CSC (no CCC is shorter there)
        dist = rng.uniform(6 * R_M, 15 * R_M)
        bearing = rng.uniform(0, 360)
        goal = (dist * _u(bearing)[0], dist * _u(bearing)[1])
        c0, c1 = rng.uniform(0, 360), rng.uniform(0, 360)
        exact = dubins_length_m(0, 0, c0, *goal, c1, R_M)
        assert exact == pytest.approx(_brute_csc((0.0, 0.0), c0, goal, c1, R_M), abs=0.05)


def test_free_course_is_the_minimum_over_final_courses() -> None:
    # independent of the CS/CC construction: the six words over a fine grid of final courses
    rng = random.Random(11)
    cases = [(10.0, 0.0), (-5.0, 20.0), (0.0, -30.0), (3.0, 1.0)]  # inside / near the circles
    cases += [(rng.uniform(-200, 200), rng.uniform(-200, 200)) for _ in range(4)]
    for e, n in cases:
        c0 = rng.uniform(0, 360)
        free = dubins_length_m(0, 0, c0, e, n, None, R_M)
        sampled = min(dubins_length_m(0, 0, c0, e, n, k / 4, R_M) for k in range(1440))
        assert free <= sampled + 1e-6
        assert free == pytest.approx(sampled, abs=0.2)


def test_the_word_found_really_ends_at_the_goal() -> None:
    # fly the free-course path found (arc, then straight or a second arc) and land on the goal
    rng = random.Random(3)
    for _ in range(20):
        e, n, c0 = rng.uniform(-100, 100), rng.uniform(-100, 100), rng.uniform(0, 360)
        length, arrival = dubins_path_free_course(0, 0, c0, e, n, R_M)
        # for a CS path the arrival course points from the end of the arc straight at the goal
        for turn in (1, -1):
            t = math.radians((turn * (arrival - c0)) % 360.0)
            e1, n1, _ = _arc_end(0, 0, c0, turn, t, R_M)
            straight = length - R_M * t
            if straight >= -1e-9:
                ue, un = _u(arrival)
                if math.hypot(e1 + straight * ue - e, n1 + straight * un - n) < 1e-6:
                    break
        else:  # a CC path: check it against the sampled minimum instead
            sampled = min(dubins_length_m(0, 0, c0, e, n, k / 4, R_M) for k in range(1440))
            assert length == pytest.approx(sampled, abs=0.2)


# -- missions ----------------------------------------------------------------------------


def test_mission_straight_then_square_corner() -> None:
    lat0, lon0 = 15.5, 32.5
    a = destination(lat0, lon0, 0.0, 300.0)
    b = destination(*a, 90.0, 300.0)
    legs = dubins_mission_legs_m((lat0, lon0, 0.0), [a, b], R_M)
    assert legs[0] == pytest.approx(300.0, abs=0.01)
    straight = math.sqrt((300 - R_M) ** 2 - R_M**2)
    assert legs[1] == pytest.approx(
        straight + R_M * (math.pi / 2 + math.atan(R_M / straight)), abs=0.1
    )
    assert dubins_mission_length_m((lat0, lon0, 0.0), [a, b], R_M) == pytest.approx(sum(legs))


def test_mission_optimum_is_no_longer_than_greedy_and_no_shorter_than_legs() -> None:
    # a zigzag: greedy arrival courses are bad for the next leg, the DP finds better ones
    lat0, lon0 = -33.9, 18.4
    pts = [(lat0, lon0)]
    for k in range(4):
        pts.append(destination(*pts[-1], 75.0 if k % 2 == 0 else 285.0, 150.0))
    start = (lat0, lon0, 75.0)
    greedy = dubins_mission_length_m(start, pts[1:], R_M)
    optimum = dubins_mission_optimum_m(start, pts[1:], R_M, course_step_deg=5.0)
    straight = sum(dubins_length_m(0, 0, 0, 0, 150.0, None, R_M) for _ in range(4))
    assert straight <= optimum <= greedy + 1e-6
    assert optimum < greedy  # the zigzag's greedy chain is not the true optimum


# -- the segments of the path ---------------------------------------------------------------

_pose = st.tuples(st.floats(-300, 300), st.floats(-300, 300), st.floats(0, 360, exclude_max=True))


@seed(12)
@settings(max_examples=300, deadline=None)
@given(_pose, _pose, st.booleans(), st.floats(5.0, 80.0))
def test_dubins_path_segments_join_up_and_have_the_shortest_length(
    a: tuple[float, float, float], b: tuple[float, float, float], free: bool, r: float
) -> None:
    from gpsnav.guidance.dubins import dubins_path, path_length_m
    from gpsnav.guidance.geodesy import wrap180

    goal_course = None if free else b[2]
    assume(math.hypot(b[0] - a[0], b[1] - a[1]) > 1e-3)
    path = dubins_path((a[0], a[1]), a[2], (b[0], b[1]), goal_course, r)
    length = dubins_length_m(a[0], a[1], a[2], b[0], b[1], goal_course, r)
    assert path_length_m(path) == pytest.approx(length, abs=1e-6)
    pos, course = (a[0], a[1]), a[2]
    for s in path:  # each piece starts where and on the course the last one ended
        assert math.hypot(s.start_e - pos[0], s.start_n - pos[1]) < 1e-6
        assert abs(wrap180(s.course_deg - course)) < 1e-6
        assert s.turn in (-1, 0, 1) and s.length_m > 0
        pos, course = s.end, s.end_course_deg
    assert math.hypot(pos[0] - b[0], pos[1] - b[1]) < 1e-6
    if goal_course is not None:
        assert abs(wrap180(course - goal_course)) < 1e-6


@seed(20261217)
@settings(max_examples=300, deadline=None)
@given(
    st.floats(0.0, 360.0),
    st.floats(-200.0, 200.0),
    st.floats(-200.0, 200.0),
    st.floats(0.0, 360.0),
    st.floats(0.0, 150.0),
    st.floats(0.0, 150.0),
)
def test_a_path_from_further_back_on_a_line_costs_no_more_than_the_line(
    c0: float, e: float, n: float, c1: float, a1: float, a2: float
) -> None:
    # the track law's planning takes the line left furthest back (and joined furthest on)
    # on this: from a pose a2 ≥ a1 back along its course, the path is at most a2 − a1 longer
    a1, a2 = sorted((a1, a2))
    ue, un = _u(c0)
    near = dubins_length_m(-a1 * ue, -a1 * un, c0, e, n, c1, R_M)
    far = dubins_length_m(-a2 * ue, -a2 * un, c0, e, n, c1, R_M)
    assert far - a2 <= near - a1 + 1e-6
    # and to a pose b on a line, from one fixed start
    to_near = dubins_length_m(e, n, c1, a1 * ue, a1 * un, c0, R_M)
    to_far = dubins_length_m(e, n, c1, a2 * ue, a2 * un, c0, R_M)
    assert to_far - a2 <= to_near - a1 + 1e-6
