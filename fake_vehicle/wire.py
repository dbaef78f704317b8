"""The fake vehicle's MAVLink wire: one encoder (sequence, signing), packets gathered per step
and written to every output together, one parser per peer.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from typing import Any

os.environ["MAVLINK20"] = "1"

from pymavlink.dialects.v20 import ardupilotmega as mav2  # noqa: E402

from fake_vehicle.faults import Faults  # noqa: E402
from fake_vehicle.links import Endpoint, Peer  # noqa: E402

_SIGNING_EPOCH_UNIX_S = 1_420_070_400  # 2015-01-01, MAVLink 2 signing timestamps' epoch
_DATAGRAM_BYTES = 1200
"""Messages of one step go out together, in writes (UDP datagrams) of at most this size."""


class MavlinkWire:
    """Sends as ``sysid``/``compid`` (signed with ``signing_key``) to ``endpoints``; parses."""

    def __init__(
        self,
        sysid: int,
        compid: int,
        signing_key: bytes | None,
        faults: Faults,
        counters: dict[str, int],
    ) -> None:
        self.mav = mav2.MAVLink(None, sysid, compid)
        self.compid = compid
        self._parser_ids = (sysid, compid)
        self.endpoints: list[Endpoint] = []
        self._signing_key = signing_key
        self._faults = faults
        self._counters = counters
        self._out = bytearray()
        if signing_key is not None:
            self.mav.signing.secret_key = signing_key
            self.mav.signing.link_id = 0
            self.mav.signing.timestamp = int((time.time() - _SIGNING_EPOCH_UNIX_S) * 100_000)
            self.mav.signing.sign_outgoing = True

    @property
    def sysid(self) -> int:
        """The system id the vehicle sends as now (SYSID_THISMAV at the last boot)."""
        return int(self.mav.srcSystem)

    def reboot(self, sysid: int) -> None:
        """Sequence numbers from 0, the new system id."""
        self.mav.seq = 0
        self.mav.srcSystem = sysid

    def for_me(self, msg: Any) -> bool:
        """``msg`` targets this system (or all) and this component (or all)."""
        return msg.target_system in (self.mav.srcSystem, 0) and msg.target_component in (
            self.compid,
            0,
        )

    def send(self, msg: Any) -> bool:
        """Pack once, queue for every MAVLink output; True when it left intact (faults)."""
        faults = self._faults
        if faults.active and faults.silent:
            return False
        mav = self.mav
        buf: bytes = msg.pack(mav)
        mav.seq = (mav.seq + 1) & 0xFF
        intact = True
        if faults.active:
            mangled, intact = faults.on_packet(buf)
            if mangled is None:
                return False
            buf = mangled
        if len(self._out) + len(buf) > _DATAGRAM_BYTES:
            self.flush()
        self._out += buf
        self._counters["messages_sent"] += 1
        self._counters["bytes_sent"] += len(buf)
        return intact

    def flush(self) -> None:
        """Write what this step packed to every MAVLink output: one datagram / write each."""
        if self._out:
            data = bytes(self._out)
            self._out.clear()
            for ep in self.endpoints:
                ep.broadcast(data)

    def route(self, msg: Any, source: Peer) -> None:
        """Forward ``msg`` from ``source`` to every other peer, unchanged, as ArduPilot's
        MAVLink routing does: a companion's heartbeat and STATUSTEXT reach the ground station
        on another port. What targets this system alone stays (overrides, commands)."""
        if getattr(msg, "target_system", 0) == self.mav.srcSystem:
            return
        data = msg.get_msgbuf()
        for ep in self.endpoints:
            ep.forward(data, source)
        self._counters["messages_forwarded"] += 1

    def parse(self, data: bytes, peer: Peer) -> Iterator[Any]:
        """The good messages in ``data`` from ``peer`` (bad packets are counted and skipped)."""
        parser = peer.state
        if parser is None:
            parser = peer.state = mav2.MAVLink(None, *self._parser_ids)
            parser.robust_parsing = True
            if self._signing_key is not None:
                parser.signing.secret_key = self._signing_key
                parser.signing.allow_unsigned_callback = lambda _mav, _msg_id: True
        for msg in parser.parse_buffer(data) or ():
            if msg.get_type() == "BAD_DATA":
                self._counters["bad_packets_received"] += 1
                continue
            self._counters["messages_received"] += 1
            yield msg
