"""The steering output seam: where the navigator's commands go, one small protocol.

The navigator decides a ``Command`` — the duty byte and a throttle, or a release — and an
output turns it into what one kind of vehicle takes:

- ``RcOverrideOutput``: RC_CHANNELS_OVERRIDE µs on the steering (and throttle) channel,
  released with 0 / 65534 (ArduPilot; PX4 when it is set up to take RC);
- ``ManualControlOutput``: MAVLink MANUAL_CONTROL, PX4's own companion stick input: the
  byte's deflection on the roll axis (y), the throttle on z; released by no longer sending
  (PX4 then applies its manual-control-loss failsafe, COM_RC_LOSS_T / NAV_RCL_ACT);
- ``DutySerialOutput``: no autopilot; the paper's serial line to the servo controller in
  ``firmware/``: a 3-byte frame with the duty byte, or a release frame.

Each output's ``send`` returns True when a message went out, False when none did (the link
could not take it, or a release by silence). ``answer`` says whether the command answers a
fix read since the last one went out (False: a timer's refresh, a failsafe, a mode change).
"""

from __future__ import annotations

import asyncio
import contextlib
import os
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

import serial

from gpsnav.link.mavlink import MavlinkLink, mavlink2
from gpsnav.link.reconnect import (
    RECONNECT_MAX_S,
    RECONNECT_MIN_S,
    LinkError,
    OnState,
    Reconnecting,
)
from gpsnav.pwm.frame import release_frame, steer_frame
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

    def send(self, command: Command, answer: bool = True) -> bool:
        """Carry ``command`` out now; True when a message went out."""
        ...


class RcOverrideOutput:
    """RC_CHANNELS_OVERRIDE on the steering channel (byte → µs by ``servo``) and throttle.

    ``hold`` (channel → µs) is sent with every drive and released with it: PX4 takes an
    override as its whole RC frame, so its other stick channels must be centred, never
    "unchanged" (it then refuses to arm: too few channels)."""

    name = "rc-override"

    def __init__(
        self,
        link: MavlinkLink,
        target: tuple[int, int],
        channel: int,
        servo: ServoChannel,
        throttle_channel: int | None = None,
        hold: Mapping[int, int] | None = None,
    ) -> None:
        self.link = link
        self.target = target
        self.channel = channel
        self.servo = servo
        self.throttle_channel = throttle_channel
        self.hold = dict(hold or {})
        driven = (channel,) + ((throttle_channel,) if throttle_channel is not None else ())
        self._release = override_values(release=tuple(dict.fromkeys((*driven, *self.hold))))
        self.unsolicited_to_all = False
        """Address a command that answers no fix to every component (0), not the target's:
        a lock-step simulator (gpsnav sim's fake vehicle) then never takes it for the answer
        to a fix it sent before the command arrived."""

    def values(self, command: Command) -> tuple[int, ...]:
        """The 18 RC_CHANNELS_OVERRIDE values of ``command`` (every other channel unchanged)."""
        if command.steer_byte is None:
            return self._release
        pwm = {**self.hold, self.channel: self.servo.byte_to_us(command.steer_byte)}
        if self.throttle_channel is not None and command.throttle_us is not None:
            pwm[self.throttle_channel] = command.throttle_us
        return override_values(pwm)

    def send(self, command: Command, answer: bool = True) -> bool:
        """Send the override of ``command`` (see ``unsolicited_to_all``)."""
        system, component = self.target
        if self.unsolicited_to_all and not answer:
            component = mavlink2.MAV_COMP_ID_ALL
        return self.link.send_override(system, component, self.values(command))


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

    def send(self, command: Command, answer: bool = True) -> bool:
        """Send the sticks of ``command``; a release sends nothing (False)."""
        if command.steer_byte is None:
            return False
        y, z = manual_control_axes(command)
        fields = self._msg.__dict__  # one reused message, as the override
        fields["y"], fields["z"] = y, z
        return self.link.send(self._msg)


DUTY_SERIAL_BAUD = 57600
"""The servo controller firmware's UART rate (firmware/Makefile BAUD)."""


def parse_duty_serial(spec: str) -> tuple[str, int]:
    """(device, baud) of ``duty-serial:DEVICE[,BAUD]``; ValueError otherwise."""
    prefix = "duty-serial:"
    if not spec.startswith(prefix) or len(spec) == len(prefix):
        raise ValueError(f"output {spec!r}: expected duty-serial:DEVICE[,BAUD]")
    device, sep, baud = spec[len(prefix) :].partition(",")
    if sep and not (baud.isdigit() and int(baud) > 0):
        raise ValueError(f"output {spec!r}: baud {baud!r} is not a positive number")
    return device, int(baud) if sep else DUTY_SERIAL_BAUD


class DutySerialOutput(Reconnecting):
    """The paper's serial line: a 3-byte frame per command (gpsnav.pwm.frame) to the servo
    controller (firmware/) on a serial port, no autopilot. The controller detects the pilot's
    takeover itself and falls back to neutral, then the pilot, when the frames stop.

    A write that the port cannot take at once is dropped and counted (the next refresh
    follows within 0.1 s); a port that fails is reopened with the usual back-off."""

    name = "duty-serial"

    def __init__(
        self,
        spec: str,
        *,
        on_state: OnState | None = None,
        reconnect_min_s: float = RECONNECT_MIN_S,
        reconnect_max_s: float = RECONNECT_MAX_S,
    ) -> None:
        self.spec = spec
        self.device, self.baud = parse_duty_serial(spec)
        self._init_reconnect(on_state, reconnect_min_s, reconnect_max_s)
        self.counts: Counter[str] = Counter()
        """``frames``, ``releases``, ``bytes``, ``dropped`` (port busy or down), ``reconnects``."""
        self._serial: serial.Serial | None = None
        self._fd: int | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._closing = False

    async def start(self) -> None:
        """Open the port; LinkError when it cannot be opened (later failures reopen)."""
        self._loop = asyncio.get_running_loop()
        self._closing = False
        await self._open()

    async def _open(self) -> None:
        try:
            port = serial.Serial(self.device, self.baud, timeout=0, write_timeout=0)
        except (OSError, ValueError) as e:  # serial.SerialException is an OSError
            raise LinkError(f"cannot open the servo controller at {self.device}: {e}") from e
        self._serial, self._fd = port, port.fileno()
        os.set_blocking(self._fd, False)
        self._set_state(True, f"opened {self.device} at {self.baud} baud")

    def _detach(self) -> None:
        if self._serial is not None:
            with contextlib.suppress(OSError):
                self._serial.close()
        self._serial = self._fd = None

    def _count_reconnect(self) -> None:
        self.counts["reconnects"] += 1

    def send(self, command: Command, answer: bool = True) -> bool:
        """Write the frame of ``command`` (a release frame for a release)."""
        frame = release_frame() if command.steer_byte is None else steer_frame(command.steer_byte)
        if self._fd is None:
            self.counts["dropped"] += 1
            return False
        try:
            n = os.write(self._fd, frame)
        except (BlockingIOError, InterruptedError):
            n = 0
        except OSError as e:
            self.counts["dropped"] += 1
            self._lost(f"write failed on {self.device}: {e.strerror or e}")
            return False
        if n != len(frame):  # a partial frame is dropped by the controller's framing
            self.counts["dropped"] += 1
            return False
        self.counts["bytes"] += n
        self.counts["releases" if command.steer_byte is None else "frames"] += 1
        return True

    def close(self) -> None:
        """Close the port (after the caller sent its releases)."""
        self._closing = True
        self._cancel_reconnect()
        if self._serial is not None:
            with contextlib.suppress(OSError, serial.SerialException):
                self._serial.flush()  # the release frames out before the port closes
        self._detach()
        self._set_state(False, "closed")
