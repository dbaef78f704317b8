"""End to end: ``gpsnav sim --law track`` over the real UDP link to the fake vehicle, and
``--law paper`` still giving the summaries recorded before the track law existed."""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import pytest
from helpers import HOME, SIM_WALL_TIMEOUT_S, gpsnav_cmd, offsets, run_sim, write_wpl

BASELINE = Path(__file__).parent / "data" / "sim_baseline_paper.json"


@pytest.mark.parametrize("vehicle", ["rover", "plane"])
def test_law_paper_gives_the_summary_recorded_before_the_track_law(
    tmp_path: Path, vehicle: str
) -> None:
    recorded = json.loads(BASELINE.read_text(encoding="utf-8"))[vehicle]
    for args in ([], ["--law", "paper"]):  # the default, and asked for by name
        # released at the last waypoint as when it was recorded (no end mode to set)
        summary = run_sim(tmp_path, *recorded["args"], *args, "--on-complete", "release")
        got = {k: summary[k] for k in recorded["summary"]}
        assert got == recorded["summary"]


def test_law_track_flies_the_bundled_mission_through_every_waypoint(tmp_path: Path) -> None:
    paper = run_sim(tmp_path, name="paper")
    track = run_sim(tmp_path, "--law", "track", name="track")
    assert track["all_reached"] is True
    assert {r["how"] for r in track["reached"]} == {"area"}
    # it holds the leg lines: far less cross-track than the paper's law, and no longer a path
    assert track["xtrack_rms_m"] < 0.5 * paper["xtrack_rms_m"]
    assert track["path_length_m"] < 1.03 * paper["path_length_m"]
    # the turn radius is measured (the fake rover's: 26.9 m)
    assert track["turn_radius_m"] == pytest.approx(26.94, rel=0.05)
    assert "turn_radius_m" not in paper


def test_the_measured_turn_radius_is_logged(tmp_path: Path) -> None:
    # a prior 22 % off the fake rover's 26.9 m: the measured radius replaces it, logged
    # (with the right prior, 27.0 m, the estimate stays within the 2 % that is logged)
    proc = subprocess.run(
        gpsnav_cmd("sim", "--law", "track", "--turn-radius", "33"),
        capture_output=True,
        text=True,
        timeout=SIM_WALL_TIMEOUT_S,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "turn radius 33.0 m at the deflection limit (prior)" in proc.stderr
    assert "at the deflection limit (measured over" in proc.stderr


def test_cut_corners_reports_the_miss_and_is_shorter(tmp_path: Path) -> None:
    square = offsets(HOME, (0.0, 270.0), (90.0, 270.0), (180.0, 270.0), (270.0, 270.0))
    mission = write_wpl(tmp_path / "square.waypoints", square)
    through = run_sim(tmp_path, "--mission", str(mission), "--law", "track", name="through")
    cut = run_sim(
        tmp_path, "--mission", str(mission), "--law", "track", "--cut-corners", name="cut"
    )
    assert [r["how"] for r in through["reached"]] == ["area"] * 4
    assert [r["how"] for r in cut["reached"]] == ["cut", "cut", "cut", "area"]
    assert all(10.0 < r["miss_m"] < 14.0 for r in cut["reached"][:3])  # r_p (√2 − 1) ≈ 11.7 m
    assert "miss_m" not in through["reached"][0]
    assert cut["path_length_m"] < through["path_length_m"] - 30.0
    assert cut["sim_time_s"] < through["sim_time_s"]


def test_law_track_from_the_config_file(tmp_path: Path) -> None:
    config = tmp_path / "gpsnav.toml"
    config.write_text('law = "track"\n\n[track]\ncut_corners = true\n', encoding="utf-8")
    summary = run_sim(tmp_path, "--config", str(config))
    assert summary["all_reached"] is True
    assert "cut" in {r["how"] for r in summary["reached"]}


def test_plot_shows_the_planned_path(tmp_path: Path) -> None:
    png = tmp_path / "track.png"
    run_sim(tmp_path, "--law", "track", "--plot", str(png))
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert png.stat().st_size > 20_000


def test_a_plane_in_fbwa_is_flown_on_the_roll_stick_and_its_radius_measured(
    tmp_path: Path,
) -> None:
    """The fake plane in FBWA banks on the roll stick as ArduPlane does: gpsnav steers channel
    1 with its deflection limit a bank (--bank-limit-deg 30 of the fake's ROLL_LIMIT_DEG 65:
    127 ± 58) and measures the turn at it, from the coordinated turn's v² / (g tan φ), to the
    fake's own v² / (0.72 · g · tan φ) ≈ 56 m at 15 m/s."""
    summary = run_sim(tmp_path, "--profile", "plane", "--mode", "FBWA", "--law", "track")
    assert [r["how"] for r in summary["reached"]] == ["area"] * summary["waypoints"]
    bank = math.radians(58 / 127 * 65.0)  # ±58 of the byte on the fake's 1100/1500/1900 µs
    true_m = 15.0**2 / (0.72 * 9.80665 * math.tan(bank))
    assert summary["turn_radius_m"] == pytest.approx(true_m, rel=0.05)  # on the rudder: 61 m
