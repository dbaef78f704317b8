"""A clone stands alone: no machine path in the project, nothing written into the checkout."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import hypothesis.configuration
import pytest

REPO = Path(__file__).resolve().parents[1]
MACHINE_ROOT = "/" + "work" + "/"  # spelled apart so this file does not match itself


def test_no_file_of_the_project_names_a_path_of_this_machine() -> None:
    offenders = [
        f"{path.relative_to(REPO)}:{n}"
        for top in ("gpsnav", "fake_vehicle", "tests", "benchmarks")
        for path in sorted((REPO / top).rglob("*.py"))
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1)
        if MACHINE_ROOT in line
    ]
    assert offenders == []


def test_hypothesis_keeps_its_files_outside_the_checkout() -> None:
    where = hypothesis.configuration.storage_directory("examples", intent_to_write=False).path
    assert not where.resolve().is_relative_to(REPO)


@pytest.mark.timeout(120)
def test_nmea_benchmark_runs_without_the_shared_logs(tmp_path: Path) -> None:
    """With no ../shared (GPSNAV_SHARED pointing at an empty dir) it reads tests/data/nmea."""
    code = (
        "import json; from benchmarks import nmea_ingest as b; "
        "print(json.dumps({'logs': len(b.load_logs()), 'dir': b._shown(b.nmea_dir())}))"
    )
    env = {**os.environ, "GPSNAV_SHARED": str(tmp_path)}
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0, out.stderr
    assert '"dir": "tests/data/nmea"' in out.stdout
    local = len(list((REPO / "tests" / "data" / "nmea").glob("*.log")))
    assert f'"logs": {local}' in out.stdout
