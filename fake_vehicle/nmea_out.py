"""NMEA 0183 sentences a GPS receiver would send: ``$GPRMC`` and ``$GPGGA`` (SPEC §4).

Pure formatting, no I/O. Positions to 1e-5 minute (≈ 2 cm), checksum = XOR of the
characters between ``$`` and ``*`` as two upper-case hex digits, CR LF terminated.
"""

from __future__ import annotations

import math
from datetime import datetime

KNOT_MPS = 1852.0 / 3600.0
"""One knot in m/s (one nautical mile, 1852 m, per hour)."""


def nmea_checksum(body: str) -> str:
    """Two hex digits: XOR of every character of ``body`` (the text between ``$`` and ``*``)."""
    x = 0
    for ch in body.encode("ascii"):
        x ^= ch
    return f"{x:02X}"


def _sentence(body: str) -> str:
    return f"${body}*{nmea_checksum(body)}\r\n"


def _ddmm(value_deg: float, deg_digits: int, pos: str, neg: str) -> tuple[str, str]:
    """Signed degrees → (``(D)DDMM.MMMMM``, hemisphere); rounding carries into the degrees."""
    minutes_total = round(abs(value_deg) * 60.0, 5)
    deg = int(minutes_total // 60.0)
    minutes = minutes_total - 60.0 * deg
    return f"{deg:0{deg_digits}d}{minutes:08.5f}", (pos if value_deg >= 0.0 else neg)


def _hhmmss(utc: datetime) -> str:
    return f"{utc:%H%M%S}.{utc.microsecond // 10000:02d}"


def rmc_sentence(
    utc: datetime,
    lat_deg: float | None,
    lon_deg: float | None,
    speed_mps: float = 0.0,
    course_deg: float | None = None,
) -> str:
    """``$GPRMC`` at UTC time ``utc``; a void (``V``, mode ``N``) one when lat/lon are None.

    Speed over ground in knots (m/s ÷ 0.51444), true course in degrees (empty when unknown),
    NMEA 2.3 mode indicator ``A`` (autonomous) for a valid fix.
    """
    date = f"{utc:%d%m%y}"
    if lat_deg is None or lon_deg is None:
        return _sentence(f"GPRMC,{_hhmmss(utc)},V,,,,,,,{date},,,N")
    lat, ns = _ddmm(lat_deg, 2, "N", "S")
    lon, ew = _ddmm(lon_deg, 3, "E", "W")
    course = "" if course_deg is None else f"{course_deg % 360.0:05.1f}"
    speed_kn = f"{speed_mps / KNOT_MPS:05.1f}"
    return _sentence(f"GPRMC,{_hhmmss(utc)},A,{lat},{ns},{lon},{ew},{speed_kn},{course},{date},,,A")


def gga_sentence(
    utc: datetime,
    lat_deg: float | None,
    lon_deg: float | None,
    alt_m: float = 0.0,
    satellites: int = 0,
    hdop: float | None = None,
) -> str:
    """``$GPGGA``: quality 1 (GPS fix) with satellites, HDOP and altitude (m above MSL).

    With lat/lon None: quality 0 and empty position, as a receiver without a fix sends.
    """
    hdop_text = "" if hdop is None or not math.isfinite(hdop) else f"{min(hdop, 99.9):.1f}"
    if lat_deg is None or lon_deg is None:
        return _sentence(f"GPGGA,{_hhmmss(utc)},,,,,0,{satellites:02d},{hdop_text},,M,,M,,")
    lat, ns = _ddmm(lat_deg, 2, "N", "S")
    lon, ew = _ddmm(lon_deg, 3, "E", "W")
    return _sentence(
        f"GPGGA,{_hhmmss(utc)},{lat},{ns},{lon},{ew},1,{satellites:02d},{hdop_text},"
        f"{alt_m:.1f},M,0.0,M,,"
    )
