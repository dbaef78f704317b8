"""The MAVLink mission protocol (mission_type 0, MISSION): download, upload, the current item.

Download: MISSION_REQUEST_LIST → MISSION_COUNT, then MISSION_REQUEST_INT per seq → its
MISSION_ITEM_INT, then MISSION_ACK. Upload: MISSION_COUNT, then the vehicle asks for each
item (MISSION_REQUEST_INT, or the older MISSION_REQUEST: both are answered with
MISSION_ITEM_INT, which ArduPilot and PX4 take either way) and ends with MISSION_ACK. Each
request waits ``MISSION_TIMEOUT_S`` and is sent at most ``MISSION_ATTEMPTS`` times (the
mission protocol's 1500 ms and 5 attempts, as QGroundControl uses them); a transfer that
still gets no answer is cancelled (MISSION_ACK OPERATION_CANCELLED) and raises
:class:`MissionTransferError`.

What the two autopilots do, measured on their SITLs (ArduPilot Rover 4.7.0-dev, PX4 1.17 SIH):

- ArduPilot keeps home as item 0 (written by the vehicle, not flown); a fresh vehicle has
  no items at all (MISSION_COUNT 0). PX4 has no home item: item 0 is the first waypoint.
- Both set the current item outside AUTO (MANUAL, armed or not) on MISSION_SET_CURRENT: no
  ack comes, the next MISSION_CURRENT shows the new seq. MAV_CMD_DO_SET_MISSION_CURRENT is
  accepted by ArduPilot (COMMAND_ACK 0) but refused by PX4 in MANUAL (MAV_RESULT 3,
  UNSUPPORTED): gpsnav sets the current item with MISSION_SET_CURRENT.
- Neither tells other links of an upload: no MISSION_ACK, no MISSION_COUNT there. PX4's
  MISSION_CURRENT carries ``mission_id`` (a checksum of the mission, new at every upload);
  ArduPilot's MISSION_CURRENT is 5 bytes long (seq, total, mission_state): ``total`` (the
  items less home) is the only sign, so an upload of as many items as before is not seen.
  pymavlink's MISSION_CURRENT has no ``mission_id`` field: :func:`mission_id_of` reads it
  from the payload.
"""

from __future__ import annotations

import logging
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from gpsnav.link.heartbeat import mavlink2
from gpsnav.link.reconnect import LinkError

if TYPE_CHECKING:
    from gpsnav.link.transport import MavlinkTransport

log = logging.getLogger(__name__)

MISSION_TIMEOUT_S = 1.5
"""Wait (s) for each answer of a transfer before the request is sent again."""
MISSION_ATTEMPTS = 5
"""How many times each request of a transfer is sent at most."""
MISSION_TYPE = mavlink2.MAV_MISSION_TYPE_MISSION
_NO_MISSION_TOTAL = 65535
"""PX4's MISSION_CURRENT.total when it holds no mission."""
_ACK_NAMES = {e: v.name for e, v in mavlink2.enums["MAV_MISSION_RESULT"].items()}


class MissionTransferError(LinkError):
    """A mission download or upload that did not complete: no answer, or refused."""


@dataclass(frozen=True)
class MissionItem:
    """One mission item as MISSION_ITEM_INT carries it: x, y in 1e-7 deg for global frames."""

    seq: int
    frame: int
    command: int
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    current: int = 0
    autocontinue: int = 1

    @classmethod
    def of(cls, msg: Any) -> MissionItem:
        """From a MISSION_ITEM_INT."""
        return cls(
            int(msg.seq), int(msg.frame), int(msg.command),
            float(msg.param1), float(msg.param2), float(msg.param3), float(msg.param4),
            int(msg.x), int(msg.y), float(msg.z), int(msg.current), int(msg.autocontinue),
        )  # fmt: skip

    def message(self, target: tuple[int, int]) -> Any:
        """As a MISSION_ITEM_INT to ``target`` (system, component)."""
        return mavlink2.MAVLink_mission_item_int_message(
            *target, self.seq, self.frame, self.command, self.current, self.autocontinue,
            self.param1, self.param2, self.param3, self.param4, self.x, self.y, self.z,
            MISSION_TYPE,
        )  # fmt: skip


def mission_id_of(msg: Any) -> int | None:
    """MISSION_CURRENT's ``mission_id`` (uint32 after seq, total, state, mode), read from the
    payload (pymavlink's message has no such field); None when the sender leaves it out
    (ArduPilot) or sends 0 (unknown)."""
    buf = msg.get_msgbuf()
    if len(buf) < 10 or buf[0] != 253:  # MAVLink 2 only: header 10 bytes, payload length buf[1]
        return None
    payload = bytes(buf[10 : 10 + buf[1]]).ljust(18, b"\0")  # trailing zeros are truncated
    (mission_id,) = struct.unpack_from("<I", payload, 6)
    return mission_id or None


def mission_total(msg: Any) -> int:
    """Items of the vehicle's mission per MISSION_CURRENT (0 when it has none)."""
    total = int(msg.total)
    return 0 if total == _NO_MISSION_TOTAL else total


def _from(target: tuple[int, int], own_system: int) -> Any:
    """A predicate: a mission message from the target's system to us (or to everyone)."""

    def ok(msg: Any) -> bool:
        return bool(
            msg.get_srcSystem() == target[0]
            and getattr(msg, "mission_type", MISSION_TYPE) == MISSION_TYPE
            and getattr(msg, "target_system", own_system) in (0, own_system)
        )

    return ok


async def download_mission(
    link: MavlinkTransport,
    target: tuple[int, int],
    *,
    timeout_s: float = MISSION_TIMEOUT_S,
    attempts: int = MISSION_ATTEMPTS,
) -> list[MissionItem]:
    """The vehicle's mission items, in seq order. Raises MissionTransferError."""
    mine = _from(target, link.source_system)
    ts, tc = target
    ask = mavlink2.MAVLink_mission_request_list_message(ts, tc, MISSION_TYPE)
    count_msg = None
    for _ in range(attempts):
        count_msg = await link.wait_message("MISSION_COUNT", mine, timeout_s, send=ask)
        if count_msg is not None:
            break
    if count_msg is None:
        raise MissionTransferError(
            f"mission download: no MISSION_COUNT from vehicle {ts} in {attempts} requests "
            f"of {timeout_s:g} s"
        )
    count = int(count_msg.count)
    items: list[MissionItem] = []
    for seq in range(count):
        request = mavlink2.MAVLink_mission_request_int_message(ts, tc, seq, MISSION_TYPE)

        def is_item(msg: Any, seq: int = seq) -> bool:
            return mine(msg) and int(msg.seq) == seq

        item = None
        for _ in range(attempts):
            item = await link.wait_message("MISSION_ITEM_INT", is_item, timeout_s, send=request)
            if item is not None:
                break
        if item is None:
            _ack(link, target, mavlink2.MAV_MISSION_OPERATION_CANCELLED)
            raise MissionTransferError(
                f"mission download: no answer for item {seq} of {count} in {attempts} "
                f"requests of {timeout_s:g} s"
            )
        items.append(MissionItem.of(item))
    if count:
        _ack(link, target, mavlink2.MAV_MISSION_ACCEPTED)
    log.info("downloaded %d mission items from vehicle %d", count, ts)
    return items


async def upload_mission(
    link: MavlinkTransport,
    target: tuple[int, int],
    items: Sequence[MissionItem],
    *,
    timeout_s: float = MISSION_TIMEOUT_S,
    attempts: int = MISSION_ATTEMPTS,
) -> None:
    """Write ``items`` (seq 0, 1, … in order) as the vehicle's mission. Raises
    MissionTransferError when the vehicle refuses it or stops answering."""
    mine = _from(target, link.source_system)
    ts, tc = target
    last: Any = mavlink2.MAVLink_mission_count_message(ts, tc, len(items), MISSION_TYPE)
    tries = 0
    types = ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK")
    while True:
        answer = await link.wait_message(types, mine, timeout_s, send=last)
        if answer is None:
            tries += 1
            if tries >= attempts:
                _ack(link, target, mavlink2.MAV_MISSION_OPERATION_CANCELLED)
                raise MissionTransferError(
                    f"mission upload: vehicle {ts} stopped answering ({attempts} tries of "
                    f"{timeout_s:g} s)"
                )
            continue  # the last message again: the count, or the item last asked for
        if answer.get_type() == "MISSION_ACK":
            if answer.type != mavlink2.MAV_MISSION_ACCEPTED:
                raise MissionTransferError(
                    f"mission upload refused: {_ACK_NAMES.get(answer.type, answer.type)}"
                )
            log.info("uploaded %d mission items to vehicle %d", len(items), ts)
            return
        seq = int(answer.seq)
        if not 0 <= seq < len(items):
            raise MissionTransferError(
                f"mission upload: vehicle asked for item {seq} of {len(items)}"
            )
        tries = 0
        last = items[seq].message(target)


def set_current(link: MavlinkTransport, target: tuple[int, int], seq: int) -> bool:
    """Ask the vehicle to make item ``seq`` its current one (MISSION_SET_CURRENT: taken by
    ArduPilot and PX4 outside AUTO; there is no ack, MISSION_CURRENT shows it)."""
    return link.send(mavlink2.MAVLink_mission_set_current_message(*target, seq))


def _ack(link: MavlinkTransport, target: tuple[int, int], result: int) -> None:
    link.send(mavlink2.MAVLink_mission_ack_message(*target, result, MISSION_TYPE))
