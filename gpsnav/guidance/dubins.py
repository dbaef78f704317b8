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

Each word's geometry is written once (``_csc_word``, ``_ccc_words``, ``_free_words``): the
lengths (``dubins_length_m``, ``dubins_path_free_course``) and the segments to follow
(``dubins_path``) are both read off it; the fixed-course length skips building pieces.
The track law's planning asks for thousands of lengths a plan: gpsnav.guidance.dubins_batch
computes them on arrays, with these words' equations.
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


def _dist(dx: float, dy: float) -> float:
    """|(dx, dy)| (m) as √(dx² + dy²): rounded as numpy rounds it (gpsnav.guidance.dubins_batch),
    so both find the same words at D = 2r and D = 4r (math.hypot rounds differently)."""
    return math.sqrt(dx * dx + dy * dy)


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


def _fixed_length_m(p0: Vec, c0_deg: float, p1: Vec, c1_deg: float, r: float) -> float:
    """Length (m) of the shortest of ``_fixed_words``, without building its pieces: the
    words of ``_csc_word`` and ``_ccc_words`` inlined in radians (what the track law's small
    batches compute one by one, gpsnav.guidance.dubins_batch)."""
    starts = (_centre(p0, c0_deg, 1, r), _centre(p0, c0_deg, -1, r))
    ends = (_centre(p1, c1_deg, 1, r), _centre(p1, c1_deg, -1, r))
    a0, a1 = math.radians(c0_deg), math.radians(c1_deg)
    two_r = 2.0 * r
    best = math.inf
    for s1, ca in ((1, starts[0]), (-1, starts[1])):
        for s2, cb in ((1, ends[0]), (-1, ends[1])):
            dx, dy = cb[0] - ca[0], cb[1] - ca[1]
            dist_m = _dist(dx, dy)
            if s1 == s2:  # the same circle: one arc, no straight
                psi, straight_m = (a1, 0.0) if dist_m < _EPS_M else (math.atan2(dx, dy), dist_m)
            elif dist_m < two_r:
                continue
            else:
                straight_m = math.sqrt(max(0.0, dist_m * dist_m - two_r * two_r))
                psi = math.atan2(dx, dy) - s2 * math.atan2(two_r, straight_m)
            length = r * (_sweep(s1 * (psi - a0)) + _sweep(s2 * (a1 - psi))) + straight_m
            if length < best:
                best = length
        cb = ends[0 if s1 == 1 else 1]
        dx, dy = cb[0] - ca[0], cb[1] - ca[1]
        dist_m = _dist(dx, dy)
        if dist_m > 2.0 * two_r or dist_m < _EPS_M:
            continue
        h = math.sqrt(max(0.0, two_r * two_r - dist_m * dist_m / 4.0))
        mx, my = (ca[0] + cb[0]) / 2.0, (ca[1] + cb[1]) / 2.0
        for side in (1.0, -1.0):
            c3e, c3n = mx + side * h * dy / dist_m, my - side * h * dx / dist_m
            psi_a = math.atan2(c3e - ca[0], c3n - ca[1]) + s1 * _QUARTER
            psi_b = math.atan2(c3e - cb[0], c3n - cb[1]) + s1 * _QUARTER
            sweeps = _sweep(s1 * (psi_a - a0)) + _sweep(-s1 * (psi_b - psi_a))
            length = r * (sweeps + _sweep(s1 * (a1 - psi_b)))
            if length < best:
                best = length
    return best  # LSL and RSR always exist


_TAU = 2.0 * math.pi
_QUARTER = 0.5 * math.pi


_FULL_TURN_SLACK_DEG = 1e-7
"""A sweep this close below 360° (deg) is rounding of "no turn": a path's straight leaving
on a course a hair past the arc's end the wrong way (a goal dead ahead, or a free path's
arrival course imposed again) turns by nothing, not a full circle."""
_FULL_TURN_SLACK_RAD = math.radians(_FULL_TURN_SLACK_DEG)


def _sweep(angle_rad: float) -> float:
    """An angle (rad) → the same turn in [0, 2π) (rad), as ``_sweep_rad`` in radians."""
    out = math.fmod(angle_rad, _TAU)
    if out < 0.0:
        out += _TAU
    return 0.0 if out >= _TAU - _FULL_TURN_SLACK_RAD else out


def _sweep_rad(turn: int, from_deg: float, to_deg: float) -> float:
    """Angle (rad, in [0, 2π)) swept turning ``turn`` from one course to another."""
    sweep_deg = wrap360(turn * (to_deg - from_deg))
    return 0.0 if sweep_deg > 360.0 - _FULL_TURN_SLACK_DEG else math.radians(sweep_deg)


# -- the words' geometry, written once: the lengths and the segments both come from it ----


def _csc_word(ca: Vec, cb: Vec, s1: int, s2: int, r: float) -> tuple[float, float] | None:
    """(course ψ deg, length m) of the straight of the word (s1) S (s2) between the start
    circle C1 = ``ca`` and the end circle C2 = ``cb``; None when it does not exist.

    With the straight of course ψ and length L from tangent point T1 to T2,
    T_i = C_i − r · u(ψ + 90° · s_i), so C2 − C1 = L · u(ψ) + r · (u(ψ + 90° s2) − u(ψ + 90° s1)).
    Same turns (LSL, RSR): the bracket vanishes, ψ = bearing(C1 → C2), L = |C1C2| = D
    (D = 0: the same circle, one arc and no straight; ψ is then any, the caller's end course).
    Opposite turns (RSL, LSR): the bracket is 2r abeam on the side of s2, so C1C2 has a
    forward part L and an abeam part 2r: L = √(D² − 4r²) (needs D ≥ 2r) and
    ψ = bearing(C1 → C2) − s2 · atan2(2r, L).
    """
    dx, dy = cb[0] - ca[0], cb[1] - ca[1]
    dist_m = _dist(dx, dy)
    if s1 == s2:
        return (math.nan, 0.0) if dist_m < _EPS_M else (math.degrees(math.atan2(dx, dy)), dist_m)
    if dist_m < 2.0 * r:
        return None
    straight_m = math.sqrt(max(0.0, dist_m * dist_m - 4.0 * r * r))
    psi = math.degrees(math.atan2(dx, dy)) - s2 * math.degrees(math.atan2(2.0 * r, straight_m))
    return psi, straight_m


def _ccc_words(ca: Vec, cb: Vec, s: int, r: float) -> list[tuple[Vec, float, float]]:
    """Both words s (−s) s (RLR for s = +1, LRL for −1) between the end circles: [(C3, course
    at the first switch ψa, course at the second ψb)]; none when D > 4r or D = 0.

    The middle circle touches both end circles, so its centre C3 is 2r from C1 and from C2:
    on the perpendicular bisector of C1C2 at h = √(4r² − (D/2)²) either side. The circles
    touch at the midpoints M13, M32, where the course is read off the end circle.
    """
    dx, dy = cb[0] - ca[0], cb[1] - ca[1]
    dist_m = _dist(dx, dy)
    if dist_m > 4.0 * r or dist_m < _EPS_M:
        return []  # too far apart; coincident circles are the single arc of the CSC words
    h = math.sqrt(max(0.0, 4.0 * r * r - dist_m * dist_m / 4.0))
    mx, my = (ca[0] + cb[0]) / 2.0, (ca[1] + cb[1]) / 2.0
    out = []
    for side in (1.0, -1.0):
        c3 = (mx + side * h * dy / dist_m, my - side * h * dx / dist_m)
        psi_a = _bearing_deg(ca, ((ca[0] + c3[0]) / 2.0, (ca[1] + c3[1]) / 2.0)) + 90.0 * s
        psi_b = _bearing_deg(cb, ((c3[0] + cb[0]) / 2.0, (c3[1] + cb[1]) / 2.0)) + 90.0 * s
        out.append((c3, psi_a, psi_b))
    return out


Piece = tuple[Vec | None, int, float, float]
"""One piece of a word: (centre, turn, from course deg, sweep rad) for an arc (turn ±1), or
(None, 0, course deg, length m) for a straight from where the piece before it ends."""


def _fixed_words(
    p0: Vec, c0_deg: float, p1: Vec, c1_deg: float, r: float
) -> list[tuple[float, list[Piece]]]:
    """Every word between two poses (CSC and CCC): [(length m, its pieces)]."""
    starts = {s: _centre(p0, c0_deg, s, r) for s in (1, -1)}
    ends = {s: _centre(p1, c1_deg, s, r) for s in (1, -1)}
    out = []
    for s1 in (1, -1):
        for s2 in (1, -1):
            word = _csc_word(starts[s1], ends[s2], s1, s2, r)
            if word is None:
                continue
            psi, straight_m = word
            psi = c1_deg if math.isnan(psi) else psi
            a1, a2 = _sweep_rad(s1, c0_deg, psi), _sweep_rad(s2, psi, c1_deg)
            pieces: list[Piece] = [(starts[s1], s1, c0_deg, a1), (None, 0, psi, straight_m),
                      (ends[s2], s2, psi, a2)]  # fmt: skip
            out.append((r * (a1 + a2) + straight_m, pieces))
    for s in (1, -1):
        for c3, psi_a, psi_b in _ccc_words(starts[s], ends[s], s, r):
            arcs: list[Piece] = [
                (starts[s], s, c0_deg, _sweep_rad(s, c0_deg, psi_a)),
                (c3, -s, psi_a, _sweep_rad(-s, psi_a, psi_b)),
                (ends[s], s, psi_b, _sweep_rad(s, psi_b, c1_deg)),
            ]
            out.append((r * (arcs[0][3] + arcs[1][3] + arcs[2][3]), arcs))
    return out


def _free_words(
    p0: Vec, c0_deg: float, goal: Vec, r: float
) -> list[tuple[float, float, list[Piece]]]:
    """Every CS and CC word to a point with free final course: [(length m, arrival course
    deg, its pieces)].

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
    out = []
    for s in (1, -1):
        c = _centre(p0, c0_deg, s, r)
        dist_m = _dist(goal[0] - c[0], goal[1] - c[1])
        if dist_m >= r:  # CS
            straight_m = math.sqrt(max(0.0, dist_m * dist_m - r * r))
            psi_deg = _bearing_deg(c, goal) + s * math.degrees(math.atan2(r, straight_m))
            sweep = wrap360(s * (psi_deg - c0_deg))
            # a goal dead ahead: atan2 can put ψ a hair past the start course the wrong way,
            # which is no turn at all, not a full circle (the straight then reaches the goal)
            arc_rad = 0.0 if sweep > 360.0 - _FULL_TURN_SLACK_DEG else math.radians(sweep)
            pieces: list[Piece] = [(c, s, c0_deg, arc_rad), (None, 0, psi_deg, straight_m)]
            out.append((r * arc_rad + straight_m, psi_deg, pieces))
        if not r <= dist_m <= 3.0 * r:
            continue
        # CC: C2 on the circles |C2 − C1| = 2r and |C2 − G| = r; a = distance from C1 along C1G
        # to the chord of the two intersections (law of cosines), h = half the chord
        a = (4.0 * r * r - r * r + dist_m * dist_m) / (2.0 * dist_m)
        h = math.sqrt(max(0.0, 4.0 * r * r - a * a))
        ex, ey = (goal[0] - c[0]) / dist_m, (goal[1] - c[1]) / dist_m
        for side in (1.0, -1.0):
            c2 = (c[0] + a * ex + side * h * ey, c[1] + a * ey - side * h * ex)
            psi_m = _bearing_deg(c, ((c[0] + c2[0]) / 2.0, (c[1] + c2[1]) / 2.0)) + 90.0 * s
            psi_g = _bearing_deg(c2, goal) - 90.0 * s
            arcs: list[Piece] = [(c, s, c0_deg, _sweep_rad(s, c0_deg, psi_m)),
                                 (c2, -s, psi_m, _sweep_rad(-s, psi_m, psi_g))]  # fmt: skip
            out.append((r * (arcs[0][3] + arcs[1][3]), psi_g, arcs))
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
    if _dist(goal_e - start_e, goal_n - start_n) < _EPS_M:
        return 0.0, wrap360(start_course_deg)
    words = _free_words((start_e, start_n), start_course_deg, (goal_e, goal_n), radius_m)
    length_m, course_deg, _ = min(words, key=lambda w: w[0])
    return length_m, wrap360(course_deg)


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
    return _fixed_length_m((start_e, start_n), start_course_deg, (goal_e, goal_n),
                           goal_course_deg, radius_m)  # fmt: skip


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


def _segments(start: Vec, pieces: Sequence[Piece], r: float) -> list[Segment]:
    """A word's segments, from ``start`` (m), its zero-length pieces dropped."""
    out: list[Segment] = []
    end = start
    for centre, turn, from_deg, amount in pieces:
        seg = (
            line_segment(end, from_deg, amount)
            if centre is None
            else arc_segment(centre, turn, from_deg, amount, r)
        )
        end = seg.end
        out.append(seg)
    return _pieces(out)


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
        if _dist(goal[0] - start[0], goal[1] - start[1]) < _EPS_M:
            return []
        pieces = min(_free_words(start, start_course_deg, goal, radius_m), key=lambda w: w[0])[2]
    else:
        words = _fixed_words(start, start_course_deg, goal, goal_course_deg, radius_m)
        pieces = min(words, key=lambda w: w[0])[1]
    return _segments(start, pieces, radius_m)
