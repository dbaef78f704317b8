"""A mission: the ordered targets the law steers to ("for all targets", Algorithm 2)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import pairwise
from typing import Any

from gpsnav.guidance.geodesy import bearing_deg, distance_m, enu_offset_m


@dataclass(frozen=True)
class Waypoint:
    """One target: latitude and longitude (deg, WGS-84), altitude (m, as the file gives it)."""

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0
    seq: int | None = field(default=None, compare=False)
    """The file's own number for it (INDEX, doJumpId, …), as planners show it; None: unknown."""
    speed_mps: float | None = field(default=None, compare=False)
    """The speed (m/s) of the leg to it, set by a DO_CHANGE_SPEED before it in the mission
    (and on until the next one); None: the run's own (``--speed``)."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lat_deg) and -90.0 <= self.lat_deg <= 90.0):
            raise ValueError(f"latitude {self.lat_deg!r} outside -90..90")
        if not (math.isfinite(self.lon_deg) and -180.0 <= self.lon_deg <= 180.0):
            raise ValueError(f"longitude {self.lon_deg!r} outside -180..180")
        if not math.isfinite(self.alt_m):
            raise ValueError(f"altitude {self.alt_m!r} is not finite")
        if self.speed_mps is not None and not (
            math.isfinite(self.speed_mps) and self.speed_mps > 0.0
        ):
            raise ValueError(f"speed {self.speed_mps!r} m/s is not a positive number")


@dataclass(frozen=True)
class Skipped:
    """An item of the file that is not a target: its number in the file (None: no number),
    the command (``DO_JUMP``, ``<trkpt>``), why, and where (``line 7``) for the log line."""

    seq: int | None
    command: str
    reason: str
    where: str = ""

    def __str__(self) -> str:
        what = f"{self.command} #{self.seq}" if self.seq is not None else self.command
        return (
            f"{self.where}: {what} skipped: {self.reason}"
            if self.where
            else (f"{what} skipped: {self.reason}")
        )


@dataclass(frozen=True)
class Mission:
    """Waypoints in the order to reach them, and the home (start) position when known."""

    waypoints: tuple[Waypoint, ...]
    home: Waypoint | None = None
    name: str = ""
    skipped: tuple[Skipped, ...] = ()
    """What the file held that is not a target (DO_* commands, …), one log line each."""

    def __post_init__(self) -> None:
        if not self.waypoints:
            raise ValueError(f"mission {self.name or '(unnamed)'} has no waypoints")

    def seq(self, index: int) -> int:
        """The file's own number of waypoint ``index`` (0-based); index + 1 when the file has
        none (planners number home 0, the first waypoint 1)."""
        seq = self.waypoints[index].seq
        return index + 1 if seq is None else seq

    def label(self, index: int) -> str:
        """How logs and summaries name waypoint ``index``: its file number, e.g. "#3"."""
        return f"#{self.seq(index)}"

    def far_start(self, lat_deg: float, lon_deg: float, limit_m: float) -> str | None:
        """Why waypoint 0 is implausibly far (more than ``limit_m``) from a vehicle at
        (lat_deg, lon_deg): a lat/lon swap or the wrong file; None when it is not."""
        wp = self.waypoints[0]
        dist = distance_m(lat_deg, lon_deg, wp.lat_deg, wp.lon_deg)
        if dist <= limit_m:
            return None
        return (
            f"waypoint {self.label(0)} is {dist / 1e3:.1f} km from the vehicle (more than "
            f"{limit_m / 1e3:g} km: a lat/lon swap or the wrong file?); allow_far_start "
            "(--allow-far-start) to fly it anyway"
        )

    def ideal_length_m(self, start: Waypoint | None = None) -> float:
        """Sum of great-circle legs (m) from ``start`` (default: home) through every waypoint."""
        points = list(self.waypoints)
        origin = start or self.home
        if origin is not None:
            points.insert(0, origin)
        return sum(
            distance_m(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg) for a, b in pairwise(points)
        )


DUPLICATE_M = 0.5
"""Consecutive waypoints closer than this (m) are reported as duplicates."""


def inside_turn_circle(
    before: Waypoint, at: Waypoint, point: Waypoint, turn_radius_m: float
) -> bool:
    """True when ``point`` lies inside either turn circle (radius m) of a vehicle at ``at``
    heading along the leg ``before`` → ``at``: it cannot be flown through from there."""
    heading = bearing_deg(before.lat_deg, before.lon_deg, at.lat_deg, at.lon_deg)
    east, north = enu_offset_m(at.lat_deg, at.lon_deg, point.lat_deg, point.lon_deg)
    rad = math.radians(heading)
    right_e, right_n = math.cos(rad), -math.sin(rad)  # unit vector 90° right of the heading
    return any(
        math.hypot(east - side * turn_radius_m * right_e, north - side * turn_radius_m * right_n)
        < turn_radius_m
        for side in (1.0, -1.0)
    )


def describe(
    mission: Mission,
    home: Waypoint | None,
    turn_radius_m: float,
    far_start_m: float,
    vehicle: str = "vehicle",
) -> dict[str, Any]:
    """What will be flown, as ``gpsnav mission --json`` prints it: home (or None), every
    waypoint by the file's number (with the speed of the leg to it, m/s, a DO_CHANGE_SPEED's;
    None: the run's), every skipped item, the legs' total length (m, from home
    when known) and warnings (far first waypoint, duplicates, a point inside the turn circle
    of radius ``turn_radius_m`` of a ``vehicle``)."""
    wps = mission.waypoints
    warnings: list[str] = []
    if home is not None:
        far = mission.far_start(home.lat_deg, home.lon_deg, far_start_m)
        if far is not None:
            warnings.append(far.replace("from the vehicle", "from home"))
    points = ([home] if home is not None else []) + list(wps)
    offset = len(points) - len(wps)  # points[k + offset] is waypoint k
    for k in range(1, len(wps)):
        a, b = wps[k - 1], wps[k]
        gap_m = distance_m(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg)
        if gap_m < DUPLICATE_M:
            warnings.append(
                f"waypoint {mission.label(k)} repeats {mission.label(k - 1)} ({gap_m:.1f} m "
                "apart): it is passed at once after it"
            )
            continue
        before = points[k - 2 + offset] if k - 2 + offset >= 0 else None
        if (
            before is not None
            and distance_m(before.lat_deg, before.lon_deg, a.lat_deg, a.lon_deg) >= DUPLICATE_M
            and inside_turn_circle(before, a, b, turn_radius_m)
        ):
            warnings.append(
                f"waypoint {mission.label(k)} is inside the {vehicle}'s turn circle at "
                f"{mission.label(k - 1)} (radius {turn_radius_m:g} m, {gap_m:.1f} m away): "
                "reached by passing it, not through it"
            )
    return {
        "home": None if home is None else {"lat_deg": home.lat_deg, "lon_deg": home.lon_deg},
        "waypoints": [
            {
                "seq": mission.seq(k),
                "lat_deg": w.lat_deg,
                "lon_deg": w.lon_deg,
                "speed_mps": w.speed_mps,
            }
            for k, w in enumerate(wps)
        ],
        "skipped": [
            {"seq": s.seq, "command": s.command, "reason": s.reason} for s in mission.skipped
        ],
        "legs_m": round(mission.ideal_length_m(home), 1),
        "warnings": warnings,
    }
