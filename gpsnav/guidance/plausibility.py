"""Is a GPS fix physically possible after the last good one? A guard, no I/O.

A fix that reports an impossible speed, or lies further from the last good fix than the
vehicle could have gone at ``max_speed_mps`` in the time between them (plus GLITCH_SLACK_M of
receiver noise), is implausible: the navigator counts and logs it and never steers on it.
Rover SITL reports longitude ≈ 0 for one fix whenever the vehicle crosses ±180°: a 16 000 km
jump. If the rejected fixes agree with one another for CONFIRM_FIXES in a row, the vehicle
really is there (the last good fix was the glitch) and the newest is taken as good.
"""

from __future__ import annotations

from dataclasses import dataclass

from gpsnav.guidance.geodesy import distance_m

GLITCH_SLACK_M = 10.0
"""Distance (m) any two fixes may disagree by beyond the speed limit: receiver noise."""
CONFIRM_FIXES = 5
"""Consecutive mutually plausible rejected fixes after which their position is believed."""


@dataclass(frozen=True, slots=True)
class Seen:
    """A fix's position (deg) and time (s): the law's, from the fixes' own stamps (FixClock)."""

    lat_deg: float
    lon_deg: float
    time_s: float


def implausible(prev: Seen | None, fix: Seen, speed_mps: float, max_speed_mps: float) -> str | None:
    """Why ``fix`` (reporting ``speed_mps``) cannot follow ``prev``; None when it can."""
    if speed_mps > max_speed_mps:
        return f"reported speed {speed_mps:.1f} m/s above {max_speed_mps:g} m/s"
    if prev is None:
        return None
    dt_s = max(fix.time_s - prev.time_s, 0.0)
    dist_m = distance_m(prev.lat_deg, prev.lon_deg, fix.lat_deg, fix.lon_deg)
    if dist_m > max_speed_mps * dt_s + GLITCH_SLACK_M:
        return (
            f"{dist_m:.0f} m from the last good fix in {dt_s:.2f} s "
            f"(more than {max_speed_mps:g} m/s)"
        )
    return None


class FixGate:
    """The last good fix and the verdict on each new one (see the module doc)."""

    def __init__(self, max_speed_mps: float) -> None:
        self.max_speed_mps = max_speed_mps
        self.rejected = 0
        """Fixes refused so far."""
        self._good: Seen | None = None
        self._last_rejected: Seen | None = None
        self._streak = 0

    def check(self, fix: Seen, speed_mps: float) -> str | None:
        """None when ``fix`` is plausible (it becomes the last good one), else why not."""
        why = implausible(self._good, fix, speed_mps, self.max_speed_mps)
        if why is None:
            self._good, self._last_rejected, self._streak = fix, None, 0
            return None
        agrees = implausible(self._last_rejected, fix, speed_mps, self.max_speed_mps) is None
        self._streak = self._streak + 1 if agrees and self._last_rejected is not None else 1
        self._last_rejected = fix
        if self._streak >= CONFIRM_FIXES and speed_mps <= self.max_speed_mps:
            self._good, self._last_rejected, self._streak = fix, None, 0
            return None
        self.rejected += 1
        return why
