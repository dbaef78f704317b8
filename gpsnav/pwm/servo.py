"""Duty byte ↔ PWM pulse width (µs) for one servo channel, as an autopilot's servo params.

The byte keeps the paper's sense (below 127 = turn right); the µs value has the
autopilot's sense (above trim = steer/yaw right, unless the channel is reversed).
Byte 127 maps to trim exactly; byte 0 to full right, 255 to full left (SPEC §2).
"""

from __future__ import annotations

from dataclasses import dataclass

from gpsnav.pwm.duty import NEUTRAL_BYTE

BYTE_MAX = 255
_RIGHT_SPAN = NEUTRAL_BYTE  # bytes 127 → 0: 127 steps to full right
_LEFT_SPAN = BYTE_MAX - NEUTRAL_BYTE  # bytes 127 → 255: 128 steps to full left


def byte_to_deflection(duty: int) -> float:
    """Duty byte (0..255) → fraction of full deflection to the right: +1 at 0, 0 at 127,
    −1 at 255."""
    if not 0 <= duty <= BYTE_MAX:
        raise ValueError(f"duty byte {duty} outside 0..{BYTE_MAX}")
    if duty <= NEUTRAL_BYTE:
        return (NEUTRAL_BYTE - duty) / _RIGHT_SPAN
    return -(duty - NEUTRAL_BYTE) / _LEFT_SPAN


@dataclass(frozen=True)
class ServoChannel:
    """One output channel's limits (µs), like ArduPilot's SERVOn_MIN/TRIM/MAX/REVERSED."""

    min_us: int = 1100
    trim_us: int = 1500
    max_us: int = 1900
    reversed: bool = False

    def __post_init__(self) -> None:
        if not 0 < self.min_us < self.trim_us < self.max_us:
            raise ValueError(
                f"servo limits must satisfy 0 < min < trim < max, got "
                f"{self.min_us}/{self.trim_us}/{self.max_us}"
            )

    def byte_to_us(self, duty: int) -> int:
        """Duty byte (0..255) → pulse width (µs) in [min, max]; 127 → trim exactly."""
        right = byte_to_deflection(duty)
        return self.deflection_to_us(-right if self.reversed else right)

    def deflection_to_us(self, deflection: float) -> int:
        """Pulse-side deflection (−1 = min_us, 0 = trim, +1 = max_us; clamped) → pulse width
        (µs). ``reversed`` is not applied here: it maps a direction to a side of trim, which
        ``byte_to_us`` does before calling this (and ``us_to_byte`` after the inverse)."""
        deflection = max(-1.0, min(1.0, deflection))
        if deflection >= 0.0:
            return round(self.trim_us + deflection * (self.max_us - self.trim_us))
        return round(self.trim_us + deflection * (self.trim_us - self.min_us))

    def us_to_deflection(self, pwm_us: float) -> float:
        """Pulse width (µs) → pulse-side deflection −1 … +1, above trim positive (clamped);
        the inverse of ``deflection_to_us``, ``reversed`` not applied either."""
        if pwm_us >= self.trim_us:
            d = (pwm_us - self.trim_us) / (self.max_us - self.trim_us)
        else:
            d = (pwm_us - self.trim_us) / (self.trim_us - self.min_us)
        return max(-1.0, min(1.0, d))

    def us_to_steps(self, pwm_us: float) -> float:
        """Pulse width (µs) → duty-byte steps from neutral toward full right (left negative),
        not rounded: the byte is ``NEUTRAL_BYTE`` minus these."""
        right = self.us_to_deflection(pwm_us)
        if self.reversed:
            right = -right
        return right * (_RIGHT_SPAN if right >= 0.0 else _LEFT_SPAN)

    def us_to_byte(self, pwm_us: float) -> int:
        """Pulse width (µs) → the nearest duty byte (0..255), the inverse of byte_to_us.

        Exact round trip byte → µs → byte when each side of trim spans ≥ 128 µs.
        """
        return NEUTRAL_BYTE - round(self.us_to_steps(pwm_us))
