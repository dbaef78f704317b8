"""Simulated seconds per wall second of ``gpsnav sim`` on the bundled mission (lock-step).

Runs ``gpsnav sim --json OUT`` (rover, seed 1, MAVLink GPS) and reads ``sim_time_s /
wall_time_s`` from its summary: the service's run from connect to release, the vehicle
stepping its physics and answering every fix (the vehicle's process is started before
gpsnav imports its service, so its start-up runs beside gpsnav's; what of it is not done
by the time the service connects is in ``wall_time_s``). The whole command's wall time (both
interpreters' start-up included) is reported beside it, the summary's own speedup from the
first fix to the end, and the CPU time both processes used per fix (the whole command: a
lock-step run is one round trip per fix, the two processes taking turns, so on a loaded
machine the wall time is this CPU time plus the waits for a core). No reference: the
figure is the simulator's own. Target: ≥ 500× real time.
"""

from __future__ import annotations

import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from benchmarks._stats import REPEATS, emit, env, gpsnav_cmd, result, stats

TARGET_SPEEDUP = 500.0
RUN_TIMEOUT_S = 120.0


def _children_cpu_s() -> float:
    """CPU time (s, user + system) of every child process waited for so far (with theirs)."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def sim_once(out: Path) -> tuple[dict[str, Any], float, float]:
    """One ``gpsnav sim`` run: its JSON summary, the command's wall time (s) and the CPU
    time (s) of the command and its vehicle."""
    argv = [*gpsnav_cmd(), "sim", "--json", str(out), "-q"]
    cpu0, t0 = _children_cpu_s(), time.perf_counter()
    proc = subprocess.run(argv, env=env(), capture_output=True, text=True, timeout=RUN_TIMEOUT_S)
    wall_s = time.perf_counter() - t0
    cpu_s = _children_cpu_s() - cpu0
    if proc.returncode != 0 or not out.exists():
        raise RuntimeError(f"gpsnav sim failed ({proc.returncode}): {proc.stderr[-2000:]}")
    summary: dict[str, Any] = json.loads(out.read_text(encoding="utf-8"))
    return summary, wall_s, cpu_s


def run(repeats: int = REPEATS) -> dict[str, object]:
    """Measure and return the JSON object."""
    speedups: list[float] = []
    command_speedups: list[float] = []
    cpu_per_fix_us: list[float] = []
    steady: list[float] = []
    last: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats):
            last, wall_s, cpu_s = sim_once(Path(tmp) / f"sim{i}.json")
            speedups.append(last["sim_time_s"] / last["wall_time_s"])
            command_speedups.append(last["sim_time_s"] / wall_s)
            cpu_per_fix_us.append(cpu_s / max(1, last["fixes"]) * 1e6)
            if last.get("speedup"):
                steady.append(last["speedup"])
            print(
                f"  repeat {i + 1}/{repeats}: {last['sim_time_s']:.1f} sim s in "
                f"{last['wall_time_s']:.3f} wall s = {speedups[-1]:.0f}x "
                f"(whole command {wall_s:.2f} s)",
                file=sys.stderr,
            )
    return result(
        "sim_speed",
        what="gpsnav sim on the bundled mission (rover, lock-step): sim_time_s / wall_time_s",
        unit="× real time",
        value=speedups,
        target=f"≥ {TARGET_SPEEDUP:g}× real time",
        met=statistics.median(speedups) >= TARGET_SPEEDUP,
        whole_command={
            "what": "sim_time_s / wall time of the whole gpsnav sim command (start-ups included)",
            "value": stats(command_speedups),
        },
        first_fix_to_end={
            "what": "the summary's speedup: simulated / wall seconds from the first fix to the "
            "end, without the connection and configuration that wall_time_s holds",
            "value": stats(steady) if steady else None,
        },
        cpu_per_fix_us={
            "what": "CPU time (user + system) of gpsnav sim and its vehicle per fix, the whole "
            "command (start-ups included)",
            "value": stats(cpu_per_fix_us),
        },
        sim_time_s=last.get("sim_time_s"),
        fixes=last.get("fixes"),
        overrides_sent=last.get("overrides_sent"),
        all_reached=last.get("all_reached"),
    )


if __name__ == "__main__":
    emit(run())
