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
(gpsnav.guidance.track_planner.corner). The minimum over ψ' is a branch and bound on two
lower bounds of the Dubins length from (W_j, ψ) to (W_{j+1}, ψ'): the shortest path to
W_{j+1} on a free arrival course, F(ψ) (one length per ψ), and the shortest from a free
start course into (W_{j+1}, ψ'), B(ψ') (per ψ' and radius, kept with V_{j+1}): ψ' in
increasing V_{j+1}(ψ') + B(ψ'), stopped once that cannot beat the best, skipped when
V_{j+1}(ψ') + F(ψ) cannot; exact (the same minimum), and a few Dubins lengths a course.

Cost: a plan's values are (legs to the horizon's end or the second held leg, at most
``horizon``) × 36 grid courses × the branch and bound's few Dubins lengths (a held leg's
direct path is bounded by its line's cost less DETOUR_R · r, so it mostly stops at the
first bound), computed once
per horizon end and radius and kept (the next waypoint's plan at the same radius reuses
them); then for T_k the 36 coarse arrival courses at V_k alone and ~15 finer ones × 3
(gpsnav.guidance.track_planner.argmin_course; benchmarks/track_plan.py measures both).

Pure: numbers in, numbers out. State: the legs, and the values of the horizons asked for.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import pairwise
from typing import NamedTuple

from gpsnav.guidance.dubins import (
    dubins_length_m,
    dubins_path_free_course,
    fixed_length_from_centres_m,
    turn_centres,
)
from gpsnav.guidance.geodesy import enu_offset_m, wrap180
from gpsnav.guidance.track_planner import DETOUR_R, After, course, u

GRID_DEG = 10.0
"""Arrival courses (deg apart) of the dynamic programme: the report's optimum's grid."""
HORIZON_LEGS = 8
"""Legs after the active one whose courses are planned together (V = 0 beyond)."""

ARRIVAL_SPREAD_DEG = 3.0
"""How far (deg) the arrival course at W_k may end up from the planned one (the follower's
error at the waypoint, or a radius estimate that moves a percent). ``tail`` is the cost of
the legs after W_k expected over that spread, ¼ V(ψ − δ) + ½ V(ψ) + ¼ V(ψ + δ): V has
cliffs (the next waypoint just outside the turn circle of the arrival: a short arc; just
inside: a loop), the cheapest course is at a cliff's edge, and an arrival a degree off
falls over it; the expectation keeps the course off the edge unless the loop it risks
costs less than what the edge saves."""
_LB_SLACK_M = 1e-9
"""Taken off each lower bound (m): the free-course lengths' rounding against a fixed one's."""
_CENTRES = 20000
"""Turn centres kept (of waypoint poses on the grid; cleared when full)."""
_TAILS = 8
"""V_k off the grid kept, by waypoint, radius and hold length (most recently asked last): a
replan at the same waypoint, and the plan at the last plan's radius beside the one at the
radius of now (TrackLaw._make_plan), ask for the same courses again."""
_CACHED = 256
"""Waypoints' values kept (of every horizon end and radius a plan asks for)."""

Vec = tuple[float, float]


_Into = tuple[float, float, float, tuple[Vec, Vec]]
"""(lower bound m, V m, course deg, turn centres m) of one arrival course: ``_into``."""


class _Values(NamedTuple):
    """V_j on the course grid (m), its (V, course deg) pairs in increasing V, and (filled
    at the first use, per planning radius) the pairs ordered by V_j(ψ') + the shortest path
    from W_{j−1} on any course into (W_j, ψ'): the branch and bound's order (``_into``)."""

    v: list[float]
    order: list[tuple[float, float]]
    into: dict[float, list[_Into]]
    best_in: dict[float, float]
    """Per planning radius: min over ψ' of in_j(ψ') + V_j(ψ') on a held leg j (``_best_into``)."""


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
        self.grid = [i * GRID_DEG for i in range(round(360.0 / GRID_DEG))]
        self._cache: dict[tuple[int, int, bool, float, float], _Values] = {}
        self._centres: dict[tuple[int, float, float], tuple[Vec, Vec]] = {}
        self._tails: dict[tuple[int, float, float], dict[float, tuple[float, float]]] = {}
        self.evaluations = 0
        """Dubins lengths computed so far (for the benchmark)."""

    @property
    def count(self) -> int:
        """Waypoints in the mission."""
        return len(self.legs) + 1

    def tail(self, k: int, r_m: float, hold_m: float) -> After | None:
        """V_k: the cost (m, up to a constant) of the legs after W_k for an arrival course at
        W_k (deg), planned at radius r_m (m) with lines held on legs of at least hold_m (m),
        expected over ±ARRIVAL_SPREAD_DEG of it; inf when it is not below a cap (m, the
        second argument); None at the last waypoint."""
        if k + 1 >= self.count:
            return None
        after = self._values(k + 1, r_m, hold_m)
        leg_m = math.hypot(*self.legs[k])
        # no leg k + 1 costs less than its chord plus the least V after it (a held one: -b)
        floor_m = -math.inf if leg_m >= hold_m else leg_m + (min(after.v) if after else 0.0)
        key = (k, r_m, hold_m)
        seen = self._tails.pop(key, None)  # ψ → (V_k(ψ), the cap it was found under)
        if seen is None:
            seen = {}
            if len(self._tails) >= _TAILS:
                self._tails.pop(next(iter(self._tails)))
        self._tails[key] = seen  # the next plan at W_k and this radius asks for the same ψ

        def at(psi_deg: float, cap: float) -> float:
            key = round(psi_deg % 360.0, 6)
            hit = seen.get(key)
            if hit is not None and (hit[0] < hit[1] or hit[1] >= cap):
                return hit[0]
            value = self._leg_cost(k + 1, key, after, r_m, hold_m, cap)
            seen[key] = (value, cap)
            return value

        def spread(psi_deg: float, cap: float, spread: bool = True) -> float:
            """¼ V_k(ψ − δ) + ½ V_k(ψ) + ¼ V_k(ψ + δ) (spread False: V_k(ψ)), inf when not
            below cap."""
            if not spread:
                return at(psi_deg, cap)
            d = ARRIVAL_SPREAD_DEG
            mid = at(psi_deg, 2.0 * cap - floor_m)  # each bounded by what the rest allow
            if mid == math.inf:
                return math.inf
            low = at(psi_deg - d, 4.0 * cap - 2.0 * mid - floor_m)
            if low == math.inf:
                return math.inf
            high = at(psi_deg + d, 4.0 * cap - 2.0 * mid - low)
            value = 0.25 * low + 0.5 * mid + 0.25 * high
            return value if value < cap else math.inf

        return spread

    def values(self, k: int, r_m: float, hold_m: float) -> list[float]:
        """V_k on the grid (m): the cost-to-go after arriving at W_k on each grid course."""
        if k + 1 >= self.count:
            return [0.0] * len(self.grid)
        after = self._values(k + 1, r_m, hold_m)
        return [self._leg_cost(k + 1, a, after, r_m, hold_m) for a in self.grid]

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
        next waypoint's plan at the same radius reuses the values this one computed."""
        key = (j, last, held, r_m, hold_m)
        values = self._cache.get(key)
        if values is not None:
            return values
        if held and j == last - 1:  # its line decouples what follows: its first piece
            values = self._of([self._out_m(last, a, r_m) for a in self.grid])
        elif j == last:  # beyond the horizon: 0, or nothing after the end
            return self._of([0.0] * len(self.grid)) if last < self.count - 1 else None
        else:  # V_j from V_{j+1}
            after = self._values_to(j + 1, last, held, r_m, hold_m)
            values = self._of([self._leg_cost(j + 1, a, after, r_m, hold_m) for a in self.grid])
        if len(self._cache) >= _CACHED:
            self._cache.pop(next(iter(self._cache)))
        self._cache[key] = values
        return values

    def _of(self, v: list[float]) -> _Values:
        return _Values(v, sorted(zip(v, self.grid, strict=True)), {}, {})

    def _leg_cost(
        self,
        j: int,
        psi_deg: float,
        after: _Values | None,
        r_m: float,
        hold_m: float,
        cap: float = math.inf,
    ) -> float:
        """min over ψ' of cost_j(ψ, ψ') + V_j(ψ') (m): leg j from W_{j−1} left on ψ (deg);
        ``after`` is V_j on the grid, None when W_j is the last waypoint (ψ' free)."""
        d = self.legs[j - 1]
        leg_m = math.hypot(*d)
        if leg_m <= 0.0:  # a duplicate: reached at once, on the same course
            return 0.0 if after is None else _interpolate(self.grid, after.v, psi_deg)
        c = course((0.0, 0.0), d)
        if leg_m >= hold_m:
            out = self._out_m(j, psi_deg, r_m)
            if after is None:
                return out  # along the line into the last waypoint
            line = out + self._best_into(j, d, c, leg_m, after, r_m)
            # the follower flies the direct path instead when it is shorter by DETOUR_R · r
            # (track_planner.detour); both less the leg
            bound = min(cap, line - DETOUR_R * r_m)
            direct = self._direct(j, psi_deg, after, r_m, bound + leg_m) - leg_m
            best = direct if direct < bound else line
            return best if best < cap else math.inf
        return self._direct(j, psi_deg, after, r_m, cap)

    def _direct(
        self, j: int, psi_deg: float, after: _Values | None, r_m: float, cap: float
    ) -> float:
        """min over ψ' of the Dubins path from (W_{j−1}, ψ) to (W_j, ψ') + V_j(ψ') (m), inf
        when not below cap; ψ' free when W_j is the last waypoint (``after`` None)."""
        d = self.legs[j - 1]
        if after is None:
            self.evaluations += 1
            return dubins_path_free_course(0.0, 0.0, psi_deg, *d, r_m)[0]
        # no path from (W_{j−1}, ψ) to W_j is shorter than the shortest on a free arrival
        # course, nor one into (W_j, ψ') than the shortest from a free start course
        self.evaluations += 1
        from_m = dubins_path_free_course(0.0, 0.0, psi_deg, *d, r_m)[0] - _LB_SLACK_M
        best = cap  # none below it: inf
        if after.order[0][0] + from_m >= best:
            return math.inf
        starts = turn_centres((0.0, 0.0), psi_deg, r_m)
        for bound, v, b_deg, ends in self._into(j, after, r_m):
            if bound >= best:  # in increasing bound: none better
                break
            if v + from_m >= best:
                continue
            # nor turns less than from ψ to ψ' (curvature at most 1 / r)
            if v + r_m * math.radians(abs(wrap180(b_deg - psi_deg))) >= best:
                continue
            self.evaluations += 1
            value = v + fixed_length_from_centres_m(starts, psi_deg, ends, b_deg, r_m)
            if value < best:
                best = value
        return best if best < cap else math.inf

    def _into(self, j: int, after: _Values, r_m: float) -> list[_Into]:
        """(V_j(ψ') + the shortest path from W_{j−1} on any course into (W_j, ψ') (m), V_j(ψ'),
        ψ' deg, the turn centres of (W_j, ψ')) in increasing first term, on short leg j at
        radius r_m (m): a lower bound of each ψ' for every start course (the path reversed
        is the free-course path from (W_j, ψ' + 180°) to W_{j−1}), computed once per V_j and
        radius."""
        out = after.into.get(r_m)
        if out is None:
            d = self.legs[j - 1]
            self.evaluations += len(after.order)
            out = after.into[r_m] = sorted(
                (v + dubins_path_free_course(*d, b_deg + 180.0, 0.0, 0.0, r_m)[0] - _LB_SLACK_M,
                 v, b_deg, self._ends(j, b_deg, r_m))
                for v, b_deg in after.order
            )  # fmt: skip
        return out

    def _held(self, j: int, hold_m: float) -> bool:
        """Leg j holds its line (at least hold_m long, m)."""
        return math.hypot(*self.legs[j - 1]) >= hold_m

    def _out_m(self, j: int, psi_deg: float, r_m: float) -> float:
        """out_j(ψ) (m): from W_{j−1} left on ψ (deg) onto held leg j's line b after it, less b."""
        d = self.legs[j - 1]
        b = min(self.line_join_r * r_m, math.hypot(*d) / 2.0)
        c = course((0.0, 0.0), d)
        ue, un = u(c)
        self.evaluations += 1
        return dubins_length_m(0.0, 0.0, psi_deg, b * ue, b * un, c, r_m) - b

    def _ends(self, j: int, b_deg: float, r_m: float) -> tuple[Vec, Vec]:
        """The turn centres (m) of the pose (W_j, b_deg) in the frame at W_{j−1}, kept."""
        key = (j, b_deg, r_m)
        out = self._centres.get(key)
        if out is None:
            if len(self._centres) > _CENTRES:
                self._centres.clear()
            out = self._centres[key] = turn_centres(self.legs[j - 1], b_deg, r_m)
        return out

    def _best_into(
        self, j: int, d: Vec, c: float, leg_m: float, after: _Values, r_m: float
    ) -> float:
        """min over ψ' of in_j(ψ') + V_j(ψ') (m) on a held leg j, computed once per V_j and
        radius (it does not depend on the course W_{j−1} is left on)."""
        kept = after.best_in.get(r_m)
        if kept is not None:
            return kept
        a = min(self.line_join_r * r_m, leg_m / 2.0)
        ue, un = u(c)
        start = (d[0] - a * ue, d[1] - a * un)
        best = math.inf
        for v, b_deg in after.order:
            if v >= best:  # in_j ≥ 0: none better
                break
            self.evaluations += 1
            best = min(best, v + dubins_length_m(*start, c, *d, b_deg, r_m) - a)
        after.best_in[r_m] = best
        return best


def _interpolate(grid: list[float], values: list[float], psi_deg: float) -> float:
    """values (on the course grid) at ψ (deg), linearly between grid courses."""
    step = grid[1] - grid[0] if len(grid) > 1 else 360.0
    x = (psi_deg % 360.0) / step
    i = math.floor(x)
    f = x - i
    return (1.0 - f) * values[i % len(values)] + f * values[(i + 1) % len(values)]
