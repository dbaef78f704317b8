"""The steering output seam: where the navigator's commands go, one small protocol.

The navigator decides a ``Command`` — the duty byte and a throttle, or a release — and an
output turns it into what one kind of vehicle takes:

- ``RcOverrideOutput``: RC_CHANNELS_OVERRIDE µs on the steering (and throttle) channel,
  released with 0 / 65534 (ArduPilot; PX4 when it is set up to take RC);
- ``ManualControlOutput``: MAVLink MANUAL_CONTROL, PX4's own companion stick input: the
  byte's deflection on the roll axis (y), the throttle on z; released by no longer sending
  (PX4 then applies its manual-control-loss failsafe, COM_RC_LOSS_T / NAV_RCL_ACT).

Each output's ``send`` returns True when a message went out, False when none did (the link
could not take it, or a release by silence).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from gpsnav.link.mavlink import MavlinkLink, mavlink2
from gpsnav.pwm.override import override_values
from gpsnav.pwm.servo import ServoChannel, byte_to_deflection


@dataclass(frozen=True, slots=True)
class Command:
    """Steer with duty byte ``steer_byte`` (0..255, below 127 = right) and throttle
    ``throttle_us`` (µs, None = leave throttle alone); ``steer_byte`` None = release all."""

    steer_byte: int | None
    throttle_us: int | None = None

    @property
    def release(self) -> bool:
        """True when this command hands every driven control back."""
        return self.steer_byte is None


RELEASE = Command(None)
"""Hand the steering (and throttle) back to the pilot / the autopilot."""


class SteeringOutput(Protocol):
    """Anything that carries a Command to the vehicle."""

    name: str
    """Short name for logs and the summary (``rc-override``, ``manual-control``, …)."""

    def send(self, command: Command) -> bool:
        """Carry ``command`` out now; True when a message went out."""
        ...


class RcOverrideOutput:
    """RC_CHANNELS_OVERRIDE on the steering channel (byte → µs by ``servo``) and throttle."""

    name = "rc-override"

    def __init__(
        self,
        link: MavlinkLink,
        target: tuple[int, int],
        channel: int,
        servo: ServoChannel,
        throttle_channel: int | None = None,
    ) -> None:
        self.link = link
        self.target = target
        self.channel = channel
        self.servo = servo
        self.throttle_channel = throttle_channel
        driven = (channel,) + ((throttle_channel,) if throttle_channel is not None else ())
        self._release = override_values(release=driven)

    def values(self, command: Command) -> tuple[int, ...]:
        """The 18 RC_CHANNELS_OVERRIDE values of ``command`` (every other channel unchanged)."""
        if command.steer_byte is None:
            return self._release
        pwm = {self.channel: self.servo.byte_to_us(command.steer_byte)}
        if self.throttle_channel is not None and command.throttle_us is not None:
            pwm[self.throttle_channel] = command.throttle_us
        return override_values(pwm)

    def send(self, command: Command) -> bool:
        """Send the override of ``command``."""
        return self.link.send_override(*self.target, self.values(command))


MANUAL_CONTROL_MAX = 1000
"""MANUAL_CONTROL axes run −1000 … 1000 (z: 0 … 1000 in PX4's reading, 500 = zero thrust)."""
THROTTLE_SCALE = ServoChannel(1000, 1500, 2000)
"""µs → z: PX4's RC3 defaults, so throttle µs 1500 is z 500 (stop) and 2000 is z 1000."""


def manual_control_axes(command: Command) -> tuple[int, int]:
    """(y, z) of a driving ``command``: y = the byte's deflection (right positive), z the
    throttle (500 when none is given: PX4's zero thrust)."""
    assert command.steer_byte is not None
    y = round(MANUAL_CONTROL_MAX * byte_to_deflection(command.steer_byte))
    if command.throttle_us is None:
        return y, MANUAL_CONTROL_MAX // 2
    # z ∈ [0, 1000] with 500 at the throttle trim: 500 · (1 + deflection)
    z = round(MANUAL_CONTROL_MAX / 2 * (1 + THROTTLE_SCALE.us_to_deflection(command.throttle_us)))
    return y, z


class ManualControlOutput:
    """MAVLink MANUAL_CONTROL to ``target_system``: steering on y (roll), throttle on z.

    A release stops the stream (nothing is sent): PX4 declares manual control lost after
    COM_RC_LOSS_T and does what NAV_RCL_ACT says."""

    name = "manual-control"

    def __init__(self, link: MavlinkLink, target_system: int) -> None:
        self.link = link
        self.target_system = target_system
        self._msg = mavlink2.MAVLink_manual_control_message(target_system, 0, 0, 500, 0, 0)

    def send(self, command: Command) -> bool:
        """Send the sticks of ``command``; a release sends nothing (False)."""
        if command.steer_byte is None:
            return False
        y, z = manual_control_axes(command)
        fields = self._msg.__dict__  # one reused message, as the override
        fields["y"], fields["z"] = y, z
        return self.link.send(self._msg)
