"""A ground station's mission upload in the tests, with pymavlink's mavutil alone: independent
of gpsnav's own mission protocol code (gpsnav.link.mission_protocol), as QGroundControl or
Mission Planner would be.

    upload(conn, (1, 1), points, home=(lat, lon))   # ArduPilot: home as item 0
    upload(conn, (2, 1), points)                    # PX4: no home item
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav2

TIMEOUT_S = 1.5
ATTEMPTS = 5


class Refused(AssertionError):
    """The vehicle's MISSION_ACK refused the upload: ``result`` (MAV_MISSION_RESULT)."""

    def __init__(self, result: int) -> None:
        self.result = result
        super().__init__(f"upload refused: {mav2.enums['MAV_MISSION_RESULT'][result].name}")


def items(
    points: Sequence[tuple[float, float]], home: tuple[float, float] | None
) -> list[tuple[int, int, float, float]]:
    """(frame, command, lat, lon) rows: home first when given, then NAV_WAYPOINTs."""
    rows = [(mav2.MAV_FRAME_GLOBAL, mav2.MAV_CMD_NAV_WAYPOINT, *home)] if home else []
    rows += [(mav2.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav2.MAV_CMD_NAV_WAYPOINT, *p) for p in points]
    return rows


def upload_rows(
    conn: Any, target: tuple[int, int], rows: Sequence[tuple[int, int, float, float]],
    recv: Any = None,
) -> None:  # fmt: skip
    """Upload ``rows`` (frame, command, lat, lon): MISSION_COUNT, answer each request with
    MISSION_ITEM_INT, until MISSION_ACK. ``recv(types, timeout_s)`` reads the next of those
    messages (default: ``conn.recv_match``); AssertionError when the vehicle refuses or stops
    answering."""
    if recv is None:

        def recv(types: list[str], timeout_s: float) -> Any:
            return conn.recv_match(type=types, blocking=True, timeout=timeout_s)

    types = ["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"]
    conn.mav.mission_count_send(*target, len(rows), mav2.MAV_MISSION_TYPE_MISSION)
    last = None
    misses = 0
    while True:
        deadline = time.monotonic() + TIMEOUT_S
        msg = None
        while msg is None and (left := deadline - time.monotonic()) > 0:
            m = recv(types, left)
            if m is not None and m.get_srcSystem() == target[0]:
                msg = m
        if msg is None:
            misses += 1
            assert misses < ATTEMPTS, "the vehicle stopped answering the upload"
            if last is None:
                conn.mav.mission_count_send(*target, len(rows), mav2.MAV_MISSION_TYPE_MISSION)
            else:
                _item(conn, target, last, rows[last])
            continue
        if msg.get_type() == "MISSION_ACK":
            if msg.type != mav2.MAV_MISSION_ACCEPTED:
                raise Refused(int(msg.type))
            return
        misses = 0
        last = int(msg.seq)
        _item(conn, target, last, rows[last])


def upload(
    conn: Any,
    target: tuple[int, int],
    points: Sequence[tuple[float, float]],
    home: tuple[float, float] | None = None,
    recv: Any = None,
) -> None:
    """Upload NAV_WAYPOINTs at ``points`` (deg), after ``home`` as item 0 when given."""
    upload_rows(conn, target, items(points, home), recv)


def _item(conn: Any, target: tuple[int, int], seq: int, row: tuple[int, int, float, float]) -> None:
    frame, command, lat, lon = row
    conn.mav.mission_item_int_send(
        *target, seq, frame, command, 0, 1, 0, 0, 0, 0,
        round(lat * 1e7), round(lon * 1e7), 0.0, mav2.MAV_MISSION_TYPE_MISSION,
    )  # fmt: skip
