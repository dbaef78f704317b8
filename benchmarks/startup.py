"""Wall time of ``gpsnav --help`` and ``python -c "import gpsnav"`` vs ``python -c pass``.

Each is a fresh subprocess of the same interpreter (the installed ``gpsnav`` script for the
first), run REPEATS times interleaved; the reference is the interpreter's own start-up. The
heaviest imports of ``gpsnav --help`` (``python -X importtime``, cumulative) are listed so a
slow start names its cause. Target: ``gpsnav --help`` ≤ 3 × ``python -c pass``.

Bytecode: every command runs with Python's bytecode cache on, in a private directory
(``PYTHONPYCACHEPREFIX``, so nothing is written into the checkout), warmed by the first run,
as an installed gpsnav starts (pip compiles it; an editable install caches on first run).
An environment with ``PYTHONDONTWRITEBYTECODE`` set would otherwise compile gpsnav's
modules from source at every start while the interpreter's own come precompiled; that
figure is reported beside it (``without_bytecode_cache``).
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time

from benchmarks._stats import REPEATS, emit, env, gpsnav_cmd, python, result, scaled, stats

TARGET_RATIO = 3.0
"""``gpsnav --help`` within this many times the interpreter's own start-up."""
REPEATS_STARTUP = scaled(max(REPEATS, 10), 2)
"""Start-ups are short: 10 repeats cost about a second."""
HEAVIEST = 6


def cached_env(cache_dir: str) -> dict[str, str]:
    """``env()`` with the bytecode cache on, in ``cache_dir`` (module doc)."""
    e = env()
    e.pop("PYTHONDONTWRITEBYTECODE", None)
    e["PYTHONPYCACHEPREFIX"] = cache_dir
    return e


def uncached_env() -> dict[str, str]:
    """``env()`` with no bytecode written or read from a cache of ours: every start compiles
    the modules that have no bytecode beside them (gpsnav's, in a checkout)."""
    e = env()
    e["PYTHONDONTWRITEBYTECODE"] = "1"
    e.pop("PYTHONPYCACHEPREFIX", None)
    return e


def wall_s(argv: list[str], child_env: dict[str, str]) -> float:
    """Wall time (s) of one run of argv to its exit; its output is discarded."""
    t0 = time.perf_counter()
    subprocess.run(
        argv, env=child_env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True
    )
    return time.perf_counter() - t0


def heaviest_imports(argv: list[str], child_env: dict[str, str]) -> list[dict[str, object]]:
    """The HEAVIEST top-level imports by cumulative time (ms) under ``-X importtime``."""
    out = subprocess.run(
        [python(), "-X", "importtime", *argv], env=child_env, capture_output=True, text=True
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
    with tempfile.TemporaryDirectory(prefix="gpsnav-pycache-") as cache_dir:
        return _run(repeats, cached_env(cache_dir))


def _run(repeats: int, cached: dict[str, str]) -> dict[str, object]:
    help_argv = [*gpsnav_cmd(), "--help"]
    commands = {
        "gpsnav --help": (help_argv, cached),
        "import gpsnav": ([python(), "-c", "import gpsnav"], cached),
        "python -c pass": ([python(), "-c", "pass"], cached),
        "gpsnav --help, no bytecode cache": (help_argv, uncached_env()),
        "python -c pass, no bytecode cache": ([python(), "-c", "pass"], uncached_env()),
    }
    times: dict[str, list[float]] = {name: [] for name in commands}
    for argv, child_env in commands.values():
        wall_s(argv, child_env)  # warm the file cache and the bytecode cache
    for i in range(repeats):
        for name, (argv, child_env) in commands.items():
            times[name].append(wall_s(argv, child_env))
        print(
            f"  repeat {i + 1}/{repeats}: "
            + ", ".join(f"{n} {t[-1]:.3f} s" for n, t in times.items()),
            file=sys.stderr,
        )
    helps, imports, bare = times["gpsnav --help"], times["import gpsnav"], times["python -c pass"]
    helps_nb = times["gpsnav --help, no bytecode cache"]
    bare_nb = times["python -c pass, no bytecode cache"]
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
        without_bytecode_cache={
            "what": "gpsnav --help / python -c pass with PYTHONDONTWRITEBYTECODE=1 (a checkout's "
            "gpsnav compiled from source at every start)",
            "value": stats(helps_nb),
            "ratio": stats([h / b for h, b in zip(helps_nb, bare_nb, strict=True)]),
        },
        heaviest_imports_of_help=heaviest_imports(["-m", "gpsnav.cli", "--help"], cached),
    )


if __name__ == "__main__":
    emit(run())
