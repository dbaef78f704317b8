"""RC_CHANNELS_OVERRIDE values: the channels we drive (µs), hand back, or leave unchanged (SPEC §3).

(The pilot's takeover switch, the paper's "manual override", is gpsnav.pwm.takeover.)
"""

from __future__ import annotations

OVERRIDE_CHANNELS = 18
"""RC_CHANNELS_OVERRIDE carries channels 1–8 (MAVLink 1) and 9–18 (MAVLink 2 extensions)."""

UNCHANGED_US = 65535
"""UINT16_MAX: leave the channel as it is (channels 1–18)."""


def release_value(channel: int) -> int:
    """The value that hands a channel back to the pilot's radio (SPEC §3).

    Channels 1–8: 0. Channels 9–18: 65534 (there 0 means "unchanged").
    """
    if not 1 <= channel <= OVERRIDE_CHANNELS:
        raise ValueError(f"RC channel {channel} outside 1..{OVERRIDE_CHANNELS}")
    return 0 if channel <= 8 else 65534


def override_values(
    pwm_us: dict[int, int] | None = None, release: tuple[int, ...] = ()
) -> tuple[int, ...]:
    """The 18 RC_CHANNELS_OVERRIDE values: ``pwm_us`` channels driven (µs), ``release``
    channels handed back, every other channel "unchanged" (never 0, SPEC §3)."""
    values = [UNCHANGED_US] * OVERRIDE_CHANNELS
    for channel in release:
        values[channel - 1] = release_value(channel)
    for channel, us in (pwm_us or {}).items():
        release_value(channel)  # validates the channel number
        if not 1 <= us <= 65533:
            raise ValueError(f"override of {us} µs on channel {channel} is not a pulse width")
        values[channel - 1] = us
    return tuple(values)
