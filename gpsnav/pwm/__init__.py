"""The controlling MCU's half: rudder byte, PWM µs, deflection limits, timers, override."""

from gpsnav.pwm.duty import DEFAULT_GAIN, DEFAULT_LIMIT, NEUTRAL_BYTE, duty_byte
from gpsnav.pwm.override import MANUAL_THRESHOLD_US, manual_override
from gpsnav.pwm.pic import pic_timer_reload, pulse_width_counts
from gpsnav.pwm.servo import ServoChannel

__all__ = [
    "DEFAULT_GAIN",
    "DEFAULT_LIMIT",
    "MANUAL_THRESHOLD_US",
    "NEUTRAL_BYTE",
    "ServoChannel",
    "duty_byte",
    "manual_override",
    "pic_timer_reload",
    "pulse_width_counts",
]
