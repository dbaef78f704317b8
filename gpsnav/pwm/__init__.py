"""The controlling MCU's half: rudder byte, PWM µs, deflection limits, timers, override."""

from gpsnav.pwm.duty import DEFAULT_GAIN, DEFAULT_LIMIT, NEUTRAL_BYTE, duty_byte
from gpsnav.pwm.override import (
    MANUAL_THRESHOLD_US,
    UNCHANGED_US,
    manual_override,
    override_values,
    release_value,
)
from gpsnav.pwm.pic import pic_timer_reload, pulse_width_counts
from gpsnav.pwm.servo import ServoChannel

__all__ = [
    "DEFAULT_GAIN",
    "DEFAULT_LIMIT",
    "MANUAL_THRESHOLD_US",
    "NEUTRAL_BYTE",
    "ServoChannel",
    "duty_byte",
    "UNCHANGED_US",
    "manual_override",
    "override_values",
    "release_value",
    "pic_timer_reload",
    "pulse_width_counts",
]
