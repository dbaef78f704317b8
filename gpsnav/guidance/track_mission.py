"""The track law's whole-mission plan: what an arrival course at a waypoint costs the legs after it.

Dynamic programming over arrival courses, as the report's optimum is computed
(gpsnav.guidance.dubins.dubins_mission_optimum_m), on the law's own leg model. Waypoints
W_0 … W_{n−1}; leg j runs from W_{j−1} to W_j, d_j (m) its offset in the flat frame at
W_{j−1}, c_j its course. With ψ the arrival course at W_{j−1} and ψ' at W_j (deg), leg j
costs (m, at the planning radius r of the legs ahead)

- a leg the law holds as a line (|d_j| ≥ ``hold_m``): out_j(ψ) + in_j(ψ'), the Dubins path
  from W_{j−1} onto the line b = min(line_join_r · r, |d_j| / 2) after it, less b, and from
  the line a before W_j into W_j on ψ', less a (the two ends do not interact) — unless the
  direct path of a shorter leg, less |d_j|, is below that by DETOUR_R · r: the follower
  flies that one then (gpsnav.guidance.track_planner.detour; a next waypoint inside the
  turn circle behind W_j, or a join that is an S onto the line and off again);
- a shorter leg: the Dubins path from (W_{j−1}, ψ) to (W_j, ψ');
- into the last waypoint, ψ' is free: along the held line (in_j = 0), or the shortest
  free-course Dubins path.

The cost-to-go after W_j on the course grid G (``GRID_DEG``) is

    V_j(ψ) = min over ψ' ∈ G of [cost_{j+1}(ψ, ψ') + V_{j+1}(ψ')],   V_{n−1} = 0,

over a receding horizon of ``horizon`` legs (V = 0 beyond), cut at the second held leg:
its line is taken to decouple what follows, which adds the same constant to every course
before it, so V there is its first piece alone, out_j(ψ) (the first held leg is not a cut:
its direct path depends on the courses after it). ``MissionPlan.tail(k, …)`` is
V_k for any ψ (not only on the grid), expected over an arrival ±ARRIVAL_SPREAD_DEG off ψ,

    T_k(ψ) = ¼ V_k(ψ − δ) + ½ V_k(ψ) + ¼ V_k(ψ + δ),

for the planner's choice of the arrival course at the active waypoint W_k
(gpsnav.guidance.track_planner.corner). The minimum over ψ' is taken over the whole grid at
once: for N start courses ψ the Dubins lengths from (W_j, ψ) to (W_{j+1}, ψ') are an N × 36
matrix (gpsnav.guidance.dubins_batch.fixed_lengths_m), V_{j+1} is added to each row and the
row's least kept; V_j on the grid is one 36 × 36 matrix a leg, and T_k at the planner's
candidate courses one N × 36 matrix a stage of its search (the courses ψ − δ, ψ, ψ + δ of
all its candidates together).

Cost: a plan's values need the grid's lengths of the legs to the horizon's end or the
second held leg (at most ``horizon``): 36 × 36 a leg and a held leg's first and last pieces
36 each, all of them one batch, kept by leg and radius (the next waypoint's plan at the same
radius reuses them, at any horizon); then for T_k the coarse arrival courses are V_k on the
grid (no new lengths), and the ~15 finer ones of each later stage of the search × 3 one
batch of × 37 (gpsnav.guidance.track_planner.argmin_course; benchmarks/track_plan.py
measures both, and ``evaluations`` counts the lengths).

Pure: numbers in, numbers out. State: the legs, and the values of the horizons asked for.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from gpsnav.guidance.dubins_batch import (
    F64,
    fixed_lengths_groups_m,
    fixed_lengths_m,
    free_lengths_m,
)
from gpsnav.guidance.geodesy import enu_offset_m
from gpsnav.guidance.track_planner import (
    ARRIVAL_SPREAD_DEG,
    DETOUR_R,
    After,
    course,
    course_key,
    u,
)

GRID_DEG = 10.0
"""Arrival courses (deg apart) of the dynamic programme: the report's optimum's grid."""
HORIZON_LEGS = 8
"""Legs after the active one whose courses are planned together (V = 0 beyond)."""

_LB_SLACK_M = 1e-9
"""Taken off a lower bound (m): the free-course lengths' rounding against a fixed one's."""
_TAILS = 8
"""V_k off the grid kept, by waypoint, radius and hold length (most recently asked last): a
replan at the same waypoint, and the plan at the last plan's radius beside the one at the
radius of now (TrackLaw._make_plan), ask for the same courses again."""
_CACHED = 256
"""Waypoints' values kept (of every horizon end and radius a plan asks for)."""
_GRIDS = 256
"""Legs' lengths on the grid kept, by leg and radius (cleared when full)."""

Vec = tuple[float, float]


@dataclass
class _Values:
    """V_j on the course grid (m), and (at its first use) min over ψ' of in_j(ψ') + V_j(ψ')
    on a held leg j (``_best_into``; V_j is kept per planning radius, so one number)."""

    v: F64
    best_in: float | None = None


@dataclass
class _Pieces:
    """The Dubins lengths (m) of one leg j at one radius for N start courses ψ at W_{j−1}:
    ``direct`` to (W_j, ψ') for each grid ψ' (N × 36; into the last waypoint, ψ' free: N;
    on the grid, for a held leg: None until its line's cost lets the direct path be flown),
    ``out`` onto the line b after W_{j−1}, less b (N), and on the grid only, ``into`` from
    the line a before W_j into (W_j, ψ') (36, not less a) and ``free`` to W_j on any course
    (N, a held leg's: a lower bound of each row of ``direct``)."""

    direct: F64 | None
    out: F64
    into: F64 | None = None
    free: F64 | None = None


class MissionPlan:
    """The legs of a mission and the cost-to-go of an arrival course at each waypoint."""

    def __init__(
        self,
        waypoints: Sequence[tuple[float, float]],
        line_join_r: float,
        horizon: int = HORIZON_LEGS,
    ) -> None:
        self.legs: list[Vec] = [enu_offset_m(*a, *b) for a, b in pairwise(waypoints)]
        """Leg j + 1's offset (m, east, north) from W_j to W_{j+1}, in the frame at W_j."""
        self.line_join_r = line_join_r
        self.horizon = horizon
        self.grid: F64 = np.arange(round(360.0 / GRID_DEG), dtype=np.float64) * GRID_DEG
        self._cache: dict[tuple[int, int, bool, float, float], _Values] = {}
        self._grids: dict[tuple[int, float], _Pieces] = {}
        self._tails: dict[tuple[int, float, float], dict[float, float]] = {}
        self.evaluations = 0
        """Dubins lengths computed so far (each element of a batch; for the benchmark)."""

    @property
    def count(self) -> int:
        """Waypoints in the mission."""
        return len(self.legs) + 1

    def tail(self, k: int, r_m: float, hold_m: float) -> After | None:
        """V_k: the cost (m, up to a constant) of the legs after W_k for arrival courses at
        W_k (deg), planned at radius r_m (m) with lines held on legs of at least hold_m (m),
        expected over ±ARRIVAL_SPREAD_DEG of each; None at the last waypoint."""
        if k + 1 >= self.count:
            return None
        after = self._values(k + 1, r_m, hold_m)
        key = (k, r_m, hold_m)
        seen = self._tails.pop(key, None)  # course key → V_k there
        if seen is None:  # V_k on the grid first: the grid's lengths are kept
            pieces = self._grid(k + 1, r_m, hold_m)
            on_grid = self._leg_costs(k + 1, pieces, after, r_m, hold_m)
            seen = dict(zip(self.grid.tolist(), on_grid.tolist(), strict=True))
            if len(self._tails) >= _TAILS:
                self._tails.pop(next(iter(self._tails)))
        self._tails[key] = seen  # the next plan at W_k and this radius asks for the same ψ

        def at(keys: list[float]) -> F64:
            missing = [x for x in dict.fromkeys(keys) if x not in seen]
            if missing:
                psis = np.array(missing)
                pieces = self._pieces(k + 1, psis, r_m, hold_m)
                values = self._leg_costs(k + 1, pieces, after, r_m, hold_m, psis)
                seen.update(zip(missing, values.tolist(), strict=True))
            return np.array([seen[x] for x in keys])

        def spread(psi_deg: F64, spread: bool = True) -> F64:
            """¼ V_k(ψ − δ) + ½ V_k(ψ) + ¼ V_k(ψ + δ) at each ψ (spread False: V_k(ψ))."""
            psis = np.asarray(psi_deg, dtype=np.float64).tolist()
            if not spread:
                return at([course_key(p) for p in psis])
            d = ARRIVAL_SPREAD_DEG
            keys = [course_key(p) for p in psis]
            mid, low, high = at(
                keys + [course_key(p - d) for p in psis] + [course_key(p + d) for p in psis]
            ).reshape(3, -1)
            out: F64 = 0.25 * low + 0.5 * mid + 0.25 * high
            return out

        return spread

    def values(self, k: int, r_m: float, hold_m: float) -> list[float]:
        """V_k on the grid (m): the cost-to-go after arriving at W_k on each grid course."""
        if k + 1 >= self.count:
            return [0.0] * len(self.grid)
        after = self._values(k + 1, r_m, hold_m)
        pieces = self._grid(k + 1, r_m, hold_m)
        return [float(x) for x in self._leg_costs(k + 1, pieces, after, r_m, hold_m)]

    def _values(self, j: int, r_m: float, hold_m: float) -> _Values | None:
        """V_j on the grid over the horizon from the active leg j − 1; None at the last
        waypoint (nothing follows it)."""
        if j + 1 >= self.count:
            return None
        last = min(self.count - 1, j + self.horizon)
        held = [i for i in range(j + 1, last + 1) if self._held(i, hold_m)][:2]
        if len(held) < 2:
            return self._values_to(j, last, False, r_m, hold_m)
        return self._values_to(j, held[1], True, r_m, hold_m)

    def _values_to(
        self, j: int, last: int, held: bool, r_m: float, hold_m: float
    ) -> _Values | None:
        """V_j (m) with the horizon ending at W_last (held: leg ``last`` holds its line, V
        before it is its first piece alone). Kept for every j by its horizon's end, so the
        next waypoint's plan at the same radius reuses the values this one computed; the
        lengths of the legs to W_last on the grid are computed together first."""
        key = (j, last, held, r_m, hold_m)
        values = self._cache.get(key)
        if values is not None:
            return values
        if j == last:  # beyond the horizon: 0, or nothing after the end
            return _Values(np.zeros(len(self.grid))) if last < self.count - 1 else None
        self._fill_grids(range(j, last + 1), r_m, hold_m)
        if held and j == last - 1:  # its line decouples what follows: its first piece
            values = _Values(self._grid(last, r_m, hold_m).out)
        else:  # V_j from V_{j+1}
            after = self._values_to(j + 1, last, held, r_m, hold_m)
            pieces = self._grid(j + 1, r_m, hold_m)
            values = _Values(self._leg_costs(j + 1, pieces, after, r_m, hold_m))
        if len(self._cache) >= _CACHED:
            self._cache.pop(next(iter(self._cache)))
        self._cache[key] = values
        return values

    def _leg_costs(
        self,
        j: int,
        pieces: _Pieces,
        after: _Values | None,
        r_m: float,
        hold_m: float,
        psi_deg: F64 | None = None,
    ) -> F64:
        """min over ψ' of cost_j(ψ, ψ') + V_j(ψ') (m) for each start course ψ (deg) at
        W_{j−1} of ``pieces`` (psi_deg; None: the grid); ``after`` is V_j on the grid, None
        when W_j is the last waypoint (ψ' free)."""
        d = self.legs[j - 1]
        leg_m = math.hypot(*d)
        if leg_m <= 0.0:  # a duplicate: reached at once, on the same course
            psis = self.grid if psi_deg is None else psi_deg
            return np.zeros(psis.shape) if after is None else _interpolate(self.grid, after.v, psis)
        if after is None:  # into the last waypoint: ψ' free, or along the held line
            assert pieces.direct is not None
            return pieces.direct if leg_m < hold_m else pieces.out
        if leg_m < hold_m:
            least: F64 = (after.v[None, :] + self._direct(j, pieces, r_m)).min(axis=1)
            return least
        line = pieces.out + self._best_into(j, after, r_m)
        # the follower flies the direct path instead when it is shorter by DETOUR_R · r
        # (track_planner.detour); both less the leg
        bound = line - DETOUR_R * r_m
        if pieces.direct is None:  # (the grid's) none shorter than on a free arrival course
            assert pieces.free is not None
            lowest = pieces.free + float(after.v.min()) - _LB_SLACK_M - leg_m
            if not (lowest < bound).any():
                return line
        x: F64 = (after.v[None, :] + self._direct(j, pieces, r_m)).min(axis=1)
        direct = x - leg_m
        chosen: F64 = np.where(direct < bound, direct, line)
        return chosen

    def _direct(self, j: int, pieces: _Pieces, r_m: float) -> F64:
        """``pieces.direct``, the grid's computed (and kept) at its first use."""
        if pieces.direct is None:
            de, dn = self.legs[j - 1]
            g = self.grid
            pieces.direct = fixed_lengths_m(0.0, 0.0, g[:, None], de, dn, g[None, :], r_m)
            self.evaluations += pieces.direct.size
        return pieces.direct

    def _best_into(self, j: int, after: _Values, r_m: float) -> float:
        """min over ψ' of in_j(ψ') + V_j(ψ') (m) on a held leg j: from the line a before W_j
        into (W_j, ψ'), less a; computed once per V_j (it does not depend on the course
        W_{j−1} is left on)."""
        if after.best_in is None:
            into = self._grids[(j, r_m)].into  # (filled with V_{j−1}'s legs)
            assert into is not None
            a = min(self.line_join_r * r_m, math.hypot(*self.legs[j - 1]) / 2.0)
            after.best_in = float((after.v + into - a).min())
        return after.best_in

    def _held(self, j: int, hold_m: float) -> bool:
        """Leg j holds its line (at least hold_m long, m)."""
        return math.hypot(*self.legs[j - 1]) >= hold_m

    def _grid(self, j: int, r_m: float, hold_m: float) -> _Pieces:
        """Leg j's lengths (m) from the grid's courses at radius r_m (m), kept (lines held
        on legs of at least hold_m, m)."""
        self._fill_grids([j], r_m, hold_m)
        return self._grids[(j, r_m)]

    def _fill_grids(self, legs: Sequence[int], r_m: float, hold_m: float) -> None:
        """Compute and keep the grid's lengths of those of ``legs`` (from W_{j−1}; 0 and
        duplicates skipped) not kept at radius r_m (m), in three batches: the direct 36 × 36
        matrices of the legs shorter than hold_m (m), every leg's line pieces, and the
        free-course lengths of the held legs and into the last waypoint."""
        todo = [j for j in legs if 0 < j < self.count and (j, r_m) not in self._grids]
        if not todo:
            return
        if len(self._grids) + len(todo) > _GRIDS:
            self._grids.clear()
        g = self.grid
        d = np.array([self.legs[j - 1] for j in todo])
        de, dn = d[:, 0, None], d[:, 1, None]
        last = [j + 1 >= self.count for j in todo]
        fixed = [i for i, j in enumerate(todo) if not last[i] and not self._held(j, hold_m)]
        free = [i for i, j in enumerate(todo) if last[i] or self._held(j, hold_m)]
        c = np.array([course((0.0, 0.0), self.legs[j - 1]) for j in todo])[:, None]
        line_m = np.array([min(self.line_join_r * r_m, math.hypot(*self.legs[j - 1]) / 2.0)
                           for j in todo])[:, None]  # fmt: skip
        ue, un = np.sin(np.radians(c)), np.cos(np.radians(c))
        # (the matrices apart: their turn centres are of 36 courses, not of every element)
        direct = fixed_lengths_m(
            0.0, 0.0, g[None, :, None], de[fixed, None], dn[fixed, None], g[None, None, :], r_m
        )
        out, into = fixed_lengths_groups_m(
            [
                (0.0, 0.0, g, line_m * ue, line_m * un, c),  # onto the line b after W_{j−1}
                (de - line_m * ue, dn - line_m * un, c, de, dn, g),  # from a before W_j
            ],
            r_m,
        )
        out = out - line_m
        frees = free_lengths_m(0.0, 0.0, g, de[free], dn[free], r_m)
        self.evaluations += direct.size + out.size + into.size + frees.size
        for i, j in enumerate(todo):
            pieces = _Pieces(None, out[i], into[i])
            if i in fixed:
                pieces.direct = direct[fixed.index(i)]
            elif last[i]:
                pieces.direct = frees[free.index(i)]
            else:
                pieces.free = frees[free.index(i)]
            self._grids[(j, r_m)] = pieces

    def _pieces(self, j: int, psi_deg: F64, r_m: float, hold_m: float) -> _Pieces:
        """Leg j's lengths (m) from W_{j−1} on each start course of psi_deg (deg), one
        batch: the direct ones (a matrix, or free into the last waypoint), and a held leg's
        first piece onto its line b after W_{j−1}, less b (else empty)."""
        de, dn = self.legs[j - 1]
        leg_m = math.hypot(de, dn)
        none = np.zeros(0)
        if leg_m <= 0.0:
            return _Pieces(none, none)
        last = j + 1 >= self.count
        if leg_m < hold_m and last:
            self.evaluations += psi_deg.size
            return _Pieces(free_lengths_m(0.0, 0.0, psi_deg, de, dn, r_m), none)
        # the ends: the line's point b after W_{j−1} on its course c (held), then W_j on each
        # grid course (not into the last waypoint)
        ends = [] if last else [(de, dn, x) for x in self.grid.tolist()]
        b = min(self.line_join_r * r_m, leg_m / 2.0)
        if leg_m >= hold_m:
            c = course((0.0, 0.0), (de, dn))
            ue, un = u(c)
            ends.insert(0, (b * ue, b * un, c))
        e, n, c_deg = (np.array(x) for x in zip(*ends, strict=True))
        lengths = fixed_lengths_m(0.0, 0.0, psi_deg[:, None], e, n, c_deg, r_m)
        self.evaluations += lengths.size
        if leg_m < hold_m:
            return _Pieces(lengths, none)
        return _Pieces(lengths[:, 1:], lengths[:, 0] - b)


def _interpolate(grid: F64, values: F64, psi_deg: F64) -> F64:
    """values (on the course grid) at each ψ (deg), linearly between grid courses."""
    step = grid[1] - grid[0] if len(grid) > 1 else 360.0
    x = np.mod(psi_deg, 360.0) / step
    i = np.floor(x).astype(np.int64)
    f = x - i
    n = len(values)
    out: F64 = (1.0 - f) * values[i % n] + f * values[(i + 1) % n]
    return out
