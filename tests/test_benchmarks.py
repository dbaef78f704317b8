"""Every benchmark runs and measures something: ``python -m benchmarks --quick`` (one short
repeat of each), as CI runs it. Targets are not asserted here (the machine is shared and
noisy; docs/benchmarks.md reports them): a benchmark that errors, times out or measures
nothing (gpsnav answering no fix, a zero figure) fails this test."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from benchmarks.__main__ import BENCHMARKS

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.timeout(600)
def test_every_benchmark_runs_in_quick_mode() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "benchmarks", "--quick"],
        cwd=REPO,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        capture_output=True,
        text=True,
        timeout=540,
    )
    results = [json.loads(ln) for ln in proc.stdout.splitlines() if ln.startswith("{")]
    assert [r["benchmark"] for r in results] == list(BENCHMARKS), proc.stderr[-3000:]
    failed = {r["benchmark"]: r["error"] for r in results if "error" in r}
    assert not failed, (failed, proc.stderr[-3000:])
    assert proc.returncode == 0, proc.stderr[-3000:]
    for r in results:
        assert r["value"]["median"] > 0, r
        assert isinstance(r["met"], bool), r
