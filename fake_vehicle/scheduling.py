"""The fake vehicle's time: simulation time on a fixed grid, the streams scheduled on it, and
the pacing against the wall clock (real time, ``speedup``, or lock-step).

Time. The physics steps at a fixed ``physics_dt_s`` (0.02 s) of simulation time; every
stream is scheduled on simulation time; boot time (``time_boot_ms``, ``time_usec``) is
simulation time since the last (re)boot. Real time by default; ``speedup`` X runs X times
faster than the wall clock (paced; a vehicle that cannot keep up runs as fast as it can).

Lock-step rule (``lockstep=True``, CLI ``--lockstep``):

1. A GPS fix is *due to be answered* when, at a GPS tick, a fix with a position (not
   during GPS dropout or fix loss) left the vehicle intact on at least one channel:
   GPS_RAW_INT packed and written (not suppressed by link silence, not dropped by the
   packet-loss fault, not hit by the corruption fault) and/or NMEA sentences written where
   a client can read them (a pty counts only while a client holds it open).
2. After sending such a fix the vehicle stops simulation time and waits until it receives
   an *accepted* RC_CHANNELS_OVERRIDE (from the GCS system id, for its own target ids,
   signed when signing is on; an all-release message counts too) that it read after the
   fix was sent, or until ``lockstep_timeout_s`` (1.0 s) of wall-clock time has passed.
   One addressed to all components (target_component 0) is applied but answers no fix:
   that is how a client marks what its timers and failsafes send (a neutral hold decided
   on a message sent just before the fix would otherwise arrive after it and be taken for
   its answer; gpsnav sim does so).
3. Then it simulates as fast as it can up to the next GPS tick: physics at the fixed dt,
   the other streams on their simulation-time schedule (their packets leave together with
   the fix). Input that arrives meanwhile is read on the step before the GPS tick and
   applied from there; it does not answer the coming fix. At the tick it sends the next
   fix and waits again (rule 2). While waiting, every message is handled as it arrives.
4. When a GPS tick produces no fix due to be answered (dropout, fix loss, link silence,
   a lost or corrupted fix) simulation time runs paced at ``speedup`` × wall clock
   (default 50 in lock-step) until a tick produces one, so a client's clock sees time pass.

With ``lockstep_start_wait_s`` (CLI ``--lockstep-start-wait S``) simulation time starts only
once a client has sent a first message and every NMEA pty has a reader (or that many wall
seconds passed); until then the vehicle sends a heartbeat every wall second so the client
can find it.

Same seed, same client answering every fix with the same commands → the same track, fix
by fix. (A client that also sends overrides on its own wall-clock timer feeds them in at
wall-clock-dependent simulation times; such extra refreshes must repeat the last command.)
Bind the client's socket before starting the vehicle so that it hears the first fix.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import Any

LOCKSTEP_DEFAULT_SPEEDUP = 50.0
"""Pace (× wall clock) of simulation time in lock-step while no fix is due to be answered."""

_READER_POLL_S = 0.002
"""Start wait: how often (wall s) to look whether a client has opened an NMEA pty (its
first fix goes out 0.2 s of simulation time, 4 ms of wall time at 50x, after that)."""

_MAX_LAG_S = 0.25
"""Paced mode: a vehicle this far (wall s) behind its schedule re-anchors instead of bursting."""


class SimClock:
    """Simulation time: integer ticks of ``dt_s`` since start; boot time since the last boot."""

    def __init__(self, dt_s: float) -> None:
        self.dt_s = dt_s
        self.tick = 0
        self.t = 0.0
        """Simulation time (s) since start."""
        self.boot_t = 0.0
        """Simulation time (s) of the last boot."""

    def advance(self) -> float:
        """One tick on; the new simulation time (s)."""
        self.tick += 1
        self.t = t = self.tick * self.dt_s
        return t

    def boot_ms(self) -> int:
        """time_boot_ms: vehicle time since boot (ms, uint32)."""
        return round((self.t - self.boot_t) * 1000.0) & 0xFFFFFFFF

    def boot_us(self) -> int:
        """time_usec: vehicle time since boot (µs)."""
        return round((self.t - self.boot_t) * 1e6)

    def next_on_grid(self, interval_s: float) -> float:
        """The next time (s) after now on the boot-time grid k · interval_s (inf stays inf)."""
        k = math.floor((self.t - self.boot_t) / interval_s + 1e-9) + 1
        return self.boot_t + k * interval_s


class Stream:
    """A message sent every ``interval_s`` of simulation time (inf = off) by ``send``."""

    __slots__ = ("name", "interval_s", "next_s", "send")

    def __init__(self, name: str, rate_hz: float, send: Callable[[], None]) -> None:
        self.name = name
        self.interval_s = 1.0 / rate_hz if rate_hz > 0.0 else math.inf
        self.next_s = 0.0
        self.send = send


class Streams:
    """The periodic messages and the GPS fix, on the clock's boot-time grid."""

    def __init__(self, clock: SimClock) -> None:
        self._clock = clock
        self.all: list[Stream] = []
        self.next_s = 0.0
        """The earliest ``next_s`` of all streams."""
        self.gps_raw_enabled = True
        """GPS_RAW_INT goes out with every fix (SET_MESSAGE_INTERVAL can only switch it)."""
        self.fix_interval_s = 1.0
        self.next_fix_s = 0.0

    def reset(
        self, rates_hz: dict[str, float], senders: dict[str, Callable[[], None]], gps_rate_hz: float
    ) -> None:
        """At boot: every stream at the first step, then on the grid; the first fix one GPS
        interval after boot.
        """
        clock = self._clock
        self.all = [Stream(name, rates_hz[name], senders[name]) for name in rates_hz]
        for s in self.all:
            s.next_s = clock.t + clock.dt_s
        self.next_s = clock.t + clock.dt_s
        self.gps_raw_enabled = True
        self.fix_interval_s = 1.0 / gps_rate_hz
        self.next_fix_s = clock.t + self.fix_interval_s

    def named(self, name: str) -> Stream | None:
        """The stream of message ``name``, if it is one."""
        return next((s for s in self.all if s.name == name), None)

    def set_interval(self, stream: Stream, interval_s: float) -> None:
        """Send ``stream`` every ``interval_s`` from the next grid point on (inf = stop)."""
        stream.interval_s = interval_s
        stream.next_s = self._clock.next_on_grid(interval_s)
        self.next_s = min(s.next_s for s in self.all)

    def send_due(self, t_s: float) -> None:
        """Send every stream due at simulation time ``t_s``."""
        if t_s + 1e-9 >= self.next_s:
            for stream in self.all:
                if t_s + 1e-9 >= stream.next_s:
                    stream.next_s = self._clock.next_on_grid(stream.interval_s)
                    stream.send()
            self.next_s = min(s.next_s for s in self.all)

    def fix_due(self, t_s: float) -> bool:
        """True (and the next fix scheduled) when a GPS fix is due at ``t_s``."""
        if t_s + 1e-9 >= self.next_fix_s:
            self.next_fix_s = self._clock.next_on_grid(self.fix_interval_s)
            return True
        return False


class Pacer:
    """When the next step runs: paced at ``speedup`` × wall clock, or lock-step (module doc)."""

    def __init__(
        self,
        clock: SimClock,
        streams: Streams,
        speedup: float,
        lockstep: bool,
        lockstep_timeout_s: float,
        counters: dict[str, int],
    ) -> None:
        self._clock = clock
        self._streams = streams
        self._speedup = speedup
        self._lockstep = lockstep
        self._timeout_s = lockstep_timeout_s
        self._counters = counters
        self._anchor_wall = 0.0
        self._anchor_tick = 0
        self.free_run = False
        """Lock-step: simulating as fast as possible up to the next fix."""
        self._awaiting_since: float | None = None

    def reset(self) -> None:
        """At boot: no fix awaits its answer."""
        self._awaiting_since = None

    def fix_sent(self, answerable: bool) -> None:
        """A GPS tick happened; ``answerable``: its fix is due to be answered (rule 1)."""
        if self._lockstep:
            if answerable:
                self._awaiting_since = time.monotonic()
            elif self.free_run:
                self.free_run = False
                self._anchor_wall, self._anchor_tick = time.monotonic(), self._clock.tick

    def answered(self) -> bool:
        """An accepted override arrived; True when it answered the awaited fix (rule 2)."""
        if self._awaiting_since is None:
            return False
        self._awaiting_since = None
        self.free_run = True
        return True

    def run(
        self,
        *,
        stop: threading.Event,
        lock: AbstractContextManager[Any],
        poll: Callable[[float], None],
        step: Callable[[], None],
        heartbeat: Callable[[], None],
        duration_s: float | None,
        start_wait_s: float,
        readers: Callable[[], bool] = lambda: True,
    ) -> None:
        """Step until ``stop`` is set or ``duration_s`` of simulation time; ``poll(timeout_s)``
        waits for input and handles it; ``step()`` runs under ``lock``; ``readers()``: every
        output without a message of its own (an NMEA pty) has a client to read it.
        """
        clock = self._clock
        dt = clock.dt_s
        duration_ticks = round(duration_s / dt) if duration_s is not None else None
        if self._lockstep and start_wait_s > 0.0:
            self._wait_for_client(start_wait_s, stop, lock, poll, heartbeat, readers)
        self._anchor_wall, self._anchor_tick = time.monotonic(), clock.tick
        while not stop.is_set():
            if duration_ticks is not None and clock.tick >= duration_ticks:
                break
            now = time.monotonic()
            if self._awaiting_since is not None:
                deadline = self._awaiting_since + self._timeout_s
                if now < deadline:
                    poll(deadline - now)
                    continue
                with lock:
                    self._awaiting_since = None
                    self.free_run = True
                    self._counters["lockstep_timeouts"] += 1
            if self.free_run:
                # read what came in while running free just before the fix tick, so that only
                # what arrives after the fix is sent answers it (and at a fixed simulation time)
                if (clock.tick + 1) * dt + 1e-9 >= self._streams.next_fix_s:
                    poll(0.0)
            else:
                due = self._anchor_wall + (clock.tick + 1 - self._anchor_tick) * dt / self._speedup
                if now < due:
                    poll(due - now)
                    continue
                if now - due > _MAX_LAG_S:
                    self._anchor_wall, self._anchor_tick = now, clock.tick
                # behind its pace (a loaded machine) it still reads what came in before each
                # step: else input waited up to _MAX_LAG_S of wall time, never at 1e6x
                poll(0.0)
            with lock:
                step()

    def _wait_for_client(
        self,
        wait_s: float,
        stop: threading.Event,
        lock: AbstractContextManager[Any],
        poll: Callable[[float], None],
        heartbeat: Callable[[], None],
        readers: Callable[[], bool],
    ) -> None:
        """Hold simulation time at 0 until a client speaks and every NMEA pty has a reader
        (or ``wait_s`` wall s passed): a fix written before the reader opened its port is
        lost (a serial line keeps nothing for a port not yet open) and answered by nobody.
        """
        deadline = time.monotonic() + wait_s
        next_heartbeat = 0.0
        while not stop.is_set():
            ready = readers()
            if ready and self._counters["messages_received"] > 0:
                return
            now = time.monotonic()
            if now >= deadline:
                return
            if now >= next_heartbeat:
                with lock:
                    heartbeat()
                next_heartbeat = now + 1.0
            # opening a pty sends no byte to wait on: look again every _READER_POLL_S
            wake = next_heartbeat if ready else min(next_heartbeat, now + _READER_POLL_S)
            poll(min(deadline, wake) - now)
