"""Real users' files, second round (issue 22): logger CSVs with hemisphere columns, QGC
surveys and the old .mission JSON, GPX files with several routes or a long track, the
format from the content only, and what ``gpsnav mission`` warns about. Every corpus file
named here is in tests/data/missions (README.md there) and is asserted item by item."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest
from helpers import run_sim

from gpsnav.cli import build_parser, config_from_args, main
from gpsnav.guidance.geodesy import destination
from gpsnav.guidance.mission import Mission
from gpsnav.link.csv_file import _CSV_NAMES
from gpsnav.link.missions import MissionError, load_mission

DATA = Path(__file__).parent / "data" / "missions"
BROKEN = DATA / "broken"
MISSIONS_PAGE = Path(__file__).parent.parent / "docs" / "missions.md"


def points(m: Mission) -> list[tuple[int | None, float, float, float]]:
    """(the file's number, lat, lon, alt) of every waypoint."""
    return [(w.seq, w.lat_deg, w.lon_deg, w.alt_m) for w in m.waypoints]


def refused(path: Path, **kw: str) -> MissionError:
    with pytest.raises(MissionError) as caught:
        load_mission(path, **kw)
    e = caught.value
    assert str(e).startswith(f"{path}:") and "\n" not in str(e)
    return e


def report(capsys: pytest.CaptureFixture[str], *argv: str) -> dict[str, Any]:
    assert main(["mission", *argv, "--json"]) == 0
    out: dict[str, Any] = json.loads(capsys.readouterr().out)
    return out


# --- 1. CSV -------------------------------------------------------------------------------


def test_a_logger_csv_with_hemisphere_columns_a_trailing_comma_and_a_no_fix_row() -> None:
    # INDEX,...,LATITUDE,N/S,LONGITUDE,E/W,HEIGHT,SPEED, : the header ends with a comma the
    # rows lack; row 1 has no fix (0, 0); row 3 has no height
    m = load_mission(DATA / "logger_hemispheres.csv")
    assert points(m) == [
        (2, -15.5012, -32.5301, 381.25),
        (3, -15.5021, -32.5309, 0.0),
        (4, -15.5026, -32.532, 382.0),
    ]
    assert [str(s) for s in m.skipped] == [
        "line 2: row #1 skipped: at 0, 0: no position (a logger writes it before its first fix)"
    ]


def test_hemisphere_letters_in_rows_without_a_header() -> None:
    m = load_mission(DATA / "hemisphere_rows.csv")  # 15.5031,S,…  and  -15.5040,S (agrees)
    assert points(m) == [
        (1, -15.5031, 32.5331, 380.0),
        (2, -15.504, 32.5342, 0.0),
        (3, -15.5046, 32.5355, 379.5),
    ]


@pytest.mark.parametrize(
    ("name", "line", "field", "words"),
    [
        (
            "contradicting_hemisphere.csv",
            3,
            "LATITUDE",
            "'-15.5109' is signed, but 'N/S' says N: which hemisphere is meant?",
        ),
        ("bad_hemisphere.csv", 2, "E/W", "(longitude hemisphere, E or W): 'X' is not E or W"),
    ],
)
def test_a_hemisphere_that_contradicts_or_is_not_one_is_refused_with_its_line(
    name: str, line: int, field: str, words: str
) -> None:
    e = refused(BROKEN / name)
    assert (e.line, e.field) == (line, field) and words in str(e)


def test_an_empty_altitude_is_zero() -> None:
    m = load_mission(DATA / "empty_altitude.csv")  # No,Latitude,Longitude,Altitude,Name
    assert points(m) == [
        (1, 15.5061, 32.5361, 0.0),
        (2, 15.5068, 32.5374, 381.5),
        (3, 15.5075, 32.5366, 0.0),
    ]


def test_a_zero_zero_row_is_skipped_and_listed_and_keeps_the_numbering() -> None:
    m = load_mission(DATA / "zero_zero_row.csv")
    assert points(m) == [(1, 15.5101, 32.5401, 0.0), (3, 15.5109, 32.5412, 0.0)]
    assert [(s.seq, s.command, s.where) for s in m.skipped] == [(2, "row", "line 3")]


def test_csv_width_errors_name_the_header(tmp_path: Path) -> None:
    f = tmp_path / "m.csv"
    f.write_text("lat,lon,alt\n15.5,32.5\n")
    e = refused(f)
    assert e.line == 2
    assert e.reason == "2 comma-separated fields, expected 3 as the header on line 1 names"
    f.write_text("lat,lon,name,\n15.5,32.5,a\n15.5,32.6,a,b,c\n")  # a header ending in ","
    assert refused(f).reason == (
        "5 comma-separated fields, expected 3 to 4 as the header on line 1 names"
    )
    f.write_text("lat,lon\n15.5,32.5,,\n")  # empty cells at the end of a row are fine
    assert [(w.lat_deg, w.lon_deg) for w in load_mission(f).waypoints] == [(15.5, 32.5)]


@pytest.mark.parametrize("cell", ["1_5.5", "\u0661\u0665.5", "15.5e", "0x10"])
def test_csv_numbers_are_read_only_as_written(tmp_path: Path, cell: str) -> None:
    f = tmp_path / "m.csv"
    f.write_text(f"lat,lon\n{cell},32.5\n", encoding="utf-8")
    assert f"{cell!r} is not a number" in str(refused(f))


def test_every_accepted_csv_column_name_is_in_the_missions_page() -> None:
    text = MISSIONS_PAGE.read_text(encoding="utf-8")
    section = text[text.index("# Missions") : text.index("## Show what will be flown")]
    named = set(re.findall(r"`([^`]+)`", section))
    assert sorted(n for n in _CSV_NAMES if n not in named) == []


# --- 2. QGC .plan and the old .mission ----------------------------------------------------


def test_a_qgc_survey_is_flown_through_its_generated_items_in_order() -> None:
    m = load_mission(DATA / "survey.plan")
    survey = "Survey, line 31 (mission.items[1])"
    assert [(w.seq, w.lat_deg, w.lon_deg, w.origin) for w in m.waypoints] == [
        (1, 15.5302797, 32.5601932, ""),
        (2, 15.5304593, 32.5604729, survey),
        (4, 15.5318068, 32.5604729, survey),
        (6, 15.5318068, 32.5610324, survey),
        (8, 15.5304593, 32.5610324, survey),
        (10, 15.5304593, 32.5615918, survey),
        (12, 15.5318068, 32.5615918, survey),
        (14, 15.5301, 32.5601, ""),  # RTL: the planned home
    ]
    assert [(s.seq, s.command) for s in m.skipped] == [
        (k, "DO_SET_CAM_TRIGG_DIST") for k in (3, 5, 7, 9, 11, 13)
    ]
    assert m.skipped[0].where == "line 61 (mission.items[1].TransectStyleComplexItem.Items[1])"


def test_a_qgc_corridor_scan_is_flown_through_its_generated_items() -> None:
    m = load_mission(DATA / "corridor_scan.plan")
    assert [(w.seq, w.lat_deg, w.lon_deg, w.alt_m) for w in m.waypoints] == [
        (1, 15.5351, 32.5651, 30.0),
        (3, 15.5351, 32.5666477, 30.0),
        (4, 15.5361241, 32.5677106, 30.0),
        (6, 15.5366271, 32.5671512, 30.0),
        (8, 15.5358186, 32.5663494, 30.0),
        (9, 15.5358186, 32.5651, 30.0),
    ]
    assert {w.origin for w in m.waypoints} == {"Corridor Scan, line 15 (mission.items[0])"}
    assert [s.seq for s in m.skipped] == [2, 5, 7, 10]


def test_gpsnav_mission_lists_each_waypoint_with_the_complex_item_it_came_from(
    capsys: pytest.CaptureFixture[str],
) -> None:
    r = report(capsys, str(DATA / "survey.plan"))
    assert [w["from"] for w in r["waypoints"]] == [None] + [
        "Survey, line 31 (mission.items[1])"
    ] * 6 + [None]
    assert main(["mission", str(DATA / "survey.plan")]) == 0
    text = capsys.readouterr().out
    assert "  #2      15.5304593    32.5604729  from Survey, line 31 (mission.items[1])\n" in text
    assert "  #1      15.5302797    32.5601932\n" in text


@pytest.mark.parametrize(
    ("name", "line", "words"),
    [
        (
            "complex_item.plan",
            14,
            "mission.items[1] is a Survey: it holds no generated items (mission.items[1]."
            "TransectStyleComplexItem.Items): open the plan in QGroundControl and save it",
        ),
        (
            "structure_scan.plan",
            31,
            "mission.items[1] is a Structure Scan: QGroundControl saves only its outline and "
            "settings and generates its waypoints when it uploads the mission",
        ),
        (
            "plan_version_2.plan",
            1,
            "version 2 is not supported: QGroundControl writes and reads a .plan file of version 1",
        ),
        ("old_survey.mission", 1, "old QGC .mission file with 1 complexItems (surveys)"),
    ],
)
def test_plans_qgc_would_not_fly_as_they_are_are_refused_saying_why(
    name: str, line: int, words: str
) -> None:
    e = refused(BROKEN / name)
    assert e.line == line and words in e.reason


def test_a_mission_object_of_another_version_is_refused(tmp_path: Path) -> None:
    text = (DATA / "qgc.plan").read_text().replace('"version": 2\n    },', '"version": 3\n    },')
    f = tmp_path / "v3.plan"
    f.write_text(text)
    e = refused(f)
    assert e.field == "mission.version" and "mission.version 3 is not supported" in e.reason


def test_the_old_qgc_mission_json_is_read() -> None:
    m = load_mission(DATA / "old_qgc.mission")  # V1: missionItem, param1..4, coordinate
    assert m.home is not None and (m.home.lat_deg, m.home.lon_deg) == (15.5695, 32.5395)
    assert points(m) == [
        (1, 15.5701, 32.5401, 20.0),
        (3, 15.5712, 32.5413, 20.0),
        (4, 15.5705, 32.5426, 20.0),
    ]
    assert m.skipped == ()  # its DO_CHANGE_SPEED (item 2) sets the speed of the legs after it
    assert [w.speed_mps for w in m.waypoints] == [None, 2.5, 2.5]


def test_the_old_mission_json_of_version_2_is_read(tmp_path: Path) -> None:
    # fileType "Mission", version 2: SimpleItems with params[4] beside a coordinate
    item = (
        '{"autoContinue": true, "command": 16, "coordinate": [15.5801, 32.5501, 10], '
        '"doJumpId": 1, "frame": 3, "params": [0, 0, 0, 0], "type": "SimpleItem"}'
    )
    f = tmp_path / "v2.mission"
    f.write_text(
        '{"fileType": "Mission", "version": 2, "firmwareType": 3,\n'
        f'"items": [\n{item}\n], "plannedHomePosition": [15.58, 32.55, 381]}}'
    )
    m = load_mission(f)
    assert m.home is not None and (m.home.lat_deg, m.home.lon_deg) == (15.58, 32.55)
    assert points(m) == [(1, 15.5801, 32.5501, 10.0)]


# --- 3. GPX -------------------------------------------------------------------------------


def test_several_gpx_routes_fly_the_first_with_a_warning_listing_them() -> None:
    m = load_mission(DATA / "two_routes.gpx")
    assert points(m) == [
        (1, 15.5451, 32.5051, 0.0),
        (2, 15.546, 32.5062, 0.0),
        (3, 15.5452, 32.5074, 0.0),
    ]
    assert m.notes == (
        "the file holds 2 routes: route 1 'Tuti bank' (3 points); route 2 'Jebel Aulia' "
        "(2 points); route 1 is flown, --route NAME|N chooses another",
    )
    assert [(s.command, s.reason) for s in m.skipped] == [
        ("route 2 'Jebel Aulia' (2 points)", "route 1 'Tuti bank' (3 points) is flown")
    ]


@pytest.mark.parametrize("route", ["2", "Jebel Aulia", "jebel aulia"])
def test_route_chooses_a_gpx_route_by_number_or_name(route: str) -> None:
    m = load_mission(DATA / "two_routes.gpx", route=route)
    assert points(m) == [(1, 15.2401, 32.4951, 0.0), (2, 15.2412, 32.496, 0.0)]
    assert m.notes == ()


def test_a_route_that_is_not_in_the_file_is_refused_listing_the_routes() -> None:
    e = refused(DATA / "two_routes.gpx", route="3")
    assert e.reason == (
        "--route '3': no such route; the file holds route 1 'Tuti bank' (3 points); "
        "route 2 'Jebel Aulia' (2 points)"
    )


def test_waypoints_beside_a_long_track_fly_with_a_warning() -> None:
    m = load_mission(DATA / "poi_and_track.gpx")
    assert points(m) == [(1, 15.5481, 32.5121, 0.0), (2, 15.5492, 32.5135, 0.0)]
    assert m.notes == (
        "the 2 waypoints (<wpt>) are flown; the file also holds a track of 40 points, not "
        "flown (--gpx-points track to fly it)",
    )


def test_gpx_points_chooses_the_kind_flown() -> None:
    m = load_mission(DATA / "poi_and_track.gpx", gpx_points="track")
    assert len(m.waypoints) == 40 and m.notes == ()
    assert points(m)[:2] == [(1, 15.5481, 32.5121, 380.0), (2, 15.54814, 32.512157, 380.1)]
    assert [str(s) for s in m.skipped] == ["2 <wpt> skipped: the track points (<trkpt>) are flown"]
    e = refused(DATA / "poi_and_track.gpx", gpx_points="route")
    assert e.reason == "--gpx-points route: the file holds no <rtept> points"
    route = load_mission(DATA / "route.gpx", gpx_points="waypoints")
    assert points(route) == [(1, 15.53, 32.56, 0.0)]


def test_a_broken_gpx_namespace_is_a_mission_error_with_its_line_not_lxmls() -> None:
    e = refused(BROKEN / "bad_namespace.gpx")
    assert e.line == 3 and e.reason.startswith("GPX/XML: Invalid tag name 'groundspea/")
    assert len(str(e)) < 200


def test_route_and_gpx_points_reach_the_loader_from_every_command(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    r = report(capsys, str(DATA / "two_routes.gpx"), "--route", "2")
    assert [w["seq"] for w in r["waypoints"]] == [1, 2]
    r = report(capsys, str(DATA / "poi_and_track.gpx"), "--gpx-points", "track")
    assert len(r["waypoints"]) == 40
    parser = build_parser()
    for command in ("run", "sim"):
        argv = [command, "--mission", "x.gpx", "--route", "Jebel Aulia", "--gpx-points", "route"]
        config = config_from_args(parser.parse_args(argv))
        assert (config.gpx_route, config.gpx_points) == ("Jebel Aulia", "route")


def test_the_gpx_points_choices_agree_everywhere() -> None:
    from dataclasses import fields

    from gpsnav.config import Config
    from gpsnav.link.gpx_file import GPX_POINTS
    from gpsnav.tunable import spec_of

    spec = spec_of(next(f for f in fields(Config) if f.name == "gpx_points"))
    assert spec is not None and spec.choices == GPX_POINTS
    mission = build_parser()._subparsers._group_actions[0].choices["mission"]
    (action,) = [a for a in mission._actions if a.dest == "gpx_points"]
    assert tuple(action.choices) == GPX_POINTS


@pytest.mark.timeout(120)
def test_gpsnav_sim_flies_the_route_chosen(tmp_path: Path) -> None:
    lat, lon = destination(15.2401, 32.4951, 180.0, 60.0)
    s = run_sim(
        tmp_path, "--mission", str(DATA / "two_routes.gpx"), "--route", "2",
        f"--home={lat:.7f},{lon:.7f}", "--time-limit", "600",
    )  # fmt: skip
    assert s["all_reached"] and [r["seq"] for r in s["reached"]] == [1, 2]
    assert s["ideal_length_m"] < 300.0  # route 2 only: route 1 is 33 km away


# --- 4. the format from the content only --------------------------------------------------


def test_the_content_decides_the_format_never_the_extension(tmp_path: Path) -> None:
    m = load_mission(DATA / "csv_content.gpx")  # lat,lon,alt rows in a file named .gpx
    assert points(m) == [
        (1, 15.5501, 32.5201, 380.0),
        (2, 15.551, 32.5213, 381.0),
        (3, 15.5503, 32.5224, 380.0),
    ]
    gpx = tmp_path / "route.csv"
    gpx.write_text((DATA / "waypoints_only.gpx").read_text())
    assert [w.lat_deg for w in load_mission(gpx).waypoints] == [15.5401, 15.5412]


def test_a_refusal_says_when_the_extension_promised_another_format(tmp_path: Path) -> None:
    f = tmp_path / "m.waypoints"
    f.write_text("1\t0\t3\t16\t0\t0\t0\t0\t15.5\t32.5\t0\t1\n")  # no QGC WPL 110 header
    assert refused(f).reason == (
        "1 comma-separated fields, expected 2 or 3 (lat,lon[,alt]) or 4 or 5 "
        "(lat,N|S,lon,E|W[,alt]) (named .waypoints, but the content is not QGC WPL 110: "
        "read as CSV)"
    )


# --- 5. what gpsnav mission warns about, the frame of what it skips ------------------------


def test_a_nav_item_in_a_frame_without_latitude_is_skipped_naming_the_frame(
    capsys: pytest.CaptureFixture[str],
) -> None:
    m = load_mission(DATA / "nav_local_frame.waypoints")
    assert [w.seq for w in m.waypoints] == [1, 3, 5]
    r = report(capsys, str(DATA / "nav_local_frame.waypoints"))
    assert r["skipped"] == [
        {"seq": 2, "command": "NAV_WAYPOINT",
         "reason": "in frame LOCAL_NED (1): x, y are not latitude, longitude"},
        {"seq": 4, "command": "NAV_WAYPOINT",
         "reason": "in frame BODY_OFFSET_NED (9): x, y are not latitude, longitude"},
    ]  # fmt: skip


def test_gpsnav_mission_warns_about_a_takeoff_or_land_item_far_from_home(
    capsys: pytest.CaptureFixture[str],
) -> None:
    r = report(capsys, str(DATA / "takeoff_far_from_home.waypoints"))
    assert r["warnings"] == [
        "NAV_TAKEOFF #1 is 400 m from home (more than 100 m): an autopilot takes off where "
        "the vehicle stands (ArduPilot ignores a takeoff's position), so AUTO would not fly "
        "this leg; gpsnav steers to it",
        "NAV_LAND #4 is 495 m from home (more than 100 m): the vehicle lands there, not at "
        "home; check that it is meant",
    ]
    assert report(capsys, str(DATA / "vtol_payload.waypoints"))["warnings"] == []


def test_the_loaders_warnings_are_in_the_report_and_logged_once_at_load(
    capsys: pytest.CaptureFixture[str], caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level("WARNING", logger="gpsnav.missions")
    m = load_mission(DATA / "two_routes.gpx")
    assert [r.getMessage() for r in caplog.records] == [f"two_routes.gpx: {m.notes[0]}"]
    assert report(capsys, str(DATA / "two_routes.gpx"))["warnings"] == list(m.notes)
