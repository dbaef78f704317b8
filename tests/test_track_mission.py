"""The whole-mission plan's cost-to-go (gpsnav.guidance.track_mission) on small geometries:
its values are the dynamic programme's, at any course and in any batch, and the arrival
spread keeps a course off a cliff's edge."""

from __future__ import annotations

import math
import random
from itertools import pairwise

import numpy as np

from gpsnav.guidance.dubins import dubins_length_m, dubins_path_free_course
from gpsnav.guidance.geodesy import destination, enu_offset_m
from gpsnav.guidance.track_mission import ARRIVAL_SPREAD_DEG, MissionPlan

HOME = (15.5, 32.53)
R_M = 27.0
GRID = [10.0 * i for i in range(36)]


def _mission(seed: int, count: int) -> list[tuple[float, float]]:
    """Seeded waypoints: legs 0.7–4 R (short: no held line), turns up to ±170°."""
    rng = random.Random(seed)
    point, course, wps = HOME, rng.uniform(0.0, 360.0), [HOME]
    for _ in range(count - 1):
        course = (course + rng.uniform(-170.0, 170.0)) % 360.0
        point = destination(*point, course, rng.uniform(0.7, 4.0) * R_M)
        wps.append(point)
    return wps


def _values_by_hand(wps: list[tuple[float, float]], r_m: float) -> list[list[float]]:
    """V_j on the grid for every waypoint of a mission of short legs (none held), from the
    definition with the scalar Dubins lengths: V_{n−1} = 0, the leg into the last waypoint
    on a free course, V_j(ψ) = min over ψ' of dubins((W_j, ψ) → (W_{j+1}, ψ')) + V_{j+1}(ψ')."""
    legs = [enu_offset_m(*a, *b) for a, b in pairwise(wps)]
    values = [[dubins_path_free_course(0.0, 0.0, c, *legs[-1], r_m)[0] for c in GRID]]
    for d in reversed(legs[:-1]):
        after = values[0]

        def v(c: float, d: tuple[float, float] = d, after: list[float] = after) -> float:
            pairs = zip(after, GRID, strict=True)
            return min(b + dubins_length_m(0, 0, c, *d, c2, r_m) for b, c2 in pairs)

        values.insert(0, [v(c) for c in GRID])
    return values  # V_0 … V_{n−2}


def test_the_costs_are_the_dynamic_programme_over_the_grid() -> None:
    hold_m = 6.0 * R_M  # no leg held: V is the Dubins legs alone
    for seed in range(1, 4):
        wps = _mission(seed, 5)
        by_hand = _values_by_hand(wps, R_M)
        plan = MissionPlan(wps, 3.0)
        for k in range(len(wps) - 1):
            got = plan.values(k, R_M, hold_m)
            assert max(abs(a - b) for a, b in zip(got, by_hand[k], strict=True)) < 1e-9, (seed, k)
        tail = plan.tail(0, R_M, hold_m)
        assert tail is not None
        psis = np.array([0.0, 23.0, 123.456789, 359.5])
        alone, spread = tail(psis, spread=False), tail(psis)
        d1 = enu_offset_m(*wps[0], *wps[1])

        def v0(x: float, d1: tuple[float, float] = d1, v1: list[float] = by_hand[1]) -> float:
            """V_0 at any course (deg): leg 1 from (W_0, x), then V_1 on the grid."""
            x %= 360.0
            return min(
                b + dubins_length_m(0, 0, x, *d1, c, R_M) for b, c in zip(v1, GRID, strict=True)
            )

        d = ARRIVAL_SPREAD_DEG
        for psi, v, t in zip(psis.tolist(), alone.tolist(), spread.tolist(), strict=True):
            assert abs(v - v0(psi)) < 1e-9
            assert abs(t - (0.25 * v0(psi - d) + 0.5 * v0(psi) + 0.25 * v0(psi + d))) < 1e-9
        # asked again, in another order and one at a time: the same values
        again = tail(psis[::-1])[::-1]
        assert np.array_equal(again, spread)
        assert [float(tail(np.array([p]))[0]) for p in psis.tolist()] == spread.tolist()


def test_the_arrival_spread_keeps_the_course_off_the_edge_of_a_loop() -> None:
    # W1 one radius from W0, 20° right of north: reached by a short path on arrival courses
    # from the edge e ≈ −10° clockwise; just anticlockwise of e it is inside the right turn
    # circle (a loop, a cliff of ~140 m). The leg into W0 (here 2 m a degree) pulls the
    # arrival anticlockwise, so the plain cost's minimum is at the cliff's edge
    w1 = destination(*HOME, 20.0, R_M)
    tail = MissionPlan([HOME, w1], 3.0).tail(0, R_M, math.inf)
    assert tail is not None
    east_m, north_m = R_M * math.sin(math.radians(20.0)), R_M * math.cos(math.radians(20.0))

    def plain(psi: float) -> float:
        return 2.0 * psi + dubins_path_free_course(0.0, 0.0, psi, east_m, north_m, R_M)[0]

    courses = [0.1 * i for i in range(-300, 301)]
    tails = dict(zip(courses, tail(np.array(courses)).tolist(), strict=True))

    def spread(psi: float) -> float:
        return 2.0 * psi + tails[psi]

    edge = min(c for c in courses if plain(c) - 2.0 * c < 2.0 * R_M)  # the last before the loop
    assert plain(edge - 0.1) > plain(edge) + 3.0 * R_M  # a cliff: a loop past the edge
    assert abs(min(courses, key=plain) - edge) < 0.15  # the plain minimum: at the edge
    best = min(courses, key=spread)
    assert best >= edge + ARRIVAL_SPREAD_DEG - 0.15  # the expected one: a spread off it
    assert plain(best) - plain(edge) < 0.5 * R_M  # for a few metres
