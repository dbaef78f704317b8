"""Dubins lengths for arrays of poses at once (numpy, broadcasting): the track law's plan.

The same words, equations and notation as gpsnav.guidance.dubins (east/north metres, courses
in degrees clockwise from north, s = +1 right, −1 left, turn centre C = P + r · u(ψ + 90° s)),
written on arrays so that a plan's thousands of lengths (a leg's 36 start × 36 arrival
courses of the whole-mission plan, gpsnav.guidance.track_mission; the candidate arrival
courses of gpsnav.guidance.track_planner.argmin_course) are a few dozen array operations
instead of one Python call each. Inputs broadcast against each other (numpy rules): start
poses of shape (N, 1) against end poses of shape (1, M) give an N × M matrix.

Fixed final course, the six words (``fixed_lengths_m``): with D = |C2 − C1| between a start
and an end circle,

- same turns (LSL, RSR): the straight's course ψ = bearing(C1 → C2), length D (D = 0: one
  arc, ψ the end course);
- opposite turns (LSR, RSL), when D ≥ 2r: L = √(D² − 4r²), ψ = bearing(C1 → C2) − s2 ·
  atan2(2r, L);
- CCC (RLR, LRL), when 0 < D ≤ 4r: the middle circle's centre C3 on the bisector of C1C2 at
  h = √(4r² − D²/4) either side, the switches where the circles touch;

each r · (the arcs' sweeps, rad) + the straight, a word that does not exist inf, and the
length the least over the words. A sweep is the turn in [0, 2π) (``_sweep``), and one
within ``_FULL_TURN_SLACK_RAD`` below a full turn is no turn (rounding of an arc of zero).

Free final course (``free_lengths_m``): CS for each turn s when the goal G is outside its
circle (|CG| ≥ r: the tangent L = √(|CG|² − r²), course bearing(C → G) + s · atan2(r, L)),
and CC when r ≤ |CG| ≤ 3r (the second circle 2r from C and r from G); 0 at the start itself.

Pure: arrays in, arrays out, no state.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from gpsnav.guidance.dubins import (
    _EPS_M,
    _FULL_TURN_SLACK_DEG,
    _FULL_TURN_SLACK_RAD,
    _fixed_length_m,
    dubins_path_free_course,
)

F64 = npt.NDArray[np.float64]
Value = float | F64
"""A scalar or an array of them (broadcast against the other inputs)."""

_TAU = 2.0 * math.pi
_QUARTER = 0.5 * math.pi
_TURNS = np.array([1.0, -1.0])
"""The turns on the leading axis of every stacked array: right (+1), then left (−1)."""
_TURNS_90 = 90.0 * _TURNS


def _sweep(angle_rad: F64) -> F64:
    """Angles (rad) → the same turns in [0, 2π) (rad); a full turn within the slack is 0, as
    is an angle a rounding below 0 (the scalar ``_sweep`` takes that up to a full turn)."""
    out = angle_rad - _TAU * np.floor(angle_rad * (1.0 / _TAU))
    keep = (out >= 0.0) & (out < _TAU - _FULL_TURN_SLACK_RAD)
    swept: F64 = out * keep
    return swept


def _sweep_deg_rad(turn: F64, from_deg: F64, to_deg: F64) -> F64:
    """Angle (rad, [0, 2π)) swept turning ``turn`` from one course (deg) to another."""
    sweep_deg = np.fmod(turn * (to_deg - from_deg), 360.0)
    sweep_deg = np.where(sweep_deg < 0.0, sweep_deg + 360.0, sweep_deg)
    keep = sweep_deg <= 360.0 - _FULL_TURN_SLACK_DEG
    swept: F64 = np.radians(sweep_deg) * keep
    return swept


def _poses(*values: Value) -> tuple[int, list[F64]]:
    """The inputs as float arrays with as many axes as the most has (leading axes of 1
    added, to broadcast behind a leading axis of turns), and that number of axes."""
    arrays = [np.asarray(x, dtype=np.float64) for x in values]
    ndim = max(x.ndim for x in arrays)
    return ndim, [x.reshape((1,) * (ndim - x.ndim) + x.shape) for x in arrays]


SCALAR_BELOW = 16
"""Batches of fewer lengths than this are computed one by one (gpsnav.guidance.dubins, ~8 µs
each on a desktop core): numpy's ~60 array operations a batch cost more than that (~130
µs) below ~16 lengths, whatever their size (tests/test_dubins_batch.py)."""


CHUNK = 4096
"""Larger batches are computed in chunks of about this many lengths along their first axis:
each array operation's temporaries then stay in the core's cache (a chunk of 1 300–4 000
lengths costs ~0.7 × as much a length as one of 10 000)."""


_FEW_CCC = 0.4
"""CCC words are computed on the lengths that have one alone when at most this fraction
(-) has: gathering them costs about what computing the rest would above it."""


def _take(x: npt.NDArray[Any], at: tuple[npt.NDArray[np.intp], ...], lead: int) -> npt.NDArray[Any]:
    """The elements ``at`` (indices into the broadcast shape) of x, whose first ``lead``
    axes are kept and whose other axes are that shape's or 1 (broadcast)."""
    zero = np.zeros_like(at[0])
    index = tuple(i if n > 1 else zero for i, n in zip(at, x.shape[lead:], strict=True))
    return x[(slice(None),) * lead + index]


def _one_by_one(length_m: Callable[..., float], poses: list[F64], shape: tuple[int, ...]) -> F64:
    """``length_m`` of each element of the broadcast ``poses``, as an array of ``shape``."""
    columns = [np.broadcast_to(x, shape).ravel().tolist() for x in poses]
    return np.array([length_m(*p) for p in zip(*columns, strict=True)]).reshape(shape)


def _centres(e: F64, n: F64, course_deg: F64, r: float) -> tuple[F64, F64]:
    """Turn centres (m) of poses, (right, left) on a leading axis: C = P + r · u(ψ + 90° s)."""
    c = np.radians(course_deg[None] + _TURNS_90.reshape((2,) + (1,) * course_deg.ndim))
    return e[None] + r * np.sin(c), n[None] + r * np.cos(c)


_SIDES = np.array([1.0, -1.0])
"""The two sides of C1C2 a CCC word's middle circle can be on (a leading axis before the
turns')."""


def _dist(dx: F64, dy: F64) -> F64:
    """|(dx, dy)| (m) as √(dx² + dy²), rounded as gpsnav.guidance.dubins._dist rounds it."""
    out: F64 = np.sqrt(dx * dx + dy * dy)
    return out


def fixed_lengths_m(
    start_e: Value,
    start_n: Value,
    start_course_deg: Value,
    goal_e: Value,
    goal_n: Value,
    goal_course_deg: Value,
    radius_m: float,
) -> F64:
    """Lengths (m) of the shortest paths of turn radius radius_m (m) between start and goal
    poses (m, deg), broadcast: the array form of gpsnav.guidance.dubins.dubins_length_m with
    a goal course (module doc). The turns are a leading axis (right, left): RSR and LSL,
    RSL and LSR, and the CCC words (with their sides before it) are each one array."""
    r = radius_m
    ndim, poses = _poses(start_e, start_n, start_course_deg, goal_e, goal_n, goal_course_deg)
    shape = np.broadcast_shapes(*(x.shape for x in poses))
    if math.prod(shape) < SCALAR_BELOW:
        return _one_by_one(
            lambda e0, n0, c0, e1, n1, c1: _fixed_length_m((e0, n0), c0, (e1, n1), c1, r),
            poses,
            shape,
        )
    if math.prod(shape) > CHUNK and shape[0] > 1:  # in chunks along the first axis
        step = max(1, CHUNK * shape[0] // math.prod(shape))
        parts = []
        for i in range(0, shape[0], step):
            e0, n0, c0, e1, n1, c1 = (x[i : i + step] if x.shape[0] > 1 else x for x in poses)
            parts.append(fixed_lengths_m(e0, n0, c0, e1, n1, c1, r))
        return np.concatenate(parts)
    e0, n0, c0, e1, n1, c1 = poses
    a0, a1 = np.radians(c0), np.radians(c1)
    se, sn = _centres(e0, n0, c0, r)
    ee, en = _centres(e1, n1, c1, r)
    s = _TURNS.reshape((2,) + (1,) * ndim)
    two_r = 2.0 * r
    with np.errstate(invalid="ignore", divide="ignore"):
        # RSR, LSL: the straight from circle to circle, ψ = bearing(C1 → C2), L = D
        dx, dy = ee - se, en - sn
        dist_m = _dist(dx, dy)
        near = dist_m < _EPS_M  # the same circle: one arc, no straight
        psi = np.where(near, a1, np.arctan2(dx, dy))
        same = r * (_sweep(s * (psi - a0)) + _sweep(s * (a1 - psi))) + np.where(near, 0.0, dist_m)
        # RSL, LSR (s2 = −s1): L = √(D² − 4r²), ψ = bearing(C1 → C2) − s2 · atan2(2r, L)
        ox, oy = ee[::-1] - se, en[::-1] - sn
        odist_m = _dist(ox, oy)
        straight_m = np.sqrt(np.maximum(0.0, odist_m * odist_m - two_r * two_r))
        psi = np.arctan2(ox, oy) - (-s) * np.arctan2(two_r, straight_m)
        opposite = r * (_sweep(s * (psi - a0)) + _sweep(-s * (a1 - psi))) + straight_m
        opposite = np.where(odist_m < two_r, np.inf, opposite)
        best: F64 = np.minimum(same, opposite).min(axis=0)
        # CCC (RLR, LRL) where the circles of a turn are 0 < D ≤ 4r apart; on those lengths
        # alone when they are few (a held line's, far from its start)
        ok = (dist_m <= 2.0 * two_r) & ~near
        wanted = ok.any(axis=0)
        count = int(np.count_nonzero(wanted))
        if count > _FEW_CCC * wanted.size:
            best = np.minimum(best, _ccc_m(se, sn, ee, en, dx, dy, dist_m, ok, s, a0, a1, r))
        elif count:
            at = np.nonzero(wanted)
            se, sn, ee, en, dx, dy, dist_m, ok = (
                _take(x, at, 1) for x in (se, sn, ee, en, dx, dy, dist_m, ok)
            )
            a0, a1 = _take(a0, at, 0), _take(a1, at, 0)
            best[at] = np.minimum(
                best[at], _ccc_m(se, sn, ee, en, dx, dy, dist_m, ok, _TURNS[:, None], a0, a1, r)
            )
    lengths: F64 = best
    return lengths


Poses = tuple[Value, Value, Value, Value, Value, Value]
"""The inputs of ``fixed_lengths_m`` but the radius: start e, n (m), course (deg), goal e, n,
course."""


def fixed_lengths_groups_m(groups: list[Poses], radius_m: float) -> list[F64]:
    """``fixed_lengths_m`` of each group of inputs (each broadcast on its own), all in one
    batch: numpy's cost is mostly per operation below a few hundred lengths."""
    shapes = [np.broadcast_shapes(*(np.shape(x) for x in g)) for g in groups]
    flat = [
        np.concatenate([np.broadcast_to(np.asarray(g[i], dtype=np.float64), shape).ravel()
                        for g, shape in zip(groups, shapes, strict=True)])
        for i in range(6)
    ]  # fmt: skip
    e0, n0, c0, e1, n1, c1 = flat
    lengths = fixed_lengths_m(e0, n0, c0, e1, n1, c1, radius_m)
    sizes = [math.prod(shape) for shape in shapes]
    ends = np.cumsum(sizes).tolist()
    return [
        lengths[e - n : e].reshape(shape) for e, n, shape in zip(ends, sizes, shapes, strict=True)
    ]


def _ccc_m(
    se: F64, sn: F64, ee: F64, en: F64, dx: F64, dy: F64, dist_m: F64, ok: npt.NDArray[np.bool_],
    s: F64, a0: F64, a1: F64, r: float,
) -> F64:  # fmt: skip
    """The shortest of the words s (−s) s (RLR, LRL, either side of C1C2) between the start
    circles (se, sn) and the end circles (ee, en) of the same turns (m; (right/left, ...),
    D = ``dist_m`` apart), start and end courses a0, a1 (rad); inf where not ``ok`` (D > 4r
    or D = 0). The middle circle's centre C3 = M ± h · (dy, −dx) / D, h = √(4r² − D²/4)."""
    two_r = 2.0 * r
    side = _SIDES.reshape((2,) + (1,) * dist_m.ndim)
    h = np.sqrt(np.maximum(0.0, two_r * two_r - dist_m * dist_m / 4.0))
    c3e = (se + ee) / 2.0 + side * h * dy / dist_m
    c3n = (sn + en) / 2.0 - side * h * dx / dist_m
    psi_a = np.arctan2(c3e - se, c3n - sn) + s * _QUARTER
    psi_b = np.arctan2(c3e - ee, c3n - en) + s * _QUARTER
    sweeps = _sweep(s * (psi_a - a0)) + _sweep(-s * (psi_b - psi_a))
    length = r * (sweeps + _sweep(s * (a1 - psi_b)))
    best: F64 = np.where(ok, length, np.inf).min(axis=(0, 1))
    return best


def free_lengths_m(
    start_e: Value,
    start_n: Value,
    start_course_deg: Value,
    goal_e: Value,
    goal_n: Value,
    radius_m: float,
) -> F64:
    """Lengths (m) of the shortest paths of turn radius radius_m (m) from start poses (m,
    deg) to goal points (m) on any final course, broadcast: the array form of
    gpsnav.guidance.dubins.dubins_path_free_course's length (module doc). The turns are a
    leading axis (right, left), the CC words' sides another before it."""
    r = radius_m
    ndim, poses = _poses(start_e, start_n, start_course_deg, goal_e, goal_n)
    shape = np.broadcast_shapes(*(x.shape for x in poses))
    if math.prod(shape) < SCALAR_BELOW:
        return _one_by_one(
            lambda e0, n0, c0, ge, gn: dubins_path_free_course(e0, n0, c0, ge, gn, r)[0],
            poses,
            shape,
        )
    e0, n0, c0, ge, gn = poses
    s = _TURNS.reshape((2,) + (1,) * ndim)
    ce, cn = _centres(e0, n0, c0, r)
    with np.errstate(invalid="ignore", divide="ignore"):
        dx, dy = ge - ce, gn - cn
        dist_m = _dist(dx, dy)
        # CS: the tangent from the circle to G (G outside it)
        straight_m = np.sqrt(np.maximum(0.0, dist_m * dist_m - r * r))
        psi_deg = np.degrees(np.arctan2(dx, dy)) + s * np.degrees(np.arctan2(r, straight_m))
        cs = r * _sweep_deg_rad(s, c0, psi_deg) + straight_m
        best: F64 = np.where(dist_m >= r, cs, np.inf).min(axis=0)
        # CC: C2 2r from C and r from G (r ≤ |CG| ≤ 3r)
        ok = (r <= dist_m) & (dist_m <= 3.0 * r)
        if ok.any():
            a = (4.0 * r * r - r * r + dist_m * dist_m) / (2.0 * dist_m)
            h = np.sqrt(np.maximum(0.0, 4.0 * r * r - a * a))
            ex, ey = dx / dist_m, dy / dist_m
            side = _SIDES.reshape((2,) + (1,) * (ndim + 1))
            c2e, c2n = ce + a * ex + side * h * ey, cn + a * ey - side * h * ex
            me, mn = (ce + c2e) / 2.0, (cn + c2n) / 2.0
            psi_m = np.degrees(np.arctan2(me - ce, mn - cn)) + 90.0 * s
            psi_g = np.degrees(np.arctan2(ge - c2e, gn - c2n)) - 90.0 * s
            arcs = _sweep_deg_rad(s, c0, psi_m) + _sweep_deg_rad(-s, psi_m, psi_g)
            best = np.minimum(best, np.where(ok, r * arcs, np.inf).min(axis=(0, 1)))
    out: F64 = np.where(_dist(ge - e0, gn - n0) < _EPS_M, 0.0, best)
    return out
