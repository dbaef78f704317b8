"""The pilot's takeover switch: the paper's "manual override" from the switch channel's
pulse (µs) (SPEC §1.10). Not RC_CHANNELS_OVERRIDE, which is gpsnav.pwm.override."""

from __future__ import annotations

MANUAL_THRESHOLD_US = 1500
"""The paper's controlling MCU treats a pulse longer than 1.5 ms as "manual"."""

VALID_PULSE_US = (800, 2200)
"""Pulse widths outside this range (µs) are no signal (0 or 65535 in RC_CHANNELS)."""


def pilot_has_taken_over(pwm_us: int, threshold_us: int = MANUAL_THRESHOLD_US) -> bool:
    """True when the pilot's switch pulse (µs) is longer than the threshold (µs).

    A value outside VALID_PULSE_US (0 = no receiver, 65535 = channel unused) is not a
    switch position and does not count as a takeover.
    """
    lo, hi = VALID_PULSE_US
    return lo <= pwm_us <= hi and pwm_us > threshold_us
