"""Reading parameters: many at once (PARAM_REQUEST_READ), the replies collected, the missing
ones asked again, a time limit for all.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from gpsnav.link.heartbeat import mavlink2

if TYPE_CHECKING:
    from gpsnav.link.transport import MavlinkTransport

PARAM_TIMEOUT_S = 3.0
"""Total wait (s) for the PARAM_VALUEs, over all attempts."""
PARAM_ATTEMPTS = 3
"""How many times an unanswered PARAM_REQUEST_READ is sent (at even intervals)."""


async def read_params(
    link: MavlinkTransport,
    target: tuple[int, int],
    names: Sequence[str],
    timeout_s: float = PARAM_TIMEOUT_S,
    attempts: int = PARAM_ATTEMPTS,
) -> dict[str, float | None]:
    """Values of ``names`` from ``target`` (system, component): every name asked at once, the
    unanswered ones again every ``timeout_s / attempts`` s; None for each never answered.
    """
    ts, tc = target
    values: dict[str, float | None] = dict.fromkeys(names)
    missing = set(values)

    def take(msg: Any) -> bool:
        """Keep every awaited PARAM_VALUE; True (done) once none is missing."""
        name = msg.param_id
        if name in missing and msg.get_srcSystem() == ts:
            values[name] = float(msg.param_value)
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
