"""GPS from gpsd (``--gps gpsd[:HOST[:PORT]]``): its JSON reports over TCP, 2947 by default.

On connecting, the source sends ``?WATCH={"enable":true,"json":true}`` and reads one JSON
object per line. Each TPV (time-position-velocity) report becomes a Fix: ``mode`` 2 or 3 is a
fix (``valid``), 0 or 1 is none (a Fix with ``valid`` False, so the navigator sees the loss at
once); latitude and longitude in degrees, course from ``track`` (degrees true), speed from
``speed`` (m/s), time from ``time`` (ISO 8601 UTC). A TPV with a fix mode but no position
(gpsd sends those while a cycle is incomplete) is counted and skipped; so is a line that is
not JSON. A dropped connection is reopened with the same back-off as the other sources.
"""

from __future__ import annotations

import asyncio
import json
import logging
import math
import time
from collections import Counter
from collections.abc import Callable
from datetime import datetime
from typing import Any

from gpsnav.link.fix import Fix, OnFix
from gpsnav.link.reconnect import (
    RECONNECT_MAX_S,
    RECONNECT_MIN_S,
    LinkError,
    OnState,
    Reconnecting,
)

log = logging.getLogger(__name__)


GPSD_HOST = "127.0.0.1"
GPSD_PORT = 2947
"""gpsd's TCP port (IANA)."""
WATCH_COMMAND = b'?WATCH={"enable":true,"json":true};\n'
"""Ask gpsd to stream its reports as JSON."""
MAX_LINE_BYTES = 65536
"""A longer line without a newline is dropped (gpsd's own lines are at most ~9 kB, SKY)."""
MIN_FIX_MODE = 2
"""TPV ``mode``: 0 unknown, 1 no fix, 2 2D fix, 3 3D fix."""


def parse_gpsd(src: str) -> tuple[str, int]:
    """(host, port) of ``gpsd``, ``gpsd:HOST`` or ``gpsd:HOST:PORT``; ValueError otherwise."""
    if src != "gpsd" and not src.startswith("gpsd:"):
        raise ValueError(f"GPS source {src!r}: expected gpsd[:HOST[:PORT]]")
    parts = src.split(":")[1:]
    host = parts[0] if parts and parts[0] else GPSD_HOST
    if len(parts) > 2 or (len(parts) == 2 and not parts[1].isdigit()):
        raise ValueError(f"GPS source {src!r}: expected gpsd[:HOST[:PORT]]")
    port = int(parts[1]) if len(parts) == 2 else GPSD_PORT
    if not 0 < port <= 65535:
        raise ValueError(f"GPS source {src!r}: port {port} is not 1..65535")
    return host, port


def _number(report: dict[str, Any], key: str) -> float | None:
    value = report.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        return None
    return float(value)


def _utc(text: Any) -> datetime | None:
    if not isinstance(text, str):
        return None
    try:
        return datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError:
        return None


def fix_from_tpv(report: dict[str, Any]) -> Fix | None:
    """A TPV report as a Fix; None when it says a fix but carries no usable position.

    mode 0/1 → a Fix with ``valid`` False (position 0, 0); mode 2/3 → ``valid`` True.
    """
    mode = report.get("mode")
    when = _utc(report.get("time"))
    if not isinstance(mode, int) or mode < MIN_FIX_MODE:
        return Fix(0.0, 0.0, None, 0.0, when, False)
    lat, lon = _number(report, "lat"), _number(report, "lon")
    if lat is None or lon is None or not (-90 <= lat <= 90 and -180 <= lon <= 180):
        return None
    track = _number(report, "track")
    speed = _number(report, "speed")
    course = None if track is None else track % 360.0
    return Fix(lat, lon, course, speed if speed is not None and speed >= 0 else 0.0, when, True)


class GpsdSource(Reconnecting):
    """A gpsd client: TPV reports → ``on_fix(fix, arrival_s)``; ``counts`` by outcome."""

    def __init__(
        self,
        src: str,
        on_fix: OnFix,
        *,
        on_state: OnState | None = None,
        clock: Callable[[], float] = time.perf_counter,
        reconnect_min_s: float = RECONNECT_MIN_S,
        reconnect_max_s: float = RECONNECT_MAX_S,
    ) -> None:
        """Configure the source (nothing opened yet); ValueError for a malformed ``src``."""
        self.src = src
        self._host, self._port = parse_gpsd(src)
        self.on_fix = on_fix
        self._init_reconnect(on_state, reconnect_min_s, reconnect_max_s)
        self._clock = clock
        self.counts: Counter[str] = Counter()
        """``fix``, ``no-fix``, ``no-position``, ``bad-json``, ``long-line``, ``reports``,
        ``bytes``, ``reconnects``, ``callback_errors``."""
        self._loop: asyncio.AbstractEventLoop | None = None
        self._transport: asyncio.Transport | None = None
        self._buf = bytearray()
        self._closing = False

    async def start(self) -> None:
        """Connect; LinkError when this first connection fails (later drops reconnect)."""
        self._loop = asyncio.get_running_loop()
        self._closing = False
        await self._open()

    def close(self) -> None:
        """Stop reading and close the connection."""
        self._closing = True
        self._cancel_reconnect()
        self._detach()
        self._set_state(False, "closed")

    async def _open(self) -> None:
        loop = self._loop
        assert loop is not None
        try:
            transport, _ = await loop.create_connection(
                lambda: _Protocol(self), self._host, self._port
            )
        except OSError as e:
            raise LinkError(f"cannot connect to gpsd at {self._host}:{self._port}: {e}") from e
        self._transport = transport
        self._buf.clear()
        transport.write(WATCH_COMMAND)
        self._set_state(True, f"connected to gpsd at {self._host}:{self._port}")

    def _detach(self) -> None:
        if self._transport is not None:
            self._transport.close()
        self._transport = None

    def _count_reconnect(self) -> None:
        self.counts["reconnects"] += 1

    def feed(self, data: bytes, arrival_s: float) -> None:
        """Split received bytes into lines and handle every complete report."""
        self.counts["bytes"] += len(data)
        self._buf += data
        while (end := self._buf.find(b"\n")) >= 0:
            line = bytes(self._buf[:end])
            del self._buf[: end + 1]
            self._line(line, arrival_s)
        if len(self._buf) > MAX_LINE_BYTES:
            self.counts["long-line"] += 1
            self._buf.clear()

    def _line(self, line: bytes, arrival_s: float) -> None:
        line = line.strip()
        if not line:
            return
        try:
            report = json.loads(line)
        except (ValueError, UnicodeDecodeError):
            self.counts["bad-json"] += 1
            return
        if not isinstance(report, dict):
            self.counts["bad-json"] += 1
            return
        self.counts["reports"] += 1
        if report.get("class") != "TPV":
            return
        fix = fix_from_tpv(report)
        if fix is None:
            self.counts["no-position"] += 1
            return
        self.counts["fix" if fix.valid else "no-fix"] += 1
        try:
            self.on_fix(fix, arrival_s)
        except Exception:
            self.counts["callback_errors"] += 1
            log.exception("on_fix failed")


class _Protocol(asyncio.Protocol):
    def __init__(self, source: GpsdSource) -> None:
        self.source = source

    def data_received(self, data: bytes) -> None:
        self.source.feed(data, self.source._clock())

    def connection_lost(self, exc: Exception | None) -> None:
        source = self.source
        if source._transport is not None and not source._closing:
            why = f": {exc}" if exc else ""
            source._lost(f"gpsd at {source._host}:{source._port} closed the connection{why}")


async def open_gpsd_source(src: str, on_fix: OnFix, **kw: Any) -> GpsdSource:
    """Create and start a ``GpsdSource`` (keyword arguments as for ``GpsdSource``)."""
    source = GpsdSource(src, on_fix, **kw)
    await source.start()
    return source
