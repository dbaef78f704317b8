"""A `.tlog` writer: MAVLink packets in both directions, as MAVProxy and MAVExplorer read them.

Each record is an 8-byte big-endian count of microseconds since the Unix epoch, then the raw
packet (header, payload, CRC and signature if any). pymavlink's own ``setup_logfile`` logs only
what it receives, so the link writes here from both its receive and its send path.
"""

from __future__ import annotations

import os
import struct
import time
from collections.abc import Callable
from types import TracebackType

TLOG_BUFFER_BYTES = 64 * 1024
"""Write buffer of the tlog file (bytes): a few seconds of traffic per disk write."""

_PACK_USEC = struct.Struct(">Q").pack


class TlogWriter:
    """Append MAVLink packets to a ``.tlog`` file, buffered, flushed on ``flush``/``close``."""

    def __init__(
        self,
        path: str | os.PathLike[str],
        clock_s: Callable[[], float] = time.time,
        buffer_bytes: int = TLOG_BUFFER_BYTES,
    ) -> None:
        """Create (truncate) ``path``; ``clock_s`` gives seconds since the Unix epoch."""
        self.path = os.fspath(path)
        self._clock_s = clock_s
        self._file = open(self.path, "wb", buffering=buffer_bytes)  # noqa: SIM115 - owned
        self.packets = 0

    def write(self, packet: bytes | bytearray, time_s: float | None = None) -> None:
        """Record one packet stamped ``time_s`` (Unix seconds; now when None)."""
        if self._file.closed:
            return
        t_s = self._clock_s() if time_s is None else time_s
        # The two low bits of the stamp carry a link number in pymavlink's reader: keep them 0.
        self._file.write(_PACK_USEC(int(t_s * 1e6) & ~3))
        self._file.write(packet)
        self.packets += 1

    def flush(self) -> None:
        """Push buffered records to the operating system."""
        if not self._file.closed:
            self._file.flush()

    def close(self) -> None:
        """Flush and close; later writes are ignored."""
        self._file.close()

    def __enter__(self) -> TlogWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
