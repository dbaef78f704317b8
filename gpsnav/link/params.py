"""Reading parameters: many at once (PARAM_REQUEST_READ), the replies collected, the missing
ones asked again, a time limit for all.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from gpsnav.link.heartbeat import mavlink2

if TYPE_CHECKING:
    from gpsnav.link.transport import MavlinkTransport

PARAM_TIMEOUT_S = 3.0
"""Total wait (s) for the PARAM_VALUEs, over all attempts."""
PARAM_ATTEMPTS = 3
"""How many times an unanswered PARAM_REQUEST_READ is sent (at even intervals)."""


_BYTEWISE_INT = {
    mavlink2.MAV_PARAM_TYPE_UINT8: "<B",
    mavlink2.MAV_PARAM_TYPE_INT8: "<b",
    mavlink2.MAV_PARAM_TYPE_UINT16: "<H",
    mavlink2.MAV_PARAM_TYPE_INT16: "<h",
    mavlink2.MAV_PARAM_TYPE_UINT32: "<I",
    mavlink2.MAV_PARAM_TYPE_INT32: "<i",
}


def param_value(value: float, param_type: int, bytewise: bool) -> float:
    """A PARAM_VALUE's number. ``bytewise`` (PX4): an integer's bytes travel in the float's
    place (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE); ArduPilot casts it to float."""
    fmt = _BYTEWISE_INT.get(param_type) if bytewise else None
    if fmt is None:
        return float(value)
    return float(struct.unpack_from(fmt, struct.pack("<f", value))[0])


async def read_params(
    link: MavlinkTransport,
    target: tuple[int, int],
    names: Sequence[str],
    timeout_s: float = PARAM_TIMEOUT_S,
    attempts: int = PARAM_ATTEMPTS,
    bytewise: bool = False,
) -> dict[str, float | None]:
    """Values of ``names`` from ``target`` (system, component): every name asked at once, the
    unanswered ones again every ``timeout_s / attempts`` s; None for each never answered.
    ``bytewise``: integers are sent as their bytes (PX4; ``param_value``).
    """
    ts, tc = target
    values: dict[str, float | None] = dict.fromkeys(names)
    missing = set(values)

    def take(msg: Any) -> bool:
        """Keep every awaited PARAM_VALUE; True (done) once none is missing."""
        name = msg.param_id
        if name in missing and msg.get_srcSystem() == ts:
            values[name] = param_value(msg.param_value, msg.param_type, bytewise)
            missing.discard(name)
        return not missing

    for _ in range(attempts):
        if not missing:
            break
        requests = [
            mavlink2.MAVLink_param_request_read_message(ts, tc, name.encode("ascii"), -1)
            for name in values
            if name in missing
        ]
        await link.wait_message("PARAM_VALUE", take, timeout_s / attempts, send=requests)
    return values
