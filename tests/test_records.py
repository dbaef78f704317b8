"""Run records in fixed memory: the latency histogram and the running track numbers."""

from __future__ import annotations

import math
import random

import pytest

from gpsnav.guidance.geodesy import destination
from gpsnav.service.records import LATENCY_BIN_S, LATENCY_BINS, LatencyHistogram, RunRecord


def test_latency_quantiles_within_one_bin_of_exact() -> None:
    rng = random.Random(7)
    values = [rng.lognormvariate(math.log(3e-4), 0.6) for _ in range(20_000)]
    h = LatencyHistogram()
    for v in values:
        h.add(v)
    exact = sorted(values)
    for q in (0.5, 0.9, 0.99):
        nearest = exact[max(1, math.ceil(q * len(exact))) - 1]
        assert 0.0 <= h.quantile_s(q) - nearest <= LATENCY_BIN_S
    assert h.max_s == exact[-1]
    assert len(h.counts) == LATENCY_BINS  # fixed memory, however many fixes
    h.add(5.0)  # slower than the last bin: counted there, max exact
    assert h.max_s == 5.0 and h.quantile_s(1.0) == 5.0


def test_empty_histogram() -> None:
    assert math.isnan(LatencyHistogram().quantile_s(0.5))


def test_run_record_path_and_cross_track_without_keeping_the_track() -> None:
    rec = RunRecord()
    start = (15.5, 32.53)
    goal = destination(*start, 0.0, 1000.0)
    leg = (start[0], start[1], goal[0], goal[1])
    for i in range(11):  # a straight line 10 m east of a northbound leg
        lat, lon = destination(*destination(*start, 0.0, 100.0 * i), 90.0, 10.0)
        rec.position(float(i), lat, lon, leg)
    s = rec.summary([], 1, 1000.0)
    assert s["path_length_m"] == pytest.approx(1000.0, rel=1e-4)
    assert s["xtrack_rms_m"] == pytest.approx(10.0, rel=1e-3)
    assert s["xtrack_max_m"] == pytest.approx(10.0, rel=1e-3)
    assert rec.track == [] and rec.commands == []
    for duty in (120, 127, 130, 125, 127, 127, 140):
        rec.command(0.0, duty)
    assert rec.steering_reversals == 3  # right → left → right → left; neutral is no side


def test_a_position_at_zero_zero_is_no_position() -> None:
    # ArduPilot SITL's Rover sends GLOBAL_POSITION_INT at 0, 0 for its first ~7 s (measured):
    # counted, one such position made a summary's path 3967 km
    rec = RunRecord()
    rec.position(0.0, 0.0, 0.0, None)
    rec.position(1.0, 15.5, 32.53, None)
    rec.position(2.0, *destination(15.5, 32.53, 0.0, 5.0), None)
    assert rec.summary([], 1, 5.0)["path_length_m"] == pytest.approx(5.0, rel=1e-6)
