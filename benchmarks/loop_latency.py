"""Fix → override latency of ``gpsnav run`` over UDP at 50 Hz vs a bare pymavlink echo.

This process plays the autopilot (plain pymavlink on a UDP socket, ``_autopilot``): it sends
HEARTBEAT and a GPS_RAW_INT every 20 ms to ``gpsnav run`` in another process and times each
fix from just before its ``sendto`` to the arrival of the RC_CHANNELS_OVERRIDE that answers
it. The reference is a bare echo process (decode GPS_RAW_INT, encode RC_CHANNELS_OVERRIDE,
send) on the same path, fed in the same run; beside it the same echo on an asyncio event
loop with a service's timers (``_autopilot.asyncio_echo``): the floor of any asyncio
navigator, so the table shows what the loop costs and what gpsnav's own work does. Each
process's fix goes out a third of a period after the last one's, so they never overlap.
Timing starts once each has answered a first fix; the mission's waypoint is 44 km away, so
gpsnav steers all along. A fix not answered by the next one's slot (6.7 ms) counts as that
(and is counted). The FIXES are cut in REPEATS blocks for the spread.
Beside the latencies, the CPU time (user + system, /proc) each process used per fix while
the fixes were sent: a figure the machine's load changes less than the latencies, and what
the gap to the echo is made of (decode, the navigator, the timers, the send).
Target: p99 ≤ 0.7 ms and p50 ≤ 1.1× the echo's p50.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

from benchmarks._autopilot import FakeAutopilot, far_mission, start_echo, start_gpsnav, stop
from benchmarks._stats import REPEATS, NothingMeasured, emit, result, scaled

RATE_HZ = 50.0
FIXES = scaled(5000, 250)
SIDES = ("gpsnav", "echo", "asyncio-echo")
"""The processes fed fixes in turn: gpsnav, then the two references."""
ANSWER_TIMEOUT_S = 1.0 / (RATE_HZ * len(SIDES))
"""A fix not answered by the time the next process's fix is due counts as this (s)."""
TARGET_P99_MS = 0.7
TARGET_P50_RATIO = 1.1
"""gpsnav's p50 within this many times the bare echo's p50 (pooled over every fix)."""


def percentile(values: list[float], q: float) -> float:
    """The q-th percentile (0..100) by nearest rank of a list of numbers."""
    s = sorted(values)
    return s[min(len(s) - 1, max(0, round(q / 100.0 * len(s) + 0.5) - 1))]


def summary_ms(latencies_s: list[float]) -> dict[str, float]:
    """p50, p99 and max (ms) of latencies (s)."""
    return {
        "p50": round(1e3 * percentile(latencies_s, 50), 4),
        "p99": round(1e3 * percentile(latencies_s, 99), 4),
        "max": round(1e3 * max(latencies_s), 4),
    }


def cpu_s(pid: int) -> float | None:
    """CPU time (s, user + system) process ``pid`` has used so far; None without /proc."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def cpu_per_fix_us(before: float | None, after: float | None, fixes: int) -> float | None:
    """CPU µs per fix between two ``cpu_s`` readings (None when either is unknown)."""
    if before is None or after is None:
        return None
    return round((after - before) / fixes * 1e6, 1)


def measure(sides: list[FakeAutopilot], fixes: int) -> tuple[list[list[float]], list[int]]:
    """Send ``fixes`` fixes at RATE_HZ to each side in turn; latencies (s) and misses per side."""
    period = 1.0 / RATE_HZ
    latencies: list[list[float]] = [[] for _ in sides]
    missed = [0] * len(sides)
    t0 = time.perf_counter()
    for k in range(fixes):
        for i, ap in enumerate(sides):
            slot = t0 + k * period + i * period / len(sides)
            while ap.wait_override(slot) is not None:  # an unasked override: not an answer
                pass
            ap.heartbeat_if_due(slot)
            sent = time.perf_counter()
            ap.send_gps(slot - t0 + 100.0)
            arrival = ap.wait_override(sent + ANSWER_TIMEOUT_S)
            if arrival is None:
                missed[i] += 1
                latencies[i].append(ANSWER_TIMEOUT_S)
            else:
                latencies[i].append(arrival - sent)
        if (k + 1) % 1000 == 0:
            p99s = ", ".join(f"{1e3 * percentile(lat[-1000:], 99):.3f}" for lat in latencies)
            print(
                f"  {k + 1}/{fixes} fixes, last 1000 p99 ms (gpsnav, echo): {p99s}", file=sys.stderr
            )
    return latencies, missed


def run(fixes: int = FIXES, repeats: int = REPEATS) -> dict[str, object]:
    """Measure and return the JSON object."""
    aps = [FakeAutopilot() for _ in SIDES]
    nav = aps[0]
    with tempfile.TemporaryDirectory() as tmp:
        gpsnav = start_gpsnav(nav.port, far_mission(Path(tmp)))
        echoes = zip(aps[1:], SIDES[1:], strict=True)
        procs = [gpsnav, *(start_echo(ap.port, kind) for ap, kind in echoes)]
        try:
            for ap in aps:
                ap.connect()
            print(f"loop_latency: {fixes} fixes at {RATE_HZ:g} Hz to each", file=sys.stderr)
            cpu0 = [cpu_s(p.pid) for p in procs]
            lats, misses = measure(aps, fixes)
            cpu1 = [cpu_s(p.pid) for p in procs]
            steer = nav.last_override
        finally:
            code = stop(gpsnav)
            for p in procs[1:]:
                stop(p)
            for ap in aps:
                ap.close()
    if max(misses) > fixes // 10:
        raise NothingMeasured(
            f"unanswered fixes of {fixes}: {dict(zip(SIDES, misses, strict=True))} "
            f"(gpsnav exit status {code})"
        )
    (lat_nav, lat_ref, lat_loop), (miss_nav, miss_ref, miss_loop) = lats, misses
    block = fixes // repeats
    blocks = [slice(b * block, (b + 1) * block) for b in range(repeats)]
    p99_nav = [1e3 * percentile(lat_nav[s], 99) for s in blocks]
    p99_ref = [1e3 * percentile(lat_ref[s], 99) for s in blocks]
    pooled_nav, pooled_ref, pooled_loop = (
        summary_ms(lat_nav),
        summary_ms(lat_ref),
        summary_ms(lat_loop),
    )
    ratio = pooled_nav["p99"] / pooled_ref["p99"]
    p50_ratio = pooled_nav["p50"] / pooled_ref["p50"]
    return result(
        "loop_latency",
        what=f"GPS_RAW_INT → RC_CHANNELS_OVERRIDE through gpsnav run, UDP, {RATE_HZ:g} Hz, "
        f"p99 of {block} fixes per repeat",
        unit="ms p99",
        value=p99_nav,
        reference={"what": "bare pymavlink echo process, same path, same run", "value": p99_ref},
        ratio=[a / b for a, b in zip(p99_nav, p99_ref, strict=True)],
        target=f"p99 ≤ {TARGET_P99_MS:g} ms and p50 ≤ {TARGET_P50_RATIO:g}× the echo's",
        met=pooled_nav["p99"] <= TARGET_P99_MS and p50_ratio <= TARGET_P50_RATIO,
        pooled={
            "fixes": fixes,
            "gpsnav_ms": pooled_nav,
            "echo_ms": pooled_ref,
            "p99_ratio": round(ratio, 3),
            "p50_ratio": round(p50_ratio, 3),
            "asyncio_echo_ms": pooled_loop,
            "asyncio_echo_p50_ratio": round(pooled_loop["p50"] / pooled_ref["p50"], 3),
            "unanswered": {"gpsnav": miss_nav, "echo": miss_ref, "asyncio_echo": miss_loop},
        },
        cpu_per_fix_us={
            "what": "CPU time (user + system) of each process per fix while the fixes were "
            "sent (gpsnav: its timers and heartbeat included)",
            "gpsnav": cpu_per_fix_us(cpu0[0], cpu1[0], fixes),
            "echo": cpu_per_fix_us(cpu0[1], cpu1[1], fixes),
            "asyncio_echo": cpu_per_fix_us(cpu0[2], cpu1[2], fixes),
        },
        gpsnav_exit_code=code,
        last_steer_us=getattr(steer, "chan1_raw", None),
    )


if __name__ == "__main__":
    emit(run())
