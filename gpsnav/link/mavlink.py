"""The MAVLink link to the vehicle: a transport (``transport.py``) that knows which vehicle it
talks to, and asks it things with one helper per kind of request.

=================  ===========================================================================
file               job
=================  ===========================================================================
``transport.py``   connection string, fd reading, reconnect, signing, tlog, send, waiters
``heartbeat.py``   the one "is this a vehicle heartbeat" rule, Heartbeat
``commands.py``    the one COMMAND_LONG with COMMAND_ACK and retry; message rates
``params.py``      reading many parameters at once, with retry and one time limit
``signing.py``     the signing key from an argument, signing set up on a connection
=================  ===========================================================================
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from functools import cached_property
from typing import Any, Literal

from gpsnav.link.commands import (
    COMMAND_ACK_TIMEOUT_S,
    COMMAND_ATTEMPTS,
    STREAM_OF_MESSAGE,
    Commands,
)
from gpsnav.link.heartbeat import NON_VEHICLE_TYPES, Heartbeat, not_vehicle_reason
from gpsnav.link.params import PARAM_ATTEMPTS, PARAM_TIMEOUT_S
from gpsnav.link.params import read_params as read_param_values
from gpsnav.link.reconnect import LinkError
from gpsnav.link.signing import signing_advice, signing_key_from_arg
from gpsnav.link.transport import (
    DIALECT,
    HEARTBEAT_RATE_HZ,
    MavlinkTransport,
    Message,
    OnMessage,
    mavlink2,
    mavutil,
)
from gpsnav.pwm.override import OVERRIDE_CHANNELS

__all__ = [
    "COMMAND_ACK_TIMEOUT_S",
    "DIALECT",
    "HEARTBEAT_RATE_HZ",
    "NON_VEHICLE_TYPES",
    "PARAM_TIMEOUT_S",
    "STREAM_OF_MESSAGE",
    "Heartbeat",
    "LinkError",
    "LinkTimeout",
    "MavlinkLink",
    "Message",
    "OnMessage",
    "mavlink2",
    "mavutil",
    "signing_key_from_arg",
]

_OVERRIDE_FIELDS = tuple(f"chan{i}_raw" for i in range(1, OVERRIDE_CHANNELS + 1))


class LinkTimeout(LinkError):
    """Nothing answered within the given time."""


class MavlinkLink(MavlinkTransport):
    """A MAVLink transport to one vehicle: ``wait_heartbeat`` finds it (``vehicle``, the default
    target of every request); overrides, commands and parameter reads go to it.
    """

    vehicle: Heartbeat | None = None
    """The vehicle of the last ``wait_heartbeat``."""

    @cached_property
    def commands(self) -> Commands:
        """COMMAND_LONG with ack and retry on this link (``command`` resolves the target)."""
        return Commands(self)

    @cached_property
    def _override(self) -> Any:
        """One RC_CHANNELS_OVERRIDE message, refilled for every send."""
        return mavlink2.MAVLink_rc_channels_override_message(0, 0, *([0] * OVERRIDE_CHANNELS))

    def send_override(
        self, target_system: int, target_component: int, values: Sequence[int]
    ) -> bool:
        """Send RC_CHANNELS_OVERRIDE with 18 values in its own semantics (µs, 0, 65534, 65535)."""
        if len(values) != OVERRIDE_CHANNELS:
            raise ValueError(
                f"RC_CHANNELS_OVERRIDE needs {OVERRIDE_CHANNELS} values, got {len(values)}"
            )
        fields = self._override.__dict__  # one reused message: no allocation per override
        fields["target_system"] = target_system
        fields["target_component"] = target_component
        fields.update(zip(_OVERRIDE_FIELDS, values, strict=True))
        return self.send(self._override)

    async def wait_heartbeat(self, timeout_s: float, system: int | None = None) -> Heartbeat:
        """The vehicle's next heartbeat (not a GCS, companion, gimbal, ADS-B or our own).

        Sets ``self.vehicle``, the default target of later requests. Raises LinkTimeout.
        """
        ignored = Counter[str]()
        own = (self.source_system, self.source_component)

        def is_vehicle(msg: Message) -> bool:
            reason = not_vehicle_reason(msg, own, system)
            if reason is not None:
                ignored[reason] += 1
            return reason is None

        msg = await self.wait_message("HEARTBEAT", is_vehicle, timeout_s)
        if msg is None:
            seen = ", ".join(f"{k} x{n}" for k, n in ignored.items()) or "none"
            raise LinkTimeout(
                f"no vehicle heartbeat on {self.url} within {timeout_s:g} s"
                f" (link {'up' if self.up else 'down'}: {self.state_reason};"
                f" {self.counts['received']} messages received,"
                f" {self._rejected_total()} rejected; heartbeats ignored: {seen})."
                + (
                    f" {advice}."
                    if (advice := signing_advice(self.counts, self._signing_key is not None))
                    else " Check the connection string and that the autopilot sends to this"
                    " address."
                )
            )
        self.vehicle = Heartbeat.of(msg)
        return self.vehicle

    def _rejected_total(self) -> int:
        keys = ("bad_crc", "bad_data", "unsigned", "bad_signature", "unknown_msg")
        return sum(self.counts[k] for k in keys)

    def _target(self, target_system: int | None, target_component: int | None) -> tuple[int, int]:
        if target_system is None:
            if self.vehicle is None:
                raise LinkError("no target: call wait_heartbeat() first or pass target_system")
            target_system = self.vehicle.system
        if target_component is None:
            vehicle = self.vehicle
            on_vehicle = vehicle is not None and vehicle.system == target_system
            target_component = vehicle.component if on_vehicle else mavlink2.MAV_COMP_ID_AUTOPILOT1  # type: ignore[union-attr]
        return target_system, target_component

    async def command(
        self,
        command: int,
        params: Sequence[float] = (),
        *,
        target_system: int | None = None,
        target_component: int | None = None,
        ack_timeout_s: float = COMMAND_ACK_TIMEOUT_S,
        attempts: int = COMMAND_ATTEMPTS,
    ) -> int | None:
        """COMMAND_LONG with ack and retry (``Commands.command_long``): the MAV_RESULT, None
        when no ack came. The target defaults to the vehicle of ``wait_heartbeat``."""
        target = self._target(target_system, target_component)
        return await self.commands.command_long(
            target, command, params, ack_timeout_s=ack_timeout_s, attempts=attempts
        )

    async def request_message_interval(
        self,
        msg_id: int,
        rate_hz: float,
        *,
        target_system: int | None = None,
        target_component: int | None = None,
        ack_timeout_s: float = COMMAND_ACK_TIMEOUT_S,
        attempts: int = COMMAND_ATTEMPTS,
    ) -> Literal["interval", "data_stream"]:
        """Ask for ``msg_id`` at ``rate_hz`` (0 stops it): SET_MESSAGE_INTERVAL, falling back to
        REQUEST_DATA_STREAM (``Commands.message_interval``)."""
        target = self._target(target_system, target_component)
        return await self.commands.message_interval(
            target, msg_id, rate_hz, ack_timeout_s=ack_timeout_s, attempts=attempts
        )

    async def read_params(
        self,
        names: Sequence[str],
        timeout_s: float = PARAM_TIMEOUT_S,
        *,
        target_system: int | None = None,
        target_component: int | None = None,
        attempts: int = PARAM_ATTEMPTS,
    ) -> dict[str, float | None]:
        """Values of parameters ``names``, asked together (``gpsnav.link.params``); None for
        each the vehicle never answered within ``timeout_s``."""
        target = self._target(target_system, target_component)
        px4 = self.vehicle is not None and self.vehicle.autopilot == mavlink2.MAV_AUTOPILOT_PX4
        return await read_param_values(self, target, names, timeout_s, attempts, bytewise=px4)

    async def read_param(
        self,
        name: str,
        timeout_s: float = PARAM_TIMEOUT_S,
        *,
        target_system: int | None = None,
        target_component: int | None = None,
        attempts: int = PARAM_ATTEMPTS,
    ) -> float | None:
        """Value of parameter ``name`` via PARAM_REQUEST_READ, asked up to ``attempts`` times
        within ``timeout_s`` in all; None when the vehicle never answers."""
        values = await self.read_params(
            [name],
            timeout_s,
            target_system=target_system,
            target_component=target_component,
            attempts=attempts,
        )
        return values[name]
