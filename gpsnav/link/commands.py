"""COMMAND_LONG with its COMMAND_ACK, resent while no ack comes: the one way gpsnav commands
a vehicle; and message rates asked with it (SET_MESSAGE_INTERVAL, REQUEST_DATA_STREAM fallback).
"""

from __future__ import annotations

import asyncio
import logging
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Literal

from gpsnav.link.heartbeat import mavlink2

if TYPE_CHECKING:
    from gpsnav.link.transport import MavlinkTransport

log = logging.getLogger(__name__)

COMMAND_ACK_TIMEOUT_S = 1.0
"""Wait (s) for one COMMAND_ACK before the command is resent."""
COMMAND_ATTEMPTS = 2
"""How many times a command is sent at most (confirmation 0, 1, …)."""

STREAM_OF_MESSAGE = {
    mavlink2.MAVLINK_MSG_ID_SYS_STATUS: mavlink2.MAV_DATA_STREAM_EXTENDED_STATUS,
    mavlink2.MAVLINK_MSG_ID_GPS_RAW_INT: mavlink2.MAV_DATA_STREAM_EXTENDED_STATUS,
    mavlink2.MAVLINK_MSG_ID_RC_CHANNELS: mavlink2.MAV_DATA_STREAM_RC_CHANNELS,
    mavlink2.MAVLINK_MSG_ID_RC_CHANNELS_RAW: mavlink2.MAV_DATA_STREAM_RC_CHANNELS,
    mavlink2.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: mavlink2.MAV_DATA_STREAM_RC_CHANNELS,
    mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: mavlink2.MAV_DATA_STREAM_POSITION,
    mavlink2.MAVLINK_MSG_ID_ATTITUDE: mavlink2.MAV_DATA_STREAM_EXTRA1,
    mavlink2.MAVLINK_MSG_ID_VFR_HUD: mavlink2.MAV_DATA_STREAM_EXTRA2,
}
"""REQUEST_DATA_STREAM group that carries a message in ArduPilot (others: MAV_DATA_STREAM_ALL)."""


class Commands:
    """Commands on one link. COMMAND_ACK names only the command, not its parameters or the
    request: one request per command id runs at a time, so an ack cannot answer the wrong one.
    """

    def __init__(self, link: MavlinkTransport) -> None:
        self._link = link
        self._locks: dict[int, asyncio.Lock] = {}

    async def command_long(
        self,
        target: tuple[int, int],
        command: int,
        params: Sequence[float] = (),
        *,
        ack_timeout_s: float = COMMAND_ACK_TIMEOUT_S,
        attempts: int = COMMAND_ATTEMPTS,
    ) -> int | None:
        """Send COMMAND_LONG ``command`` (params padded to 7) to ``target`` (system, component),
        resent up to ``attempts`` times while no COMMAND_ACK comes within ``ack_timeout_s``;
        the ack's MAV_RESULT, None when none came. The ack must name ``command`` and come from
        the target system.
        """
        if len(params) > 7:
            raise ValueError(f"COMMAND_LONG has 7 params, got {len(params)}")
        ts, tc = target
        p = (*params, *(0.0,) * (7 - len(params)))

        def is_ack(msg: Any) -> bool:
            return bool(msg.command == command and msg.get_srcSystem() == ts)

        lock = self._locks.setdefault(command, asyncio.Lock())
        async with lock:
            for attempt in range(attempts):
                msg = mavlink2.MAVLink_command_long_message(ts, tc, command, attempt, *p)
                ack = await self._link.wait_message("COMMAND_ACK", is_ack, ack_timeout_s, send=msg)
                if ack is not None:
                    return int(ack.result)
        return None

    async def message_interval(
        self,
        target: tuple[int, int],
        msg_id: int,
        rate_hz: float,
        *,
        ack_timeout_s: float = COMMAND_ACK_TIMEOUT_S,
        attempts: int = COMMAND_ATTEMPTS,
    ) -> Literal["interval", "data_stream"]:
        """Ask for ``msg_id`` at ``rate_hz`` (0 stops it) with SET_MESSAGE_INTERVAL.

        "interval" when the vehicle accepted it; when the ack says no or never comes, falls
        back to REQUEST_DATA_STREAM for the group that carries the message (which has no ack)
        and returns "data_stream".
        """
        mav = mavlink2
        # interval in µs: 1e6 / rate; -1 disables the message (MAV_CMD_SET_MESSAGE_INTERVAL)
        interval_us = 1e6 / rate_hz if rate_hz > 0 else -1.0
        result = await self.command_long(
            target,
            mav.MAV_CMD_SET_MESSAGE_INTERVAL,
            (msg_id, interval_us),
            ack_timeout_s=ack_timeout_s,
            attempts=attempts,
        )
        if result == mav.MAV_RESULT_ACCEPTED:
            return "interval"
        if result is not None:
            log.info("SET_MESSAGE_INTERVAL %d refused (MAV_RESULT %d)", msg_id, result)
        stream_id = STREAM_OF_MESSAGE.get(msg_id, mav.MAV_DATA_STREAM_ALL)
        rate = max(1, math.ceil(rate_hz)) if rate_hz > 0 else 0
        ts, tc = target
        self._link.send(
            mav.MAVLink_request_data_stream_message(ts, tc, stream_id, rate, 1 if rate else 0)
        )
        return "data_stream"
