"""The fake vehicle's faults: what a fault is, when it starts and ends, and the seeded link faults.

Faults (``FaultSpec``; CLI ``--fault KIND[@START_S[:DURATION_S]][=MAGNITUDE]``; Python
``FakeVehicle.inject_fault``; MAVLink COMMAND_LONG MAV_CMD_USER_1 (31010) with param1 = code,
param2 = duration s (< 0 = until cleared, 0 = clear that fault), param3 = magnitude).
Times are simulation seconds since start; no ``@`` = from the start; no duration = for
ever (reboot: duration = time it stays down, default 0):

====  ============  =========================================================================
code  kind          effect
====  ============  =========================================================================
1     gps-dropout   no GPS at all: no GPS_RAW_INT, no NMEA
2     fix-loss      GPS_RAW_INT fix_type 1 (no fix, zero position, cog 65535), NMEA RMC ``V``
3     glitch        GPS position (MAVLink and NMEA) moved MAGNITUDE m to the north
4     silence       MAVLink link silent: nothing sent, everything received dropped
5     packet-loss   MAGNITUDE % of outgoing MAVLink packets dropped (seeded)
6     corrupt       MAGNITUDE % of outgoing MAVLink bytes get one bit flipped (seeded): bad CRC
7     reboot        down (silent, servos at trim, vehicle stopping) for DURATION s, then boots:
                    boot time from 0, params kept, overrides cleared, arm/mode/stream rates and
                    sequence numbers as at start, SYSID_THISMAV applied
====  ============  =========================================================================

NMEA (the receiver's own wire) is affected by gps-dropout, fix-loss and glitch only.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable
from dataclasses import dataclass

FAULT_CODES: dict[str, int] = {
    "gps-dropout": 1,
    "fix-loss": 2,
    "glitch": 3,
    "silence": 4,
    "packet-loss": 5,
    "corrupt": 6,
    "reboot": 7,
}
"""Fault kinds and their MAV_CMD_USER_1 param1 codes."""

_NEEDS_MAGNITUDE = ("glitch", "packet-loss", "corrupt")
_PERCENT = ("packet-loss", "corrupt")


@dataclass(frozen=True)
class FaultSpec:
    """A fault at ``start_s`` (simulation s; None = when injected) for ``duration_s`` s."""

    kind: str
    start_s: float | None = 0.0
    duration_s: float = math.inf
    magnitude: float = 0.0
    """glitch: metres; packet-loss and corrupt: percent."""

    def __post_init__(self) -> None:
        if self.kind not in FAULT_CODES:
            raise ValueError(f"unknown fault {self.kind!r}: one of {', '.join(FAULT_CODES)}")
        if self.kind in _NEEDS_MAGNITUDE and self.duration_s > 0.0 and not self.magnitude > 0.0:
            raise ValueError(f"fault {self.kind} needs a magnitude > 0 (=VALUE)")
        if self.kind in _PERCENT and self.magnitude > 100.0:
            raise ValueError(f"fault {self.kind}: {self.magnitude} % is more than 100 %")
        if not self.duration_s >= 0.0 or (self.start_s is not None and not self.start_s >= 0.0):
            raise ValueError("fault start and duration must be >= 0")


def parse_fault(text: str) -> FaultSpec:
    """``KIND[@START_S[:DURATION_S]][=MAGNITUDE]`` → FaultSpec, e.g. ``glitch@30:5=50``."""
    spec, _, magnitude = text.partition("=")
    kind, _, when = spec.partition("@")
    start, _, duration = when.partition(":")
    try:
        return FaultSpec(
            kind=kind.strip(),
            start_s=float(start) if start else 0.0,
            duration_s=float(duration) if duration else (0.0 if kind == "reboot" else math.inf),
            magnitude=float(magnitude) if magnitude else 0.0,
        )
    except ValueError as exc:
        raise ValueError(f"bad fault {text!r}: {exc}") from None


def fault_from_command(code: float, duration_s: float, magnitude: float) -> FaultSpec | None:
    """MAV_CMD_USER_1's params → the fault to start now, or None when they name no valid fault."""
    kinds = {c: k for k, c in FAULT_CODES.items()}
    kind = kinds.get(round(code))
    if kind is None:
        return None
    if duration_s < 0:
        duration_s = math.inf
    try:
        return FaultSpec(kind, None, duration_s, magnitude)
    except ValueError:
        return None


class Faults:
    """The active faults (kind → (end time s, magnitude)), the scheduled ones, the link faults.

    ``on_change`` runs whenever a fault starts or ends (outputs may change); ``on_boot`` when a
    reboot ends (the vehicle boots).
    """

    def __init__(
        self,
        scheduled: tuple[FaultSpec, ...],
        seed: int,
        counters: dict[str, int],
        on_change: Callable[[], None],
        on_boot: Callable[[], None],
    ) -> None:
        self.active: dict[str, tuple[float, float]] = {}
        self.scheduled = sorted(
            (f for f in scheduled if f.start_s is not None), key=lambda f: f.start_s or 0.0
        )
        """Faults still to start, in start order."""
        self._rng = random.Random(seed ^ 0x5EED)
        self._counters = counters
        self._on_change = on_change
        self._on_boot = on_boot

    def __contains__(self, kind: str) -> bool:
        return kind in self.active

    @property
    def silent(self) -> bool:
        """The MAVLink link is down: nothing is sent, everything received is dropped."""
        return "silence" in self.active or "reboot" in self.active

    def start(self, spec: FaultSpec, now_s: float) -> None:
        """Start ``spec`` (at ``now_s`` when it has no start time); duration 0 clears that kind."""
        if spec.duration_s == 0.0 and spec.kind != "reboot":
            self.active.pop(spec.kind, None)
            return
        self._on_change()
        start_s = now_s if spec.start_s is None else spec.start_s
        self.active[spec.kind] = (start_s + spec.duration_s, spec.magnitude)
        if spec.kind == "reboot" and spec.duration_s == 0.0:
            self.end("reboot")

    def end(self, kind: str) -> None:
        """End the fault ``kind`` now (the end of a reboot boots the vehicle)."""
        self._on_change()
        if self.active.pop(kind, None) is not None and kind == "reboot":
            self._on_boot()

    def end_all(self) -> None:
        """End every active fault now."""
        for kind in list(self.active):
            self.end(kind)

    def due(self, t_s: float) -> None:
        """Start the scheduled faults and end the lapsed ones at simulation time ``t_s``."""
        while self.scheduled and (self.scheduled[0].start_s or 0.0) <= t_s + 1e-9:
            self.start(self.scheduled.pop(0), t_s)
        if self.active:
            for kind, (end_s, _) in list(self.active.items()):
                if end_s <= t_s + 1e-9:
                    self.end(kind)

    def on_packet(self, buf: bytes) -> tuple[bytes | None, bool]:
        """An outgoing packet through packet-loss and corrupt: (None when dropped, intact)."""
        loss = self.active.get("packet-loss")
        if loss is not None and self._rng.random() * 100.0 < loss[1]:
            self._counters["packets_dropped"] += 1
            return None, False
        corrupt = self.active.get("corrupt")
        if corrupt is not None:
            return self._corrupt(buf, corrupt[1] / 100.0)
        return buf, True

    def _corrupt(self, buf: bytes, p_byte: float) -> tuple[bytes, bool]:
        """Flip one random bit in each byte with probability p_byte (seeded)."""
        rng = self._rng
        out = bytearray(buf)
        hit = False
        for i in range(len(out)):
            if rng.random() < p_byte:
                out[i] ^= 1 << rng.randrange(8)
                hit = True
        if hit:
            self._counters["packets_corrupted"] += 1
        return bytes(out), not hit
