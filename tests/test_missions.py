"""Mission files: every format loads, every broken file is refused with its line and field."""

from __future__ import annotations

from importlib import resources
from itertools import pairwise
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gpsnav.guidance.geodesy import bearing_deg, distance_m, wrap180
from gpsnav.guidance.mission import Mission, Waypoint
from gpsnav.link.missions import MissionError, load_mission, save_waypoints

DATA = Path(__file__).parent / "data" / "missions"
BROKEN = DATA / "broken"


def latlon(mission: Mission) -> list[tuple[float, float]]:
    return [(w.lat_deg, w.lon_deg) for w in mission.waypoints]


def test_mission_planner_waypoints_home_do_commands_and_rtl() -> None:
    m = load_mission(DATA / "mission_planner.waypoints")  # CRLF, as Mission Planner writes
    assert m.home == Waypoint(15.512, 32.541, 381.0)
    assert latlon(m) == [
        (15.5138, 32.5412),  # NAV_WAYPOINT
        (15.5141, 32.5431),  # NAV_WAYPOINT
        (15.5125, 32.5439),  # NAV_SPLINE_WAYPOINT
        (15.5115, 32.5425),  # NAV_LOITER_TIME
        (15.512, 32.541),  # NAV_RETURN_TO_LAUNCH → home
    ]
    assert m.name == "mission_planner.waypoints"
    assert [w.seq for w in m.waypoints] == [2, 4, 5, 6, 8]  # the file's INDEX (RTL: its own)
    assert [str(s) for s in m.skipped] == [
        "line 3: NAV_TAKEOFF #1 skipped: at 0, 0: ArduPilot flies it where the vehicle is when "
        "it becomes active",
        "line 9: DO_SET_SERVO #7 skipped: not a position",
    ]
    # DO_CHANGE_SPEED #3 (ground speed 6 m/s) sets the speed from the next waypoint on
    assert [w.speed_mps for w in m.waypoints] == [None, 6.0, 6.0, 6.0, 6.0]


def test_qgc_plan_with_planned_home() -> None:
    m = load_mission(DATA / "qgc.plan")
    assert m.home == Waypoint(15.5201, 32.5499, 381.0)
    assert latlon(m) == [
        (15.5215, 32.5502),
        (15.5231, 32.5518),
        (15.5219, 32.5534),
        (15.5201, 32.5499),
    ]
    assert m.waypoints[2].alt_m == 2.0
    assert [w.seq for w in m.waypoints] == [1, 3, 4, 5]  # doJumpId, as QGC numbers them
    assert m.skipped == ()  # the DO_CHANGE_SPEED #2 (4 m/s) is applied
    assert [w.speed_mps for w in m.waypoints] == [None, 4.0, 4.0, 4.0]


def test_gpx_route_wins_over_waypoints_and_track() -> None:
    m = load_mission(DATA / "route.gpx")
    assert m.home is None
    assert latlon(m) == [(15.531, 32.561), (15.5325, 32.5612), (15.5322, 32.563)]
    assert [w.alt_m for w in m.waypoints] == [380.5, 0.0, 0.0]
    assert [str(s) for s in m.skipped] == [
        "1 <wpt> skipped: the route points (<rtept>) are flown",
        "2 <trkpt> skipped: the route points (<rtept>) are flown",
    ]


def test_gpx_waypoints_only() -> None:
    m = load_mission(DATA / "waypoints_only.gpx")
    assert latlon(m) == [(15.5401, 32.5702), (15.5412, 32.5715)]
    assert m.waypoints[0].alt_m == 379.0


def test_gpx_track_only(tmp_path: Path) -> None:
    f = tmp_path / "walk.gpx"
    f.write_text(
        '<gpx version="1.1" creator="t"><trk><trkseg><trkpt lat="1.5" lon="2.5"/></trkseg>'
        '<trkseg><trkpt lat="1.6" lon="2.6"/></trkseg></trk></gpx>'
    )
    assert latlon(load_mission(f)) == [(1.5, 2.5), (1.6, 2.6)]


def test_csv_with_header_comments_blank_lines_and_quotes() -> None:
    m = load_mission(DATA / "header.csv")
    assert [(w.lat_deg, w.lon_deg, w.alt_m) for w in m.waypoints] == [
        (15.5501, 32.5801, 381.0),
        (15.5515, 32.5809, 382.5),
        (15.5509, 32.5824, 380.0),
    ]
    assert m.home is None


def test_csv_without_header() -> None:
    assert latlon(load_mission(DATA / "no_header.csv")) == [(15.5601, 32.5901), (15.5612, 32.5911)]


def test_csv_header_names_the_column_order(tmp_path: Path) -> None:
    f = tmp_path / "swapped.csv"
    f.write_text("lon,lat\n32.5,15.5\n")
    assert latlon(load_mission(f)) == [(15.5, 32.5)]


def test_csv_row_errors(tmp_path: Path) -> None:
    f = tmp_path / "m.csv"
    f.write_text("15.5;32.5\n")  # a semicolon spreadsheet export
    with pytest.raises(MissionError, match=r"m.csv:1: 1 comma-separated fields, expected 2 or 3"):
        load_mission(f)
    f.write_text("lat,lon\n15.5,32.5,3\n")
    with pytest.raises(MissionError, match=r"m.csv:2: 3 comma-separated fields, expected 2"):
        load_mission(f)
    f.write_text("lat,lon\n")
    with pytest.raises(MissionError, match="no waypoints"):
        load_mission(f)
    f.write_text('{"mission": []}')  # sniffed as .plan JSON whatever the extension
    with pytest.raises(MissionError, match="m.csv:1: mission: missing or not an object"):
        load_mission(f)


@pytest.mark.parametrize(
    ("name", "line", "field", "words"),
    [
        ("bad_number.waypoints", 4, "x", "field 'x' (latitude, column 9): '15,52' is not a number"),
        ("too_few_fields.waypoints", 3, "z", "10 fields, expected 12"),
        ("bad_header.waypoints", 1, "header", "'QGC WPL 100' is not supported"),
        ("no_positions.waypoints", None, None, "no waypoints"),
        ("ambiguous_header.csv", 1, "Latitude (deg)", "'lat' and 'Latitude (deg)' both name"),
        ("lat_out_of_range.csv", 3, "lat", "155.1 is outside -90..90"),
        ("notes.txt", 1, "Hello", "not understood"),
        ("syntax_error.plan", 6, None, "JSON syntax: Expecting property name"),
        ("complex_item.plan", 14, "mission.items[1]", "is a Survey: it holds no generated"),
        ("no_points.gpx", None, None, "no route (rtept), waypoint (wpt) or track (trkpt)"),
        ("bad_lat.gpx", 5, "lat", "'15.53x' is not a number"),
        ("syntax_error.gpx", 5, None, "GPX/XML syntax"),
        ("empty.waypoints", None, None, "the file is empty"),
        ("image.png", None, None, "binary data (starts b'\\x89PNG"),
    ],
)
def test_broken_file_is_refused_with_line_and_field(
    name: str, line: int | None, field: str | None, words: str
) -> None:
    path = BROKEN / name
    with pytest.raises(MissionError) as caught:
        load_mission(path)
    e = caught.value
    assert (e.path, e.line, e.field) == (str(path), line, field)
    where = f"{path}:{line}: " if line is not None else f"{path}: "
    assert str(e).startswith(where)
    assert words in str(e)


def write(tmp_path: Path, name: str, text: str) -> Path:
    f = tmp_path / name
    f.write_text(text)
    return f


HOME_ROW = "0\t1\t0\t16\t0\t0\t0\t0\t15.5\t32.5\t381\t1\n"


@pytest.mark.parametrize(
    ("row", "field", "words"),
    [
        (
            "1\t0\t3\t16\t0\t0\t0\t0\tnan\t32.5\t0\t1",
            "x",
            "'x' (latitude, column 9): NaN (or null) is not a finite",
        ),
        ("1\t0\t3\t16\t0\t0\t0\t0\t15.5\t181\t0\t1", "y", "181 is outside -180..180"),
        ("1\t0\t3\t16.0\t0\t0\t0\t0\t15.5\t32.5\t0\t1", "command", "'16.0' is not an integer"),
    ],
)
def test_waypoints_row_errors(tmp_path: Path, row: str, field: str, words: str) -> None:
    f = write(tmp_path, "m.waypoints", "QGC WPL 110\n" + HOME_ROW + "# a comment\n\n" + row + "\n")
    with pytest.raises(MissionError) as caught:
        load_mission(f)
    assert (caught.value.line, caught.value.field) == (5, field)
    assert words in str(caught.value)


def test_waypoints_without_home_and_rtl_without_home(tmp_path: Path) -> None:
    rows = "1\t0\t3\t16\t0\t0\t0\t0\t15.5\t32.5\t0\t1\n2\t0\t3\t20\t0\t0\t0\t0\t0\t0\t0\t1\n"
    m = load_mission(write(tmp_path, "m.waypoints", "QGC WPL 110\n" + rows))  # no INDEX 0 row
    assert m.home is None and latlon(m) == [(15.5, 32.5)]
    assert [str(s) for s in m.skipped] == ["line 3: NAV_RETURN_TO_LAUNCH #2 skipped: home unknown"]
    unknown_home = "0\t1\t0\t16\t0\t0\t0\t0\t0\t0\t0\t1\n"  # Mission Planner before a GPS fix
    m = load_mission(write(tmp_path, "m.waypoints", "QGC WPL 110\n" + unknown_home + rows))
    assert m.home is None and len(m.waypoints) == 1


def test_byte_order_mark_before_a_waypoints_header(tmp_path: Path) -> None:
    # Windows editors write one; the other formats already stripped it, .waypoints refused it
    f = tmp_path / "bom.waypoints"
    row = "1\t0\t3\t16\t0\t0\t0\t0\t15.51\t32.51\t0\t1\r\n"
    f.write_bytes(b"\xef\xbb\xbf" + ("QGC WPL 110\r\n" + HOME_ROW + row).encode())
    m = load_mission(f)
    assert m.home == Waypoint(15.5, 32.5, 381.0) and latlon(m) == [(15.51, 32.51)]


def test_plan_errors_name_the_item(tmp_path: Path) -> None:
    item = '{"type": "SimpleItem", "command": 16, "frame": 3, "params": [0, 0, 0, 0, 95, 32.5, 0]}'
    f = write(tmp_path, "m.plan", '{"fileType": "Plan", "mission": {"items": [\n' + item + "\n]}}")
    with pytest.raises(MissionError) as caught:
        load_mission(f)
    assert (caught.value.line, caught.value.field) == (2, "mission.items[0].params[4]")
    assert "95 is outside -90..90" in str(caught.value)
    f = write(tmp_path, "m.plan", '{"fileType": "Fence"}')
    with pytest.raises(MissionError, match="fileType 'Fence' is not 'Plan'"):
        load_mission(f)


def test_unreadable_path(tmp_path: Path) -> None:
    with pytest.raises(MissionError, match="cannot read: No such file"):
        load_mission(tmp_path / "missing.waypoints")
    with pytest.raises(MissionError, match="cannot read"):
        load_mission(tmp_path)


def test_bundled_khartoum_mission() -> None:
    ref = resources.files("gpsnav") / "data" / "khartoum.waypoints"
    with resources.as_file(ref) as path:
        m = load_mission(path)
    assert m.home is not None and m.skipped == ()
    assert abs(m.home.lat_deg - 15.5) < 0.05 and abs(m.home.lon_deg - 32.53) < 0.05
    assert 5 <= len(m.waypoints) <= 7
    points = [m.home, *m.waypoints]
    legs = [distance_m(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg) for a, b in pairwise(points)]
    assert all(150.0 <= d <= 400.0 for d in legs), legs
    assert 1500.0 <= m.ideal_length_m() <= 2500.0
    courses = [bearing_deg(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg) for a, b in pairwise(points)]
    turns = [abs(wrap180(b - a)) for a, b in pairwise(courses)]
    assert max(turns) > 120.0 and min(turns) < 60.0
    end = m.waypoints[-1]
    assert distance_m(end.lat_deg, end.lon_deg, m.home.lat_deg, m.home.lon_deg) < 50.0


def test_save_then_load_round_trip(tmp_path: Path) -> None:
    m = load_mission(DATA / "qgc.plan")
    f = tmp_path / "out.waypoints"
    save_waypoints(m, f)
    back = load_mission(f)
    assert (back.home, back.waypoints) == (m.home, m.waypoints)
    no_home = Mission(m.waypoints, None, "x")
    save_waypoints(no_home, f)
    assert load_mission(f).home is None


def test_save_then_load_keeps_the_speeds(tmp_path: Path) -> None:
    m = load_mission(DATA / "do_change_speed.waypoints")
    f = tmp_path / "out.waypoints"
    save_waypoints(m, f)
    back = load_mission(f)
    assert [w.speed_mps for w in back.waypoints] == [None, 2.0, 2.0, 4.0]
    # one DO_CHANGE_SPEED before each change (#2, #5), none where the speed stays
    assert [w.seq for w in back.waypoints] == [1, 3, 4, 6] and back.skipped == ()


coordinate = st.tuples(
    st.integers(-89_999_999, 89_999_999),
    st.integers(-179_999_999, 179_999_999),
    st.integers(-100, 3000),
).filter(lambda c: (c[0], c[1]) != (0, 0))


@settings(max_examples=40, deadline=None)
@given(st.lists(coordinate, min_size=1, max_size=8), coordinate)
def test_round_trip_keeps_six_decimals(
    tmp_path_factory: pytest.TempPathFactory,
    points: list[tuple[int, int, int]],
    home: tuple[int, int, int],
) -> None:
    def wp(c: tuple[int, int, int]) -> Waypoint:
        return Waypoint(c[0] / 1e6, c[1] / 1e6, float(c[2]))

    m = Mission(tuple(wp(c) for c in points), wp(home), "r")
    f = tmp_path_factory.mktemp("rt") / "r.waypoints"
    save_waypoints(m, f)
    back = load_mission(f)
    assert (back.home, back.waypoints) == (m.home, m.waypoints)


# --- what users' files hold (issue 10): each of these was refused or silently misread ------


def test_nav_items_at_zero_zero_are_skipped_as_ardupilot_flies_them() -> None:
    m = load_mission(DATA / "zero_zero_waypoint.waypoints")  # was refused: "Null Island"
    assert latlon(m) == [(15.501, 32.53), (15.501, 32.531)]
    assert [(s.seq, s.command) for s in m.skipped] == [
        (2, "NAV_WAYPOINT"), (3, "NAV_SPLINE_WAYPOINT"), (5, "NAV_LOITER_TIME"),
    ]  # fmt: skip
    assert all("where the vehicle is when it becomes active" in s.reason for s in m.skipped)


def test_null_altitudes_of_a_qgc_plan_are_not_refused() -> None:
    m = load_mission(DATA / "null_altitude.plan")
    assert [w.seq for w in m.waypoints] == [1, 3, 4, 5]  # 5: RTL, the planned home
    assert all(w.alt_m == 0.0 for w in m.waypoints)
    assert m.home is not None and m.home.alt_m == 0.0


def test_every_nav_command_with_a_location_is_a_target_by_pymavlink() -> None:
    m = load_mission(DATA / "vtol_payload.waypoints")  # VTOL_TAKEOFF, LOITER_TO_ALT, ...
    assert [w.seq for w in m.waypoints] == [1, 2, 3, 4]
    assert [(s.seq, s.command, s.reason) for s in m.skipped] == [
        (5, "DO_SET_ROI", "its location is not a place to go")
    ]


def test_do_jump_is_skipped_with_why_and_logged_once_at_load(
    caplog: pytest.LogCaptureFixture,
) -> None:
    caplog.set_level("INFO", logger="gpsnav.missions")
    m = load_mission(DATA / "do_jump.waypoints")
    assert len(m.waypoints) == 4
    (jump,) = m.skipped
    assert (jump.seq, jump.command) == (5, "DO_JUMP")
    assert jump.reason == "jump to item 1, forever: not followed, the items are flown once"
    assert [r.getMessage() for r in caplog.records] == [f"do_jump.waypoints: {jump}"]


def test_gpx_track_points_left_for_waypoints_are_listed_and_logged(
    caplog: pytest.LogCaptureFixture,
) -> None:
    caplog.set_level("INFO", logger="gpsnav.missions")
    m = load_mission(DATA / "waypoints_and_track.gpx")
    assert len(m.waypoints) == 2
    assert [str(s) for s in m.skipped] == ["3 <trkpt> skipped: the waypoints (<wpt>) are flown"]
    assert "3 <trkpt> skipped" in caplog.text


@pytest.mark.parametrize(
    ("name", "seqs"),
    [("units_header.csv", [1, 2, 3]), ("pid_lon_lat.csv", [10, 20, 30]), ("name_column.csv", [1])],
)
def test_csv_columns_are_picked_by_name(name: str, seqs: list[int]) -> None:
    m = load_mission(DATA / name)
    assert [w.seq for w in m.waypoints] == seqs
    assert all(abs(w.lat_deg - 15.5) < 0.05 and abs(w.lon_deg - 32.53) < 0.05 for w in m.waypoints)


def test_csv_without_a_latitude_column_is_refused_clearly(tmp_path: Path) -> None:
    f = write(tmp_path, "m.csv", "name,lon\nA,32.5\n")
    with pytest.raises(MissionError, match="no latitude column"):
        load_mission(f)


def test_a_byte_order_mark_and_crlf_in_a_waypoints_file() -> None:
    m = load_mission(DATA / "bom_crlf.waypoints")
    assert m.home == Waypoint(15.5, 32.53, 381.0) and [w.seq for w in m.waypoints] == [1, 2]
