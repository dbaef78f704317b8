"""Shared helpers for the benchmarks: repeats, median and spread, the one-JSON-object result.

Every benchmark measures its subject and its reference in the same run, interleaved repeat
by repeat, and reports the median over the repeats with the spread, since this machine is
shared and noisy. A ratio is computed per repeat (subject / reference of the same repeat)
and then its median taken, so a slow moment of the machine hits both sides of one ratio.
"""

from __future__ import annotations

import json
import os
import statistics
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

QUICK = os.environ.get("GPSNAV_BENCH_QUICK") == "1"
"""Quick mode (``python -m benchmarks --quick``, CI): one short repeat of each benchmark, to
show that it runs and measures something; its figures are not the benchmark's."""

REPEATS = 1 if QUICK else 5
"""Repeats per figure (≥ 5 for the spread; 1 in quick mode)."""


def scaled(full: int | float, quick: int | float) -> Any:
    """``full`` normally, ``quick`` in quick mode: a benchmark's size (fixes, seconds …)."""
    return quick if QUICK else full


class NothingMeasured(RuntimeError):
    """A benchmark whose subject did not do the work measured (gpsnav answered no fix …):
    an error, not a figure (``python -m benchmarks`` exits 1)."""


REPO = Path(__file__).resolve().parents[1]
"""The gpsnav checkout the benchmarks run from."""


def nmea_dir() -> Path:
    """The gpsd regression logs (BSD-2-Clause): ``$GPSNAV_SHARED/nmea`` or ``../shared/nmea``
    beside the checkout when present (57 logs), else the copies in ``tests/data/nmea``."""
    shared = Path(os.environ.get("GPSNAV_SHARED") or REPO.parent / "shared") / "nmea"
    return shared if any(shared.glob("*.log")) else REPO / "tests" / "data" / "nmea"


def python() -> str:
    """The interpreter running the benchmarks (the venv's, so gpsnav and pymavlink import)."""
    return sys.executable


def gpsnav_cmd() -> list[str]:
    """argv prefix of the ``gpsnav`` command: the installed script beside this interpreter."""
    script = Path(sys.executable).with_name("gpsnav")
    return [str(script)] if script.exists() else [python(), "-m", "gpsnav.cli"]


def env() -> dict[str, str]:
    """Environment for child processes: the checkout first on sys.path."""
    e = dict(os.environ)
    e["PYTHONPATH"] = str(REPO) + (os.pathsep + e["PYTHONPATH"] if e.get("PYTHONPATH") else "")
    return e


def stats(samples: Sequence[float]) -> dict[str, float]:
    """Median, min, max and spread (max − min as % of the median) of some repeats."""
    med = statistics.median(samples)
    lo, hi = min(samples), max(samples)
    return {
        "median": _round(med),
        "min": _round(lo),
        "max": _round(hi),
        "spread_pct": round(100.0 * (hi - lo) / med, 1) if med else 0.0,
        "n": len(samples),
    }


def _round(x: float) -> float:
    """Four significant digits: more would be noise on this machine."""
    return float(f"{x:.4g}")


def paired(
    subject: Callable[[], float], reference: Callable[[], float], repeats: int = REPEATS
) -> tuple[list[float], list[float], list[float]]:
    """Run subject and reference alternately ``repeats`` times; their values and ratios."""
    subj: list[float] = []
    ref: list[float] = []
    for i in range(repeats):
        # alternate the order so neither side always runs first (cache, CPU frequency)
        if i % 2:
            r, s = reference(), subject()
        else:
            s, r = subject(), reference()
        subj.append(s)
        ref.append(r)
        print(f"  repeat {i + 1}/{repeats}: {s:.4g} vs reference {r:.4g}", file=sys.stderr)
    return subj, ref, [s / r for s, r in zip(subj, ref, strict=True)]


def result(
    benchmark: str,
    *,
    what: str,
    unit: str,
    value: Sequence[float],
    target: str,
    met: bool,
    reference: dict[str, Any] | None = None,
    ratio: Sequence[float] | None = None,
    **extra: Any,
) -> dict[str, Any]:
    """The benchmark's JSON object: the measured value, the reference, the ratio, the target.

    ``value`` and ``ratio`` are the per-repeat samples; ``reference`` is ``{"what": …,
    "value": samples}`` (its samples are summarised here too).
    """
    out: dict[str, Any] = {"benchmark": benchmark, "what": what, "unit": unit}
    out["value"] = stats(value)
    if reference is not None:
        ref = dict(reference)
        if isinstance(ref.get("value"), list):
            ref["value"] = stats(ref["value"])
        out["reference"] = ref
    if ratio is not None:
        out["ratio"] = stats(ratio)
    out["target"] = target
    out["met"] = bool(met)
    out.update(extra)
    return out


def emit(obj: dict[str, Any]) -> None:
    """Print the benchmark's one JSON object on stdout (progress goes to stderr)."""
    print(json.dumps(obj, ensure_ascii=False), flush=True)
