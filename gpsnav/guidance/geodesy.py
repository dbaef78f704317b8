"""Geodesy for short-range navigation: NMEA degrees, angle wrapping, bearings, distances.

Pure functions, degrees in and out unless a name says otherwise. Equation numbers are
the paper's (SUST JECS vol. 16 no. 3, 2015); ``SPEC §n`` points at ``docs/SPEC.md``.
"""

from __future__ import annotations

import math
import re
from typing import Literal

EARTH_RADIUS_M = 6_371_008.8
"""Mean earth radius R1 of IUGG (m), used by the haversine distance and the reaching area."""

BearingMethod = Literal["great-circle", "equirect", "paper"]
BEARING_METHODS: tuple[BearingMethod, ...] = ("great-circle", "equirect", "paper")

_HEMISPHERE_SIGN = {"N": 1.0, "E": 1.0, "S": -1.0, "W": -1.0}


_DDMM = re.compile(r"\s*(\d*?)(\d{1,2}(?:\.\d*)?)\s*\Z", re.ASCII)
"""``(D)DDMM.MMMM`` as text: the degrees, then the last two digits before the point and the
decimals (minutes)."""


def ddmm_to_degrees(value: str | float, hemisphere: str) -> float:
    """NMEA ``(D)DDMM.MMMM`` plus hemisphere → signed decimal degrees (eq. 2); S and W < 0.

    ``DD + MM.MMMM / 60``. Refuses (ValueError) non-numbers, negative values, minutes
    ≥ 60 and hemispheres other than N, S, E, W. The paper also applies eq. 2 to the true
    course: that is an erratum, the course is already in degrees (SPEC §1.2).
    """
    sign = _HEMISPHERE_SIGN.get(hemisphere.strip().upper() if isinstance(hemisphere, str) else "")
    if sign is None:
        raise ValueError(f"bad hemisphere {hemisphere!r}: expected N, S, E or W")
    digits = _DDMM.match(value) if isinstance(value, str) else None
    if digits is not None:  # the digits decide: float rounding may carry 59.99… to 60
        degrees, minutes = float(digits[1] or 0), float(digits[2])
    else:
        try:
            raw = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"not a number: {value!r}") from None
        if not math.isfinite(raw) or raw < 0.0:
            raise ValueError(f"not a DDMM.MMMM value: {value!r}")
        degrees = math.floor(raw / 100.0)
        minutes = raw - 100.0 * degrees
    if minutes >= 60.0:
        raise ValueError(f"minutes {minutes:g} >= 60 in {value!r}")
    limit = 90.0 if hemisphere.strip().upper() in "NS" else 180.0
    result = degrees + minutes / 60.0
    if result > limit:
        raise ValueError(f"{value!r} {hemisphere} is beyond {limit:g} degrees")
    return sign * result


def wrap180(deg: float) -> float:
    """Angle (deg) → the same direction in (−180, 180] (deg).

    ``fmod`` is exact, and both corrections are exact by Sterbenz's lemma, so the
    result is idempotent: ``wrap180(wrap180(x)) == wrap180(x)``.
    """
    if -180.0 < deg <= 180.0:
        return deg  # already wrapped (fmod would return it unchanged): most calls, fast
    r = math.fmod(deg, 360.0)
    if r <= -180.0:
        r += 360.0
    elif r > 180.0:
        r -= 360.0
    return r


def wrap360(deg: float) -> float:
    """Angle (deg) → the same direction in [0, 360) (deg), as NMEA and MAVLink courses are."""
    r = math.fmod(deg, 360.0)
    if r < 0.0:
        r += 360.0
    return 0.0 if r >= 360.0 else r


def heading_error_deg(target_deg: float, course_deg: float) -> float:
    """Shortest turn from the true course to the target heading (deg); positive = turn right.

    ``error = target − true_course`` wrapped into (−180, 180] (SPEC §1.6), so the vehicle
    never makes a 300° right turn where a 60° left turn will do.
    """
    return wrap180(target_deg - course_deg)


def distance_m(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    """Great-circle distance (m) between two points (deg), haversine on a sphere of R1."""
    phi1, phi2 = math.radians(lat1), math.radians(lat2)
    dphi = phi2 - phi1
    dlam = math.radians(wrap180(lon2 - lon1))
    h = math.sin(dphi / 2.0) ** 2 + math.cos(phi1) * math.cos(phi2) * math.sin(dlam / 2.0) ** 2
    return 2.0 * EARTH_RADIUS_M * math.asin(math.sqrt(min(1.0, h)))


def bearing_deg(
    lat1: float, lon1: float, lat2: float, lon2: float, method: BearingMethod = "great-circle"
) -> float:
    """Target heading (deg, clockwise from true north, in (−180, 180]) from point 1 to 2.

    ``great-circle``: initial great-circle bearing, the paper's "correct way" (SPEC §1.5)
        θ = atan2(sin Δλ · cos φ2, cos φ1 · sin φ2 − sin φ1 · cos φ2 · cos Δλ).
    ``equirect``: the paper's flat triangle with a degree of longitude scaled by
        cos(mean latitude): θ = atan2(Δλ · cos φm, Δφ); exact enough for legs of a few km.
    ``paper``: the paper's formula exactly, θ = atan2(dLon, dLat) in raw degrees. It
        ignores the cos(latitude) scale (13° off at 51.5° N on a north-east leg) and does
        not wrap dLon, so it turns the long way across ±180° longitude, as the paper's MCU
        would.
    ``great-circle`` and ``equirect`` take the short way across the antimeridian.
    """
    if method == "great-circle":
        phi1, phi2 = math.radians(lat1), math.radians(lat2)
        dlam = math.radians(wrap180(lon2 - lon1))
        y = math.sin(dlam) * math.cos(phi2)
        x = math.cos(phi1) * math.sin(phi2) - math.sin(phi1) * math.cos(phi2) * math.cos(dlam)
        theta = math.atan2(y, x)
    elif method == "equirect":
        dlon_deg = wrap180(lon2 - lon1)
        theta = math.atan2(dlon_deg * math.cos(math.radians((lat1 + lat2) / 2.0)), lat2 - lat1)
    elif method == "paper":
        theta = math.atan2(lon2 - lon1, lat2 - lat1)
    else:
        raise ValueError(f"unknown bearing method {method!r}: expected one of {BEARING_METHODS}")
    return wrap180(math.degrees(theta))


def enu_offset_m(lat0: float, lon0: float, lat: float, lon: float) -> tuple[float, float]:
    """(east_m, north_m) of a point relative to an origin, local flat-earth (equirectangular).

    east = R · Δλ · cos φ0, north = R · Δφ, Δλ taken the short way. Good to a few cm over
    the few hundred metres around a waypoint where the reach and cross-track tests use it.
    """
    east = EARTH_RADIUS_M * math.radians(wrap180(lon - lon0)) * math.cos(math.radians(lat0))
    north = EARTH_RADIUS_M * math.radians(lat - lat0)
    return east, north


def destination(
    lat: float, lon: float, bearing_to_deg: float, dist_m: float
) -> tuple[float, float]:
    """Point (lat_deg, lon_deg) reached from (lat, lon) along a great circle (direct problem).

    φ2 = asin(sin φ1 cos δ + cos φ1 sin δ cos θ), λ2 = λ1 + atan2(sin θ sin δ cos φ1,
    cos δ − sin φ1 sin φ2), with δ = dist / R. The longitude is wrapped into (−180, 180].
    """
    phi1, lam1 = math.radians(lat), math.radians(lon)
    theta = math.radians(bearing_to_deg)
    delta = dist_m / EARTH_RADIUS_M
    sin_phi2 = math.sin(phi1) * math.cos(delta) + math.cos(phi1) * math.sin(delta) * math.cos(theta)
    phi2 = math.asin(max(-1.0, min(1.0, sin_phi2)))
    lam2 = lam1 + math.atan2(
        math.sin(theta) * math.sin(delta) * math.cos(phi1),
        math.cos(delta) - math.sin(phi1) * sin_phi2,
    )
    return math.degrees(phi2), wrap180(math.degrees(lam2))


def reach_box_deg(radius_m: float) -> float:
    """Half-width X (deg) of the paper's reaching box for a reach radius R (m) (eq. 4).

    X = R / R_earth in degrees of arc: 3 m → 2.7e-5°. The paper applies the same X to
    latitude and longitude.
    """
    return math.degrees(radius_m / EARTH_RADIUS_M)
