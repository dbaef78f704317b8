"""Wall time of ``gpsnav --help`` and ``python -c "import gpsnav"`` vs ``python -c pass``.

Each is a fresh subprocess of the same interpreter (the installed ``gpsnav`` script for the
first), run REPEATS times interleaved; the reference is the interpreter's own start-up. The
heaviest imports of ``gpsnav --help`` (``python -X importtime``, cumulative) are listed so a
slow start names its cause. Target: ``gpsnav --help`` ≤ 3 × ``python -c pass``.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

from benchmarks._stats import REPEATS, emit, env, gpsnav_cmd, python, result, scaled, stats

TARGET_RATIO = 3.0
"""``gpsnav --help`` within this many times the interpreter's own start-up."""
REPEATS_STARTUP = scaled(max(REPEATS, 10), 2)
"""Start-ups are short: 10 repeats cost about a second."""
HEAVIEST = 6


def wall_s(argv: list[str]) -> float:
    """Wall time (s) of one run of argv to its exit; its output is discarded."""
    t0 = time.perf_counter()
    subprocess.run(
        argv, env=env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True
    )
    return time.perf_counter() - t0


def heaviest_imports(argv: list[str]) -> list[dict[str, object]]:
    """The HEAVIEST top-level imports by cumulative time (ms) under ``-X importtime``."""
    out = subprocess.run(
        [python(), "-X", "importtime", *argv], env=env(), capture_output=True, text=True
    )
    rows: list[tuple[int, str]] = []
    for line in out.stderr.splitlines():
        if not line.startswith("import time:") or "|" not in line:
            continue
        _, cumulative, name = line.split("|")
        if cumulative.strip().isdigit() and not name.startswith("  "):  # top level only
            rows.append((int(cumulative), name.strip()))
    rows.sort(reverse=True)
    return [{"module": n, "cumulative_ms": round(us / 1000, 1)} for us, n in rows[:HEAVIEST]]


def run(repeats: int = REPEATS_STARTUP) -> dict[str, object]:
    """Measure and return the JSON object."""
    commands = {
        "gpsnav --help": [*gpsnav_cmd(), "--help"],
        "import gpsnav": [python(), "-c", "import gpsnav"],
        "python -c pass": [python(), "-c", "pass"],
    }
    times: dict[str, list[float]] = {name: [] for name in commands}
    for argv in commands.values():
        wall_s(argv)  # warm the file cache
    for i in range(repeats):
        for name, argv in commands.items():
            times[name].append(wall_s(argv))
        print(
            f"  repeat {i + 1}/{repeats}: "
            + ", ".join(f"{n} {t[-1]:.3f} s" for n, t in times.items()),
            file=sys.stderr,
        )
    helps, imports, bare = times["gpsnav --help"], times["import gpsnav"], times["python -c pass"]
    return result(
        "startup",
        what="wall time of `gpsnav --help` (subprocess)",
        unit="s",
        value=helps,
        reference={"what": "python -c pass", "value": bare},
        ratio=[h / b for h, b in zip(helps, bare, strict=True)],
        target=f"≤ {TARGET_RATIO:g}× python -c pass",
        met=statistics.median([h / b for h, b in zip(helps, bare, strict=True)]) <= TARGET_RATIO,
        import_gpsnav={
            "what": 'python -c "import gpsnav"',
            "value": stats(imports),
            "ratio": stats([m / b for m, b in zip(imports, bare, strict=True)]),
        },
        heaviest_imports_of_help=heaviest_imports(["-m", "gpsnav.cli", "--help"]),
    )


if __name__ == "__main__":
    emit(run())
