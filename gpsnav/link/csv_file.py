"""CSV (``lat,lon[,alt]`` or named columns) → :class:`Mission`, for
gpsnav.link.missions.load_mission."""

from __future__ import annotations

import csv
import re
from dataclasses import replace
from pathlib import Path

from gpsnav.guidance.mission import Mission, Waypoint
from gpsnav.link.missions import MissionError, _Field, _lines, _point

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
