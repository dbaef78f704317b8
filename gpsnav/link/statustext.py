"""STATUSTEXT to the ground station: texts chunked as MAVLink 2 allows, a bounded queue, a rate.

What the ground station shows in its messages panel (QGroundControl, Mission Planner) comes
from STATUSTEXT: a severity (MAV_SEVERITY_*, RFC 5424: 0 emergency … 7 debug) and a 50-byte
``text``. MAVLink 2 added ``id`` and ``chunk_seq`` for longer texts: a text that fits in one
message goes with ``id`` 0; a longer one is cut into 50-byte chunks sharing a non-zero ``id``,
``chunk_seq`` 0, 1, …, the last one shorter than 50 bytes (null-terminated; an empty one when
the text is a multiple of 50 bytes), as ArduPilot's ``GCS::send_textv`` cuts them.

The parts, pure first:

- ``chunk_text``: one text → its STATUSTEXT chunks (``Chunk``), ASCII (pymavlink and the
  ground stations decode ``text`` as ASCII), at most ``MAX_CHUNKS``.
- ``TextQueue``: the texts waiting, at most ``QUEUE_TEXTS``; a text that does not fit pushes
  out the least important one (the highest severity number, the oldest of those), counted in
  ``dropped``. Chunks leave at most ``RATE_HZ`` a second (a token bucket of ``BURST``), a
  text's chunks one after the other, in the order the texts came.
- ``StatusTextSender``: the queue drained on the event loop onto a MAVLink link. ``say`` never
  blocks and never sends in the caller's stack: the fix → override path only appends to a
  deque. A chunk the link cannot take (a TCP link down) stays queued until the link is up.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from gpsnav.link.transport import mavlink2

__all__ = [
    "BURST",
    "MAX_CHUNKS",
    "PREFIX",
    "QUEUE_TEXTS",
    "RATE_HZ",
    "TEXT_BYTES",
    "Chunk",
    "StatusTextSender",
    "TextQueue",
    "chunk_text",
    "to_ascii",
]

TEXT_BYTES = mavlink2.MAVLink_statustext_message.array_lengths[1]
"""Bytes of STATUSTEXT's ``text`` field (50)."""
PREFIX = "gpsnav: "
"""Every text starts so: the GCS shows the sender's words, not whose they are."""
MAX_CHUNKS = 4
"""Most chunks of one text (200 bytes); a longer text is cut short, ending in "...". QGC
shows a chunked text only once its last chunk arrives; keep texts to one chunk where the
words allow."""
QUEUE_TEXTS = 16
"""Texts kept waiting at most; a 17th pushes out the least important."""
RATE_HZ = 4.0
"""STATUSTEXT messages (chunks) a second at most, in the long run: a telemetry radio at
57600 baud carries ~100 such messages a second, so a few leave room for everything else."""
BURST = 4
"""Chunks that may leave at once after a quiet spell (the token bucket's size)."""

_ASCII = {
    "°": " deg",
    "µ": "u",
    "→": "->",
    "←": "<-",
    "×": "x",
    "–": "-",
    "—": "-",
    "≤": "<=",
    "≥": ">=",
    "…": "...",
    "‘": "'",
    "’": "'",
    "“": '"',
    "”": '"',
}


def to_ascii(text: str) -> str:
    """``text`` in ASCII: the symbols gpsnav's messages use spelled out, anything else "?"."""
    spelled = "".join(_ASCII.get(c, c) for c in text)
    return spelled.encode("ascii", "replace").decode("ascii")


@dataclass(frozen=True, slots=True)
class Chunk:
    """One STATUSTEXT: MAV_SEVERITY, ``text`` (≤ TEXT_BYTES ASCII bytes), ``id`` (0: the only
    chunk), ``chunk_seq`` (from 0)."""

    severity: int
    text: bytes
    id: int = 0
    chunk_seq: int = 0

    def message(self) -> Any:
        """The pymavlink STATUSTEXT message of this chunk (``text`` null-padded by packing)."""
        return mavlink2.MAVLink_statustext_message(
            self.severity, self.text, self.id, self.chunk_seq
        )


def chunk_text(severity: int, text: str, text_id: int) -> list[Chunk]:
    """The STATUSTEXT chunks of ``text`` (made ASCII) at MAV_SEVERITY ``severity``.

    Up to TEXT_BYTES bytes: one chunk with id 0 (``text_id`` unused). Longer: chunks of
    TEXT_BYTES with id ``text_id`` (1…65535), the last one shorter, an empty one after a
    text of a whole number of chunks so the receiver sees its end; at most MAX_CHUNKS, a
    longer text cut to end in "..." in its last chunk."""
    if not 0 <= severity <= mavlink2.MAV_SEVERITY_DEBUG:
        raise ValueError(f"MAV_SEVERITY is 0..{mavlink2.MAV_SEVERITY_DEBUG}, got {severity}")
    data = to_ascii(text).encode("ascii")
    if len(data) <= TEXT_BYTES:
        return [Chunk(severity, data)]
    if not 1 <= text_id <= 0xFFFF:
        raise ValueError(f"a chunked STATUSTEXT id is 1..65535, got {text_id}")
    most = MAX_CHUNKS * TEXT_BYTES - 1  # the last chunk keeps room for its terminator
    if len(data) > most:
        data = data[: most - 3] + b"..."
    pieces = [data[i : i + TEXT_BYTES] for i in range(0, len(data), TEXT_BYTES)]
    if len(pieces[-1]) == TEXT_BYTES:
        pieces.append(b"")
    return [Chunk(severity, p, text_id, seq) for seq, p in enumerate(pieces)]


class TextQueue:
    """Texts waiting to be sent, bounded, chunked, rate-limited (see module doc). Pure: the
    time (s, any monotonic clock) comes with each call."""

    def __init__(
        self, capacity: int = QUEUE_TEXTS, rate_hz: float = RATE_HZ, burst: int = BURST
    ) -> None:
        if capacity < 1 or rate_hz <= 0.0 or burst < 1:
            raise ValueError("capacity and burst must be ≥ 1, rate_hz > 0")
        self.capacity = capacity
        self.rate_hz = rate_hz
        self.burst = burst
        self._texts: deque[list[Chunk]] = deque()  # the first one may be partly sent
        self._tokens = float(burst)
        self._tokens_s: float | None = None  # when the tokens were counted
        self._next_id = 0
        self.queued = 0
        """Texts accepted into the queue."""
        self.dropped = 0
        """Texts pushed out by more important ones (or refused as the least important)."""
        self.sent = 0
        """Chunks handed out by ``due``."""

    def __len__(self) -> int:
        return len(self._texts)

    def push(self, severity: int, text: str) -> None:
        """Queue ``text`` at MAV_SEVERITY ``severity``; when full, the least important text
        (highest severity number, the oldest of those; never one half sent) goes."""
        chunks = chunk_text(severity, text, self._take_id())
        if len(self._texts) >= self.capacity:
            # the first text may have chunks out already: finish it rather than cut it
            start = 1 if self._texts[0][0].chunk_seq > 0 else 0
            waiting = list(self._texts)[start:]
            worst = max((t[0].severity for t in waiting), default=-1)
            if worst < severity:
                self.dropped += 1  # less important than everything waiting
                return
            for i, t in enumerate(waiting, start):
                if t[0].severity == worst:
                    del self._texts[i]
                    break
            self.dropped += 1
        self._texts.append(chunks)
        self.queued += 1

    def _take_id(self) -> int:
        self._next_id = self._next_id % 0xFFFF + 1  # 1 … 65535, then 1 again
        return self._next_id

    def _refill(self, now_s: float) -> None:
        if self._tokens_s is not None:
            gained = max(0.0, now_s - self._tokens_s) * self.rate_hz
            self._tokens = min(float(self.burst), self._tokens + gained)
        self._tokens_s = now_s

    def peek(self, now_s: float) -> Chunk | None:
        """The next chunk if the rate allows one now, else None (the queue unchanged)."""
        self._refill(now_s)
        if not self._texts or self._tokens < 1.0:
            return None
        return self._texts[0][0]

    def take(self) -> None:
        """The chunk of ``peek`` went out: remove it and spend a token."""
        first = self._texts[0]
        first.pop(0)
        if not first:
            self._texts.popleft()
        self._tokens -= 1.0
        self.sent += 1

    def due(self, now_s: float) -> list[Chunk]:
        """Every chunk the rate lets out now, removed from the queue, in order."""
        out = []
        while (chunk := self.peek(now_s)) is not None:
            out.append(chunk)
            self.take()
        return out

    def next_due_s(self, now_s: float) -> float | None:
        """Seconds from ``now_s`` until the next chunk may leave; None when nothing waits."""
        if not self._texts:
            return None
        self._refill(now_s)
        return max(0.0, (1.0 - self._tokens) / self.rate_hz)

    def drain(self) -> list[Chunk]:
        """Every chunk still waiting, the rate aside (the last word before closing)."""
        out = [c for t in self._texts for c in t]
        self._texts.clear()
        self.sent += len(out)
        return out


class Link(Protocol):
    """What the sender needs of a MAVLink link (gpsnav.link.transport.MavlinkTransport)."""

    up: bool

    def send(self, msg: Any) -> bool:
        """Send one message now; False when it could not go."""
        ...

    def send_as(self, msg: Any, source_system: int) -> bool:
        """Send one message now as system ``source_system``; False when it could not go."""
        ...


class StatusTextSender:
    """STATUSTEXT onto ``link`` from a TextQueue, drained on the running event loop.

    ``say`` queues and schedules the drain (``call_soon`` / ``call_later``); a chunk the link
    refuses (down) waits and is tried again at ``link_up`` or the next ``say``. ``close``
    sends what is left, the rate aside, once (the release's news before the link goes).
    ``system``: the system id the texts go as (the vehicle's, once known: a ground station
    shows a vehicle's texts only from its system id); None: the link's own."""

    def __init__(
        self,
        link: Link,
        queue: TextQueue | None = None,
        clock: Callable[[], float] | None = None,
    ) -> None:
        self.link = link
        self.queue = queue or TextQueue()
        self._clock = clock
        self._handle: asyncio.Handle | None = None
        self._closed = False
        self.system: int | None = None
        self.failed = 0
        """Chunks the link refused (tried again later)."""

    def _now(self) -> float:
        return self._clock() if self._clock is not None else asyncio.get_running_loop().time()

    def say(self, severity: int, text: str) -> None:
        """Queue ``PREFIX + text`` at MAV_SEVERITY ``severity``; sent from the event loop."""
        if self._closed:
            return
        self.queue.push(severity, PREFIX + text)
        self._schedule(0.0)

    def link_up(self) -> None:
        """The link is (back) up: send what waited for it."""
        self._schedule(0.0)

    def _schedule(self, delay_s: float) -> None:
        if self._handle is not None or self._closed:
            return
        with contextlib.suppress(RuntimeError):  # no running loop: sent at the next say
            loop = asyncio.get_running_loop()
            self._handle = loop.call_later(delay_s, self._drain)

    def _drain(self) -> None:
        self._handle = None
        if not self.link.up:
            return  # link_up() calls again
        q = self.queue
        now_s = self._now()
        while (chunk := q.peek(now_s)) is not None:
            if not self._send(chunk):
                self.failed += 1
                return  # down after all: link_up() calls again
            q.take()
        wait_s = q.next_due_s(now_s)
        if wait_s is not None:
            self._schedule(wait_s)

    def close(self) -> None:
        """Send every chunk still queued now (if the link takes them) and stop."""
        if self._handle is not None:
            self._handle.cancel()
            self._handle = None
        self._closed = True
        if self.link.up:
            for chunk in self.queue.drain():
                self._send(chunk)

    def _send(self, chunk: Chunk) -> bool:
        msg = chunk.message()
        if self.system is None:
            return self.link.send(msg)
        return self.link.send_as(msg, self.system)

    @property
    def counts(self) -> dict[str, int]:
        """Texts queued and dropped, chunks sent and refused by the link."""
        q = self.queue
        return {"queued": q.queued, "dropped": q.dropped, "sent": q.sent, "failed": self.failed}
