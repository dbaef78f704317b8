"""The service's clocks: the monotonic wall clock, or the vehicle's own time since boot.

``gpsnav run`` uses the monotonic clock. ``gpsnav sim`` uses the vehicle's clock: every
message that carries ``time_boot_ms`` (or GPS_RAW_INT's ``time_usec``) sets it, so timers
(refresh, GPS and link timeouts, release delays) run in simulated seconds and a lock-step run
behaves exactly as a real-time one, only faster. When the vehicle falls silent (a link
fault) the clock goes on at the vehicle's pacing rate (``idle_speedup`` × wall), so a
link-loss timeout still expires in simulated seconds.
"""

from __future__ import annotations

import time
from typing import Any, Protocol


class Clock(Protocol):
    """A source of "now" in seconds; ``observe`` sees every MAVLink message received."""

    def now(self) -> float: ...

    def observe(self, msg: Any) -> None: ...


class MonotonicClock:
    """Wall time (s) from ``time.monotonic``; ignores messages."""

    def now(self) -> float:
        return time.monotonic()

    def observe(self, msg: Any) -> None:
        return None


class VehicleClock:
    """Vehicle time since boot (s), made monotonic across reboots, extrapolated in silence."""

    def __init__(self, idle_speedup: float = 1.0, idle_after_s: float = 2.0) -> None:
        self.idle_speedup = idle_speedup
        """Simulated seconds per wall second while the vehicle sends nothing."""
        self.idle_after_s = idle_after_s
        """Wall seconds of silence before the clock starts to extrapolate."""
        self._vehicle_s = 0.0  # last time the vehicle reported, plus reboot offsets
        self._offset_s = 0.0  # added after a reboot so that time never runs backwards
        self._last_raw_s = 0.0
        self._wall_at_last = time.monotonic()
        self._now_s = 0.0
        self._seen = False  # nothing to extrapolate from until the vehicle has reported
        self._owed = False  # a fix is unanswered: a lock-step vehicle is waiting for us

    def observe(self, msg: Any) -> None:
        """Take the vehicle's time from a message that carries it."""
        raw_ms = getattr(msg, "time_boot_ms", None)
        if raw_ms is not None:
            raw_s = raw_ms * 1e-3
        elif msg.get_type() == "GPS_RAW_INT":
            raw_s = msg.time_usec * 1e-6
        else:
            return
        if raw_s + 1.0 < self._last_raw_s:  # the vehicle rebooted: boot time restarted at 0
            self._offset_s = self._now_s - raw_s
        self._last_raw_s = raw_s
        self._vehicle_s = raw_s + self._offset_s
        self._seen = True
        self._wall_at_last = time.monotonic()
        self._now_s = max(self._now_s, self._vehicle_s)

    def owe_answer(self, owed: bool) -> None:
        """The service left the last fix unanswered (True) or answered it (False). A
        lock-step vehicle stands still while a fix is owed, so its clock must too."""
        self._owed = owed

    def _extrapolated_s(self) -> float:
        """Wall seconds to extrapolate over: the silence beyond idle_after_s, 0 while the
        vehicle talks, has never talked, or waits for our answer."""
        if not self._seen or self._owed:
            return 0.0
        return max(0.0, time.monotonic() - self._wall_at_last - self.idle_after_s)

    def extrapolating(self) -> bool:
        """True when the vehicle has been silent long enough for the clock to extrapolate;
        until then every message advances it and wall-clock timers have nothing to add."""
        return self._extrapolated_s() > 0.0

    def now(self) -> float:
        """Simulated seconds: the vehicle's last time, or beyond it after a silence."""
        ahead_s = self._extrapolated_s()
        if ahead_s > 0.0:
            self._now_s = max(self._now_s, self._vehicle_s + ahead_s * self.idle_speedup)
        return self._now_s
