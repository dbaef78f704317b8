"""A mission: the ordered targets the law steers to ("for all targets", Algorithm 2)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import pairwise

from gpsnav.guidance.geodesy import distance_m


@dataclass(frozen=True)
class Waypoint:
    """One target: latitude and longitude (deg, WGS-84), altitude (m, as the file gives it)."""

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0
    seq: int | None = field(default=None, compare=False)
    """The file's own number for it (INDEX, doJumpId, …), as planners show it; None: unknown."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lat_deg) and -90.0 <= self.lat_deg <= 90.0):
            raise ValueError(f"latitude {self.lat_deg!r} outside -90..90")
        if not (math.isfinite(self.lon_deg) and -180.0 <= self.lon_deg <= 180.0):
            raise ValueError(f"longitude {self.lon_deg!r} outside -180..180")
        if not math.isfinite(self.alt_m):
            raise ValueError(f"altitude {self.alt_m!r} is not finite")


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
