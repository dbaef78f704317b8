"""Async NMEA sources for ``--nmea SRC``: a serial device or pty, ``udpin:``, ``tcp:``, a file.

Each source hands the bytes it receives to an ``NmeaStreamReader`` from inside the event loop's
read callback and calls ``on_fix(fix, arrival_s)`` for every Fix, ``arrival_s`` being ``clock()``
when the bytes were read. Serial ports and TCP connections that drop are reopened with a
bounded back-off; ``on_state(up, reason)`` reports each change. A file is replayed, as fast as
the loop allows or paced at ``rate_hz`` fixes per second, and then the source ends.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import serial

from gpsnav.config import Config
from gpsnav.link.fix import Fix, OnFix
from gpsnav.link.nmea import NmeaStreamReader
from gpsnav.link.reconnect import (
    RECONNECT_MAX_S,
    RECONNECT_MIN_S,
    LinkError,
    OnState,
    Reconnecting,
)

log = logging.getLogger(__name__)

SourceKind = Literal["serial", "udp", "tcp", "file"]

READ_CHUNK_BYTES = 4096
"""Most bytes taken in one read: about 50 sentences."""
FILE_LINES_PER_YIELD = 200
"""Unpaced file replay gives the loop a turn after this many lines."""


def parse_source(src: str) -> tuple[SourceKind, str, int]:
    """(kind, host or path, port) for an ``--nmea`` argument; port is 0 for paths."""
    for prefix, kind in (("udpin:", "udp"), ("udp:", "udp"), ("tcp:", "tcp")):
        if src.startswith(prefix):
            host, sep, port = src[len(prefix) :].rpartition(":")
            if not sep or not port.isdigit() or not 0 <= int(port) <= 65535:
                raise ValueError(f"NMEA source {src!r}: expected {prefix}HOST:PORT")
            return kind, host or "0.0.0.0", int(port)  # type: ignore[return-value]
    if Path(src).is_file():
        return "file", src, 0
    return "serial", src, 0


class NmeaSource(Reconnecting):
    """One NMEA input; ``counts`` adds the reader's per-line outcomes to byte/reconnect tallies."""

    def __init__(
        self,
        src: str,
        on_fix: OnFix,
        *,
        on_state: OnState | None = None,
        baud: int = Config.nmea_baud,
        rate_hz: float | None = None,
        clock: Callable[[], float] = time.perf_counter,
        reconnect_min_s: float = RECONNECT_MIN_S,
        reconnect_max_s: float = RECONNECT_MAX_S,
        reader: NmeaStreamReader | None = None,
    ) -> None:
        """Configure the source (nothing opened yet); ValueError for a malformed ``src``."""
        self.src = src
        self.kind, self._host, self._port = parse_source(src)
        self.on_fix = on_fix
        self._init_reconnect(on_state, reconnect_min_s, reconnect_max_s)
        self.reader = reader if reader is not None else NmeaStreamReader()
        self.finished = asyncio.Event()  # set when a file has been replayed or on close
        self._baud = baud
        self._period_s = 1.0 / rate_hz if rate_hz else 0.0
        self._clock = clock
        self._own: Counter[str] = Counter()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._serial: serial.Serial | None = None
        self._fd: int | None = None
        self._transport: asyncio.BaseTransport | None = None
        self._task: asyncio.Task[None] | None = None
        self._closing = False

    @property
    def counts(self) -> Counter[str]:
        """Reader outcomes (``fix``, ``void``, ``checksum``…) plus ``bytes``, ``reconnects``."""
        return self.reader.counts + self._own

    @property
    def local_address(self) -> tuple[str, int] | None:
        """(host, port) a ``udpin:`` source is bound to; None for other kinds."""
        if self.kind == "udp" and self._transport is not None:
            host, port = self._transport.get_extra_info("sockname")[:2]
            return host, port
        return None

    async def start(self) -> None:
        """Open the source; LinkError when this first open fails (later drops reconnect)."""
        self._loop = asyncio.get_running_loop()
        self._closing = False
        if self.kind == "file":
            self._task = self._loop.create_task(self._replay())
            self._set_state(True, f"replaying {self.src}")
            return
        await self._open()

    def close(self) -> None:
        """Stop reading and close whatever is open."""
        self._closing = True
        if self._task is not None:
            self._task.cancel()
            self._task = None
        self._cancel_reconnect()
        self._detach()
        self._set_state(False, "closed")
        self.finished.set()

    # ---- open / drop / reopen ---------------------------------------------------------------

    async def _open(self) -> None:
        loop = self._loop
        assert loop is not None
        try:
            if self.kind == "udp":
                self._transport, _ = await loop.create_datagram_endpoint(
                    lambda: _Protocol(self), local_addr=(self._host, self._port)
                )
            elif self.kind == "tcp":
                self._transport, _ = await loop.create_connection(
                    lambda: _Protocol(self), self._host, self._port
                )
            else:
                port = serial.Serial(self._host, self._baud, timeout=0)
                self._serial, self._fd = port, port.fileno()
                os.set_blocking(self._fd, False)
                loop.add_reader(self._fd, self._on_readable)
        except (OSError, ValueError) as e:  # serial.SerialException is an OSError
            raise LinkError(f"cannot open NMEA source {self.src!r}: {e}") from e
        self._set_state(True, f"opened {self.src}")

    def _detach(self) -> None:
        if self._fd is not None and self._loop is not None:
            self._loop.remove_reader(self._fd)
        if self._serial is not None:
            with contextlib.suppress(OSError):
                self._serial.close()
        if self._transport is not None:
            self._transport.close()
        self._serial = self._fd = self._transport = None

    def _count_reconnect(self) -> None:
        self._own["reconnects"] += 1

    # ---- receive ----------------------------------------------------------------------------

    def _on_readable(self) -> None:
        arrival_s = self._clock()
        assert self._fd is not None
        data = self._read_or_lose(self._fd, self.src, READ_CHUNK_BYTES)
        if data is not None:
            self.feed(data, arrival_s)

    def feed(self, data: bytes, arrival_s: float) -> None:
        """Parse received bytes and report each Fix they complete."""
        self._own["bytes"] += len(data)
        for fix in self.reader.feed(data):
            self._emit(fix, arrival_s)

    def _emit(self, fix: Fix, arrival_s: float) -> None:
        try:
            self.on_fix(fix, arrival_s)
        except Exception:
            self._own["callback_errors"] += 1
            log.exception("on_fix failed")

    async def _replay(self) -> None:
        """Feed the file line by line; with ``rate_hz``, one fix every 1/rate_hz seconds."""
        loop = asyncio.get_running_loop()
        next_s = loop.time()
        try:
            with open(self._host, "rb") as f:
                for n, line in enumerate(f, 1):
                    self._own["bytes"] += len(line)
                    for fix in self.reader.feed(line):
                        if self._period_s:
                            next_s += self._period_s
                            await asyncio.sleep(max(0.0, next_s - loop.time()))
                        self._emit(fix, self._clock())
                    if not self._period_s and n % FILE_LINES_PER_YIELD == 0:
                        await asyncio.sleep(0)
                for fix in self.reader.flush():
                    self._emit(fix, self._clock())
        except OSError as e:
            self._set_state(False, f"read failed on {self.src}: {e.strerror or e}")
        else:
            self._set_state(False, f"end of {self.src}")
        self.finished.set()


class _Protocol(asyncio.Protocol, asyncio.DatagramProtocol):
    """Bytes from a UDP socket or TCP connection straight into the source's reader."""

    def __init__(self, source: NmeaSource) -> None:
        self.source = source

    def data_received(self, data: bytes) -> None:
        self.source.feed(data, self.source._clock())

    def datagram_received(self, data: bytes, addr: Any) -> None:
        self.source.feed(data, self.source._clock())

    def connection_lost(self, exc: Exception | None) -> None:
        source = self.source
        if source._transport is not None and not source._closing:
            why = f": {exc}" if exc else ""
            source._lost(f"{source.src} closed by the other end{why}")

    def error_received(self, exc: Exception) -> None:
        self.source._own["recv_errors"] += 1


async def open_nmea_source(src: str, on_fix: OnFix, **kw: Any) -> NmeaSource:
    """Create and start an ``NmeaSource`` (keyword arguments as for ``NmeaSource``)."""
    source = NmeaSource(src, on_fix, **kw)
    await source.start()
    return source
