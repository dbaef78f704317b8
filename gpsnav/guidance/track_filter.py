"""The track law's fix filters: position, course, and where the first fix was.

Position (first order, velocity-aided, against the GPS noise):
p̂ += v Δt + a · (p − p̂ − v Δt), a = max(Δt / τ, 1 / n) (τ = ``position_tau_s``, n the fixes
since the filter started: from a start the estimate is the mean of the fixes so far).
Course: χ̂ += κ V Δt + a · (χ − χ̂ − κ V Δt), a = max(Δt V² / ``course_tau_m2ps``, V² / Σ V²),
predicted on the arc the last byte commands (κ, 1/m) so a steady turn is not lagged. The GPS
course's noise is k / V, so a course weighs V²; Σ is over the courses since the filter
started, so from a start (a vehicle moving off, its first courses the slowest and noisiest)
the estimate is their V²-weighted mean, not the first course kept. Start: the first fix's
position as the mean of the fixes so far, each less its dead-reckoned travel since the first.

State: the last filtered fix, the last filtered course, the start sums.
"""

from __future__ import annotations

import math

from gpsnav.guidance.geodesy import enu_offset_m, wrap180, wrap360
from gpsnav.guidance.track_follow import offset, shift
from gpsnav.guidance.track_planner import u


class FixFilter:
    """The position and course filters (module doc)."""

    def __init__(self, position_tau_s: float, course_tau_m2ps: float) -> None:
        self.position_tau_s = position_tau_s
        self.course_tau_m2ps = course_tau_m2ps
        self._pos: tuple[float, float, float, float, float] | None = None
        # filtered fix: (time_s, lat_deg, lon_deg, course_deg, speed_mps)
        self.count = 0
        """Fixes in the filtered position since it (re)started."""
        self._course: tuple[float, float] | None = None  # filtered (time_s, course_deg)
        self.course_weight = 0.0
        """Σ V² (m²/s²) of the courses averaged since the course filter (re)started."""

    def position(
        self, lat: float, lon: float, course_deg: float | None, speed_mps: float, time_s: float
    ) -> tuple[float, float]:
        """One fix (deg, deg, deg or None, m/s, s) → the filtered position (deg)."""
        tau = self.position_tau_s
        last = self._pos
        self._pos = None if course_deg is None else (time_s, lat, lon, course_deg, speed_mps)
        dt = math.inf if last is None else time_s - last[0]
        if last is None or tau <= 0.0 or course_deg is None or not 0.0 < dt <= 1.0:
            self.count = 1
            return lat, lon
        # predicted with the mean of the two velocities (a turn's chord, not its tangent)
        mean_deg = last[3] + 0.5 * wrap180(course_deg - last[3])
        ds = 0.5 * (speed_mps + last[4]) * dt
        pred_lat, pred_lon = offset(last[1], last[2], mean_deg, ds)
        de, dn = enu_offset_m(pred_lat, pred_lon, lat, lon)
        self.count += 1
        a = min(1.0, max(dt / tau, 1.0 / self.count))
        flat, flon = shift(pred_lat, pred_lon, a * de, a * dn)
        self._pos = (time_s, flat, flon, course_deg, speed_mps)
        return flat, flon

    def start_sure(self, course_deg: float | None, start_fixes: int, min_speed_mps: float) -> bool:
        """A vehicle moving off (not yet at ``min_speed_mps`` since the first fix, the
        caller's to know), for at most ``start_fixes`` fixes with a course, is steered once
        its filtered course is as sure as one fix's at that speed: Σ V² of the courses
        averaged at least that speed squared, the course noise being k / V. A bicycle's
        radius does not depend on its speed; a boat driven straight to 1 m/s (2.2 s, 1.3 m)
        can have its first waypoint inside its turn circle by then. A vehicle that stays
        under ``min_speed_mps`` is held neutral after those fixes."""
        return (
            course_deg is not None
            and self.count <= start_fixes
            and self.course_weight >= min_speed_mps**2
        )

    def course(
        self, course_deg: float | None, speed_mps: float, time_s: float, kappa: float
    ) -> float | None:
        """One GPS course (deg or None) → the filtered course (deg), predicted on the arc of
        curvature ``kappa`` (1/m, the last byte's)."""
        last = self._course
        self._course = None if course_deg is None else (time_s, course_deg)
        c = self.course_tau_m2ps
        if course_deg is None:
            self.course_weight = 0.0
            return None
        dt = 0.0 if last is None else time_s - last[0]
        if last is None or c <= 0.0 or speed_mps <= 0.0 or not 0.0 < dt <= 1.0:
            self.course_weight = speed_mps * speed_mps  # (re)started at this course
            return course_deg
        pred = last[1] + math.degrees(kappa * speed_mps * dt)
        v2 = speed_mps * speed_mps
        self.course_weight += v2
        a = min(1.0, max(dt * v2 / c, v2 / self.course_weight))
        out = wrap360(pred + a * wrap180(course_deg - pred))
        self._course = (time_s, out)
        return out


class StartEstimate:
    """Where the first fix was (deg), from the fixes until the first plan (module doc)."""

    def __init__(self) -> None:
        self.first: tuple[float, float] | None = None
        self._sum = (0.0, 0.0, 0)  # Σ (fix − travel since the first) east, north m; n
        self._travel = (0.0, 0.0)  # travel (m east, north) since the first fix
        self._fix_s: float | None = None  # time (s) of the last fix in it

    def add(
        self, lat: float, lon: float, course_deg: float | None, speed_mps: float, time_s: float
    ) -> None:
        """One fix (deg, deg, deg or None, m/s, s): this fix less the travel since the first,
        dead-reckoned on the GPS velocities (a slow fix's as standing)."""
        if self.first is None:
            self.first = (lat, lon)
        te, tn = self._travel
        last, self._fix_s = self._fix_s, time_s
        if last is not None and course_deg is not None and 0.0 < time_s - last <= 1.0:
            ue, un = u(course_deg)
            ds = speed_mps * (time_s - last)
            te, tn = te + ds * ue, tn + ds * un
            self._travel = (te, tn)
        e, n = enu_offset_m(*self.first, lat, lon)
        se, sn, count = self._sum
        self._sum = (se + e - te, sn + n - tn, count + 1)

    def estimate(self, fallback: tuple[float, float]) -> tuple[float, float]:
        """The first fix's position (deg) as the mean of the fixes so far places it."""
        se, sn, count = self._sum
        if count == 0 or self.first is None:
            return fallback
        return shift(*self.first, se / count, sn / count)
