"""The track law's planner: the path into the active waypoint W_k, as pure functions.

In a flat east/north frame (m) at W_k: the leg line runs from the previous waypoint (or the
start) ``prev`` to W_k on course c_k; the vehicle is at ``p0`` on ``course_deg``; the next
waypoint, if any, is at ``nxt``. With r_p the planning radius (m) the path is

- a leg of at least ``line_min_r`` · r_p: a Dubins path (gpsnav.guidance.dubins) from the
  pose onto the leg line (none from a pose on it within replan_m and ON_LINE_DEG), the line
  itself, and a Dubins path from the line (at most ``line_join_r`` · r_p before W_k) into
  W_k on the arrival course ψ_k;
- a shorter leg: one Dubins path from the pose into W_k on ψ_k (a loop when W_k is inside
  the turn circle).

ψ_k minimises the length into W_k (a held line's, or its direct path where ``detour``
flies that) plus what it costs the legs after it (``corner``): the
whole mission's cost-to-go (gpsnav.guidance.track_mission; a held next leg costed as its
line or, where ``detour`` drops that, its direct path), or without it the next leg's first
piece. With
``cut_corners`` a corner between two held legs is an arc of r_p tangent to both lines: the
turn starts d = r_p · tan(|Δc| / 2) before W_k and misses it by r_p · (1 / cos(Δc / 2) − 1).

Pure: numbers in, segments out; no state.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import NamedTuple, Protocol

import numpy as np
import numpy.typing as npt

from gpsnav.guidance.dubins import (
    Segment,
    dubins_length_m,
    dubins_path,
    dubins_path_free_course,
    line_segment,
)
from gpsnav.guidance.dubins_batch import F64, Value, fixed_lengths_m, free_lengths_m
from gpsnav.guidance.geodesy import wrap180, wrap360
from gpsnav.guidance.track_params import TrackParams
from gpsnav.guidance.wind import WindFit

Vec = tuple[float, float]


class After(Protocol):
    """Arrival courses (deg, an array) → the cost (m) of the legs after W_k at each.
    ``spread`` False: at each course alone, not expected over the arrival's spread."""

    def __call__(self, psi_deg: F64, spread: bool = True) -> F64: ...


Tail = Callable[[float, float], After | None]
"""(radius m, hold-from m) → the cost of the legs after W_k (``After``)."""
Cost = Callable[[F64], F64]
"""Courses (deg, an array) → their costs (m), one batch."""

ON_LINE_DEG = 10.0
"""A pose within replan_m of a leg line and this close (deg) to its course joins it by the
line itself (L1), not by a Dubins S-turn (fewer rudder reversals at the start of a leg)."""
_COARSE_DEG = 10.0
"""Arrival courses tried first (deg apart) for ψ_k; then _ARRIVAL_GRID_DEG, then 1°."""
_KEEP = 3
"""Coarse courses whose neighbourhoods are searched at _ARRIVAL_GRID_DEG."""
_ARRIVAL_GRID_DEG = 5.0
"""The middle grid (deg) of the search for ψ_k."""
_SEED_DEG = 2
"""A seed of the search (a free-course arrival) is tried with the courses this far (deg, 1°
apart) either side of it."""
_FINE_DEG = 4
"""The search ends on the best course so far and those this far (deg, 1° apart) either side."""
ARRIVAL_SPREAD_DEG = 3.0
"""How far (deg) the arrival course at W_k may end up from the planned one (the follower's
error at the waypoint, or a radius estimate that moves a percent). ``tail`` is the cost of
the legs after W_k expected over that spread, ¼ V(ψ − δ) + ½ V(ψ) + ¼ V(ψ + δ): V has
cliffs (the next waypoint just outside the turn circle of the arrival: a short arc; just
inside: a loop), the cheapest course is at a cliff's edge, and an arrival a degree off
falls over it; the expectation keeps the course off the edge unless the loop it risks
costs less than what the edge saves."""
DETOUR_R = 0.25
"""A held line is flown unless the direct path into W_k is shorter by this (× r_p, m). A
held leg is at least line_min_r · r_p long, so its line costs at most ~4 % of it; after
a hairpin's loop the line is an S onto it and off again, 0.1–0.5 r_p longer (the sweep of
tests/test_track_missions.py)."""
JOIN_STEP_R = 0.25
"""Join points on the leg line tried (in r_p apart)."""


class LegPlan(NamedTuple):
    """A planned path into W_k (frame at W_k, m)."""

    segments: list[Segment]
    cut_miss_m: float | None
    """The planned miss (m) when the path ends where a cut corner's turn begins."""
    holds_line: bool
    """The path holds the leg line."""


def plan_leg(
    p0: Vec,
    course_deg: float,
    prev: Vec,
    nxt: Vec | None,
    r_p: float,
    track: TrackParams,
    final_m: float,
    reach_radius_m: float,
    line_scale: float = 1.0,
    tail: Tail | None = None,
) -> LegPlan:
    """The path from the pose (p0 m, course_deg deg) into W_k (the origin) with arcs of r_p
    (m); which legs hold their line is decided at line_scale · r_p (the radius_margin's
    radius). ``tail``: the whole mission's cost of the legs after W_k, given the planning
    radius of the legs ahead and the leg length (m) from which a line is held
    (gpsnav.guidance.track_mission); None = one leg ahead."""
    t = track
    leg_m = math.hypot(prev[0], prev[1])
    c_k = course(prev, (0.0, 0.0)) if leg_m > 0.0 else course_deg
    line_r_p = line_scale * r_p
    hold = leg_m >= t.line_min_r * line_r_p
    a_k = min(t.line_join_r * r_p, leg_m / 2.0)
    cut_miss: float | None = None
    leave_m = 0.0  # distance before W_k where the held line ends
    psi: float | None = None
    direct = False  # the held line is a detour: the direct path is flown (``corner``)
    if nxt is not None:
        next_m = math.hypot(*nxt)
        c_next = course((0.0, 0.0), nxt) if next_m > 0.0 else c_k
        hold_next = next_m >= t.line_min_r * line_r_p
        turn = wrap180(c_next - c_k)
        d_cut = r_p * math.tan(math.radians(abs(turn)) / 2.0) if abs(turn) < 179.0 else math.inf
        fits = d_cut <= min(leg_m - a_k, next_m / 2.0)
        if t.cut_corners and hold and hold_next and fits and d_cut > reach_radius_m:
            leave_m = d_cut
            cut_miss = r_p * (1.0 / math.cos(math.radians(turn) / 2.0) - 1.0)
        if cut_miss is None:
            line_m = None  # the held line's path to W_k, for the direct path beside it
            if hold:  # joined as late as a leave at the first a of ``corner``'s grid allows
                a_0 = min(a_k, JOIN_STEP_R * 2.0 * r_p)
                base = line_plan(p0, course_deg, prev, c_k, leg_m, a_0, None, r_p, t, final_m)
                line_m = sum(s.length_m for s in base) + a_0 if base else None
            psi, leave_m, direct = corner(
                p0, course_deg, hold, c_k, a_k, nxt, c_next, r_p, line_r_p, t, final_m, tail,
                line_m,
            )  # fmt: skip
            leave_m = leave_m if hold else 0.0
    segments: list[Segment] = []
    if hold and not direct:  # (a detour is an S onto the line and off again)
        segments = line_plan(p0, course_deg, prev, c_k, leg_m, leave_m, psi, r_p, t, final_m)
    held = bool(segments)
    if not segments:  # a short leg, or too far along it: one Dubins path through W_k
        if psi is None:
            segments = dubins_path(p0, course_deg, (0.0, 0.0), None, r_p)
        else:
            segments = into(p0, course_deg, psi, r_p, final_m)
        cut_miss = None
    return LegPlan(segments, cut_miss, held)


def corner(
    p0: Vec,
    course_deg: float,
    hold: bool,
    c_k: float,
    a_max: float,
    nxt: Vec,
    c_next: float,
    r_p: float,
    line_r_p: float,
    track: TrackParams,
    final_m: float,
    tail: Tail | None = None,
    line_m: float | None = None,
) -> tuple[float, float, bool]:
    """Arrival course ψ_k (deg), where the held line is left (m before W_k), and whether
    the held line is a detour, so the direct path from the pose is flown instead.

    ψ_k minimises (into W_k) + (the next leg's first piece), each less the
    line it replaces: into W_k from the held line left a before it (a on a grid up to
    ``a_max``), or from the pose when the line is not held or, for a held line whose path
    along it to W_k is ``line_m`` (m, joined as late as it can be), where the direct path
    from the pose is shorter by DETOUR_R · r_p (``detour``: the path flown then, on that
    ψ_k, as the whole-mission plan costs a held leg after W_k); then the whole mission's
    cost of the legs after W_k (``tail``); without it, onto the next line b after W_k when that
    is held, or else the path to the next waypoint. a is the shortest within
    ``join_slack_r`` of the best.

    Each piece less its line is non-increasing in a (in b): from further back the path can
    follow the line to where a shorter one starts (Dubins paths are shortest), so the
    course's cost takes the largest a and b, two lengths a course instead of one per a and b.
    """
    t = track
    next_m = math.hypot(*nxt)
    hold_next = next_m >= t.line_min_r * line_r_p
    step = JOIN_STEP_R * 2.0 * r_p
    a_grid = [min(a_max, step * (i + 1)) for i in range(max(1, math.ceil(a_max / step)))]
    b_max = min(t.line_join_r * r_p, next_m / 2.0) if hold_next else 0.0
    ue, un = u(c_k)
    ve, vn = u(c_next)
    after = None if tail is None else tail(r_p, t.line_min_r * line_r_p)

    # the first piece's starts: the held line a_max before W_k, and the pose (the line not
    # held, or a held line's direct path beside it); one batch of lengths for both
    starts = [(-a_grid[-1] * ue, -a_grid[-1] * un, c_k)] if hold else []
    if not hold or line_m is not None:
        starts.append((*p0, course_deg))
    start_e, start_n, start_c = (np.array(x)[:, None] for x in zip(*starts, strict=True))

    firsts: dict[float, float] = {}  # course (deg, a cost's key) → its first piece (m)

    def first_pieces(keys: list[float]) -> None:
        """The first piece (m) into W_k at each course (deg) not yet costed, one batch: a
        held line whose direct path is shorter by DETOUR_R · r_p is flown as that, and
        costed so, as the whole-mission plan costs the held legs after W_k."""
        new = [x for x in dict.fromkeys(keys) if x not in firsts]
        if not new:
            return
        lengths = into_m((start_e, start_n), start_c, np.array(new), r_p, final_m)
        if not hold:
            values = lengths[0]
        else:
            values = lengths[0] - a_grid[-1]
            if line_m is not None:
                direct = lengths[1] - line_m
                values = np.where(detour(values, direct, r_p), direct, values)
        firsts.update(zip(new, values.tolist(), strict=True))

    def first_piece(psi: F64) -> F64:
        keys = psi.tolist()
        if any(x not in firsts for x in keys):  # with the 1° steps the search takes next
            fine = range(-_FINE_DEG, _FINE_DEG + 1)
            first_pieces(keys + [course_key(x + d) for x in keys for d in fine])
        return np.array([firsts[x] for x in keys])

    def out(psi: F64, spread: bool = True) -> F64:
        if after is not None:
            return after(psi, spread)
        if not hold_next:
            return free_lengths_m(0.0, 0.0, psi, *nxt, r_p)
        return fixed_lengths_m(0.0, 0.0, psi, b_max * ve, b_max * vn, c_next, r_p) - b_max

    cold = True  # the tail not yet asked off the coarse grid
    spread = math.ceil(ARRIVAL_SPREAD_DEG)  # the tail at ψ asks for ψ and ψ ± the spread

    def cost(psi: F64) -> F64:
        nonlocal cold
        if after is not None and cold:  # first the tail of every course the rest of the
            cold = False  # search can ask, in one batch: each valley's 1° steps ±4° and their
            # spread ±3° (of the seeds: ±2°, ±4°, ±3°)
            near, far = _FINE_DEG + spread, _SEED_DEG + _FINE_DEG + spread
            ahead = [x + d for x in psi.tolist() for d in range(-near, near + 1)]
            after(np.array(ahead + [x + d for x in seeds for d in range(-far, far + 1)]), False)
        return first_piece(psi) + out(psi)

    def rough(psi: F64) -> F64:
        return first_piece(psi) + out(psi, False)

    seeds = []
    if not hold or line_m is not None:  # into W_k from the pose: its free-course arrival
        seeds.append(dubins_path_free_course(*p0, course_deg, 0.0, 0.0, r_p)[1])
    # the first pieces of the coarse grid and each seed's ±6° (its ±2°, then ±4° about the
    # best) in one batch; those of the valleys' courses and their 1° steps in another
    grid = [i * _COARSE_DEG for i in range(round(360.0 / _COARSE_DEG))]
    seeds_m = range(-_SEED_DEG - _FINE_DEG, _SEED_DEG + _FINE_DEG + 1)
    first_pieces(grid + [course_key(x + m) for x in seeds for m in seeds_m])
    psi = argmin_course(cost, seeds, rough if after is not None else None)
    if not hold:  # from the pose: every a alike (and none flown)
        return psi, a_grid[0], False
    # into W_k from the line left at each a, and the pose's direct path: one batch
    froms = [(-a * ue, -a * un, c_k) for a in a_grid]
    froms += [(*p0, course_deg)] if line_m is not None else []
    e, n, c = (np.array(x) for x in zip(*froms, strict=True))
    lengths = into_m((e, n), c, np.array(psi), r_p, final_m).tolist()
    extras = [x - a for x, a in zip(lengths, a_grid, strict=False)]
    best = min(extras)
    a = next(a for a, x in zip(a_grid, extras, strict=True) if x <= best + t.join_slack_r * r_p)
    flown = line_m is not None and bool(detour(extras[-1], lengths[-1] - line_m, r_p))
    return psi, a, flown


def line_plan(
    p0: Vec,
    course_deg: float,
    prev: Vec,
    c_k: float,
    leg_m: float,
    leave_m: float,
    psi: float | None,
    r_p: float,
    track: TrackParams,
    final_m: float,
) -> list[Segment]:
    """Onto the leg line, along it, and off it ``leave_m`` before W_k into ψ (None: along
    the line to W_k). Empty when the vehicle is too far along the leg for that."""
    ue, un = u(c_k)
    s0 = (p0[0] - prev[0]) * ue + (p0[1] - prev[1]) * un  # vehicle's position along
    s_max = leg_m - leave_m
    s_lo = max(s0, 0.0) + JOIN_STEP_R * r_p
    if s_lo > s_max:
        return []

    def at(s: float) -> Vec:
        return prev[0] + s * ue, prev[1] + s * un

    # on the line already, within the GPS noise: the line itself (L1 converges with a step
    # or two), not a full-lock S-turn onto it (2 reversals, and the noise followed)
    off_m = (p0[0] - prev[0]) * un - (p0[1] - prev[1]) * ue
    if abs(off_m) < track.replan_m and abs(wrap180(course_deg - c_k)) < ON_LINE_DEG:
        s_on = max(s0, 0.0)
        segments = [line_segment(at(s_on), c_k, s_max - s_on)]
        if psi is not None:
            segments += into(at(s_max), c_k, psi, r_p, final_m)
        return segments

    steps = max(1, math.ceil((s_max - s_lo) / (JOIN_STEP_R * r_p)))
    cands = [s_lo + (s_max - s_lo) * i / steps for i in range(steps + 1)]
    for turn in (1, -1):  # one arc from the pose tangent to the line (a cut corner's)
        ce, cn = (
            p0[0] + r_p * u(course_deg + 90 * turn)[0],
            p0[1] + r_p * u(course_deg + 90 * turn)[1],
        )
        off = (ce - prev[0]) * un - (cn - prev[1]) * ue  # centre right of the line (m)
        s_t = (ce - prev[0]) * ue + (cn - prev[1]) * un
        if abs(abs(off) - r_p) < 0.02 * r_p and s_lo - JOIN_STEP_R * r_p <= s_t <= s_max:
            cands = sorted({*cands, max(s_t, 0.0)})

    def extra(s: float) -> float:  # the join to s, less the line it replaces
        return dubins_length_m(*p0, course_deg, *at(s), c_k, r_p) - (s - s0)

    # non-increasing in s (a later join can follow an earlier one and the line), so the
    # best is the last and the first within join_slack_r of it is found by bisection
    limit = extra(cands[-1]) + track.join_slack_r * r_p
    lo, hi = 0, len(cands) - 1
    while lo < hi:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if extra(cands[mid]) <= limit else (mid + 1, hi)
    s_join = cands[lo]
    segments = dubins_path(p0, course_deg, at(s_join), c_k, r_p)
    if s_max - s_join > 1e-6:
        segments.append(line_segment(at(s_join), c_k, s_max - s_join))
    if psi is not None:
        segments += into(at(s_max), c_k, psi, r_p, final_m)
    return segments


def course_key(psi_deg: float) -> float:
    """The course (deg) a cost is computed and kept at: ψ in [0, 360), to the µ°."""
    return round(psi_deg % 360.0, 6)


def detour(line_m: Value, direct_m: Value, r_p: float) -> bool | npt.NDArray[np.bool_]:
    """Whether a path along the held line (``line_m``, m) is longer than the direct Dubins
    path between the same poses (``direct_m``, m; both may be less the same constant) by
    more than DETOUR_R · r_p (m): the arrival is so far off the line's course that joining
    it is an S onto the line and off again (a next waypoint inside the turn circle behind
    W_k, a hairpin's loop). Elementwise on arrays (an array of bools)."""
    return direct_m < line_m - DETOUR_R * r_p


def needed_radius_m(segments: Sequence[Segment], wind: WindFit, radius_m: float) -> float:
    """The radius (m) arcs like these can be flown at: r times the largest f(χ) over the
    courses they sweep (gpsnav.guidance.wind), at least r. r itself in calm."""
    f = max(
        (wind.arc_factor(s.course_deg, s.turn * math.degrees(s.length_m / s.radius_m))
         for s in segments if s.turn != 0),
        default=1.0,
    )  # fmt: skip
    return radius_m * max(1.0, f)


def into(
    start: Vec, course_deg: float, psi_deg: float, r_p: float, final_m: float
) -> list[Segment]:
    """A Dubins path from a pose to the origin arriving on ψ, its last ``final_m`` straight."""
    ue, un = u(psi_deg)
    pre = (-final_m * ue, -final_m * un)
    return [*dubins_path(start, course_deg, pre, psi_deg, r_p), line_segment(pre, psi_deg, final_m)]


def into_m(start: tuple[Value, Value], course_deg: Value, psi_deg: F64, r_p: float,
           final_m: float) -> F64:  # fmt: skip
    """Lengths (m) of ``into`` for each arrival course of psi_deg (deg; the start poses, m
    and deg, may be arrays too, broadcast)."""
    c = np.radians(psi_deg)
    ue, un = np.sin(c), np.cos(c)
    lengths = fixed_lengths_m(*start, course_deg, -final_m * ue, -final_m * un, psi_deg, r_p)
    out: F64 = lengths + final_m
    return out


def on_line(start: Vec, here: Vec, course_deg: float, within_m: float, within_deg: float) -> bool:
    """Whether a pose (``here`` m, ``course_deg``) is on the leg line from ``start`` (m) to
    the origin: within ``within_m`` of it and ``within_deg`` of its course."""
    line_deg = course(start, (0.0, 0.0))
    ue, un = u(line_deg)
    xt_m = (here[0] - start[0]) * un - (here[1] - start[1]) * ue
    return abs(xt_m) < within_m and abs(wrap180(course_deg - line_deg)) < within_deg


def start_hold_wanted(
    start: Vec, here: Vec, course_deg: float, line_m: float, t: TrackParams
) -> bool:
    """Whether to hold neutral before a leg's first plan: the leg from ``start`` (m, the
    waypoint at the origin) holds its line (at least ``line_m`` and 2 · replan_m long) and the
    vehicle (``here`` m, ``course_deg``) is on it, within 2 · replan_m and capture_deg. A plan
    from a fix or two is a full-lock S-turn onto a line only the GPS noise away; a shorter leg
    is planned at once (driven straight, a waypoint near the start ends up inside the turn
    circle: a loop)."""
    if math.hypot(*start) < max(2.0 * t.replan_m, line_m):
        return False
    return on_line(start, here, course_deg, 2.0 * t.replan_m, t.capture_deg)


def u(course_deg: float) -> Vec:
    """Unit vector (east, north) of a course (deg)."""
    c = math.radians(course_deg)
    return math.sin(c), math.cos(c)


def course(a: Vec, b: Vec) -> float:
    """Course (deg, [0, 360)) of a → b in the flat frame."""
    return wrap360(math.degrees(math.atan2(b[0] - a[0], b[1] - a[1])))


def argmin_course(cost: Cost, seeds: Sequence[float] = (), rough: Cost | None = None) -> float:
    """The course (deg) of least cost: a _COARSE_DEG grid, then _ARRIVAL_GRID_DEG around its
    _KEEP best (cost has more than one valley: loops either way), then 1° around the best
    (~45 courses). ``seeds``: courses tried besides the grid, each with 2° around it (a
    valley narrower than the grid: the arrival of a waypoint near the turn circle). Each
    stage's new courses are one batch of ``cost``; a course is costed once (to the µ°), and
    of equal costs the first in the stage's order is taken.

    ``rough``: a cheaper cost the coarse grid is ranked by instead (the legs after W_k at
    the course alone, not over the arrival's spread: a third of the lengths, and on the
    coarse courses the values the whole-mission plan keeps); the _KEEP valleys it finds are
    then searched on ``cost``."""
    seen: dict[float, float] = {}

    def least(courses: list[float]) -> float:
        """The course of least cost among ``courses`` (the first of equal ones)."""
        keys = [course_key(x) for x in courses]
        new = [k for k in dict.fromkeys(keys) if k not in seen]
        if new:
            seen.update(zip(new, cost(np.array(new)).tolist(), strict=True))
        return min(zip(courses, keys, strict=True), key=lambda ck: seen[ck[1]])[0]

    grid = [i * _COARSE_DEG for i in range(round(360.0 / _COARSE_DEG))]
    if rough is None:
        least(grid)
        ranked = [seen[x] for x in grid]
    else:
        ranked = rough(np.array(grid)).tolist()
    order = sorted(range(len(grid)), key=ranked.__getitem__)  # (stable: ties in grid order)
    steps = round(_COARSE_DEG / _ARRIVAL_GRID_DEG)
    best = least(
        [grid[i] + k * _ARRIVAL_GRID_DEG for i in order[:_KEEP] for k in range(-steps + 1, steps)]
    )
    near = [x + d for x in seeds for d in range(-_SEED_DEG, _SEED_DEG + 1)]
    if near:
        best = least([best, *near])
    return wrap360(least([best + d for d in range(-_FINE_DEG, _FINE_DEG + 1)]))
