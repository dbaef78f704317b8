"""The track law moving off: its course filter from a start (gpsnav.guidance.track_filter)
and when it steers below min_speed_mps (FixFilter.start_sure). Pure, no I/O."""

from __future__ import annotations

import math

from gpsnav.guidance.law import GuidanceParams
from gpsnav.guidance.mission import Waypoint
from gpsnav.guidance.track import TrackLaw, TrackParams
from gpsnav.guidance.track_filter import FixFilter

TAU_M2PS = 8.0  # TrackParams.course_tau_m2ps


def test_moving_off_the_course_is_the_speed_squared_weighted_mean() -> None:
    """A vehicle moving off at 0.5 → 1.0 m/s, 5 Hz, straight: its first course (the slowest,
    k / V the noisiest) reads 10°, the rest 0°. The courses weigh V² (their noise is k / V),
    so the filtered course is their V²-weighted mean, 10 · 0.25 / 3.55 = 0.70°; a gain of
    Δt V² / τ alone (0.006–0.025 a fix) kept 9.6° of the first one."""
    f = FixFilter(0.0, TAU_M2PS)
    speeds = [0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    out = None
    for i, v in enumerate(speeds):
        out = f.course(10.0 if i == 0 else 0.0, v, 0.2 * i, 0.0)
    assert out is not None
    expected = 10.0 * 0.25 / sum(v * v for v in speeds)
    assert math.isclose(out, expected, abs_tol=1e-9), out
    assert math.isclose(f.course_weight, sum(v * v for v in speeds))


def test_at_speed_the_gain_is_the_time_constants() -> None:
    """Once Σ V² is past τ / Δt the gain is Δt V² / τ (0.1 at 2 m/s, 5 Hz): a 1° step in the
    GPS course moves the filtered one by 0.1°."""
    f = FixFilter(0.0, TAU_M2PS)
    for i in range(100):
        f.course(0.0, 2.0, 0.2 * i, 0.0)
    out = f.course(1.0, 2.0, 20.0, 0.0)
    assert out is not None and math.isclose(out, 0.2 * 4.0 / TAU_M2PS, abs_tol=1e-9), out


def test_a_gap_or_a_lost_course_restarts_the_weight() -> None:
    """No course (too slow), or a gap over 1 s: the next course starts the mean again."""
    f = FixFilter(0.0, TAU_M2PS)
    for i in range(20):
        f.course(0.0, 2.0, 0.2 * i, 0.0)
    assert f.course(None, 0.3, 4.0, 0.0) is None and f.course_weight == 0.0
    assert f.course(30.0, 0.6, 4.2, 0.0) == 30.0
    assert math.isclose(f.course_weight, 0.36)
    assert f.course(40.0, 1.0, 6.0, 0.0) == 40.0  # 1.8 s later
    assert math.isclose(f.course_weight, 1.0)


def _fixes(speeds: list[float]) -> list[str]:
    """The track law's step statuses for fixes due north at these speeds (m/s), 5 Hz, from
    15.5° N, the only waypoint 100 m ahead."""
    law = TrackLaw([Waypoint(15.5 + 100.0 / 111_195.0, 32.53)], GuidanceParams(min_speed_mps=1.0))
    law.set_vehicle_type(11)
    out, north_m = [], 0.0
    for i, v in enumerate(speeds):
        north_m += 0.2 * v
        step = law.update(15.5 + north_m / 111_195.0, 32.53, 0.0, v, 0.2 * i)
        out.append(step.status)
    return out


def test_moving_off_steered_once_the_course_is_as_sure_as_at_min_speed() -> None:
    """Moving off at 0.5 → 0.9 m/s (min_speed_mps 1): steered from the fix whose Σ V² reaches
    1 m²/s² (0.25 + 0.36 + 0.49), not held neutral until 1 m/s."""
    statuses = _fixes([0.5, 0.6, 0.7, 0.8, 0.9])
    assert statuses[:2] == ["slow", "slow"] and statuses[2] != "slow", statuses


def test_a_vehicle_that_stays_under_min_speed_is_held_after_start_fixes() -> None:
    """A vehicle that never reaches min_speed_mps (0.8 m/s with 1 m/s asked) is steered
    moving off for at most start_fixes fixes, then held neutral ("slow") as before."""
    statuses = _fixes([0.8] * 30)
    n = TrackParams().start_fixes
    assert all(s == "slow" for s in statuses[n:]), statuses
