"""Record the track law's plans (``track_planner.plan_leg`` with the whole-mission tail) and
whole-mission values for tests/test_track_plan_recorded.py, from whichever gpsnav is first on
``sys.path``: the code a change to the planner's arithmetic must agree with.

    PYTHONPATH=/path/to/reference/checkout python tools/record_track_plans.py OUT.json NOTE

Cases: every plan_leg call of benchmarks.track_plan's closed-loop flights (their inputs
rounded, then planned again from the rounded inputs), seeded random plans on seeded random
missions, and the grid values V_0 of the benchmark's long random missions. Each case keeps
its inputs and the plan's length (m), arrival course (deg, the last segment's course) and
segment count.
"""

from __future__ import annotations

import json
import math
import random
import sys
from pathlib import Path
from typing import Any

RANDOM_CASES = 240
"""Seeded random plans recorded besides the flights'."""
RANDOM_MISSIONS = 24
"""Seeded random missions they are planned on (8 waypoints each)."""
HOME = (15.5, 32.53)


def _r(x: float, places: int = 6) -> float:
    return round(x, places)


def plan_case(
    case: dict[str, Any], missions: list[list[list[float]]], plans: dict[Any, Any] | None = None
) -> dict[str, Any]:
    """Plan one case (its inputs) with the gpsnav on the path: the recorded outputs. ``plans``
    keeps one MissionPlan a mission and track (as the law keeps it, its caches shared: the
    same values, faster); None: a new one a case. tests/test_track_plan_recorded.py replays
    the recorded cases with it."""
    from gpsnav.guidance.track import FINAL_M, TrackParams
    from gpsnav.guidance.track_mission import MissionPlan
    from gpsnav.guidance.track_planner import plan_leg

    t = TrackParams(**case["track"])
    key = (case["mission"], json.dumps(case["track"]))
    plan = None if plans is None else plans.get(key)
    if plan is None:
        wps = [(a, b) for a, b in missions[case["mission"]]]
        plan = MissionPlan(wps, t.line_join_r, t.plan_legs)
        if plans is not None:
            plans[key] = plan
    k = case["k"]
    nxt = tuple(case["nxt"]) if case["nxt"] is not None else None
    leg = plan_leg(
        tuple(case["p0"]), case["course_deg"], tuple(case["prev"]), nxt, case["r_p"], t,
        FINAL_M, case["reach_m"], case["line_scale"], lambda r, h: plan.tail(k, r, h),
    )  # fmt: skip
    segs = leg.segments
    return {
        "length_m": sum(s.length_m for s in segs),
        "psi_deg": segs[-1].course_deg % 360.0 if segs else None,
        "segments": len(segs),
        "holds_line": leg.holds_line,
    }


def flight_cases(missions: list[list[list[float]]]) -> list[dict[str, Any]]:
    """The plan_leg calls of the benchmark's flights, inputs rounded (µm, µdeg)."""
    import gpsnav.guidance.track as track_module
    from benchmarks import track_plan

    cases: list[dict[str, Any]] = []
    original = track_module.plan_leg
    current: list[Any] = []  # the law flying now

    def recording(*args: Any) -> Any:
        p0, course_deg, prev, nxt, r_p, t, _final, reach_m, line_scale, _tail = args
        law = current[0]
        wps = [[w.lat_deg, w.lon_deg] for w in law.waypoints]
        if wps not in missions:
            missions.append(wps)
        cases.append({
            "mission": missions.index(wps), "k": law.index, "track": {},
            "p0": [_r(p0[0]), _r(p0[1])], "course_deg": _r(course_deg),
            "prev": [_r(prev[0]), _r(prev[1])],
            "nxt": None if nxt is None else [_r(nxt[0]), _r(nxt[1])],
            "r_p": _r(r_p, 9), "reach_m": reach_m, "line_scale": _r(line_scale, 9),
        })  # fmt: skip
        assert t == track_module.TrackParams(), "the flights fly the default track params"
        return original(*args)

    class _Law(track_plan._TimedLaw):
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            current[:] = [self]

    track_module.plan_leg = recording
    track_plan._TimedLaw = _Law  # type: ignore[misc]
    try:
        for mission, profile in track_plan.FLIGHTS:
            track_plan.fly(mission, profile)
    finally:
        track_module.plan_leg = original
    return cases


def random_cases(missions: list[list[list[float]]]) -> list[dict[str, Any]]:
    """Seeded random poses on seeded random missions (legs 0.5–12 r, turns up to ±178°), at
    rover and plane radii, some with cut corners."""
    from gpsnav.guidance.geodesy import destination, enu_offset_m

    rng = random.Random(21)
    first = len(missions)
    for _ in range(RANDOM_MISSIONS):
        r = rng.choice((27.0, 61.0))
        course, point, wps = rng.uniform(0.0, 360.0), HOME, [list(HOME)]
        for _ in range(7):
            course = (course + rng.uniform(-178.0, 178.0)) % 360.0
            point = destination(*point, course, rng.uniform(0.5, 12.0) * r)
            wps.append([_r(point[0], 9), _r(point[1], 9)])
        missions.append(wps)
    cases = []
    for _ in range(RANDOM_CASES):
        m = rng.randrange(first, len(missions))
        wps = missions[m]
        k = rng.randrange(1, len(wps))
        r_p = rng.choice((27.0, 61.0)) * rng.uniform(0.9, 1.3)

        def en(p: list[float], k: int = k, wps: list[list[float]] = wps) -> list[float]:
            return [_r(x) for x in enu_offset_m(*wps[k], *p)]

        prev = en(wps[k - 1])
        f, off = rng.uniform(-0.2, 1.0), rng.uniform(-2.0, 2.0) * r_p
        leg_m = math.hypot(*prev) or 1.0
        ue, un = -prev[0] / leg_m, -prev[1] / leg_m  # along the leg
        p0 = [_r(prev[0] + f * leg_m * ue + off * un), _r(prev[1] + f * leg_m * un - off * ue)]
        course_deg = _r(math.degrees(math.atan2(ue, un)) + rng.gauss(0.0, 70.0))
        cases.append({
            "mission": m, "k": k, "track": {"cut_corners": rng.random() < 0.2},
            "p0": p0, "course_deg": course_deg, "prev": prev,
            "nxt": en(wps[k + 1]) if k + 1 < len(wps) else None,
            "r_p": _r(r_p, 9), "reach_m": 3.0, "line_scale": rng.choice((1.0, 1.1)),
        })  # fmt: skip
    return cases


def whole_mission_values() -> list[dict[str, Any]]:
    """V_0 on the grid of the benchmark's long random missions (20 waypoints, seeds 1–3)."""
    from benchmarks import track_plan
    from gpsnav.guidance.geodesy import destination
    from gpsnav.guidance.track import TrackParams
    from gpsnav.guidance.track_mission import MissionPlan

    out = []
    for seed in (1, 2, 3):
        rng = random.Random(seed)
        point, course, wps = HOME, 0.0, []
        for _ in range(20):
            course = (course + rng.uniform(-170.0, 170.0)) % 360.0
            point = destination(*point, course, rng.uniform(0.7, 10.0) * 27.0)
            wps.append(point)
        t = TrackParams()
        r_m, hold_m = (1.0 + t.short_margin) * 27.0, t.line_min_r * (1.0 + t.radius_margin) * 27.0
        plan = MissionPlan(wps, t.line_join_r, horizon=len(wps))
        out.append({"seed": seed, "values": plan.values(0, r_m, hold_m)})
    assert track_plan.MISSION_WAYPOINTS >= 20
    return out


def main(path: str, note: str) -> None:
    missions: list[list[list[float]]] = []
    cases = flight_cases(missions)
    # the flights' missions rounded as recorded (their waypoints are the law's own)
    cases += random_cases(missions)
    for case in cases:
        case.update(plan_case(case, missions))
    Path(path).write_text(
        json.dumps(
            {
                "recorded_from": note,
                "missions": missions,
                "plans": cases,
                "values": whole_mission_values(),
            }
        )
        + "\n"  # fmt: skip
    )
    print(f"{len(cases)} plans on {len(missions)} missions -> {path}", file=sys.stderr)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
