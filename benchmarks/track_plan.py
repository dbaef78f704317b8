"""ms per path the track law plans (``TrackLaw._make_plan``), on quality missions in closed loop.

The law flies benchmarks.quality's square, zigzag, U-turn and "inside" missions with the fake
vehicle's rover and plane models (seeded GPS noise, 5 Hz fixes, in process, no link); each
plan it makes is timed. A plan runs inside one fix's update, so its worst time is how long
the old command stands (a Raspberry Pi is ~10× slower than a desktop core; at SITL speedup
20 each 50 ms is a second of vehicle time). Reference: the median update of a fix without a
plan. Target: the worst plan ≤ 10 ms here. The worst plan is the first of a run of short
legs (the zigzag): the whole-mission values of every leg ahead, to the horizon's end or
the second held leg (gpsnav.guidance.track_mission, "Cost"). The JSON's
``worst_plan_mission_dubins`` counts that part's Dubins lengths, each element of a batch
(gpsnav.guidance.dubins_batch) one: no load changes it.

Also the whole-mission plan (gpsnav.guidance.track_mission) of a long mission: the arrival
courses of every waypoint of a seeded random mission of MISSION_WAYPOINTS waypoints (legs
0.7–10 turn radii, turns up to ±170°) chosen together in one dynamic programme over the
whole mission (the law itself plans ``plan_legs`` legs ahead, so this bounds its cost), and
the per-fix cost while following (the median update of a fix without a plan, above).
"""

from __future__ import annotations

import random
import statistics
import sys
import time
from typing import Any

from benchmarks._stats import REPEATS, emit, result, scaled
from benchmarks.quality import MISSIONS, turn_radius_m
from fake_vehicle.model import PROFILES, VehicleModel
from gpsnav.guidance.geodesy import destination
from gpsnav.guidance.law import GuidanceParams
from gpsnav.guidance.mission import Waypoint
from gpsnav.guidance.track import TrackLaw, TrackParams
from gpsnav.guidance.track_follow import Path
from gpsnav.guidance.track_mission import MissionPlan
from gpsnav.pwm.duty import NEUTRAL_BYTE
from gpsnav.pwm.servo import ServoChannel

FLIGHTS = tuple((m, p) for m in ("square", "zigzag", "uturn", "inside") for p in ("rover", "plane"))
TARGET_MS = 10.0
FIX_DT_S = 0.2
MISSION_WAYPOINTS = scaled(100, 20)
"""Waypoints of the long mission planned whole."""


class _TimedLaw(TrackLaw):
    """The track law, timing each plan and each fix's update (ms)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.plan_ms: list[float] = []
        self.plan_lengths: list[int] = []
        """Dubins lengths the whole-mission plan computed in each plan (each element of its
        batches; load-independent)."""

    def _make_plan(self, lat: float, lon: float, course_deg: float) -> Path:
        before = self._mission.evaluations if self._mission is not None else 0
        t0 = time.perf_counter()
        plan = super()._make_plan(lat, lon, course_deg)
        self.plan_ms.append(1e3 * (time.perf_counter() - t0))
        after = self._mission.evaluations if self._mission is not None else 0
        self.plan_lengths.append(after - before)
        return plan


def fly(mission: str, profile: str) -> tuple[list[float], list[float], int]:
    """One closed-loop flight: (ms of each plan, ms of each fix's update without a plan,
    the most Dubins lengths one plan's whole-mission part computed)."""
    start, wps = MISSIONS[mission].build(turn_radius_m(profile))
    prof = PROFILES[profile]
    model = VehicleModel(prof, start[0], start[1], heading_deg=start[2], seed=1)
    law = _TimedLaw([Waypoint(*w) for w in wps], GuidanceParams(), start=Waypoint(*start[:2]))
    law.set_vehicle_type(prof.mav_type)
    servo = ServoChannel()
    throttle_us = model.throttle_us_for_speed(prof.cruise_speed_mps)
    steer_us, t, fix_ms = servo.trim_us, 0.0, []
    while not law.done and t < 600.0:
        for _ in range(10):
            model.advance(FIX_DT_S / 10, steer_us, throttle_us)
        t += FIX_DT_S
        g = model.gps_fix()
        plans = len(law.plan_ms)
        t0 = time.perf_counter()
        step = law.update(g.lat_deg, g.lon_deg, g.course_deg, g.speed_mps, t)
        if len(law.plan_ms) == plans:
            fix_ms.append(1e3 * (time.perf_counter() - t0))
        duty = step.duty if step.status in ("steer", "dead-band") else NEUTRAL_BYTE
        steer_us = servo.byte_to_us(duty)
    return law.plan_ms, fix_ms, max(law.plan_lengths, default=0)


def plan_whole_mission_ms(count: int, radius_m: float = 27.0, seed: int = 1) -> float:
    """ms to choose the arrival course at every waypoint of a seeded random mission of
    ``count`` waypoints together (one programme over the whole mission)."""
    rng = random.Random(seed)
    point, course, wps = (15.5, 32.53), 0.0, []
    for _ in range(count):
        course = (course + rng.uniform(-170.0, 170.0)) % 360.0
        point = destination(*point, course, rng.uniform(0.7, 10.0) * radius_m)
        wps.append(point)
    t = TrackParams()
    plan = MissionPlan(wps, t.line_join_r, horizon=count)
    hold_m = t.line_min_r * (1.0 + t.radius_margin) * radius_m
    t0 = time.perf_counter()
    plan.values(0, (1.0 + t.short_margin) * radius_m, hold_m)
    return 1e3 * (time.perf_counter() - t0)


def run(repeats: int = REPEATS) -> dict[str, object]:
    """Measure and return the JSON object."""
    worst, median, fix = [], [], []
    whole = [plan_whole_mission_ms(MISSION_WAYPOINTS, seed=i + 1) for i in range(repeats)]
    count = lengths = 0
    for i in range(repeats):
        plans: list[float] = []
        fixes: list[float] = []
        for mission, profile in FLIGHTS:
            p, f, n = fly(mission, profile)
            plans += p
            fixes += f
            lengths = max(lengths, n)
        count = len(plans)
        worst.append(max(plans))
        median.append(statistics.median(plans))
        fix.append(statistics.median(fixes))
        print(f"  repeat {i + 1}/{repeats}: {count} plans, worst {worst[-1]:.1f} ms, "
              f"median {median[-1]:.1f} ms", file=sys.stderr)  # fmt: skip
    return result(
        "track_plan",
        what="worst ms per track-law plan (rover + plane: square, zigzag, U-turn, inside)",
        unit="ms",
        value=worst,
        reference={"what": "median ms of a fix's update without a plan", "value": fix},
        target=f"≤ {TARGET_MS:g} ms",
        met=statistics.median(worst) <= TARGET_MS,
        median_plan_ms=statistics.median(median),
        worst_plan_mission_dubins=lengths,
        whole_mission_plan_ms=statistics.median(whole),
        whole_mission_waypoints=MISSION_WAYPOINTS,
        plans=count,
        python=sys.version.split()[0],
    )


if __name__ == "__main__":
    emit(run())
