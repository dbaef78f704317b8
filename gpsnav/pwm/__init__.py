"""The controlling MCU's half: rudder byte, PWM µs, deflection limits, timers, override.

No re-exports: import from the module that holds a name (``gpsnav.pwm.servo``,
``gpsnav.pwm.duty``, ...), so that importing one pure leaf (as the fake vehicle does with the
servo arithmetic) loads nothing else.
"""
