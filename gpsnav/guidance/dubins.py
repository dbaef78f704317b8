"""Dubins paths: the shortest path a vehicle with a minimum turn radius can fly (Dubins, 1957).

Pure maths in a local east/north frame (metres); courses in degrees clockwise from north,
as everywhere in gpsnav. A vehicle moving forwards at constant speed with turn radius ≥ r
is the Dubins car; its shortest paths are made of arcs of radius r (C = L or R) and straight
segments (S).

Notation. ``u(ψ) = (sin ψ, cos ψ)`` is the unit vector of course ψ (east, north). A turn
direction s is +1 for right (the course increases) and −1 for left. A vehicle at P with
course ψ turning s moves on the circle of centre ``C = P + r · u(ψ + 90° · s)`` (the centre
is on the side it turns to); conversely, at a point P of that circle its course is
``ψ = bearing(C → P) + 90° · s``. Turning from course ψ1 to ψ2 in direction s sweeps
``wrap360(s · (ψ2 − ψ1))`` degrees, an arc of that angle (rad) times r.

Fixed final course: the six words LSL, RSR, LSR, RSL, RLR, LRL; Dubins proved one of them
is shortest. Free final course (what a waypoint is): the shortest path is CS or CC
(Bui, Souères, Boissonnat, Laumond 1994); both families are computed and the shorter kept.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import pairwise
from typing import NamedTuple

from gpsnav.guidance.geodesy import enu_offset_m, wrap360

_EPS_M = 1e-9
"""Lengths (m) below this are treated as zero (coincident circle centres)."""

Vec = tuple[float, float]


def _u(course_deg: float) -> Vec:
    """Unit vector (east, north) of a course (deg clockwise from north)."""
    c = math.radians(course_deg)
    return math.sin(c), math.cos(c)


def _bearing_deg(a: Vec, b: Vec) -> float:
    """Course (deg) of the vector a → b in the flat frame: atan2(east, north)."""
    return math.degrees(math.atan2(b[0] - a[0], b[1] - a[1]))


def _centre(p: Vec, course_deg: float, turn: int, radius_m: float) -> Vec:
    """Centre (m) of the circle a vehicle at p, on this course, turning ``turn`` flies.

    C = P + r · u(ψ + 90° · s): the centre lies abeam on the side the vehicle turns to.
    """
    ue, un = _u(course_deg + 90.0 * turn)
    return p[0] + radius_m * ue, p[1] + radius_m * un


_FULL_TURN_SLACK_DEG = 1e-7
"""In a CS path, a sweep this close below 360° (deg) is rounding of "no turn" (see below)."""


def _sweep_rad(turn: int, from_deg: float, to_deg: float) -> float:
    """Angle (rad, in [0, 2π)) swept turning ``turn`` from one course to another."""
    return math.radians(wrap360(turn * (to_deg - from_deg)))


def _csc(
    p0: Vec, c0_deg: float, p1: Vec, c1_deg: float, s1: int, s2: int, r: float
) -> float | None:
    """Length (m) of the word (s1) S (s2) from pose 0 to pose 1, None when it does not exist.

    With centres C1, C2 and the straight of course ψ and length L from tangent point T1 to T2,
    T_i = C_i − r · u(ψ + 90° · s_i), so C2 − C1 = L · u(ψ) + r · (u(ψ + 90° s2) − u(ψ + 90° s1)).
    Same turns (LSL, RSR): the bracket vanishes, ψ = bearing(C1 → C2), L = |C1C2| = D.
    Opposite turns (RSL, LSR): the bracket is 2r abeam on the side of s2, so C1C2 has a
    forward part L and an abeam part 2r: L = √(D² − 4r²) (needs D ≥ 2r) and
    ψ = bearing(C1 → C2) − s2 · atan2(2r, L).
    """
    ca, cb = _centre(p0, c0_deg, s1, r), _centre(p1, c1_deg, s2, r)
    dist_m = math.hypot(cb[0] - ca[0], cb[1] - ca[1])
    if s1 == s2:
        if dist_m < _EPS_M:  # the same circle: one arc, no straight
            return r * _sweep_rad(s1, c0_deg, c1_deg)
        psi_deg, straight_m = _bearing_deg(ca, cb), dist_m
    else:
        if dist_m < 2.0 * r:
            return None
        straight_m = math.sqrt(max(0.0, dist_m * dist_m - 4.0 * r * r))
        psi_deg = _bearing_deg(ca, cb) - s2 * math.degrees(math.atan2(2.0 * r, straight_m))
    return r * (_sweep_rad(s1, c0_deg, psi_deg) + _sweep_rad(s2, psi_deg, c1_deg)) + straight_m


def _ccc(p0: Vec, c0_deg: float, p1: Vec, c1_deg: float, s: int, r: float) -> float | None:
    """Shortest (m) of the two words s (−s) s (RLR for s = +1, LRL for −1), None if none exists.

    The middle circle touches both end circles, so its centre C3 is 2r from C1 and from C2:
    on the perpendicular bisector of C1C2 at h = √(4r² − (D/2)²) either side (needs D ≤ 4r).
    The circles touch at the midpoints M13, M32, where the course is read off either circle.
    """
    ca, cb = _centre(p0, c0_deg, s, r), _centre(p1, c1_deg, s, r)
    dx, dy = cb[0] - ca[0], cb[1] - ca[1]
    dist_m = math.hypot(dx, dy)
    if dist_m > 4.0 * r or dist_m < _EPS_M:
        return None  # too far apart; coincident circles are the single arc of _csc
    h = math.sqrt(max(0.0, 4.0 * r * r - dist_m * dist_m / 4.0))
    mx, my = (ca[0] + cb[0]) / 2.0, (ca[1] + cb[1]) / 2.0
    best: float | None = None
    for side in (1.0, -1.0):
        c3 = (mx + side * h * dy / dist_m, my - side * h * dx / dist_m)
        m13 = ((ca[0] + c3[0]) / 2.0, (ca[1] + c3[1]) / 2.0)
        m32 = ((c3[0] + cb[0]) / 2.0, (c3[1] + cb[1]) / 2.0)
        psi_a = _bearing_deg(ca, m13) + 90.0 * s  # course at the first switch
        psi_b = _bearing_deg(cb, m32) + 90.0 * s  # course at the second switch
        length = r * (
            _sweep_rad(s, c0_deg, psi_a)
            + _sweep_rad(-s, psi_a, psi_b)
            + _sweep_rad(s, psi_b, c1_deg)
        )
        best = length if best is None else min(best, length)
    return best


def _free_course_paths(p0: Vec, c0_deg: float, goal: Vec, r: float) -> list[tuple[float, float]]:
    """Every CS and CC candidate to a point with free final course: [(length_m, course_deg)].

    CS, turn s: from C (the start circle) the tangent to G has length L = √(|CG|² − r²)
    (right triangle C, tangent point T, G), needs G outside the circle (|CG| ≥ r); with
    G − C = L · u(ψ) − r · u(ψ + 90° s), the straight's course is ψ = bearing(C → G) + s ·
    atan2(r, L). If G is inside the circle of s, the CS of −s always exists (the two start
    circles touch only at the start, so G is outside the other one), but a CC can be shorter:
    turn s by some angle, then −s on a circle through G. That circle's centre C2 is 2r from
    C1 (the circles touch) and r from G: an intersection of two circles, which exists for
    r ≤ |C1G| ≤ 3r. The course at the switch point M = (C1 + C2)/2 is read off C1, the arrival
    course off C2 at G.
    """
    out: list[tuple[float, float]] = []
    for s in (1, -1):
        c = _centre(p0, c0_deg, s, r)
        dist_m = math.hypot(goal[0] - c[0], goal[1] - c[1])
        if dist_m >= r:  # CS
            straight_m = math.sqrt(max(0.0, dist_m * dist_m - r * r))
            psi_deg = _bearing_deg(c, goal) + s * math.degrees(math.atan2(r, straight_m))
            sweep = wrap360(s * (psi_deg - c0_deg))
            # a goal dead ahead: atan2 can put ψ a hair past the start course the wrong way,
            # which is no turn at all, not a full circle (the straight then reaches the goal)
            arc_rad = 0.0 if sweep > 360.0 - _FULL_TURN_SLACK_DEG else math.radians(sweep)
            out.append((r * arc_rad + straight_m, wrap360(psi_deg)))
        if not r <= dist_m <= 3.0 * r:
            continue
        # CC: C2 on the circles |C2 − C1| = 2r and |C2 − G| = r; a = distance from C1 along C1G
        # to the chord of the two intersections (law of cosines), h = half the chord
        a = (4.0 * r * r - r * r + dist_m * dist_m) / (2.0 * dist_m)
        h = math.sqrt(max(0.0, 4.0 * r * r - a * a))
        ex, ey = (goal[0] - c[0]) / dist_m, (goal[1] - c[1]) / dist_m
        for side in (1.0, -1.0):
            c2 = (c[0] + a * ex + side * h * ey, c[1] + a * ey - side * h * ex)
            m = ((c[0] + c2[0]) / 2.0, (c[1] + c2[1]) / 2.0)
            psi_m = _bearing_deg(c, m) + 90.0 * s
            psi_g = _bearing_deg(c2, goal) - 90.0 * s
            length = r * (_sweep_rad(s, c0_deg, psi_m) + _sweep_rad(-s, psi_m, psi_g))
            out.append((length, wrap360(psi_g)))
    return out


def dubins_path_free_course(
    start_e: float,
    start_n: float,
    start_course_deg: float,
    goal_e: float,
    goal_n: float,
    radius_m: float,
) -> tuple[float, float]:
    """Shortest path to a point with any final course: (length_m, arrival_course_deg)."""
    _check_radius(radius_m)
    if math.hypot(goal_e - start_e, goal_n - start_n) < _EPS_M:
        return 0.0, wrap360(start_course_deg)
    paths = _free_course_paths((start_e, start_n), start_course_deg, (goal_e, goal_n), radius_m)
    return min(paths)


def dubins_length_m(
    start_e: float,
    start_n: float,
    start_course_deg: float,
    goal_e: float,
    goal_n: float,
    goal_course_deg: float | None,
    radius_m: float,
) -> float:
    """Length (m) of the shortest forward path of turn radius ≥ radius_m between two poses.

    Positions east/north (m) in one flat frame, courses in degrees clockwise from north;
    ``goal_course_deg`` None = any final course (the shortest CS or CC path).
    """
    if goal_course_deg is None:
        return dubins_path_free_course(
            start_e, start_n, start_course_deg, goal_e, goal_n, radius_m
        )[0]
    _check_radius(radius_m)
    p0, p1 = (start_e, start_n), (goal_e, goal_n)
    lengths = [
        _csc(p0, start_course_deg, p1, goal_course_deg, s1, s2, radius_m)
        for s1 in (1, -1)
        for s2 in (1, -1)
    ]
    lengths += [_ccc(p0, start_course_deg, p1, goal_course_deg, s, radius_m) for s in (1, -1)]
    return min(x for x in lengths if x is not None)  # LSL and RSR always exist


def dubins_mission_legs_m(
    start: tuple[float, float, float],
    waypoints: Sequence[tuple[float, float]],
    radius_m: float,
) -> list[float]:
    """Length (m) of each leg of a mission flown as chained shortest free-course legs (greedy).

    ``start`` is (lat_deg, lon_deg, course_deg), ``waypoints`` (lat_deg, lon_deg) pairs. Each
    leg is the shortest path from the pose the previous leg arrived in, in a flat frame at the
    leg's start (``enu_offset_m``); its arrival course starts the next leg. Meridian
    convergence between the frames (Δλ · sin φ) is below 0.02° for legs under 1 km at 70° and
    is ignored.
    """
    _check_radius(radius_m)
    lat, lon, course_deg = start
    legs_m: list[float] = []
    for wp_lat, wp_lon in waypoints:
        east_m, north_m = enu_offset_m(lat, lon, wp_lat, wp_lon)
        length_m, course_deg = dubins_path_free_course(
            0.0, 0.0, course_deg, east_m, north_m, radius_m
        )
        legs_m.append(length_m)
        lat, lon = wp_lat, wp_lon
    return legs_m


def dubins_mission_length_m(
    start: tuple[float, float, float],
    waypoints: Sequence[tuple[float, float]],
    radius_m: float,
) -> float:
    """Length (m) of the greedy chain of shortest free-course legs (``dubins_mission_legs_m``).

    This is the best a navigator can do that, like the paper's law, steers only for the
    current waypoint and passes through it: the physically flyable reference to compare the
    navigator with. It is not a strict lower bound of the mission: a worse arrival course at
    one waypoint can shorten the next leg by more (``dubins_mission_optimum_m`` optimises all
    arrival courses together), and a navigator that counts a waypoint reached within a
    radius R may cut each corner by up to about R.
    """
    return sum(dubins_mission_legs_m(start, waypoints, radius_m))


def dubins_mission_optimum_m(
    start: tuple[float, float, float],
    waypoints: Sequence[tuple[float, float]],
    radius_m: float,
    course_step_deg: float = 10.0,
) -> float:
    """Shortest path (m) through the waypoints in order, arrival courses on a grid (DP).

    Dynamic programming over the arrival course at each waypoint, k · course_step_deg:
    best(i + 1, ψ') = min over ψ of best(i, ψ) + dubins(wp_i, ψ → wp_i+1, ψ'); the last leg
    has a free course. Restricting courses to the grid can only lengthen a path, so this is
    ≥ the true optimum and converges to it as the step shrinks; it is ≤ the greedy chain
    whenever the grid holds the greedy arrival courses closely enough.
    """
    _check_radius(radius_m)
    lat, lon, course0_deg = start
    points = [(lat, lon), *((w[0], w[1]) for w in waypoints)]
    grid = [k * course_step_deg for k in range(math.ceil(360.0 / course_step_deg))]
    # frames at each waypoint: offsets (m) of the next one
    legs = [enu_offset_m(*a, *b) for a, b in pairwise(points)]
    if len(legs) == 1:
        return dubins_path_free_course(0.0, 0.0, course0_deg, *legs[0], radius_m)[0]
    best = [dubins_length_m(0.0, 0.0, course0_deg, *legs[0], c, radius_m) for c in grid]
    for east_m, north_m in legs[1:-1]:
        best = [
            min(
                b + dubins_length_m(0.0, 0.0, c, east_m, north_m, c2, radius_m)
                for b, c in zip(best, grid, strict=True)
            )
            for c2 in grid
        ]
    east_m, north_m = legs[-1]
    return min(
        b + dubins_path_free_course(0.0, 0.0, c, east_m, north_m, radius_m)[0]
        for b, c in zip(best, grid, strict=True)
    )


def _check_radius(radius_m: float) -> None:
    if not (math.isfinite(radius_m) and radius_m > 0.0):
        raise ValueError(f"turn radius must be > 0 m, got {radius_m!r}")


# -- the paths themselves: lines and arcs to follow ------------------------------------


class Segment(NamedTuple):
    """One piece of a planned path in a flat east/north frame (m, deg clockwise from north).

    A line (``turn`` 0) starts at (start_e, start_n) on ``course_deg`` and runs ``length_m``.
    An arc (``turn`` +1 right, −1 left) of ``radius_m`` about (centre_e, centre_n) starts on
    ``course_deg`` and sweeps ``length_m / radius_m`` rad; its start point is
    C − r · u(ψ + 90° · s).
    """

    turn: int
    start_e: float
    start_n: float
    course_deg: float
    length_m: float
    radius_m: float = math.inf
    centre_e: float = 0.0
    centre_n: float = 0.0

    @property
    def end_course_deg(self) -> float:
        """Course (deg) at the segment's end: ψ + s · sweep."""
        if self.turn == 0:
            return self.course_deg
        return self.course_deg + self.turn * math.degrees(self.length_m / self.radius_m)

    @property
    def end(self) -> Vec:
        """End point (m): the start plus L · u(ψ), or C − r · u(ψ_end + 90° · s) on an arc."""
        if self.turn == 0:
            ue, un = _u(self.course_deg)
            return self.start_e + self.length_m * ue, self.start_n + self.length_m * un
        oe, on = _u(self.end_course_deg + 90.0 * self.turn)
        return self.centre_e - self.radius_m * oe, self.centre_n - self.radius_m * on


def line_segment(start: Vec, course_deg: float, length_m: float) -> Segment:
    """A straight piece from ``start`` (m) on ``course_deg`` for ``length_m``."""
    return Segment(0, start[0], start[1], course_deg, length_m)


def arc_segment(centre: Vec, turn: int, from_deg: float, sweep_rad: float, r: float) -> Segment:
    """An arc about ``centre`` (m) turning ``turn`` from course ``from_deg`` by ``sweep_rad``."""
    oe, on = _u(from_deg + 90.0 * turn)
    start = (centre[0] - r * oe, centre[1] - r * on)
    return Segment(turn, start[0], start[1], from_deg, r * sweep_rad, r, centre[0], centre[1])


def _pieces(segments: Sequence[Segment]) -> list[Segment]:
    return [s for s in segments if s.length_m > _EPS_M]


def _csc_path(
    p0: Vec, c0_deg: float, p1: Vec, c1_deg: float, s1: int, s2: int, r: float
) -> list[Segment] | None:
    """The segments of the word (s1) S (s2) (see ``_csc`` for the geometry)."""
    ca, cb = _centre(p0, c0_deg, s1, r), _centre(p1, c1_deg, s2, r)
    dist_m = math.hypot(cb[0] - ca[0], cb[1] - ca[1])
    if s1 == s2:
        if dist_m < _EPS_M:
            return _pieces([arc_segment(ca, s1, c0_deg, _sweep_rad(s1, c0_deg, c1_deg), r)])
        psi_deg, straight_m = _bearing_deg(ca, cb), dist_m
    else:
        if dist_m < 2.0 * r:
            return None
        straight_m = math.sqrt(max(0.0, dist_m * dist_m - 4.0 * r * r))
        psi_deg = _bearing_deg(ca, cb) - s2 * math.degrees(math.atan2(2.0 * r, straight_m))
    first = arc_segment(ca, s1, c0_deg, _sweep_rad(s1, c0_deg, psi_deg), r)
    last = arc_segment(cb, s2, psi_deg, _sweep_rad(s2, psi_deg, c1_deg), r)
    t1 = (ca[0] - r * _u(psi_deg + 90.0 * s1)[0], ca[1] - r * _u(psi_deg + 90.0 * s1)[1])
    return _pieces([first, line_segment(t1, psi_deg, straight_m), last])


def _ccc_paths(
    p0: Vec, c0_deg: float, p1: Vec, c1_deg: float, s: int, r: float
) -> list[list[Segment]]:
    """The segments of both words s (−s) s (see ``_ccc``)."""
    ca, cb = _centre(p0, c0_deg, s, r), _centre(p1, c1_deg, s, r)
    dx, dy = cb[0] - ca[0], cb[1] - ca[1]
    dist_m = math.hypot(dx, dy)
    if dist_m > 4.0 * r or dist_m < _EPS_M:
        return []
    h = math.sqrt(max(0.0, 4.0 * r * r - dist_m * dist_m / 4.0))
    mx, my = (ca[0] + cb[0]) / 2.0, (ca[1] + cb[1]) / 2.0
    out = []
    for side in (1.0, -1.0):
        c3 = (mx + side * h * dy / dist_m, my - side * h * dx / dist_m)
        psi_a = _bearing_deg(ca, ((ca[0] + c3[0]) / 2.0, (ca[1] + c3[1]) / 2.0)) + 90.0 * s
        psi_b = _bearing_deg(cb, ((c3[0] + cb[0]) / 2.0, (c3[1] + cb[1]) / 2.0)) + 90.0 * s
        out.append(_pieces([
            arc_segment(ca, s, c0_deg, _sweep_rad(s, c0_deg, psi_a), r),
            arc_segment(c3, -s, psi_a, _sweep_rad(-s, psi_a, psi_b), r),
            arc_segment(cb, s, psi_b, _sweep_rad(s, psi_b, c1_deg), r),
        ]))  # fmt: skip
    return out


def _free_paths(p0: Vec, c0_deg: float, goal: Vec, r: float) -> list[list[Segment]]:
    """The segments of every CS and CC path to a point, any final course (as
    ``_free_course_paths``)."""
    out = []
    for s in (1, -1):
        c = _centre(p0, c0_deg, s, r)
        dist_m = math.hypot(goal[0] - c[0], goal[1] - c[1])
        if dist_m >= r:
            straight_m = math.sqrt(max(0.0, dist_m * dist_m - r * r))
            psi_deg = _bearing_deg(c, goal) + s * math.degrees(math.atan2(r, straight_m))
            sweep = wrap360(s * (psi_deg - c0_deg))
            arc_rad = 0.0 if sweep > 360.0 - _FULL_TURN_SLACK_DEG else math.radians(sweep)
            arc = arc_segment(c, s, c0_deg, arc_rad, r)
            out.append(_pieces([arc, line_segment(arc.end, psi_deg, straight_m)]))
        if not r <= dist_m <= 3.0 * r:
            continue
        a = (4.0 * r * r - r * r + dist_m * dist_m) / (2.0 * dist_m)
        h = math.sqrt(max(0.0, 4.0 * r * r - a * a))
        ex, ey = (goal[0] - c[0]) / dist_m, (goal[1] - c[1]) / dist_m
        for side in (1.0, -1.0):
            c2 = (c[0] + a * ex + side * h * ey, c[1] + a * ey - side * h * ex)
            m = ((c[0] + c2[0]) / 2.0, (c[1] + c2[1]) / 2.0)
            psi_m = _bearing_deg(c, m) + 90.0 * s
            psi_g = _bearing_deg(c2, goal) - 90.0 * s
            out.append(_pieces([
                arc_segment(c, s, c0_deg, _sweep_rad(s, c0_deg, psi_m), r),
                arc_segment(c2, -s, psi_m, _sweep_rad(-s, psi_m, psi_g), r),
            ]))  # fmt: skip
    return out


def path_length_m(path: Sequence[Segment]) -> float:
    """Total length (m) of a path's segments."""
    return sum(s.length_m for s in path)


def dubins_path(
    start: Vec, start_course_deg: float, goal: Vec, goal_course_deg: float | None, radius_m: float
) -> list[Segment]:
    """The segments of the shortest path of ``dubins_length_m`` (same frame, same words).

    Empty when the goal is the start (and, with a course, the start course).
    """
    _check_radius(radius_m)
    if goal_course_deg is None:
        if math.hypot(goal[0] - start[0], goal[1] - start[1]) < _EPS_M:
            return []
        candidates = _free_paths(start, start_course_deg, goal, radius_m)
    else:
        candidates = [
            p
            for s1 in (1, -1)
            for s2 in (1, -1)
            if (p := _csc_path(start, start_course_deg, goal, goal_course_deg, s1, s2, radius_m))
            is not None
        ]
        for s in (1, -1):
            candidates += _ccc_paths(start, start_course_deg, goal, goal_course_deg, s, radius_m)
    return min(candidates, key=path_length_m)
