"""Command-line arguments users type: negative coordinates, pass-through options, outputs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gpsnav.cli import main

pytestmark = pytest.mark.timeout(120)


def canberra_csv(tmp_path: Path) -> Path:
    f = tmp_path / "canberra.csv"
    f.write_text("lat,lon\n-35.3005,149.1\n-35.3005,149.1010\n", encoding="utf-8")
    return f


def test_a_southern_and_eastern_home_with_a_space(tmp_path: Path) -> None:
    out = tmp_path / "s.json"
    argv = ["sim", "-q", "--mission", str(canberra_csv(tmp_path)), "--home", "-35.3,149.1",
            "--time-limit", "2", "--json", str(out)]  # fmt: skip
    assert main(argv) == 1  # the limit, not argparse's "expected one argument" (exit 2)
    s = json.loads(out.read_text())
    assert s["stopped_because"] == "time limit of 2 simulated seconds"


def test_vehicle_arg_passes_an_option_as_the_help_shows_it(tmp_path: Path) -> None:
    out = tmp_path / "s.json"
    argv = ["sim", "-q", "--vehicle-arg", "--fault=gps-dropout@1:2", "--time-limit", "6",
            "--json", str(out)]  # fmt: skip
    assert main(argv) == 1
    s = json.loads(out.read_text())
    assert any("fix lost" in e["reason"] for e in s["events"])  # the fault reached the vehicle


def test_a_vehicle_arg_the_vehicle_refuses_is_an_error_not_a_traceback(
    capfd: pytest.CaptureFixture[str],
) -> None:
    assert main(["sim", "-q", "--vehicle-arg", "--fault=gps_dropout@1:2"]) == 2
    err = capfd.readouterr().err
    assert "unknown fault 'gps_dropout'" in err  # the vehicle's own words (its stderr)
    assert "gpsnav: error: the fake vehicle exited at start (status 2)" in err
    assert "Traceback" not in err


@pytest.mark.parametrize("flag", ["--plot", "--json", "--telemetry", "--tlog", "--gpx"])
def test_every_output_path_is_checked_before_the_run(
    flag: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = str(tmp_path / "missing" / "x.out")
    assert main(["sim", "-q", flag, bad]) == 2
    err = capsys.readouterr().err
    assert f"{flag} {bad}: the directory {tmp_path / 'missing'} does not exist" in err
    assert "gpsnav sim:" not in err  # refused before any vehicle was started
    assert main(["sim", "-q", flag, str(tmp_path)]) == 2
    assert "is a directory" in capsys.readouterr().err
