"""One GPS position report, whatever the source (NMEA RMC now, MAVLink GPS_RAW_INT later)."""

from __future__ import annotations

from collections.abc import Callable
from datetime import datetime
from typing import NamedTuple

KNOT_MPS = 1852.0 / 3600.0
"""One knot in m/s: one nautical mile (1852 m, exact) per hour."""


class Fix(NamedTuple):
    """A GPS fix: position (deg), true course (deg) or None, ground speed (m/s), UTC time.

    Immutable; a NamedTuple, as one is built for every fix (a frozen dataclass takes twice
    as long to construct, a quarter of an NMEA sentence's parse).

    ``valid`` is the source's own verdict that the position is a real measurement; a fix
    with ``valid`` False is still reported so that "receiver alive, no fix" can be told
    apart from silence. ``course_deg`` is already in degrees in [0, 360): the paper's eq. 2
    does not apply to it (SPEC §1.2).
    """

    lat_deg: float
    lon_deg: float
    course_deg: float | None
    speed_mps: float
    time: datetime | None
    valid: bool
    stamp_s: float | None = None
    """The source's own time of the fix (s) on any epoch, for intervals between fixes: an
    autopilot's boot time (ArduPilot SITL's GPS_RAW_INT), else ``time`` as UNIX seconds."""


OnFix = Callable[[Fix, float], None]
"""``on_fix(fix, arrival_s)``: what a GPS source calls with each fix (arrival on its clock)."""
