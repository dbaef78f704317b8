"""The orbit guard: a vehicle circling its target without getting closer gives it up.

Law-agnostic: it watches only the active target's index, the distance to it and the
vehicle's course, so any guidance law (the paper's, the track-following one) gets the same
guard from the navigator. A target inside the turn circle, or one the reaching rules can
never mark reached, would otherwise be circled until a pilot notices.

State: the active index, the distance (m) at which the vehicle last got closer by at least
``progress_m``, the net course change (deg, signed) since then, and the last course (deg).
"""

from __future__ import annotations

from dataclasses import dataclass

from gpsnav.guidance.geodesy import wrap180


@dataclass(frozen=True)
class OrbitParams:
    """When circling counts as an orbit."""

    max_turn_deg: float = 540.0
    """Net course change (deg, one way round) without getting closer: 1.5 turns."""
    progress_m: float = 1.0
    """Getting closer by at least this (m) than the last such point starts the count anew."""

    def __post_init__(self) -> None:
        if self.max_turn_deg < 360.0:
            raise ValueError(f"orbit turn must be >= 360 deg, got {self.max_turn_deg}")
        if self.progress_m <= 0.0:
            raise ValueError(f"orbit progress must be > 0 m, got {self.progress_m}")


class OrbitGuard:
    """Feed every fix's (target index, distance m, course deg or None); True = orbiting."""

    def __init__(self, params: OrbitParams | None = None) -> None:
        self.params = params or OrbitParams()
        self._index: int | None = None
        self._best_m = 0.0
        self._turned_deg = 0.0
        self._course_deg: float | None = None

    @property
    def turned_deg(self) -> float:
        """Net course change (deg, + = clockwise) since the vehicle last got closer."""
        return self._turned_deg

    def update(self, index: int, dist_m: float, course_deg: float | None) -> bool:
        """One fix: True once the net course change exceeds ``max_turn_deg`` without the
        distance to target ``index`` shrinking by ``progress_m``. A course of None (too
        slow, unknown) adds no turn. A new index starts afresh."""
        if index != self._index:
            self._index, self._best_m, self._turned_deg = index, dist_m, 0.0
            self._course_deg = course_deg
            return False
        if dist_m <= self._best_m - self.params.progress_m:
            self._best_m, self._turned_deg = dist_m, 0.0
        elif course_deg is not None and self._course_deg is not None:
            self._turned_deg += wrap180(course_deg - self._course_deg)
        if course_deg is not None:
            self._course_deg = course_deg
        return abs(self._turned_deg) > self.params.max_turn_deg

    def reset(self) -> None:
        """Forget the count (the target was given up, or the navigator paused)."""
        self._index = None
