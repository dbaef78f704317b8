"""GPX → :class:`Mission`, for gpsnav.link.missions.load_mission."""

from __future__ import annotations

import bisect
import re
from dataclasses import replace
from pathlib import Path
from xml.etree import ElementTree

import gpxpy
import gpxpy.gpx

from gpsnav.guidance.mission import Mission, Skipped, Waypoint
from gpsnav.link.mission_build import MissionError, _Field, _point

_GPX_KINDS = (("rtept", "route point"), ("wpt", "waypoint"), ("trkpt", "track point"))


def _gpx_tags(text: str, tag: str) -> list[tuple[int, str]]:
    """(line, attributes) of every ``<tag ...>`` in document order (gpxpy keeps no lines)."""
    pattern = re.compile(rf"<(?:[\w.-]+:)?{tag}\b([^>]*)>")
    newlines = [m.start() for m in re.finditer("\n", text)]
    return [
        (bisect.bisect_left(newlines, m.start()) + 1, m.group(1)) for m in pattern.finditer(text)
    ]


GPX_POINTS = ("auto", "route", "waypoints", "track")
"""What ``--gpx-points`` may choose: auto (the route points, else the waypoints, else the
track points) or one kind."""
_KIND_OF = {"route": "rtept", "waypoints": "wpt", "track": "trkpt"}

_Point = gpxpy.gpx.GPXWaypoint | gpxpy.gpx.GPXRoutePoint | gpxpy.gpx.GPXTrackPoint


def _short(e: BaseException) -> str:
    """An exception's message on one line, at most 100 characters (lxml can quote a page)."""
    text = " ".join(str(e).split()) or type(e).__name__
    return text if len(text) <= 100 else text[:97] + "..."


def _parse(path: str, text: str) -> gpxpy.gpx.GPX:
    """gpxpy.parse, every failure a MissionError with the line where the XML is broken."""
    try:
        return gpxpy.parse(text)
    except gpxpy.gpx.GPXXMLSyntaxException as e:
        position = getattr(e.__cause__, "position", None)
        line = position[0] if position else _syntax_line(text)
        raise MissionError(path, f"GPX/XML syntax: {_short(e.__cause__ or e)}", line) from None
    except gpxpy.gpx.GPXException as e:
        _refuse_point(path, text)
        raise MissionError(path, f"GPX: {_short(e)}") from None
    except Exception as e:  # lxml's ValueError on a broken namespace, …: never a traceback
        raise MissionError(path, f"GPX/XML: {_short(e)}", _syntax_line(text)) from None


def _syntax_line(text: str) -> int | None:
    """The line where the standard library's XML parser finds the text broken, if it does."""
    try:
        ElementTree.fromstring(text)
    except ElementTree.ParseError as e:
        return int(e.position[0])
    except Exception:  # noqa: BLE001 - only a line for the message is wanted here
        return None
    return None


def _refuse_point(path: str, text: str) -> None:
    """Raise the MissionError naming the point gpxpy refused (a lat or lon not a number)."""
    for tag, _ in _GPX_KINDS:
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


def _groups(gpx: gpxpy.gpx.GPX) -> dict[str, list[tuple[str, list[_Point]]]]:
    """Per tag, the named groups of points in document order: every route, the waypoints
    (one group), every track (its segments joined)."""
    return {
        "rtept": [(r.name or "", list(r.points)) for r in gpx.routes],
        "wpt": [("", list(gpx.waypoints))] if gpx.waypoints else [],
        "trkpt": [(t.name or "", [p for s in t.segments for p in s.points]) for t in gpx.tracks],
    }


def _named(tag: str, k: int, name: str, points: list[_Point]) -> str:
    what = "route" if tag == "rtept" else "track"
    return f"{what} {k + 1}{f' {name!r}' if name else ''} ({len(points)} points)"


def _choose(
    path: str, tag: str, groups: list[tuple[str, list[_Point]]], route: str | None
) -> tuple[int, list[str]]:
    """Which route (or track) to fly: ``route`` by name or number (1-based), else the first;
    the notes when there was a choice."""
    names = [_named(tag, k, n, p) for k, (n, p) in enumerate(groups)]
    what = "route" if tag == "rtept" else "track"
    if route is not None:
        k = int(route) - 1 if route.strip().isdigit() else None
        if k is None:
            matches = [i for i, (n, _) in enumerate(groups) if n == route]
            matches = matches or [
                i for i, (n, _) in enumerate(groups) if n.lower() == route.lower()
            ]
            k = matches[0] if matches else None
        if k is None or not 0 <= k < len(groups):
            raise MissionError(
                path, f"--route {route!r}: no such {what}; the file holds {'; '.join(names)}"
            )
        return k, []
    if len(groups) == 1:
        return 0, []
    return 0, [
        f"the file holds {len(groups)} {what}s: {'; '.join(names)}; {what} 1 is flown, "
        "--route NAME|N chooses another"
    ]


def _load_gpx(path: str, text: str, route: str | None = None, gpx_points: str = "auto") -> Mission:
    """GPX: the points of one route (the first, or ``route``), else the waypoints, else one
    track; or the kind ``gpx_points`` names. The rest is listed as skipped, and a choice
    the user may not expect (several routes, a long track left for waypoints) is a note."""
    gpx = _parse(path, text)
    groups = _groups(gpx)
    if gpx_points not in GPX_POINTS:
        raise MissionError(path, f"--gpx-points {gpx_points!r}: not one of {GPX_POINTS}")
    if gpx_points == "auto":
        tag = next((t for t, _ in _GPX_KINDS if any(p for _, p in groups[t])), None)
        if tag is None:
            raise MissionError(
                path, "GPX holds no route (rtept), waypoint (wpt) or track (trkpt) points"
            )
    else:
        tag = _KIND_OF[gpx_points]
        if not any(p for _, p in groups[tag]):
            raise MissionError(path, f"--gpx-points {gpx_points}: the file holds no <{tag}> points")
    what = dict(_GPX_KINDS)[tag]
    notes: list[str] = []
    k = 0
    if tag != "wpt":
        k, notes = _choose(path, tag, groups[tag], route)
    elif route is not None:
        notes.append(f"--route {route!r} is not used: the waypoints (<wpt>) are flown")
    points = groups[tag][k][1]
    if not points:
        raise MissionError(path, f"{_named(tag, k, *groups[tag][k])} holds no <{tag}> points")
    lines = [line for line, _ in _gpx_tags(text, tag)]
    before = sum(len(p) for _, p in groups[tag][:k])
    if len(lines) != sum(len(p) for _, p in groups[tag]):
        lines = []  # a tag the regular expression cannot see (CDATA, a comment): no lines
    fields = (
        _Field("lat", f"<{tag}> latitude"),
        _Field("lon", f"<{tag}> longitude"),
        _Field("ele", f"<{tag}> elevation"),
    )
    targets: list[Waypoint] = []
    for i, p in enumerate(points):
        line = lines[before + i] if lines else None
        point = _point(path, line, fields, p.latitude, p.longitude, p.elevation or 0.0)
        targets.append(replace(point, seq=i + 1))
    skipped = [
        Skipped(None, _named(tag, j, n, p), f"{_named(tag, k, *groups[tag][k])} is flown")
        for j, (n, p) in enumerate(groups[tag])
        if j != k
    ]
    for t, _ in _GPX_KINDS:
        other = sum(len(p) for _, p in groups[t])
        if t == tag or not other:
            continue
        skipped.append(Skipped(None, f"{other} <{t}>", f"the {what}s (<{tag}>) are flown"))
        if gpx_points == "auto" and t == "trkpt" and other > len(points):
            notes.append(
                f"the {len(points)} {what}s (<{tag}>) are flown; the file also holds a track "
                f"of {other} points, not flown (--gpx-points track to fly it)"
            )
    return Mission(tuple(targets), None, Path(path).name, tuple(skipped), tuple(notes))
