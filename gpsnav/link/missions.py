"""Mission files → :class:`Mission`: QGC WPL 110 ``.waypoints``, QGC ``.plan``, GPX, CSV.

The format is sniffed from the content (the extension only decides how to report a file
that matches nothing). Every problem is a :class:`MissionError` naming the file, the
line and the field; a file is either loaded whole or refused.
"""

from __future__ import annotations

import io
import logging
import os
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from pymavlink import mavutil, mavwp

from gpsnav.guidance.mission import Mission, Waypoint
from gpsnav.link.mission_build import (
    GLOBAL_FRAMES,
    MAV_CMD_DO_CHANGE_SPEED,
    SPEED_TYPES,
    MissionError,
    _build,
    _Field,
    _home,
    _Item,
    _lines,
    change_speed,
    command_name,
    frame_name,
    is_target_command,
)

if TYPE_CHECKING:
    from gpsnav.link.mission_protocol import MissionItem

__all__ = [
    "GLOBAL_FRAMES",
    "SPEED_TYPES",
    "MissionError",
    "change_speed",
    "command_name",
    "frame_name",
    "is_target_command",
    "load_mission",
    "mission_from_items",
    "mission_items",
    "save_waypoints",
]
"""The mission API (the shared pieces re-exported from ``mission_build``)."""

log = logging.getLogger("gpsnav.missions")

# --- a vehicle's mission (MISSION_ITEM_INT) -----------------------------------------------

_ITEM_FIELDS = (
    _Field("frame", "MAV_FRAME"),
    _Field("x", "latitude"),
    _Field("y", "longitude"),
    _Field("z", "altitude"),
)


def mission_from_items(name: str, items: Sequence[MissionItem], *, home_first: bool) -> Mission:
    """A vehicle's mission items (MISSION_ITEM_INT, downloaded) → Mission, by the rules a file
    gets: NAV commands with a location are targets, DO_CHANGE_SPEED sets the speed of what
    follows, 0, 0 items and the rest skipped and listed. ``home_first``: item 0 is home
    (ArduPilot), not a target. ``Waypoint.seq`` is the item's seq on the vehicle. ``name``
    names the mission in messages ("vehicle 1"). MissionError when it holds no waypoint (an
    empty mission too)."""
    if not items or (home_first and len(items) == 1):
        raise MissionError(
            name,
            "the vehicle holds no mission (no items"
            + (" but home" if items else "")
            + "): upload one from the ground station, or give --mission FILE",
        )
    rows = [
        _Item(
            None, f"item {it.seq}", it.seq, it.command, it.frame, it.x * 1e-7, it.y * 1e-7,
            it.z, (it.param1, it.param2), _ITEM_FIELDS,
        )
        for it in items
    ]  # fmt: skip
    home = None
    if home_first:
        first = rows.pop(0)
        home = _home(name, None, _ITEM_FIELDS, first.lat, first.lon, first.alt)
    mission = _build(name, home, rows, mission_name=name)
    for item in mission.skipped:
        log.info("%s: %s", mission.name, item)
    return mission


def mission_items(mission: Mission, *, home_first: bool) -> list[MissionItem]:
    """``mission``'s targets as items to upload: NAV_WAYPOINTs (frame GLOBAL_RELATIVE_ALT)
    and a DO_CHANGE_SPEED (ground speed) before each whose speed changes, after home as item 0
    when ``home_first`` (ArduPilot; 0, 0 if unknown). Skipped items are not written: the
    vehicle numbers the items 1, 2, … (0, 1, … without home)."""
    from gpsnav.link.mission_protocol import MissionItem

    mav = mavutil.mavlink
    rel = mav.MAV_FRAME_GLOBAL_RELATIVE_ALT
    rows: list[MissionItem] = []

    def add(frame: int, command: int, w: Waypoint, p1: float = 0.0, p2: float = 0.0) -> None:
        x, y = round(w.lat_deg * 1e7), round(w.lon_deg * 1e7)
        rows.append(MissionItem(len(rows), frame, command, p1, p2, x=x, y=y, z=w.alt_m))

    if home_first:
        add(mav.MAV_FRAME_GLOBAL, mav.MAV_CMD_NAV_WAYPOINT, mission.home or Waypoint(0.0, 0.0))
    speed_mps: float | None = None
    for w in mission.waypoints:
        if w.speed_mps is not None and w.speed_mps != speed_mps:
            speed_mps = w.speed_mps
            add(rel, MAV_CMD_DO_CHANGE_SPEED, Waypoint(0.0, 0.0), 1.0, speed_mps)
        add(rel, mav.MAV_CMD_NAV_WAYPOINT, w)
    return rows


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


# --- dispatch -----------------------------------------------------------------------------


_NOT_A_MISSION = "not a mission file: expected QGC WPL 110, .plan JSON, GPX or lat,lon CSV text"


_FORMAT_OF_SUFFIX = {
    ".waypoints": "QGC WPL 110", ".plan": ".plan JSON", ".mission": ".plan JSON", ".gpx": "GPX",
    ".csv": "CSV",
}  # fmt: skip
"""The format a file's extension promises, only to explain a refusal (the content decides)."""


def _sniff(text: str) -> str:
    """The format of a mission file from its first characters: the extension never decides
    (a CSV named .gpx is a CSV)."""
    head = text.lstrip()
    if head.startswith("QGC WPL"):
        return "QGC WPL 110"
    if head.startswith("{"):
        return ".plan JSON"
    if head.startswith("<"):
        return "GPX"
    return "CSV"


def load_mission(
    path: str | os.PathLike[str], *, route: str | None = None, gpx_points: str = "auto"
) -> Mission:
    """Read a mission file (QGC WPL 110, QGC .plan or .mission, GPX or CSV, recognised from
    the content) → Mission. ``route`` (a name or 1-based number) and ``gpx_points`` (auto,
    route, waypoints, track) choose what a GPX file flies.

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
    # here, not at the top: gpxpy's import is a noticeable part of start-up (≈ 0.15 s of the
    # ≈ 0.7 s this package takes), and a run on the vehicle's mission reads no file
    from gpsnav.link.csv_file import _load_csv
    from gpsnav.link.gpx_file import _load_gpx
    from gpsnav.link.plan_file import _load_plan

    kind = _sniff(bare)
    try:
        if kind == "QGC WPL 110":
            mission = _load_waypoints(name, bare)
        elif kind == ".plan JSON":
            mission = _load_plan(name, bare)
        elif kind == "GPX":
            mission = _load_gpx(name, bare, route, gpx_points)
        else:
            mission = _load_csv(name, bare)
    except MissionError as e:
        promised = _FORMAT_OF_SUFFIX.get(Path(name).suffix.lower())
        if promised is None or promised == kind:
            raise
        hint = f" (named {Path(name).suffix}, but the content is not {promised}: read as {kind})"
        raise MissionError(name, e.reason + hint, e.line, e.field) from None
    if route is not None and kind != "GPX":
        unused = f"--route {route!r} is for GPX files: not used"
        mission = replace(mission, notes=(*mission.notes, unused))
    for item in mission.skipped:  # once, at load
        log.info("%s: %s", mission.name, item)
    for note in mission.notes:
        log.warning("%s: %s", mission.name, note)
    return mission
