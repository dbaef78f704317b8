"""The track law's plans are the ones the scalar branch and bound made (main 6732813,
recorded by tools/record_track_plans.py in tests/data/track_plans_main.json): every plan of
benchmarks.track_plan's closed-loop flights and 240 seeded random plans on random missions,
planned again from their recorded inputs, arrive on the same course ψ_k within 1e-6° with a
path as long within 1e-6 m (numpy's trigonometry and math's differ in the last ulp, and
nothing more); the whole-mission values V_0 of the benchmark's long missions within 1e-6 m."""

from __future__ import annotations

import json
import random
import sys
from pathlib import Path

import pytest

from gpsnav.guidance.geodesy import destination, wrap180
from gpsnav.guidance.track import TrackParams
from gpsnav.guidance.track_mission import MissionPlan

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
from record_track_plans import plan_case  # noqa: E402 - the recorder's own replay

RECORDED = json.loads(
    (Path(__file__).parent / "data" / "track_plans_main.json").read_text(encoding="utf-8")
)
TOL = 1e-6
HOME = (15.5, 32.53)
"""Where the benchmark's long missions start (benchmarks.track_plan.plan_whole_mission_ms)."""


@pytest.mark.timeout(300)
def test_the_plans_are_the_scalar_plans() -> None:
    plans: dict[tuple[int, str], MissionPlan] = {}
    cases = RECORDED["plans"]
    assert len(cases) >= 400
    off = []
    for i, case in enumerate(cases):
        got = plan_case(case, RECORDED["missions"], plans)
        d_psi = 0.0 if case["psi_deg"] is None else abs(wrap180(got["psi_deg"] - case["psi_deg"]))
        same = (got["segments"], got["holds_line"]) == (case["segments"], case["holds_line"])
        if abs(got["length_m"] - case["length_m"]) > TOL or d_psi > TOL or not same:
            off.append((i, got, {k: case[k] for k in got}))
    assert not off, off[:5]


def test_the_whole_mission_values_are_the_scalar_values() -> None:
    t = TrackParams()
    for recorded in RECORDED["values"]:
        rng = random.Random(recorded["seed"])
        point, course, wps = HOME, 0.0, []
        for _ in range(20):
            course = (course + rng.uniform(-170.0, 170.0)) % 360.0
            point = destination(*point, course, rng.uniform(0.7, 10.0) * 27.0)
            wps.append(point)
        r_m, hold_m = (1.0 + t.short_margin) * 27.0, t.line_min_r * (1.0 + t.radius_margin) * 27.0
        values = MissionPlan(wps, t.line_join_r, horizon=len(wps)).values(0, r_m, hold_m)
        assert max(abs(a - b) for a, b in zip(values, recorded["values"], strict=True)) < TOL
