"""Mission files → :class:`Mission`: QGC WPL 110 ``.waypoints``, QGC ``.plan``, GPX, CSV.

The format is sniffed from the content (the extension only decides how to report a file
that matches nothing). Every problem is a :class:`MissionError` naming the file, the
line and the field; a file is either loaded whole or refused.
"""

from __future__ import annotations

import bisect
import csv
import io
import json
import json.decoder
import json.scanner
import logging
import math
import os
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import gpxpy
import gpxpy.gpx
from pymavlink import mavutil, mavwp

from gpsnav.guidance.mission import Mission, Skipped, Waypoint

log = logging.getLogger("gpsnav.missions")

_MAV_CMD = mavutil.mavlink.enums["MAV_CMD"]
MAV_CMD_NAV_RETURN_TO_LAUNCH = mavutil.mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH
MAV_CMD_DO_JUMP = mavutil.mavlink.MAV_CMD_DO_JUMP
MAV_CMD_DO_CHANGE_SPEED = mavutil.mavlink.MAV_CMD_DO_CHANGE_SPEED
MAV_CMD_NAV_LAST = mavutil.mavlink.MAV_CMD_NAV_LAST
"""NAV commands are the MAV_CMDs up to this one (ArduPilot's AP_Mission::is_nav_cmd)."""
NOT_DESTINATIONS = frozenset(
    {mavutil.mavlink.MAV_CMD_NAV_ROI, mavutil.mavlink.MAV_CMD_NAV_PATHPLANNING}
)
"""NAV commands whose location is not a place to go: where to look, a planner's goal."""


def is_target_command(command: int) -> bool:
    """A MAV_CMD the vehicle flies to: a NAV command (≤ MAV_CMD_NAV_LAST) that carries a
    location by pymavlink's MAV_CMD table (mavwp's ``is_location_command``), not an ROI."""
    return (
        command <= MAV_CMD_NAV_LAST
        and command not in NOT_DESTINATIONS
        and mavwp.MAVWPLoader().is_location_command(command)
    )


GLOBAL_FRAMES = frozenset({0, 3, 5, 6, 10, 11})
"""MAV_FRAMEs whose x, y are latitude, longitude (GLOBAL, RELATIVE_ALT, TERRAIN_ALT, _INT)."""


class MissionError(ValueError):
    """A mission file that cannot be loaded: ``path``, ``line`` (1-based or None), ``field``."""

    def __init__(
        self,
        path: str | os.PathLike[str],
        message: str,
        line: int | None = None,
        field: str | None = None,
    ) -> None:
        self.path = str(path)
        self.line = line
        self.field = field
        self.reason = message
        where = self.path if line is None else f"{self.path}:{line}"
        super().__init__(f"{where}: {message}")


@dataclass(frozen=True)
class _Field:
    """Where a value sits, for messages: ``name`` as the file spells it, ``what`` it means."""

    name: str
    what: str

    def error(self, path: str, line: int | None, problem: str) -> MissionError:
        return MissionError(path, f"field {self.name!r} ({self.what}): {problem}", line, self.name)


@dataclass(frozen=True)
class _Item:
    """One mission item of a .waypoints or .plan file, before it is judged."""

    line: int | None
    label: str
    seq: int | None
    """The item's number in the file (INDEX, doJumpId), as planners show it."""
    command: int
    frame: int
    lat: float
    lon: float
    alt: float
    params: tuple[float, float]
    """param1, param2 (DO_JUMP: target item, repeat count)."""
    fields: tuple[_Field, ...]
    """Fields holding the frame, latitude, longitude, altitude (for messages)."""


def _point(
    path: str, line: int | None, fields: tuple[_Field, ...], lat: float, lon: float, alt: float
) -> Waypoint:
    """Checked Waypoint: finite, lat −90..90, lon −180..180, not lat = lon = 0 (Null Island)."""
    f_lat, f_lon, f_alt = fields[-3:]
    for f, value, limit in ((f_lat, lat, 90.0), (f_lon, lon, 180.0), (f_alt, alt, math.inf)):
        if math.isnan(value):
            raise f.error(path, line, "NaN (or null) is not a finite number: no position")
        if not math.isfinite(value):
            raise f.error(path, line, f"{value!r} is not a finite number")
        if abs(value) > limit:
            raise f.error(path, line, f"{value:g} is outside -{limit:g}..{limit:g}")
    if lat == 0.0 and lon == 0.0:
        raise f_lat.error(path, line, "lat = lon = 0 (Null Island): the position was never set")
    return Waypoint(lat, lon, alt)


def _home(
    path: str, line: int | None, fields: tuple[_Field, ...], lat: float, lon: float, alt: float
) -> Waypoint | None:
    """Home row → Waypoint, or None when it is 0, 0 (planners write that when home is unknown)."""
    if lat == 0.0 and lon == 0.0:
        return None
    return _point(path, line, fields, lat, lon, alt)


def command_name(command: int) -> str:
    """``DO_JUMP`` for 177: the MAV_CMD's name without its prefix; ``MAV_CMD 9999`` unknown."""
    entry = _MAV_CMD.get(command)
    return entry.name.removeprefix("MAV_CMD_") if entry is not None else f"MAV_CMD {command}"


def _skip_reason(it: _Item) -> str:
    """Why a command that is not a target is skipped (what the vehicle would do instead)."""
    if it.command == MAV_CMD_DO_JUMP:
        p1, p2 = it.params
        times = "forever" if p2 < 0 else f"{p2:g} times"
        return f"jump to item {p1:g}, {times}: not followed, the items are flown once"
    if it.command in _MAV_CMD and mavwp.MAVWPLoader().is_location_command(it.command):
        return "its location is not a place to go"
    return "not a position"


SPEED_TYPES = {0: "airspeed", 1: "ground speed", 2: "climb speed", 3: "descent speed"}
"""DO_CHANGE_SPEED param1 (SPEED_TYPE). gpsnav holds one speed: a rover's ground speed, a
plane's airspeed, so 0 and 1 both set it (ArduPilot Rover too ignores the type)."""


def change_speed(
    params: tuple[float, float], speed_mps: float | None
) -> tuple[float | None, str | None]:
    """A DO_CHANGE_SPEED (param1 speed type, param2 speed m/s; −1, −2: no change) on the
    speed so far: the speed from it on, and why it changes nothing (None: it does)."""
    kind, value = int(params[0]), params[1]
    if kind not in (0, 1):
        return speed_mps, f"{SPEED_TYPES.get(kind, f'speed type {kind}')}: not a speed gpsnav holds"
    if not (math.isfinite(value) and value > 0.0):
        return speed_mps, f"speed {value:g}: no change (−1 and −2 keep the speed, 0 is none)"
    return value, None


def _build(path: str, home: Waypoint | None, items: list[_Item]) -> Mission:
    """Items → Mission: NAV commands with a location are targets, RTL appends home, the rest
    skipped (each with the file's number and why)."""
    targets: list[Waypoint] = []
    skipped: list[Skipped] = []
    speed_mps: float | None = None  # the last DO_CHANGE_SPEED's, carried onto what follows
    for it in items:
        name = command_name(it.command)

        def skip(reason: str, it: _Item = it, name: str = name) -> None:
            skipped.append(Skipped(it.seq, name, reason, it.label))

        if it.command == MAV_CMD_DO_CHANGE_SPEED:
            speed_mps, why = change_speed(it.params, speed_mps)
            if why is not None:
                skip(why)
            continue

        if it.command == MAV_CMD_NAV_RETURN_TO_LAUNCH:
            if home is not None:
                targets.append(replace(home, seq=it.seq, speed_mps=speed_mps))
            else:
                skip("home unknown")
            continue
        if not is_target_command(it.command):
            skip(_skip_reason(it))
            continue
        if it.lat == 0.0 and it.lon == 0.0:
            # ArduPilot (Location::sanitize): 0, 0 means "where the vehicle is" when the item
            # becomes active: there is nothing to steer to
            skip("at 0, 0: ArduPilot flies it where the vehicle is when it becomes active")
            continue
        if it.frame not in GLOBAL_FRAMES:
            raise it.fields[0].error(
                path, it.line, f"{name} in frame {it.frame}: x, y are not latitude, longitude"
            )
        alt = 0.0 if math.isnan(it.alt) else it.alt  # QGC writes null; not used for steering
        point = _point(path, it.line, it.fields, it.lat, it.lon, alt)
        targets.append(replace(point, seq=it.seq, speed_mps=speed_mps))
    if not targets:
        raise MissionError(path, "no waypoints: the file holds no position to steer to")
    return Mission(tuple(targets), home, Path(path).name, tuple(skipped))


# --- QGC WPL 110 (.waypoints) -------------------------------------------------------------

_WPL_FIELDS = (
    ("index", "INDEX", int),
    ("current", "CURRENT_WP", int),
    ("frame", "COORD_FRAME", int),
    ("command", "COMMAND", int),
    ("param1", "PARAM1", float),
    ("param2", "PARAM2", float),
    ("param3", "PARAM3", float),
    ("param4", "PARAM4", float),
    ("x", "latitude", float),
    ("y", "longitude", float),
    ("z", "altitude", float),
    ("autocontinue", "AUTOCONTINUE", int),
)
_WPL_HEADER = "QGC WPL 110"


def _wpl_field(i: int) -> _Field:
    name, what, _ = _WPL_FIELDS[i]
    return _Field(name, f"{what}, column {i + 1}")


def _load_waypoints(path: str, text: str) -> Mission:
    """QGC WPL 110: checked line by line here (mavwp gives no line), then loaded by mavwp."""
    text = text.removeprefix("\ufeff")  # a byte-order mark (Windows editors): not content
    lines = _lines(text)
    header = lines[0].strip()
    if header != _WPL_HEADER:
        raise MissionError(
            path, f"header {header[:40]!r} is not supported: expected {_WPL_HEADER!r}", 1, "header"
        )
    rows: list[tuple[int, list[str]]] = []
    for number, raw in enumerate(lines[1:], start=2):
        if raw.startswith("#") or not raw.strip():  # the same rules as mavwp's reader
            continue
        values = raw.split()
        if len(values) != len(_WPL_FIELDS):
            missing = _wpl_field(len(values)) if len(values) < len(_WPL_FIELDS) else None
            raise MissionError(
                path,
                f"{len(values)} fields, expected 12 (INDEX CURRENT_WP COORD_FRAME COMMAND "
                "PARAM1..4 X/LAT Y/LON Z/ALT AUTOCONTINUE, tab-separated)"
                + (f": field {missing.name!r} ({missing.what}) onwards missing" if missing else ""),
                number,
                missing.name if missing else None,
            )
        for i, (value, (_, _, kind)) in enumerate(zip(values, _WPL_FIELDS, strict=True)):
            try:
                kind(value)
            except ValueError:
                what = "an integer" if kind is int else "a number"
                raise _wpl_field(i).error(path, number, f"{value!r} is not {what}") from None
        rows.append((number, values))
    loader = mavwp.MAVWPLoader()
    try:  # mavwp's own reader, fed the text already read (its load() re-opens the path)
        loader._read_waypoints_v110(io.StringIO("\n".join(lines[1:])))
    except (mavwp.MAVWPError, ValueError) as e:
        raise MissionError(path, f"pymavlink's mavwp cannot read it: {e}") from None
    if loader.count() != len(rows):
        raise MissionError(path, f"mavwp read {loader.count()} items of {len(rows)} rows")
    fields = (_wpl_field(2), _wpl_field(8), _wpl_field(9), _wpl_field(10))
    items = [
        _Item(
            n,
            f"line {n}",
            int(values[0]),
            w.command,
            w.frame,
            w.x,
            w.y,
            w.z,
            (w.param1, w.param2),
            fields,
        )
        for (n, values), w in zip(rows, loader.wpoints, strict=True)
    ]  # fmt: skip  (INDEX from the row: mavwp renumbers seq)
    home = None
    if items and int(rows[0][1][0]) == 0:  # INDEX 0 is home (Mission Planner, QGC, MAVProxy)
        first = items.pop(0)
        home = _home(path, first.line, fields, first.lat, first.lon, first.alt)
    return _build(path, home, items)


def save_waypoints(mission: Mission, path: str | os.PathLike[str]) -> None:
    """Write ``mission`` as QGC WPL 110 via mavwp: home row 0 (0, 0 if unknown), NAV_WAYPOINTs,
    and a DO_CHANGE_SPEED (ground speed) before each waypoint whose speed changes.

    Coordinates keep 6 decimals (≈ 0.1 m, mavwp's format); ``skipped`` items are not written.
    """
    loader = mavwp.MAVWPLoader()
    home = mission.home or Waypoint(0.0, 0.0, 0.0)
    mav = mavutil.mavlink

    def add(frame: int, command: int, p1: float, p2: float, w: Waypoint) -> None:
        seq = loader.count()
        loader.add(
            mav.MAVLink_mission_item_message(
                0, 0, seq, frame, command, int(seq == 0), 1, p1, p2, 0, 0, w.lat_deg, w.lon_deg,
                w.alt_m,
            )
        )  # fmt: skip

    add(0, mav.MAV_CMD_NAV_WAYPOINT, 0, 0, home)  # frame 0 GLOBAL, 3 RELATIVE_ALT
    speed_mps: float | None = None
    for w in mission.waypoints:
        if w.speed_mps is not None and w.speed_mps != speed_mps:
            speed_mps = w.speed_mps
            add(3, MAV_CMD_DO_CHANGE_SPEED, 1, speed_mps, Waypoint(0.0, 0.0))
        add(3, mav.MAV_CMD_NAV_WAYPOINT, 0, 0, w)
    loader.save(os.fspath(path))


# --- QGC .plan (JSON) ---------------------------------------------------------------------


class _LinedDict(dict[str, Any]):
    """A JSON object that remembers the line (1-based) of its opening brace."""

    line: int = 0


def _json_with_lines(text: str) -> Any:
    """json.loads whose objects are :class:`_LinedDict` (pure-Python scanner, small files)."""
    newlines = [m.start() for m in re.finditer("\n", text)]

    def parse_object(s_and_end: tuple[str, int], *args: Any) -> tuple[_LinedDict, int]:
        obj, end = json.decoder.JSONObject(s_and_end, *args)  # type: ignore[attr-defined]
        lined = _LinedDict(obj)
        lined.line = bisect.bisect_left(newlines, s_and_end[1]) + 1
        return lined, end

    decoder = json.JSONDecoder()
    decoder.parse_object = parse_object  # type: ignore[attr-defined]
    decoder.scan_once = json.scanner.py_make_scanner(decoder)  # type: ignore[attr-defined]
    return decoder.decode(text)


def _plan_number(path: str, line: int, field: _Field, value: Any) -> float:
    """A .plan number: null → NaN (QGC writes unused params as null)."""
    if value is None:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise field.error(path, line, f"{value!r} is not a number")
    return float(value)


def _plan_int(path: str, item: _LinedDict, where: str, key: str) -> int:
    value = item.get(key)
    if isinstance(value, bool) or not isinstance(value, int):
        field = _Field(f"{where}.{key}", f"MAV_{key.upper()}")
        raise field.error(path, item.line, f"{value!r} is not an integer")
    return value


def _load_plan(path: str, text: str) -> Mission:
    """QGC .plan: SimpleItems (params[4..6] or coordinate), plannedHomePosition as home."""
    try:
        top = _json_with_lines(text)
    except json.JSONDecodeError as e:
        raise MissionError(path, f"JSON syntax: {e.msg} (column {e.colno})", e.lineno) from None
    if isinstance(top, _LinedDict) and top.get("fileType", "Plan") != "Plan":
        raise MissionError(
            path, f"fileType {top['fileType']!r} is not 'Plan'", top.line, "fileType"
        )
    mission = top.get("mission") if isinstance(top, _LinedDict) else None
    if not isinstance(mission, _LinedDict):
        line = top.line if isinstance(top, _LinedDict) else 1
        raise MissionError(path, "mission: missing or not an object", line, "mission")
    raw_items = mission.get("items")
    if not isinstance(raw_items, list):
        raise MissionError(
            path, "mission.items: missing or not a list", mission.line, "mission.items"
        )
    home = None
    planned = mission.get("plannedHomePosition")
    if planned is not None:
        f_home = tuple(
            _Field(f"mission.plannedHomePosition[{i}]", w)
            for i, w in enumerate(("latitude", "longitude", "altitude"))
        )
        if not isinstance(planned, list) or len(planned) != 3:
            raise f_home[0].error(path, mission.line, "expected [latitude, longitude, altitude]")
        lat, lon, alt = (
            _plan_number(path, mission.line, f, v) for f, v in zip(f_home, planned, strict=True)
        )
        home = _home(path, mission.line, f_home, lat, lon, 0.0 if math.isnan(alt) else alt)
    items = []
    for i, item in enumerate(raw_items):
        where = f"mission.items[{i}]"
        if not isinstance(item, _LinedDict):
            raise MissionError(path, f"{where} is not an object", mission.line, where)
        kind = item.get("type")
        if kind == "ComplexItem":
            raise MissionError(
                path,
                f"{where} is a ComplexItem ({item.get('complexItemType', '?')}): this navigator "
                "flies waypoints only; convert it to waypoints in QGroundControl",
                item.line,
                where,
            )
        if kind != "SimpleItem":
            raise MissionError(path, f"{where}: type {kind!r} is not SimpleItem", item.line, where)
        command, frame = (_plan_int(path, item, where, key) for key in ("command", "frame"))
        if "coordinate" in item:
            names = [f"{where}.coordinate[{k}]" for k in range(3)]
            values = item["coordinate"]
        else:
            names = [f"{where}.params[{k}]" for k in (4, 5, 6)]
            params = item.get("params")
            values = params[4:7] if isinstance(params, list) and len(params) == 7 else None
        fields = (_Field(f"{where}.frame", "MAV_FRAME"),) + tuple(
            _Field(n, w) for n, w in zip(names, ("latitude", "longitude", "altitude"), strict=True)
        )
        if not isinstance(values, list) or len(values) != 3:
            raise fields[1].error(path, item.line, "expected params (7 values) or coordinate (3)")
        lat, lon, alt = (
            _plan_number(path, item.line, f, v) for f, v in zip(fields[1:], values, strict=True)
        )
        label = f"line {item.line} ({where})"
        seq = item.get("doJumpId")  # the number QGC shows; home is 0, the first item 1
        seq = seq if isinstance(seq, int) and not isinstance(seq, bool) else i + 1
        params = item.get("params")
        p12 = tuple(
            float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else math.nan
            for v in (params[:2] if isinstance(params, list) and len(params) >= 2 else (0, 0))
        )
        items.append(
            _Item(item.line, label, seq, command, frame, lat, lon, alt, (p12[0], p12[1]), fields)
        )
    return _build(path, home, items)


# --- GPX ----------------------------------------------------------------------------------

_GPX_KINDS = (("rtept", "route point"), ("wpt", "waypoint"), ("trkpt", "track point"))


def _gpx_tags(text: str, tag: str) -> list[tuple[int, str]]:
    """(line, attributes) of every ``<tag ...>`` in document order (gpxpy keeps no lines)."""
    pattern = re.compile(rf"<(?:[\w.-]+:)?{tag}\b([^>]*)>")
    newlines = [m.start() for m in re.finditer("\n", text)]
    return [
        (bisect.bisect_left(newlines, m.start()) + 1, m.group(1)) for m in pattern.finditer(text)
    ]


def _load_gpx(path: str, text: str) -> Mission:
    """GPX: the route points of every route, else the waypoints, else every track point."""
    try:
        gpx = gpxpy.parse(text)
    except gpxpy.gpx.GPXXMLSyntaxException as e:
        position = getattr(e.__cause__, "position", None)
        line = position[0] if position else None
        raise MissionError(path, f"GPX/XML syntax: {e.__cause__ or e}", line) from None
    except gpxpy.gpx.GPXException as e:
        for tag, _ in _GPX_KINDS:  # find the point gpxpy refused, to name its line
            for line, attrs in _gpx_tags(text, tag):
                for name in ("lat", "lon"):
                    m = re.search(rf"\b{name}\s*=\s*[\"']([^\"']*)[\"']", attrs)
                    try:
                        float(m.group(1) if m else "")
                    except ValueError:
                        value = repr(m.group(1)) if m else "missing"
                        what = "latitude" if name == "lat" else "longitude"
                        raise _Field(name, f"<{tag}> {what}").error(
                            path, line, f"{value} is not a number"
                        ) from None
        raise MissionError(path, f"GPX: {e}") from None
    candidates: list[
        list[gpxpy.gpx.GPXWaypoint | gpxpy.gpx.GPXRoutePoint | gpxpy.gpx.GPXTrackPoint]
    ] = [
        [p for r in gpx.routes for p in r.points],
        list(gpx.waypoints),
        [p for t in gpx.tracks for s in t.segments for p in s.points],
    ]
    for (tag, what), points in zip(_GPX_KINDS, candidates, strict=True):
        if not points:
            continue
        lines = [line for line, _ in _gpx_tags(text, tag)]
        fields = (
            _Field("lat", f"<{tag}> latitude"),
            _Field("lon", f"<{tag}> longitude"),
            _Field("ele", f"<{tag}> elevation"),
        )
        targets: list[Waypoint] = []
        for i, p in enumerate(points):
            line = lines[i] if len(lines) == len(points) else None
            point = _point(path, line, fields, p.latitude, p.longitude, p.elevation or 0.0)
            targets.append(replace(point, seq=i + 1))
        notes = [
            Skipped(None, f"{len(other)} <{t}>", f"the {what}s (<{tag}>) are flown")
            for (t, _), other in zip(_GPX_KINDS, candidates, strict=True)
            if other and t != tag
        ]
        return Mission(tuple(targets), None, Path(path).name, tuple(notes))
    raise MissionError(path, "GPX holds no route (rtept), waypoint (wpt) or track (trkpt) points")


# --- CSV ----------------------------------------------------------------------------------

_CSV_NAMES = {
    "lat": "lat", "latitude": "lat", "lat_deg": "lat", "y": "lat",
    "lon": "lon", "lng": "lon", "long": "lon", "longitude": "lon", "lon_deg": "lon", "x": "lon",
    "alt": "alt", "altitude": "alt", "alt_m": "alt", "ele": "alt", "elevation": "alt",
    "seq": "seq", "id": "seq", "pid": "seq", "index": "seq", "wp": "seq", "no": "seq", "#": "seq",
}  # fmt: skip
"""Header names (lower case, units in brackets dropped: ``Latitude (deg)``) → column role."""
_CSV_WHAT = {"lat": "latitude", "lon": "longitude", "alt": "altitude", "seq": "number"}


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _csv_role(name: str) -> str | None:
    """A header cell → its role (lat, lon, alt, seq) or None for a column not used."""
    bare = re.sub(r"[\(\[].*?[\)\]]", "", name).strip().lower()
    return _CSV_NAMES.get(bare)


def _csv_header(path: str, number: int, values: list[str]) -> dict[str, int]:
    """Header cells → {role: column}; other columns are not used; ambiguity is refused."""
    columns: dict[str, int] = {}
    for k, value in enumerate(values):
        role = _csv_role(value)
        if role is None:
            continue
        if role in columns:
            raise MissionError(
                path,
                f"header: columns {values[columns[role]]!r} and {value!r} both name the "
                f"{_CSV_WHAT[role]}: keep one",
                number,
                value,
            )
        columns[role] = k
    missing = [_CSV_WHAT[r] for r in ("lat", "lon") if r not in columns]
    if missing:
        raise MissionError(
            path,
            f"header {','.join(values)[:60]!r} not understood: no {' or '.join(missing)} column "
            "(expected names such as lat, lon, Latitude (deg); a file that is not QGC WPL 110, "
            ".plan JSON or GPX is read as CSV)",
            number,
            values[0] if values else None,
        )
    return columns


def _load_csv(path: str, text: str) -> Mission:
    """``lat,lon[,alt]`` rows, or any columns a header names (lat, Latitude (deg), lon, alt,
    pid/seq…; other columns not used); ``#`` lines skipped."""
    columns: dict[str, int] | None = None
    header: list[str] = []
    width = 0
    targets: list[Waypoint] = []
    for number, raw in enumerate(_lines(text), start=1):
        if not raw.strip() or raw.lstrip().startswith("#"):
            continue
        values = [v.strip() for v in next(csv.reader([raw]))]
        words = not any(_is_number(v) for v in values) and any(c.isalpha() for c in raw)
        if columns is None and not targets and words:
            columns, header, width = _csv_header(path, number, values), values, len(values)
            continue
        if columns is None and len(values) in (2, 3):
            wanted = dict(zip(("lat", "lon", "alt"), range(len(values)), strict=False))
        elif columns is not None and len(values) == width:
            wanted = columns
        else:
            want = width if columns is not None else "2 or 3"
            raise MissionError(
                path,
                f"{len(values)} comma-separated fields, expected {want} (lat,lon[,alt])",
                number,
            )
        row: dict[str, float] = {}
        for role, k in wanted.items():
            if not _is_number(values[k]):
                field = _Field(header[k] if header else role, _CSV_WHAT[role])
                raise field.error(path, number, f"{values[k]!r} is not a number")
            row[role] = float(values[k])
        fields = tuple(_Field(n, _CSV_WHAT[n]) for n in ("lat", "lon", "alt"))
        point = _point(path, number, fields, row["lat"], row["lon"], row.get("alt", 0.0))
        seq = row.get("seq")
        number_in_file = int(seq) if seq is not None and seq.is_integer() else len(targets) + 1
        targets.append(replace(point, seq=number_in_file))
    if not targets:
        raise MissionError(path, "no waypoints: the CSV holds no lat,lon row")
    return Mission(tuple(targets), None, Path(path).name)


# --- dispatch -----------------------------------------------------------------------------


def _lines(text: str) -> list[str]:
    """Lines as a text-mode file reads them (\\n, \\r\\n and \\r end a line)."""
    return text.replace("\r\n", "\n").replace("\r", "\n").split("\n")


_NOT_A_MISSION = "not a mission file: expected QGC WPL 110, .plan JSON, GPX or lat,lon CSV text"


def load_mission(path: str | os.PathLike[str]) -> Mission:
    """Read a mission file (QGC WPL 110, QGC .plan, GPX or CSV, sniffed) → Mission.

    Raises MissionError naming the file, line and field of the first problem found.
    """
    name = os.fspath(path)
    try:
        data = Path(name).read_bytes()
    except OSError as e:
        raise MissionError(name, f"cannot read: {e.strerror or e}") from None
    if not data.strip():
        raise MissionError(name, "the file is empty, not a mission")
    if b"\x00" in data[:4096]:
        raise MissionError(name, f"binary data (starts {data[:8]!r}), {_NOT_A_MISSION}")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise MissionError(name, f"byte {e.start} is not UTF-8 text, {_NOT_A_MISSION}") from None
    bare = text.removeprefix("\ufeff")  # a byte-order mark (Windows editors): not content
    head = bare.lstrip()
    suffix = Path(name).suffix.lower()
    if head.startswith("QGC WPL") or (suffix == ".waypoints" and not head.startswith(("{", "<"))):
        mission = _load_waypoints(name, bare)
    elif head.startswith("{") or suffix == ".plan":
        mission = _load_plan(name, bare)
    elif head.startswith("<") or suffix == ".gpx":
        mission = _load_gpx(name, bare)
    else:
        mission = _load_csv(name, bare)
    for item in mission.skipped:  # once, at load
        log.info("%s: %s", mission.name, item)
    return mission
