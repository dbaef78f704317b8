"""The rudder duty byte: the paper's proportional law (eq. 5) and deflection limits.

The byte is the paper's servo command: 0 is full deflection one way, 255 the other,
127 neutral. Below 127 turns right (SPEC §1.7).
"""

from __future__ import annotations

import math

NEUTRAL_BYTE = 127
"""Servo neutral (byte). The paper: 256 / 2 = 127.5, truncated to 127."""

DEFAULT_LIMIT = 20
"""Deflection limit (byte steps either side of neutral): 107 full right … 147 full left.

The paper's plane has no ailerons; full rudder would roll it into a spiral (SPEC §1.8).
"""

DEFAULT_GAIN = 0.5
"""K (byte steps per degree of heading error).

0.5 puts the deflection limit (±20) at a 40° heading error: small errors, the ones GPS
course noise makes (1–2° at speed), move the byte by at most one step, so the law does not
chase noise (the paper's "without excessive steering"), while any turn larger than 40°
gets the full limited deflection and so the tightest turn the limit allows.
"""


def _round_half_away(x: float) -> int:
    """Round to the nearest integer, halves away from zero (symmetric about 0)."""
    return int(math.copysign(math.floor(abs(x) + 0.5), x))


def duty_byte(error_deg: float, gain: float = DEFAULT_GAIN, limit: int = DEFAULT_LIMIT) -> int:
    """Rudder byte for a heading error (deg; positive = turn right) (eq. 5 + limits).

    duty = 127 − K · error, rounded half away from neutral, clamped to 127 ± limit.
    Positive error (turn right) gives a byte below 127. Symmetric: duty(−e) − 127 =
    −(duty(e) − 127).
    """
    if not 0 <= limit <= NEUTRAL_BYTE:
        raise ValueError(f"deflection limit {limit} outside 0..{NEUTRAL_BYTE}")
    if not math.isfinite(error_deg):
        raise ValueError(f"heading error is not finite: {error_deg!r}")
    offset = _round_half_away(gain * error_deg)
    offset = max(-limit, min(limit, offset))
    return NEUTRAL_BYTE - offset
