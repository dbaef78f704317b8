"""QGC ``.plan`` (JSON) → :class:`Mission`, for gpsnav.link.missions.load_mission."""

from __future__ import annotations

import bisect
import json
import json.decoder
import json.scanner
import math
import re
from dataclasses import replace
from typing import Any

from gpsnav.guidance.mission import Mission, Waypoint
from gpsnav.link.mission_build import MissionError, _build, _Field, _home, _Item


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


PLAN_VERSION = 1
"""The .plan file version QGroundControl writes and reads (PlanMasterController)."""
PLAN_MISSION_VERSION = 2
"""The version of a .plan's ``mission`` object (QGC's MissionController, MAVSDK's importer)."""
COMPLEX_NAMES = {
    "survey": "Survey",
    "CorridorScan": "Corridor Scan",
    "StructureScan": "Structure Scan",
    "fwLandingPattern": "Fixed Wing Landing Pattern",
    "vtolLandingPattern": "VTOL Landing Pattern",
}
"""QGC's complexItemType → the name its Plan view shows."""
GENERATED_ONLY_ON_UPLOAD = frozenset({"StructureScan", "fwLandingPattern", "vtolLandingPattern"})
"""Complex items whose waypoints QGC does not save in the file (only their outline and
settings); it generates them when it uploads the mission."""


def _load_plan(path: str, text: str) -> Mission:
    """QGC .plan: SimpleItems (params[4..6] or coordinate) and the items QGC generated for a
    Survey or Corridor Scan (``TransectStyleComplexItem.Items``), in order;
    plannedHomePosition as home. The older QGC ``.mission`` JSON too (no ``mission`` object)."""
    try:
        top = _json_with_lines(text)
    except json.JSONDecodeError as e:
        raise MissionError(path, f"JSON syntax: {e.msg} (column {e.colno})", e.lineno) from None
    except (ValueError, RecursionError) as e:  # a 5000-digit integer, nesting 1000 deep
        raise MissionError(path, f"JSON: {str(e)[:80] or type(e).__name__}") from None
    if isinstance(top, _LinedDict) and "mission" not in top and _is_old_mission(top):
        return _load_old_mission(path, top)
    if isinstance(top, _LinedDict) and top.get("fileType", "Plan") != "Plan":
        raise MissionError(
            path, f"fileType {top['fileType']!r} is not 'Plan'", top.line, "fileType"
        )
    mission = top.get("mission") if isinstance(top, _LinedDict) else None
    if not isinstance(mission, _LinedDict):
        line = top.line if isinstance(top, _LinedDict) else 1
        raise MissionError(path, "mission: missing or not an object", line, "mission")
    _check_version(path, top, "version", PLAN_VERSION, "a .plan file")
    _check_version(path, mission, "mission.version", PLAN_MISSION_VERSION, "a .plan's mission")
    raw_items = mission.get("items")
    if not isinstance(raw_items, list):
        raise MissionError(
            path, "mission.items: missing or not a list", mission.line, "mission.items"
        )
    home = _planned_home(path, mission, "mission.plannedHomePosition")
    return _build(path, home, _items(path, mission.line, raw_items, "mission.items"))


def _check_version(path: str, obj: _LinedDict, name: str, wanted: int, what: str) -> None:
    """Refuse a ``version`` other than ``wanted``, as QGroundControl and MAVSDK do; a file
    without one is read (gpsnav's tests and hand-written plans leave it out)."""
    key = name.rpartition(".")[2]
    if key not in obj or (type(obj[key]) is int and obj[key] == wanted):
        return
    raise MissionError(
        path,
        f"{name} {obj[key]!r} is not supported: QGroundControl writes and reads {what} of "
        f"version {wanted} (save the file again with QGroundControl)",
        obj.line,
        name,
    )


def _planned_home(path: str, mission: _LinedDict, name: str) -> Waypoint | None:
    """``plannedHomePosition``: [lat, lon, alt] (or, in an old .mission, an item with a
    ``coordinate``) → home; None when absent or 0, 0."""
    planned = mission.get("plannedHomePosition")
    line = mission.line
    if isinstance(planned, _LinedDict):  # the old .mission: a mission item
        line, name, planned = planned.line, f"{name}.coordinate", planned.get("coordinate")
    if planned is None:
        return None
    f_home = tuple(
        _Field(f"{name}[{i}]", w) for i, w in enumerate(("latitude", "longitude", "altitude"))
    )
    if not isinstance(planned, list) or len(planned) != 3:
        raise f_home[0].error(path, line, "expected [latitude, longitude, altitude]")
    lat, lon, alt = (_plan_number(path, line, f, v) for f, v in zip(f_home, planned, strict=True))
    return _home(path, line, f_home, lat, lon, 0.0 if math.isnan(alt) else alt)


def _items(path: str, line: int, raw_items: list[Any], prefix: str) -> list[_Item]:
    """A mission's item list → _Items in flying order, complex items expanded."""
    items: list[_Item] = []
    for i, item in enumerate(raw_items):
        where = f"{prefix}[{i}]"
        if not isinstance(item, _LinedDict):
            raise MissionError(path, f"{where} is not an object", line, where)
        kind = item.get("type")
        if kind == "ComplexItem":
            items += _complex_items(path, item, where, len(items) + 1)
        elif kind == "SimpleItem" or (kind == "missionItem" and prefix == "items"):
            items.append(_simple_item(path, item, where, len(items) + 1))
        else:
            raise MissionError(path, f"{where}: type {kind!r} is not SimpleItem", item.line, where)
    return items


def _complex_items(path: str, item: _LinedDict, where: str, first_seq: int) -> list[_Item]:
    """The items QGC generated for a complex item and saved with it, each marked with the
    complex item; a complex item saved without them is refused, saying how to get them."""
    kind = item.get("complexItemType")
    name = COMPLEX_NAMES.get(kind) if isinstance(kind, str) else None
    name = name or f"ComplexItem {kind!r}"
    inner = item.get("TransectStyleComplexItem")
    generated = inner.get("Items") if isinstance(inner, _LinedDict) else None
    key = f"{where}.TransectStyleComplexItem.Items"
    if generated is None and isinstance(item.get("Items"), list):
        generated, key = item["Items"], f"{where}.Items"
    if not isinstance(generated, list) or not generated:
        if kind in GENERATED_ONLY_ON_UPLOAD:
            how = (
                "QGroundControl saves only its outline and settings and generates its "
                "waypoints when it uploads the mission: upload it with QGroundControl, "
                "download it back from the vehicle and save that plan (it holds waypoints)"
            )
        else:
            how = (
                f"it holds no generated items ({key.rpartition('.')[0]}.Items): open the "
                "plan in QGroundControl and save it, which writes them"
            )
        raise MissionError(path, f"{where} is a {name}: {how}", item.line, where)
    origin = f"{name}, line {item.line} ({where})"
    out: list[_Item] = []
    for k, sub in enumerate(generated):
        sub_where = f"{key}[{k}]"
        if not isinstance(sub, _LinedDict) or sub.get("type", "SimpleItem") != "SimpleItem":
            line = sub.line if isinstance(sub, _LinedDict) else item.line
            raise MissionError(path, f"{sub_where} is not a SimpleItem", line, sub_where)
        out.append(replace(_simple_item(path, sub, sub_where, first_seq + k), origin=origin))
    return out


def _simple_item(path: str, item: _LinedDict, where: str, default_seq: int) -> _Item:
    """A SimpleItem (params[7], or params[4] + coordinate; the old .mission's missionItem:
    param1..param4 + coordinate) → _Item; ``doJumpId`` (old: ``id``) is its number."""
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
    seq = item.get("doJumpId", item.get("id"))  # the number QGC shows; home 0, first item 1
    seq = seq if isinstance(seq, int) and not isinstance(seq, bool) else default_seq
    params = item.get("params")
    raw12 = params[:2] if isinstance(params, list) else [item.get("param1"), item.get("param2")]
    p1, p2 = (
        float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else math.nan
        for v in (list(raw12) + [0, 0])[:2]
    )
    return _Item(item.line, label, seq, command, frame, lat, lon, alt, (p1, p2), fields)


def _is_old_mission(top: _LinedDict) -> bool:
    """QGC's ``.mission`` JSON (before .plan): ``fileType`` "Mission", or the items at the
    top level beside ``plannedHomePosition`` / ``MAV_AUTOPILOT`` / ``complexItems``."""
    if top.get("fileType") == "Mission":
        return True
    return isinstance(top.get("items"), list) and any(
        k in top for k in ("plannedHomePosition", "MAV_AUTOPILOT", "complexItems")
    )


def _load_old_mission(path: str, top: _LinedDict) -> Mission:
    """QGC's older ``.mission`` JSON, which QGroundControl still opens: ``items`` (V1
    ``missionItem``s with param1..4 + coordinate, or SimpleItems), ``plannedHomePosition``
    (an item, or [lat, lon, alt]); its separate ``complexItems`` (V1 surveys) are refused."""
    raw_items = top.get("items")
    if not isinstance(raw_items, list):
        raise MissionError(path, "old QGC .mission file: items missing or not a list", top.line)
    complex_items = top.get("complexItems")
    if isinstance(complex_items, list) and complex_items:
        raise MissionError(
            path,
            f"old QGC .mission file with {len(complex_items)} complexItems (surveys): gpsnav "
            "does not read them; open the file in QGroundControl and save it as a .plan, "
            "which holds their waypoints",
            top.line,
            "complexItems",
        )
    home = _planned_home(path, top, "plannedHomePosition")
    return _build(path, home, _items(path, top.line, raw_items, "items"))
