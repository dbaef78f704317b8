"""What every mission reader shares: :class:`MissionError`, the item a reader makes of a row
(``_Item``, with the ``_Field`` names its messages use) and ``_build``, the rules that turn
items into a :class:`Mission` (ArduPilot's: NAV commands with a location are targets,
DO_CHANGE_SPEED sets the speed of what follows, RTL flies home, the rest is skipped and said).

The readers (``missions.py`` for QGC WPL 110 and a vehicle's items, ``plan_file.py``,
``gpx_file.py``, ``csv_file.py``) import from here and not from each other, so the format
dispatch in ``missions.py`` may import them all.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, replace
from pathlib import Path

from pymavlink import mavutil, mavwp

from gpsnav.guidance.mission import Mission, Skipped, Waypoint

_MAV_CMD = mavutil.mavlink.enums["MAV_CMD"]
_MAV_FRAME = mavutil.mavlink.enums["MAV_FRAME"]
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
    origin: str = ""
    """The complex item that generated it (a QGC Survey's ``Items``), "" for a plain item."""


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


def frame_name(frame: int) -> str:
    """``LOCAL_NED (1)`` for 1: the MAV_FRAME's name without its prefix, and its number."""
    entry = _MAV_FRAME.get(frame)
    return f"{entry.name.removeprefix('MAV_FRAME_')} ({frame})" if entry else f"{frame}"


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


def _build(
    path: str, home: Waypoint | None, items: list[_Item], mission_name: str | None = None
) -> Mission:
    """Items → Mission: NAV commands with a location are targets, RTL appends home, the rest
    skipped (each with the file's number and why). ``mission_name``: None = the file's."""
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
            skip(f"in frame {frame_name(it.frame)}: x, y are not latitude, longitude")
            continue
        alt = 0.0 if math.isnan(it.alt) else it.alt  # QGC writes null; not used for steering
        point = _point(path, it.line, it.fields, it.lat, it.lon, alt)
        targets.append(
            replace(point, seq=it.seq, speed_mps=speed_mps, command=name, origin=it.origin)
        )
    if not targets:
        what = "the file" if mission_name is None else "the mission"
        raise MissionError(path, f"no waypoints: {what} holds no position to steer to")
    title = Path(path).name if mission_name is None else mission_name
    return Mission(tuple(targets), home, title, tuple(skipped))


def _lines(text: str) -> list[str]:
    """Lines as a text-mode file reads them (\\n, \\r\\n and \\r end a line)."""
    return text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
