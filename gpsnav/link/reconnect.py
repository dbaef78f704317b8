"""Link state and the backed-off reopen shared by every input that can drop (MAVLink, NMEA)."""

from __future__ import annotations

import asyncio
import logging
import os
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import TypeVar

log = logging.getLogger("gpsnav.link")

OnState = Callable[[bool, str], None]
"""``on_state(up, reason)``: called on every change of a link's ``up``."""

RECONNECT_MIN_S = 0.5
"""First wait (s) before reopening a dropped link; doubled after each failed attempt."""
RECONNECT_MAX_S = 5.0
"""Longest wait (s) between two reopen attempts."""


_R = TypeVar("_R", bound="Reconnecting")


class LinkError(Exception):
    """The link cannot be opened, or a request on it failed."""


class Reconnecting(ABC):
    """``up`` / ``state_reason`` with an ``on_state`` callback, and reopen after a drop.

    A subclass sets the attributes in ``_init_reconnect`` and implements ``start``, ``close``,
    ``_open`` (raises LinkError), ``_detach`` (forgets the broken connection) and
    ``_count_reconnect``; ``async with`` starts and closes it.
    """

    up: bool
    state_reason: str
    on_state: OnState | None
    _closing: bool
    _loop: asyncio.AbstractEventLoop | None

    def _init_reconnect(self, on_state: OnState | None, min_s: float, max_s: float) -> None:
        self.on_state = on_state
        self.up = False
        self.state_reason = "not started"
        self._reconnect_min_s = min_s
        self._reconnect_max_s = max_s
        self._reconnect_task: asyncio.Task[None] | None = None

    @abstractmethod
    async def start(self) -> None:
        """Open the link; LinkError when this first opening fails (later drops reopen)."""

    @abstractmethod
    def close(self) -> None:
        """Close the link for good (no reopening)."""

    async def __aenter__(self: _R) -> _R:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        self.close()

    @abstractmethod
    async def _open(self) -> None:
        """Open the connection and set the state up; LinkError when it cannot."""

    @abstractmethod
    def _detach(self) -> None:
        """Forget a broken or closed connection (readers, fds, transports)."""

    @abstractmethod
    def _count_reconnect(self) -> None:
        """Count one successful reopen."""

    def _cancel_reconnect(self) -> None:
        if self._reconnect_task is not None:
            self._reconnect_task.cancel()
            self._reconnect_task = None

    def _lost(self, reason: str) -> None:
        """The connection failed: drop it, say so, and reopen in the background."""
        self._detach()
        self._set_state(False, reason)
        task = self._reconnect_task
        if not self._closing and self._loop is not None and (task is None or task.done()):
            self._reconnect_task = self._loop.create_task(self._reconnect())

    async def _reconnect(self) -> None:
        delay_s = self._reconnect_min_s
        while not self._closing:
            await asyncio.sleep(delay_s)
            try:
                await self._open()
            except LinkError as e:
                log.debug("%s; next attempt in %.1f s", e, delay_s)
                self.state_reason = str(e)
                delay_s = min(2.0 * delay_s, self._reconnect_max_s)
            else:
                self._count_reconnect()
                return

    def _read_or_lose(self, fd: int, name: str, max_bytes: int) -> bytes | None:
        """What a non-blocking fd has to read; None when nothing is there yet, or when the
        read failed or the other end closed (then the link is lost and reopens)."""
        try:
            data = os.read(fd, max_bytes)
        except (BlockingIOError, InterruptedError):
            return None
        except OSError as e:
            self._lost(f"read failed on {name}: {e.strerror or e}")
            return None
        if not data:
            self._lost(f"{name} closed by the other end")
            return None
        return data

    def _set_state(self, up: bool, reason: str) -> None:
        self.state_reason = reason
        if up != self.up:
            self.up = up
            if self.on_state is not None:
                self.on_state(up, reason)
