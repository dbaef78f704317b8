"""Peak RSS of ``gpsnav run`` over one simulated hour of 10 Hz GPS, and its growth.

This process plays the autopilot (``_autopilot``, plain pymavlink over UDP): it sends one
hour's worth of GPS_RAW_INT at 10 Hz of vehicle time (``time_usec`` advancing 100 ms a fix),
each as soon as gpsnav has answered the previous one, with a heartbeat every wall second.
RSS and peak RSS are read from ``/proc/PID/status`` (VmRSS, VmHWM) every simulated
SAMPLE_EVERY_S; growth is the RSS at the end minus the RSS after the first simulated
WARM_S (imports and first allocations done). No reference: the figures are absolute.
Target: peak ≤ 80 MB and no growth (≤ GROWTH_LIMIT_MB over the hour).
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from benchmarks._autopilot import FakeAutopilot, far_mission, start_gpsnav, stop
from benchmarks._stats import REPEATS, NothingMeasured, emit, result, scaled, stats

FIX_RATE_HZ = 10.0
SIM_S = scaled(3600.0, 120.0)
WARM_S = scaled(60.0, 20.0)
SAMPLE_EVERY_S = scaled(360.0, 20.0)
ANSWER_TIMEOUT_S = 1.0
TARGET_PEAK_MB = 80.0
GROWTH_LIMIT_MB = 1.0
""""No growth": under 1 MB more after the hour than after the first minute (RSS noise)."""


def status_mb(pid: int) -> dict[str, float]:
    """VmRSS and VmHWM (MB) of a process, from /proc/PID/status."""
    out: dict[str, float] = {}
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        key, _, value = line.partition(":")
        if key in ("VmRSS", "VmHWM"):
            out[key] = int(value.split()[0]) / 1024.0  # kB → MB
    return out


@dataclass
class HourRun:
    """One run: peak and RSS (MB), the RSS samples (simulated s, MB) and the counts."""

    peak_mb: float
    start_mb: float
    end_mb: float
    bytes_per_fix: float
    """Steady growth: least-squares slope of RSS over the samples, per fix (bytes)."""
    samples: list[tuple[int, float]]
    fixes: int
    unanswered: int
    wall_s: float
    exit_code: int

    @property
    def growth_mb(self) -> float:
        """RSS at the end minus RSS after the warm-up (MB)."""
        return self.end_mb - self.start_mb


def one_hour(sim_s: float = SIM_S) -> HourRun:
    """Drive one gpsnav run through ``sim_s`` of 10 Hz fixes; its RSS figures."""
    ap = FakeAutopilot()
    with tempfile.TemporaryDirectory() as tmp:
        proc = start_gpsnav(ap.port, far_mission(Path(tmp)))
        try:
            ap.connect()
            fixes = round(sim_s * FIX_RATE_HZ)
            every = round(SAMPLE_EVERY_S * FIX_RATE_HZ)
            warm = round(WARM_S * FIX_RATE_HZ)
            samples: list[tuple[float, float]] = []  # (simulated s, VmRSS MB)
            missed = 0
            t0 = time.perf_counter()
            for k in range(1, fixes + 1):
                now = time.perf_counter()
                ap.heartbeat_if_due(now)
                ap.send_gps(100.0 + k / FIX_RATE_HZ)
                if ap.wait_override(now + ANSWER_TIMEOUT_S) is None:
                    missed += 1
                    if missed > fixes // 10:  # gpsnav is not steering: nothing to measure
                        raise NothingMeasured(f"gpsnav left {missed} of {k} fixes unanswered")
                if k == warm or k % every == 0:
                    samples.append((k / FIX_RATE_HZ, status_mb(proc.pid)["VmRSS"]))
            wall_s = time.perf_counter() - t0
            final = status_mb(proc.pid)
        finally:
            code = stop(proc)
            ap.close()
    # least-squares slope of RSS over simulated time after the warm-up: the steady growth
    slope_mb_s = statistics.linear_regression([t for t, _ in samples], [mb for _, mb in samples])[0]
    return HourRun(
        peak_mb=round(final["VmHWM"], 2),
        start_mb=round(samples[0][1], 2),
        end_mb=round(final["VmRSS"], 2),
        bytes_per_fix=round(slope_mb_s * 2**20 / FIX_RATE_HZ, 1),
        samples=[(round(t), round(mb, 2)) for t, mb in samples],
        fixes=fixes,
        unanswered=missed,
        wall_s=round(wall_s, 2),
        exit_code=code,
    )


def run(repeats: int = REPEATS) -> dict[str, object]:
    """Measure and return the JSON object."""
    runs: list[HourRun] = []
    for i in range(repeats):
        r = one_hour()
        runs.append(r)
        print(
            f"  repeat {i + 1}/{repeats}: peak {r.peak_mb:.1f} MB, RSS {r.start_mb:.1f} → "
            f"{r.end_mb:.1f} MB, {r.fixes} fixes in {r.wall_s} s wall",
            file=sys.stderr,
        )
    peaks = [r.peak_mb for r in runs]
    growths = [r.growth_mb for r in runs]
    return result(
        "memory",
        what="peak RSS (VmHWM) of gpsnav run over one simulated hour of 10 Hz GPS_RAW_INT",
        unit="MB",
        value=peaks,
        target=f"≤ {TARGET_PEAK_MB:g} MB peak, no growth (≤ {GROWTH_LIMIT_MB:g} MB over the hour)",
        met=statistics.median(peaks) <= TARGET_PEAK_MB
        and statistics.median(growths) <= GROWTH_LIMIT_MB,
        growth_mb=stats(growths),
        growth_what=f"VmRSS after the hour minus VmRSS after the first {WARM_S:g} simulated s",
        bytes_per_fix=stats([r.bytes_per_fix for r in runs]),
        rss_samples_last_run=runs[-1].samples,
        fixes_per_run=runs[-1].fixes,
        unanswered=[r.unanswered for r in runs],
        wall_s=[r.wall_s for r in runs],
        exit_codes=[r.exit_code for r in runs],
    )


if __name__ == "__main__":
    emit(run())
