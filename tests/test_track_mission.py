"""The whole-mission plan's cost-to-go (gpsnav.guidance.track_mission) on small geometries:
its bounds are exact, and the arrival spread keeps a course off a cliff's edge."""

from __future__ import annotations

import math
import random

from gpsnav.guidance.dubins import dubins_path_free_course
from gpsnav.guidance.geodesy import destination
from gpsnav.guidance.track_mission import ARRIVAL_SPREAD_DEG, MissionPlan

HOME = (15.5, 32.53)
R_M = 27.0


def _mission(seed: int, count: int) -> list[tuple[float, float]]:
    """Seeded waypoints: legs 0.7–4 R (short: no held line), turns up to ±170°."""
    rng = random.Random(seed)
    point, course, wps = HOME, rng.uniform(0.0, 360.0), [HOME]
    for _ in range(count - 1):
        course = (course + rng.uniform(-170.0, 170.0)) % 360.0
        point = destination(*point, course, rng.uniform(0.7, 4.0) * R_M)
        wps.append(point)
    return wps


def test_a_capped_cost_is_exact_below_its_cap_and_inf_only_at_or_above_it() -> None:
    hold_m = 6.0 * R_M
    for seed in range(1, 4):
        wps = _mission(seed, 5)
        free = MissionPlan(wps, 3.0).tail(0, R_M, hold_m)
        assert free is not None
        for psi in range(0, 360, 23):
            exact = free(psi, math.inf)
            for cap in (exact - 5.0, exact, exact + 5.0):
                capped = MissionPlan(wps, 3.0).tail(0, R_M, hold_m)
                assert capped is not None
                capped(psi + 40.0, cap - 10.0)  # a bound asked first must not stick
                got = capped(psi, cap)
                assert got == math.inf if exact >= cap else math.isclose(got, exact), (
                    seed, psi, cap, got, exact,
                )  # fmt: skip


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

    def spread(psi: float) -> float:
        return 2.0 * psi + tail(psi, math.inf)

    courses = [0.1 * i for i in range(-300, 301)]
    edge = min(c for c in courses if plain(c) - 2.0 * c < 2.0 * R_M)  # the last before the loop
    assert plain(edge - 0.1) > plain(edge) + 3.0 * R_M  # a cliff: a loop past the edge
    assert abs(min(courses, key=plain) - edge) < 0.15  # the plain minimum: at the edge
    best = min(courses, key=spread)
    assert best >= edge + ARRIVAL_SPREAD_DEG - 0.15  # the expected one: a spread off it
    assert plain(best) - plain(edge) < 0.5 * R_M  # for a few metres
