"""The mission corpus (tests/data/missions, README.md there): ``gpsnav mission`` shows every
file, the broken ones are refused, and every loadable one flies to the end without orbiting."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from helpers import run_sim

from gpsnav.cli import main
from gpsnav.guidance.geodesy import destination
from gpsnav.link.missions import load_mission

DATA = Path(__file__).parent / "data" / "missions"
CORPUS = sorted(p for p in DATA.iterdir() if p.is_file() and p.suffix != ".md")
BROKEN = sorted((DATA / "broken").iterdir())


def mission_json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict[str, object]:
    assert main(["mission", *argv, "--json"]) == 0
    out: dict[str, object] = json.loads(capsys.readouterr().out)
    return out


@pytest.mark.parametrize("path", CORPUS, ids=lambda p: p.name)
def test_gpsnav_mission_shows_every_file_of_the_corpus(
    path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    r = mission_json(capsys, str(path))
    assert list(r) == ["home", "waypoints", "skipped", "legs_m", "warnings"]
    m = load_mission(path)
    assert r["waypoints"] == [
        {
            "seq": m.seq(k),
            "lat_deg": w.lat_deg,
            "lon_deg": w.lon_deg,
            "speed_mps": w.speed_mps,
            "from": w.origin or None,
        }
        for k, w in enumerate(m.waypoints)
    ]
    assert r["skipped"] == [
        {"seq": s.seq, "command": s.command, "reason": s.reason} for s in m.skipped
    ]
    assert (r["home"] is None) == (m.home is None)
    assert main(["mission", str(path)]) == 0
    text = capsys.readouterr().out
    assert text.startswith(f"mission {path.name}\nhome: ") and "legs: " in text


@pytest.mark.parametrize("path", BROKEN, ids=lambda p: p.name)
def test_gpsnav_mission_refuses_a_broken_file_with_the_loaders_error(
    path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["mission", str(path), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.startswith(f"gpsnav: error: {path}")


def test_what_gpsnav_mission_warns_about(capsys: pytest.CaptureFixture[str]) -> None:
    stale = mission_json(capsys, str(DATA / "stale_home.waypoints"))
    assert stale["warnings"] == [
        "waypoint #1 is 13394.8 km from home (more than 50 km: a lat/lon swap or the wrong "
        "file?); allow_far_start (--allow-far-start) to fly it anyway"
    ]
    dup = mission_json(capsys, str(DATA / "duplicate.csv"), "--home", "40.071375,-105.229789")
    assert dup["home"] == {"lat_deg": 40.071375, "lon_deg": -105.229789}
    assert dup["warnings"] == [
        "waypoint #2 is inside the rover's turn circle at #1 (radius 27 m, 10.5 m away): "
        "reached by passing it, not through it",
        "waypoint #3 repeats #2 (0.0 m apart): it is passed at once after it",
    ]
    tight = mission_json(capsys, str(DATA / "tight_turn.csv"))
    assert tight["warnings"] == [
        "waypoint #3 is inside the rover's turn circle at #2 (radius 27 m, 8.0 m away): "
        "reached by passing it, not through it"
    ]
    plane = mission_json(capsys, str(DATA / "do_jump.waypoints"), "--profile", "plane")
    assert len(plane["warnings"]) == 3  # 120 m legs at right angles: a 61 m turn circle
    assert mission_json(capsys, str(DATA / "do_jump.waypoints"))["warnings"] == []
    jump = mission_json(capsys, str(DATA / "do_jump.waypoints"))
    assert jump["skipped"] == [{"seq": 5, "command": "DO_JUMP",
        "reason": "jump to item 1, forever: not followed, the items are flown once"}]  # fmt: skip
    assert jump["legs_m"] == 460.0


def home_for(path: Path) -> list[str]:
    """A --home 60 m south of waypoint 1 where the file has none (or a stale one)."""
    m = load_mission(path)
    if m.home is not None and path.name != "stale_home.waypoints":
        return []
    w = m.waypoints[0]
    lat, lon = destination(w.lat_deg, w.lon_deg, 180.0, 60.0)
    return [f"--home={lat:.7f},{lon:.7f}"]


@pytest.mark.timeout(120)
@pytest.mark.parametrize("path", CORPUS, ids=lambda p: p.name)
def test_every_file_of_the_corpus_flies_to_the_end_without_orbiting(
    path: Path, tmp_path: Path
) -> None:
    s = run_sim(tmp_path, "--mission", str(path), *home_for(path), "--time-limit", "900")
    assert s["all_reached"] and s["orbits"] == 0 and s["stopped_because"] == "mission complete"
    assert s["path_length_m"] < 1.5 * s["ideal_length_m"] + 50.0
    assert s["skipped"] == mission_skipped(path)


def mission_skipped(path: Path) -> list[dict[str, object]]:
    return [
        {"seq": k.seq, "command": k.command, "reason": k.reason} for k in load_mission(path).skipped
    ]


def test_a_stale_home_row_far_away_is_refused_by_gpsnav_sim(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["sim", "-q", "--mission", str(DATA / "stale_home.waypoints")]) == 2
    assert "waypoint #1 is 13394.8 km from the vehicle" in capsys.readouterr().err


@pytest.mark.timeout(120)
def test_waypoints_are_numbered_as_the_file_numbers_them_everywhere(tmp_path: Path) -> None:
    import csv

    path = DATA / "mission_planner.waypoints"  # targets are INDEX 2, 4, 5, 6, 8 (RTL)
    telemetry = tmp_path / "t.csv"
    s = run_sim(tmp_path, "--mission", str(path), "--telemetry", str(telemetry))
    assert [r["seq"] for r in s["reached"]] == [2, 4, 5, 6, 8]
    with telemetry.open(newline="") as f:
        column = {row["waypoint"] for row in csv.DictReader(f)} - {""}
    assert column == {"2", "4", "5", "6", "8"}
    assert "(#2:" in s["_stderr"] and ", #8:" in s["_stderr"]  # the summary as printed
