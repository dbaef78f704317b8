"""MAVLink GPS_RAW_INT → Fix (SPEC §3): degE7, cm/s and centidegrees into degrees and m/s."""

from __future__ import annotations

import math
from datetime import datetime, timezone
from typing import Any

from gpsnav.link.fix import Fix

UNKNOWN_U16 = 65535
"""GPS_RAW_INT's "unknown" for ``vel`` and ``cog`` (UINT16_MAX)."""

MIN_STEERING_FIX_TYPE = 2
"""GPS_FIX_TYPE_2D_FIX: below it (0 no GPS, 1 no fix) the position is not a measurement."""


GPS_EPOCH_MIN_US = 1_000_000_000 * 1_000_000
"""A GPS_RAW_INT time_usec at or above this (2001-09-09 UTC in µs) is UNIX time."""


def fix_from_gps_raw_int(msg: Any) -> Fix:
    """A GPS_RAW_INT message as a Fix; ``valid`` needs fix_type ≥ 2 and a real position.

    ``cog`` 65535 (unknown) gives ``course_deg`` None; ``vel`` 65535 gives 0 m/s, so the law
    holds neutral rather than steer on a course it cannot trust. A position outside ±90/±180°
    or exactly 0, 0 (receivers without a fix send zeros) is not valid.
    """
    lat_deg = msg.lat * 1e-7
    lon_deg = msg.lon * 1e-7
    valid = (
        msg.fix_type >= MIN_STEERING_FIX_TYPE
        and -90.0 <= lat_deg <= 90.0
        and -180.0 <= lon_deg <= 180.0
        and (msg.lat, msg.lon) != (0, 0)
    )
    course = None if msg.cog == UNKNOWN_U16 else msg.cog * 0.01
    speed = 0.0 if msg.vel == UNKNOWN_U16 else msg.vel * 0.01
    # ArduPilot's time_usec is UNIX time (µs) once the GPS has a time; else boot time / 0
    when = None
    if msg.time_usec >= GPS_EPOCH_MIN_US:
        when = datetime.fromtimestamp(msg.time_usec * 1e-6, timezone.utc)
    stamp_s = msg.time_usec * 1e-6 if msg.time_usec > 0 else None  # UNIX or boot time
    return Fix(lat_deg, lon_deg, course, speed, when, valid, stamp_s)


def ground_speed_from_global_position_int(msg: Any) -> float:
    """The autopilot's own ground speed estimate (m/s) in a GLOBAL_POSITION_INT: |(vx, vy)|,
    its north and east velocity in cm/s (ArduPilot's and PX4's EKF)."""
    return float(math.hypot(msg.vx, msg.vy)) * 0.01


def pose_from_global_position_int(msg: Any) -> tuple[float, float, float, float]:
    """The autopilot's own position and velocity estimate in a GLOBAL_POSITION_INT: (lat,
    lon deg; north, east m/s), from its lat, lon (1e-7 deg) and vx, vy (cm/s)."""
    return msg.lat * 1e-7, msg.lon * 1e-7, msg.vx * 0.01, msg.vy * 0.01
