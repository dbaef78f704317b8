"""GPX → :class:`Mission`, for gpsnav.link.missions.load_mission."""

from __future__ import annotations

import bisect
import re
from dataclasses import replace
from pathlib import Path

import gpxpy
import gpxpy.gpx

from gpsnav.guidance.mission import Mission, Skipped, Waypoint
from gpsnav.link.missions import MissionError, _Field, _point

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
