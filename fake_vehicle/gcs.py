"""The fake vehicle's ground stations, as ArduPilot sees them: heartbeats forwarded between
links, and the GCS failsafe (SPEC: measured on Rover SITL 4.7.0-dev, docs/safe-end.md).

Routing (ArduPilot's MAVLink_routing::handle_heartbeat): every (system, component) heard is a
route to the peer it came from; a HEARTBEAT is forwarded to every other peer except those that
are themselves a route of the same (system, component) — so a second client with the same ids
as the first never hears the first's heartbeat.

The failsafe: any HEARTBEAT or accepted RC_CHANNELS_OVERRIDE from the ground-station system id
(MAV_GCS_SYSID) keeps the GCS alive. Once one has been seen, with FS_GCS_ENABLE (Plane:
FS_GCS_ENABL) on and the vehicle armed, silence for FS_GCS_TIMEOUT (Plane: FS_LONG_TIMEOUT)
seconds of vehicle time is the failsafe: the mode of FS_ACTION (Plane: RTL) and the STATUSTEXT
"GCS Failsafe"; the GCS heard again clears it ("GCS Failsafe Cleared"), the mode stays.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from fake_vehicle.links import Peer

ROVER_FS_MODES = {1: "RTL", 2: "HOLD", 3: "RTL", 4: "HOLD", 5: "HOLD", 6: "LOITER"}
"""Rover's FS_ACTION → mode: 3/4 SmartRTL-or-RTL/Hold fall back (no SmartRTL path here),
5 Terminate holds, 6 Loiter."""


class GroundStations:
    """Routes heartbeats between peers; keeps the GCS failsafe (see the module doc).

    ``param(name)`` reads the vehicle's parameters; ``set_mode(name)`` and ``text(str)`` act.
    State: the routes, when the ground-station id was last heard (vehicle s), whether the
    failsafe is on."""

    def __init__(
        self,
        plane: bool,
        param: Callable[[str], float],
        set_mode: Callable[[str], None],
        text: Callable[[str], None],
    ) -> None:
        self._plane = plane
        self._param = param
        self._set_mode = set_mode
        self._text = text
        self._routes: dict[tuple[int, int], set[int]] = {}
        self._peers: dict[int, Peer] = {}
        self.last_gcs_s: float | None = None
        self.failsafe = False

    def heard(self, msg: Any, peer: Peer, now_s: float, gcs_sysid: int) -> bool:
        """Any message from ``peer``: learn its route. A heartbeat is forwarded here (True;
        every other message is the wire's to route) and, from the ground-station id, keeps
        the GCS alive."""
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        self._peers[id(peer)] = peer
        self._routes.setdefault(src, set()).add(id(peer))
        if msg.get_type() != "HEARTBEAT":
            return False
        sources = self._routes[src]
        data = bytes(msg.get_msgbuf())
        for key, other in self._peers.items():
            if key not in sources:
                other.send(data)
        if src[0] == gcs_sysid:
            self.seen(now_s)
        return True

    def seen(self, now_s: float) -> None:
        """The ground station was heard at ``now_s`` (a heartbeat or an accepted override)."""
        self.last_gcs_s = now_s
        if self.failsafe:
            self.failsafe = False
            self._text("GCS Failsafe Cleared")

    def check(self, now_s: float, armed: bool) -> None:
        """Run the failsafe at vehicle time ``now_s`` (s)."""
        if self.failsafe or self.last_gcs_s is None or not armed:
            return
        names = ("FS_GCS_ENABL", "FS_LONG_TIMEOUT") if self._plane else ("FS_GCS_ENABLE",)
        if not self._param(names[0]):
            return
        timeout_s = self._param("FS_LONG_TIMEOUT" if self._plane else "FS_GCS_TIMEOUT")
        if now_s - self.last_gcs_s < timeout_s:
            return
        self.failsafe = True
        self._text("GCS Failsafe")
        mode = "RTL" if self._plane else ROVER_FS_MODES.get(int(self._param("FS_ACTION")))
        if mode is not None:
            self._set_mode(mode)
