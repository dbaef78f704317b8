"""The track law's corners cut inside the reach area (``--cut-within``): the arc through its edge.

A corner W_k between two held legs (in on course c_k, out on c_{k+1}, turn Δ = c_{k+1} − c_k,
s = sign Δ) is flown on an arc of the planning radius r_p through the point P_k a distance
d (``cut_within_m``, below the reach radius R) from W_k on the bisector of the turn, inside
it, on the course h_k = c_k + Δ / 2 (tangent to the arc there):

    P_k = W_k + d · b,   b = u(h_k + 90° · s)   (the unit vector into the turn).

An arc of r tangent to two lines that meet at a vertex V passes V by m(r) = r (1 / cos(Δ/2) − 1)
on the bisector (--cut-corners' miss), so the arc through P_k is tangent to the leg lines
moved to the vertex

    W'_k = W_k + (d − m(r_p)) · b:

outward where the tangent arc at W_k would pass further than d (a wide turn: the legs move
out by r_p (1 − cos(Δ/2)) − d cos(Δ/2) and the arc cuts the corner through P_k), inward
where it would pass nearer (a tight turn: the corner is cut more, still within d). It is the
shortest path of curvature at most 1 / r_p from leg to leg that passes within d of W_k (by
symmetry it crosses the bisector there on h_k), for any r_p. The turn starts
t = r_p · tan(|Δ| / 2) before W'_k on the moved line from W'_{k−1} (the vertex of the corner
before, moved alike, or W_{k−1}).

The path into W_k is the moved line, joined from the pose as a held line is
(gpsnav.guidance.track_planner.line_plan), and the half arc from the turn's start to P_k; it
ends at P_k on h_k, so the next path goes on from there on the other half (a Dubins path
onto the next moved line). W_k is reached as any waypoint is (in its area: the path passes
d from it), or looped back to. A corner qualifies as --cut-corners' does: both legs hold
their line, and t fits on them; else it is planned through W_k as usual.

Pure: numbers in, segments out; no state.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from gpsnav.guidance.dubins import Segment, arc_segment, dubins_path
from gpsnav.guidance.geodesy import wrap180
from gpsnav.guidance.mission import Waypoint
from gpsnav.guidance.track_params import TrackParams
from gpsnav.guidance.track_planner import LegPlan, course, line_plan, u

Vec = tuple[float, float]

MIN_TURN_DEG = 1.0
"""Turns (deg) below this are not corners: the bisector of a straight is not defined."""


class Corner:
    """A qualifying corner's geometry at a planning radius (frame at W_k, m; module doc)."""

    def __init__(self, prev: Vec, nxt: Vec, r_p: float, within_m: float) -> None:
        c_in, c_out = course(prev, (0.0, 0.0)), course((0.0, 0.0), nxt)
        self.turn_deg = wrap180(c_out - c_in)
        """Δ (deg, + = right)."""
        self.course_deg = c_in + self.turn_deg / 2.0
        """h_k (deg): the course at P_k."""
        half = math.radians(abs(self.turn_deg)) / 2.0
        side = 1.0 if self.turn_deg > 0.0 else -1.0
        be, bn = u(self.course_deg + 90.0 * side)
        self.point = (within_m * be, within_m * bn)
        """P_k (m)."""
        shift_m = within_m - r_p * (1.0 / math.cos(half) - 1.0)
        self.vertex = (shift_m * be, shift_m * bn)
        """W'_k (m): the vertex whose tangent arc of r_p passes through P_k."""
        self.start_m = r_p * math.tan(half)
        """t (m): the turn starts this far before W'_k."""
        self.centre = (self.point[0] + r_p * be, self.point[1] + r_p * bn)
        """The arc's centre (m): r_p from P_k, into the turn."""
        self.side = int(side)
        """+1 a right turn, −1 left."""


def corner_at(
    prev: Vec | None, nxt: Vec | None, r_p: float, track: TrackParams, line_r_p: float
) -> Corner | None:
    """The corner at W_k (the origin) between the leg from ``prev`` and the leg to ``nxt``
    (m), cut within ``track.cut_within_m`` at r_p (m), if it qualifies (module doc): both legs
    hold their line (at least line_min_r · line_r_p) and the turn fits on them."""
    within = track.cut_within_m
    if within is None or prev is None or nxt is None:
        return None
    leg_m, next_m = math.hypot(*prev), math.hypot(*nxt)
    hold_m = track.line_min_r * line_r_p
    if leg_m < hold_m or next_m < hold_m:
        return None
    turn_deg = abs(wrap180(course((0.0, 0.0), nxt) - course(prev, (0.0, 0.0))))
    if not MIN_TURN_DEG <= turn_deg < 179.0:
        return None
    corner = Corner(prev, nxt, r_p, within)
    a_k = min(track.line_join_r * r_p, leg_m / 2.0)
    if corner.start_m > min(leg_m - a_k, next_m / 2.0):
        return None
    return corner


def plan_corner(
    p0: Vec,
    course_deg: float,
    before: Vec | None,
    prev: Vec,
    nxt: Vec | None,
    r_p: float,
    track: TrackParams,
    line_r_p: float,
    final_m: float,
) -> LegPlan | None:
    """The path from the pose (p0 m, course_deg deg) into W_k (the origin) through its
    corner's P_k with arcs of r_p (m), the leg from W_{k−1} at ``prev`` (m) to the leg to
    ``nxt`` (m; ``before``: W_{k−2}, m, whose corner moves the line's start), or None when the
    corner does not qualify (``corner_at``, legs held at line_r_p, m): onto the moved line from
    W'_{k−1} to W'_k, along it and the half arc to P_k; from a pose too far along for that,
    one Dubins path into P_k on h_k."""
    corner = corner_at(prev, nxt, r_p, track, line_r_p)
    if corner is None:
        return None
    origin = prev  # W'_{k−1}: W_{k−1}, or its own corner's moved vertex
    if before is not None:
        back = corner_at((before[0] - prev[0], before[1] - prev[1]), (-prev[0], -prev[1]),
                         r_p, track, line_r_p)  # fmt: skip
        if back is not None:
            origin = (prev[0] + back.vertex[0], prev[1] + back.vertex[1])
    # the line from W'_{k−1} tangent to the arc: at T, where the arc's course is the line's
    # (three steps of T → the line's course → T: the line turns by t / |leg| of a degree)
    ce, cn = corner.centre
    line_deg = course(origin, corner.vertex)
    for _ in range(3):
        oe, on = u(line_deg + 90.0 * corner.side)
        turn_at = (ce - r_p * oe, cn - r_p * on)
        line_deg = course(origin, turn_at)
    start = (origin[0] - turn_at[0], origin[1] - turn_at[1])  # in the frame at T
    here = (p0[0] - turn_at[0], p0[1] - turn_at[1])
    on_line = line_plan(
        here, course_deg, start, line_deg, math.hypot(*start), 0.0, None, r_p, track, final_m
    )
    segments = [moved(s, *turn_at) for s in on_line]
    if segments:  # the half arc, from the line's course at T to h_k at P_k
        sweep = math.radians(abs(wrap180(corner.course_deg - line_deg)))
        segments.append(arc_segment(corner.centre, corner.side, line_deg, sweep, r_p))
    else:
        segments = dubins_path(p0, course_deg, corner.point, corner.course_deg, r_p)
    return LegPlan(segments, None, bool(on_line))


def corner_before(
    origin: tuple[float, float] | None,
    passed: Sequence[Waypoint],
    leg_start: tuple[float, float] | None,
    en: Callable[[tuple[float, float]], Vec],
) -> Vec | None:
    """Where the leg before the active one began (m, ``en`` of its lat, lon): W_{k−2}, or
    ``origin`` (the first fix) before W_0, when the active leg runs from W_{k−1}
    (``leg_start``); ``passed`` the waypoints before W_k (the last two are enough). None for
    the first leg or a leg from a skip: no corner moves its line's start."""
    starts = [origin, *((w.lat_deg, w.lon_deg) for w in passed)]
    starts = starts[-2:] if len(passed) >= 2 else starts
    if len(starts) < 2 or starts[0] is None or leg_start != starts[-1]:
        return None
    return en(starts[0])


def moved(seg: Segment, de_m: float, dn_m: float) -> Segment:
    """The segment moved by (de_m, dn_m) (m)."""
    return seg._replace(
        start_e=seg.start_e + de_m,
        start_n=seg.start_n + dn_m,
        centre_e=seg.centre_e + de_m if seg.turn else seg.centre_e,
        centre_n=seg.centre_n + dn_m if seg.turn else seg.centre_n,
    )
