"""QGC ``.plan`` (JSON) → :class:`Mission`, for gpsnav.link.missions.load_mission."""

from __future__ import annotations

import bisect
import json
import json.decoder
import json.scanner
import math
import re
from typing import Any

from gpsnav.guidance.mission import Mission
from gpsnav.link.missions import MissionError, _build, _Field, _home, _Item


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
