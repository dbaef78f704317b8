"""``python -m benchmarks [NAME …] [--docs FILE]``: run the benchmarks, print the table.

Each benchmark runs in its own process (``python -m benchmarks.NAME``, exactly as on its
own) so none inherits another's imports, heap or threads. Prints the Markdown table, then
one JSON object per benchmark, one per line. ``--docs FILE`` also writes the table, the
command and the machine to FILE (docs/benchmarks.md). Exit status 0 whether targets are
met or not (a benchmark is not a test); 1 if a benchmark failed to run or measured nothing.
``--quick`` runs one short repeat of each (CI runs it: a benchmark that is not run rots).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from benchmarks._stats import REPO, env, python

BENCHMARKS = ("guidance_step", "track_plan", "nmea_ingest", "loop_latency", "sim_speed", "memory",
              "startup")  # fmt: skip
TIMEOUT_S = {"loop_latency": 240.0}
"""Wall-time limit of one benchmark process (s); 120 s unless listed."""


def run_one(name: str, quick: bool = False) -> dict[str, Any]:
    """Run ``python -m benchmarks.NAME`` (``quick``: one short repeat); its JSON object, or
    an ``error`` one when it failed, timed out or measured nothing."""
    t0 = time.perf_counter()
    child_env = env()
    if quick:
        child_env["GPSNAV_BENCH_QUICK"] = "1"
    try:
        proc = subprocess.run(
            [python(), "-m", f"benchmarks.{name}"],
            env=child_env,
            cwd=REPO,
            stdout=subprocess.PIPE,
            text=True,
            timeout=TIMEOUT_S.get(name, 120.0),
        )
    except subprocess.TimeoutExpired:
        return {"benchmark": name, "error": "timed out", "met": False}
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        return {"benchmark": name, "error": f"exit status {proc.returncode}", "met": False}
    out: dict[str, Any] = json.loads(lines[-1])
    if not out["value"]["median"] > 0:
        return {"benchmark": name, "error": "measured nothing (a zero figure)", "met": False}
    out["benchmark_wall_s"] = round(time.perf_counter() - t0, 1)
    return out


def _n(x: float) -> str:
    """A number for the table: 3 significant digits, thousands grouped."""
    if abs(x) >= 1000:
        return f"{x:,.0f}".replace(",", " ")
    return f"{x:.3g}"


def _v(s: dict[str, float], unit: str = "") -> str:
    """``median (min–max) unit`` of a stats dict."""
    return f"{_n(s['median'])} ({_n(s['min'])}–{_n(s['max'])}){' ' + unit if unit else ''}"


def rows(r: dict[str, Any]) -> list[list[str]]:
    """The table rows of one benchmark's JSON object."""
    name = r["benchmark"]
    if "error" in r:
        return [[name, f"failed: {r['error']}", "", "", "", "no"]]
    met = "yes" if r["met"] else "**no**"
    ref = _v(r["reference"]["value"], r["unit"]) if "reference" in r else "—"
    ratio = f"{_n(r['ratio']['median'])}×" if "ratio" in r else "—"
    main = [name, _v(r["value"], r["unit"]), ref, ratio, r["target"], met]
    out = [main]
    if name == "nmea_ingest":
        w = r["whole_logs"]
        out.append(["↳ whole logs", _v(w["reader"], "RMC/s"), _v(w["pynmea2"], "RMC/s"),
                    f"{_n(w['ratio']['median'])}×", "(all sentence types)", ""])  # fmt: skip
        if "parse_only" in r:
            po = r["parse_only"]
            out.append(["↳ vs pynmea2.parse alone", _v(po["reader"], "RMC/s"),
                        _v(po["pynmea2"], "RMC/s"), f"{_n(po['ratio']['median'])}×",
                        "(str in, no checksum, no field read)", ""])  # fmt: skip
        main[2] += " (pynmea2 bytes → Fix, RMC lines)"
    elif name == "loop_latency":
        p = r["pooled"]
        g, e = p["gpsnav_ms"], p["echo_ms"]
        out.append([f"↳ all {p['fixes']} fixes",
                    f"p50 {_n(g['p50'])} / p99 {_n(g['p99'])} / max {_n(g['max'])} ms",
                    f"p50 {_n(e['p50'])} / p99 {_n(e['p99'])} / max {_n(e['max'])} ms",
                    f"{_n(p['p50_ratio'])}× p50, {_n(p['p99_ratio'])}× p99", "", ""])  # fmt: skip
        if "asyncio_echo_ms" in p:
            a = p["asyncio_echo_ms"]
            out.append(["↳ the echo on asyncio (the loop's floor)",
                        f"p50 {_n(a['p50'])} / p99 {_n(a['p99'])} / max {_n(a['max'])} ms",
                        f"p50 {_n(e['p50'])} ms", f"{_n(p['asyncio_echo_p50_ratio'])}× p50",
                        "(no target)", ""])  # fmt: skip
        cpu = r.get("cpu_per_fix_us", {})
        if cpu.get("gpsnav") and cpu.get("echo"):
            out.append(["↳ CPU per fix", f"{_n(cpu['gpsnav'])} µs", f"{_n(cpu['echo'])} µs",
                        f"{_n(cpu['gpsnav'] / cpu['echo'])}×", "(user + system)", ""])  # fmt: skip
        main[2] += " (echo)"
    elif name == "memory":
        out.append(["↳ growth over the hour", _v(r["growth_mb"], "MB"), "—", "—",
                    f"{_n(r['bytes_per_fix']['median'])} bytes per fix", ""])  # fmt: skip
    elif name == "startup":
        m = r["import_gpsnav"]
        out.append(["↳ import gpsnav", _v(m["value"], "s"), ref.split(" (")[0],
                    f"{_n(m['ratio']['median'])}×", "", ""])  # fmt: skip
        if "without_bytecode_cache" in r:
            nb = r["without_bytecode_cache"]
            out.append(["↳ no bytecode cache", _v(nb["value"], "s"), "—",
                        f"{_n(nb['ratio']['median'])}×", "(DONTWRITEBYTECODE)", ""])  # fmt: skip
        main[2] += " (python -c pass)"
    elif name == "guidance_step":
        main[2] += " (bare maths)"
    elif name == "sim_speed":
        w = r["whole_command"]["value"]
        out.append(["↳ whole command", _v(w, "×"), "—", "—", "(start-ups included)", ""])
        ff = r.get("first_fix_to_end", {}).get("value")
        if ff:
            out.append(["↳ first fix to end", _v(ff, "×"), "—", "—", "(no start-up)", ""])
        if "cpu_per_fix_us" in r:
            c = r["cpu_per_fix_us"]["value"]
            out.append(["↳ CPU per fix", _v(c, "µs"), "—", "—", "(both processes, whole command)",
                        ""])  # fmt: skip
    return out


def table(results: list[dict[str, Any]]) -> str:
    """The Markdown table of all results."""
    head = ["benchmark", "measured: median (min–max)", "reference, same run", "ratio", "target",
            "met"]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in results:
        lines += ["| " + " | ".join(row) + " |" for row in rows(r)]
    return "\n".join(lines)


def machine() -> str:
    """One line about where the numbers were measured, and how busy the machine was."""
    return (
        f"{platform.python_implementation()} {platform.python_version()} on "
        f"{platform.system()} {platform.machine()}, {os.cpu_count()} CPUs, "
        f"load average {os.getloadavg()[0]:.1f}"
    )


def write_docs(path: Path, text: str, command: str, wall_s: float, where: str) -> None:
    """docs/benchmarks.md: the table, the command that made it, when and where."""
    when = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    path.write_text(
        "# Benchmarks\n\n"
        f"Made by `{command}` ({wall_s:.0f} s), {when}, {where} at the start.\n"
        "Each figure is the median over the repeats with the range in brackets; the reference\n"
        "is measured in the same run, interleaved with the subject, and the ratio is taken per\n"
        "repeat. What each benchmark measures, and how, is in the docstring of\n"
        "`benchmarks/NAME.py`; `python -m benchmarks.NAME` runs one and prints its JSON.\n\n"
        f"{text}\n",
        encoding="utf-8",
    )


def main(argv: list[str] | None = None) -> int:
    """Run the named benchmarks (all by default); print the table and the JSON objects."""
    p = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__)
    p.add_argument("names", nargs="*", metavar="NAME",
                   help=f"benchmarks to run (default all): {', '.join(BENCHMARKS)}")  # fmt: skip
    p.add_argument("--docs", metavar="FILE", help="also write the table to FILE (Markdown)")
    p.add_argument(
        "--quick", action="store_true",
        help="one short repeat of each (CI: shows each runs and measures; not its figures)",
    )  # fmt: skip
    args = p.parse_args(argv)
    unknown = [n for n in args.names if n not in BENCHMARKS]
    if args.quick and args.docs:
        p.error("--quick figures are not the benchmarks': no --docs with --quick")
    if unknown:
        p.error(f"unknown benchmark {', '.join(unknown)}: choose from {', '.join(BENCHMARKS)}")
    names = args.names or list(BENCHMARKS)
    t0 = time.perf_counter()
    started_on = machine()
    results = []
    for name in names:
        print(f"== {name}", file=sys.stderr, flush=True)
        results.append(run_one(name, args.quick))
    wall_s = time.perf_counter() - t0
    text = table(results)
    print(text)
    print(f"\n({len(results)} benchmarks in {wall_s:.0f} s; at the start: {started_on})\n")
    for r in results:
        print(json.dumps(r, ensure_ascii=False))
    if args.docs:
        command = "python -m benchmarks" + (" " + " ".join(args.names) if args.names else "")
        write_docs(Path(args.docs), text, command + f" --docs {args.docs}", wall_s, started_on)
    return 1 if any("error" in r for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
