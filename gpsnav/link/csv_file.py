"""CSV (``lat,lon[,alt]`` or named columns) → :class:`Mission`, for
gpsnav.link.missions.load_mission."""

from __future__ import annotations

import csv
import re
from dataclasses import replace
from pathlib import Path

from gpsnav.guidance.mission import Mission, Skipped, Waypoint
from gpsnav.link.mission_build import MissionError, _Field, _lines, _point

_CSV_NAMES = {
    "lat": "lat", "latitude": "lat", "lat_deg": "lat", "y": "lat",
    "lon": "lon", "lng": "lon", "long": "lon", "longitude": "lon", "lon_deg": "lon", "x": "lon",
    "alt": "alt", "altitude": "alt", "alt_m": "alt", "ele": "alt", "elevation": "alt",
    "height": "alt",
    "seq": "seq", "id": "seq", "pid": "seq", "index": "seq", "wp": "seq", "no": "seq", "#": "seq",
    "n/s": "ns", "ns": "ns", "lat_ref": "ns", "latref": "ns", "latitude_ref": "ns",
    "e/w": "ew", "ew": "ew", "lon_ref": "ew", "lonref": "ew", "longitude_ref": "ew",
}  # fmt: skip
"""Header names (lower case, units in brackets dropped: ``Latitude (deg)``) → column role.
``ns`` / ``ew``: the hemisphere of a logger's unsigned latitude / longitude (``N``, ``W``).
docs/missions.md lists every name (tests/test_mission_files.py checks)."""
_CSV_WHAT = {
    "lat": "latitude", "lon": "longitude", "alt": "altitude", "seq": "number",
    "ns": "latitude hemisphere, N or S", "ew": "longitude hemisphere, E or W",
}  # fmt: skip
_HEMISPHERES = {
    "ns": {"n": 1.0, "north": 1.0, "s": -1.0, "south": -1.0},
    "ew": {"e": 1.0, "east": 1.0, "w": -1.0, "west": -1.0},
}
"""A hemisphere cell (lower case) → the sign it gives its unsigned coordinate."""
_SIGNED = {"ns": "lat", "ew": "lon"}
_NUMBER = re.compile(
    r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|[+-]?(?:nan|inf(?:inity)?)", re.I | re.ASCII
)
"""A number as a spreadsheet or logger writes it (ASCII digits; NaN/inf so that they are
named when refused): not every string Python's float() takes (``1_5``, other scripts'
digits) — a position is read only as it is written."""
_ZERO_ZERO = "at 0, 0: no position (a logger writes it before its first fix)"


def _is_number(text: str) -> bool:
    return _NUMBER.fullmatch(text) is not None


def _csv_role(name: str) -> str | None:
    """A header cell → its role (lat, lon, alt, seq, ns, ew) or None for a column not used."""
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


def _hemisphere_row(values: list[str]) -> bool:
    """``28.649061,N,17.896196,W[,alt]``: a logger's row without a header."""
    return (
        len(values) in (4, 5)
        and values[1].lower() in _HEMISPHERES["ns"]
        and values[3].lower() in _HEMISPHERES["ew"]
    )


def _headerless(values: list[str]) -> dict[str, int] | None:
    """The columns of a row without a header: lat,lon[,alt] or lat,N/S,lon,E/W[,alt]."""
    if len(values) in (2, 3):
        return dict(zip(("lat", "lon", "alt"), range(len(values)), strict=False))
    if _hemisphere_row(values):
        return dict(zip(("lat", "ns", "lon", "ew", "alt"), range(len(values)), strict=False))
    return None


def _fits(values: list[str], header: list[str]) -> bool:
    """A row fits its header: as wide, or differing only by empty cells at the end (a
    logger's header ends with a comma its rows do not have, or the other way round)."""
    return len(values) >= _used(header) and not any(values[len(header) :])


def _widths(header: list[str]) -> str:
    """The row widths a header allows, as text: "3", or "3 to 4" when it ends with ","."""
    used = _used(header)
    return f"{used}" if used == len(header) else f"{used} to {len(header)}"


def _used(header: list[str]) -> int:
    """The header's width without the empty names it ends with."""
    used = len(header)
    while used and not header[used - 1]:
        used -= 1
    return used


def _row(
    path: str, number: int, values: list[str], wanted: dict[str, int], header: list[str]
) -> dict[str, float]:
    """The cells of one row by role, as numbers; hemispheres applied to lat and lon."""

    def field(role: str) -> _Field:
        k = wanted[role]
        return _Field(header[k] if header and header[k] else role, _CSV_WHAT[role])

    row: dict[str, float] = {}
    for role, k in wanted.items():
        cell = values[k] if k < len(values) else ""
        if role in _HEMISPHERES:
            sign = _HEMISPHERES[role].get(cell.lower())
            if sign is None:
                letters = "N or S" if role == "ns" else "E or W"
                raise field(role).error(path, number, f"{cell!r} is not {letters}")
            row[role] = sign
        elif role == "alt" and not cell:
            row[role] = 0.0  # unknown (GPSBabel leaves it empty); not used for steering
        elif not _is_number(cell):
            raise field(role).error(path, number, f"{cell!r} is not a number")
        else:
            row[role] = float(cell)
    for ref, role in _SIGNED.items():
        if ref not in row:
            continue
        value, sign = row[role], row[ref]
        if value < 0.0 and sign > 0.0:
            side = "N" if ref == "ns" else "E"
            raise field(role).error(
                path,
                number,
                f"{values[wanted[role]]!r} is signed, but {field(ref).name!r} says {side}: "
                "which hemisphere is meant?",
            )
        row[role] = value if value < 0.0 else sign * value
    return row


def _load_csv(path: str, text: str) -> Mission:
    """``lat,lon[,alt]`` or ``lat,N,lon,W[,alt]`` rows, or any columns a header names (lat,
    Latitude (deg), lon, alt, N/S, E/W, pid/seq…; other columns not used); ``#`` lines
    skipped; a row at 0, 0 skipped and listed."""
    columns: dict[str, int] | None = None
    header: list[str] = []
    header_line = 0
    targets: list[Waypoint] = []
    skipped: list[Skipped] = []
    rows = 0
    for number, raw in enumerate(_lines(text), start=1):
        if not raw.strip() or raw.lstrip().startswith("#"):
            continue
        try:
            values = [v.strip() for v in next(csv.reader([raw], strict=True))]
        except csv.Error as e:
            raise MissionError(path, f"CSV: {e}", number) from None
        words = not any(_is_number(v) for v in values) and any(c.isalpha() for c in raw)
        if columns is None and not rows and words:
            columns, header, header_line = _csv_header(path, number, values), values, number
            continue
        wanted = _headerless(values) if columns is None else columns
        if wanted is None or (columns is not None and not _fits(values, header)):
            want = (
                "2 or 3 (lat,lon[,alt]) or 4 or 5 (lat,N|S,lon,E|W[,alt])"
                if columns is None
                else f"{_widths(header)} as the header on line {header_line} names"
            )
            raise MissionError(
                path, f"{len(values)} comma-separated fields, expected {want}", number
            )
        rows += 1
        row = _row(path, number, values, wanted, header)
        seq = row.get("seq")
        number_in_file = int(seq) if seq is not None and seq.is_integer() else rows
        if row["lat"] == 0.0 and row["lon"] == 0.0:
            skipped.append(Skipped(number_in_file, "row", _ZERO_ZERO, f"line {number}"))
            continue
        fields = tuple(_Field(n, _CSV_WHAT[n]) for n in ("lat", "lon", "alt"))
        point = _point(path, number, fields, row["lat"], row["lon"], row.get("alt", 0.0))
        targets.append(replace(point, seq=number_in_file))
    if not targets:
        raise MissionError(path, "no waypoints: the CSV holds no lat,lon row")
    return Mission(tuple(targets), None, Path(path).name, tuple(skipped))
