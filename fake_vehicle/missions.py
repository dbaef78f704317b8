"""The fake vehicle's mission store, as ArduPilot Rover 4.7 SITL keeps one (measured there).

- Download: MISSION_REQUEST_LIST → MISSION_COUNT (0 on a fresh vehicle, else home + items),
  MISSION_REQUEST_INT / MISSION_REQUEST → MISSION_ITEM_INT; item 0 is home.
- Upload: MISSION_COUNT → MISSION_REQUEST for each seq (ArduPilot asks with MISSION_REQUEST
  and takes MISSION_ITEM_INT or MISSION_ITEM answers) → MISSION_ACK to the uploader only. A
  repeated item or count is answered by asking again for the item wanted (the uploader's
  retry), the last item again by the MISSION_ACK again; the vehicle keeps no timer. The
  current item is kept when it still exists.
- The current item: MISSION_SET_CURRENT (no ack) and MAV_CMD_DO_SET_MISSION_CURRENT
  (COMMAND_ACK) in any mode; MISSION_CURRENT goes out at once and on its stream, 5 bytes as
  ArduPilot sends it (seq, total = items less home, mission_state) with no ``mission_id``:
  an upload shows to other links only as a new ``total``, as on ArduPilot.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav2

MISSION = mav2.MAV_MISSION_TYPE_MISSION


@dataclass(frozen=True)
class Item:
    """One stored item, as MISSION_ITEM_INT has it (x, y: 1e-7 deg)."""

    frame: int
    command: int
    params: tuple[float, float, float, float]
    x: int
    y: int
    z: float
    autocontinue: int = 1

    @classmethod
    def of(cls, msg: Any) -> Item:
        """From a MISSION_ITEM_INT, or a MISSION_ITEM (float degrees)."""
        scaled = msg.get_type() == "MISSION_ITEM_INT"
        x = int(msg.x) if scaled else round(msg.x * 1e7)
        y = int(msg.y) if scaled else round(msg.y * 1e7)
        params = (msg.param1, msg.param2, msg.param3, msg.param4)
        return cls(msg.frame, msg.command, params, x, y, msg.z, msg.autocontinue)


def load_waypoints(path: str) -> list[Item]:
    """A QGC WPL 110 file (pymavlink's mavwp) → items, home first.

    mavwp is imported here, for a file only: with mavutil it is a sixth of the vehicle's
    start-up, which ``gpsnav sim`` (a mission uploaded, not a file) would wait for."""
    from pymavlink import mavwp

    loader = mavwp.MAVWPLoader()
    loader.load(path)
    return [
        Item(w.frame, w.command, (w.param1, w.param2, w.param3, w.param4),
             round(w.x * 1e7), round(w.y * 1e7), w.z, w.autocontinue)
        for w in loader.wpoints
    ]  # fmt: skip


class MissionStore:
    """Items, the current seq and an upload under way; ``send`` goes to every link."""

    def __init__(
        self, send: Callable[[Any], bool], sysid: Callable[[], int], items: list[Item] | None = None
    ) -> None:
        self._send = send
        self._sysid = sysid
        self.items: list[Item] = list(items or [])
        self.current = 1 if len(self.items) > 1 else 0
        self.uploads = 0
        """Uploads completed (a test counts them)."""
        self.history: list[int] = [self.current]
        """Every current item in turn (a test reads what its clients made current)."""
        self._upload: tuple[tuple[int, int], int, list[Item]] | None = None
        # (uploader system, component), count, items received so far
        self._uploader: tuple[int, int] | None = None  # who uploaded the items last

    def _for_me(self, msg: Any) -> bool:
        return bool(
            msg.target_system == self._sysid() and getattr(msg, "mission_type", MISSION) == MISSION
        )

    @staticmethod
    def _sender(msg: Any) -> tuple[int, int]:
        return msg.get_srcSystem(), msg.get_srcComponent()

    def _ack(self, to: tuple[int, int], result: int) -> None:
        self._send(mav2.MAVLink_mission_ack_message(*to, result, MISSION))

    # --- download -------------------------------------------------------------------------

    def on_request_list(self, msg: Any, peer: object) -> None:
        """MISSION_REQUEST_LIST → MISSION_COUNT."""
        if self._for_me(msg):
            self._send(
                mav2.MAVLink_mission_count_message(*self._sender(msg), len(self.items), MISSION)
            )

    def on_request(self, msg: Any, peer: object) -> None:
        """MISSION_REQUEST_INT / MISSION_REQUEST: an item to download, or one to upload next."""
        if not self._for_me(msg):
            return
        seq, to = int(msg.seq), self._sender(msg)
        if not 0 <= seq < len(self.items):
            self._ack(to, mav2.MAV_MISSION_INVALID_SEQUENCE)
            return
        it = self.items[seq]
        self._send(
            mav2.MAVLink_mission_item_int_message(
                *to, seq, it.frame, it.command, int(seq == self.current), it.autocontinue,
                *it.params, it.x, it.y, it.z, MISSION,
            )
        )  # fmt: skip

    def on_ack(self, msg: Any, peer: object) -> None:
        """MISSION_ACK of a download: nothing to do (ArduPilot answers none)."""

    # --- upload ---------------------------------------------------------------------------

    def on_count(self, msg: Any, peer: object) -> None:
        """MISSION_COUNT: an upload begins (again, if one was under way); 0 clears."""
        if not self._for_me(msg):
            return
        to, count = self._sender(msg), int(msg.count)
        if count == 0:
            self._replace([])
            self._ack(to, mav2.MAV_MISSION_ACCEPTED)
            return
        self._upload = (to, count, [])
        self._ask(to, 0)

    def on_item(self, msg: Any, peer: object) -> None:
        """MISSION_ITEM_INT / MISSION_ITEM of an upload under way."""
        if not self._for_me(msg):
            return
        if self._upload is None:  # the last item again: our MISSION_ACK was lost
            if self._sender(msg) == self._uploader and int(msg.seq) == len(self.items) - 1:
                self._ack(self._uploader, mav2.MAV_MISSION_ACCEPTED)
            return
        to, count, got = self._upload
        if self._sender(msg) != to:
            self._ack(self._sender(msg), mav2.MAV_MISSION_DENIED)  # another uploader is busy
            return
        seq = int(msg.seq)
        if seq != len(got):  # a repeat (our request was lost) or out of order: ask again
            self._ask(to, len(got))
            return
        got.append(Item.of(msg))
        if len(got) < count:
            self._ask(to, len(got))
            return
        self._upload = None
        self._uploader = to
        self._replace(got)
        self.uploads += 1
        self._ack(to, mav2.MAV_MISSION_ACCEPTED)

    def on_clear_all(self, msg: Any, peer: object) -> None:
        """MISSION_CLEAR_ALL: no items."""
        if self._for_me(msg):
            self._replace([])
            self._ack(self._sender(msg), mav2.MAV_MISSION_ACCEPTED)

    def _ask(self, to: tuple[int, int], seq: int) -> None:
        self._send(mav2.MAVLink_mission_request_message(*to, seq, MISSION))

    def _replace(self, items: list[Item]) -> None:
        self.items = items
        if self.current >= len(items):
            self.current = 0
            self.history.append(0)
        self.send_current()

    # --- the current item -----------------------------------------------------------------

    def on_set_current(self, msg: Any, peer: object) -> None:
        """MISSION_SET_CURRENT: taken in any mode, no ack (ArduPilot)."""
        if msg.target_system == self._sysid():
            self.set_current(int(msg.seq))

    def set_current(self, seq: int) -> bool:
        """Make ``seq`` current (False: no such item); MISSION_CURRENT says so at once."""
        if not 0 <= seq < len(self.items):
            return False
        if seq != self.current:
            self.history.append(seq)
        self.current = seq
        self.send_current()
        return True

    def send_current(self) -> None:
        """MISSION_CURRENT: seq, items less home, NO_MISSION / NOT_STARTED."""
        total = max(0, len(self.items) - 1)
        state = mav2.MISSION_STATE_NOT_STARTED if total else mav2.MISSION_STATE_NO_MISSION
        self._send(mav2.MAVLink_mission_current_message(self.current, total, state, 0))
