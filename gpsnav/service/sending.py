"""What goes out to the steering output, and when.

One command per batch of input (the last decided), PX4's centred stick from start-up until
the navigator first drives, and the release at the end. The output itself (RC override,
MANUAL_CONTROL, duty-serial) is chosen once the vehicle is known: gpsnav.link.output.
"""

from __future__ import annotations

import asyncio
import logging
import time

from gpsnav.link.output import Command, ManualControlOutput, SteeringOutput
from gpsnav.pwm.duty import NEUTRAL_BYTE
from gpsnav.service.records import RunRecord

log = logging.getLogger("gpsnav.service")

NEUTRAL_THROTTLE_US = 1500
"""PX4's centred throttle stick (RC3_TRIM, MANUAL_CONTROL z 500) before gpsnav drives."""


class Sender:
    """The navigator's commands to ``output``, counted in ``record`` (overrides, latency)."""

    def __init__(self, record: RunRecord) -> None:
        self.record = record
        self.output: SteeringOutput | None = None
        """Where the commands go; None until the vehicle is known (nothing is sent)."""
        self.ever_sent = False
        """True once anything went out: the channels are then released at the end."""
        self._outbox: Command | None = None
        self._outbox_arrival_s: float | None = None  # perf_counter s of the fix it answers
        self._fix_unanswered = False  # a fix was read since the last command went out
        self._answered: Command | None = None  # a fix's answer sent during this read
        self._centred: asyncio.Task[None] | None = None
        self.reading = False
        """True while the link's messages of one read are handled: ``batch_end`` sends."""

    def send(self, values: Command | None, arrival_s: float | None = None) -> None:
        """Send ``values`` once the messages being read are handled: of the commands decided
        while reading one batch (a vehicle step's datagram, with the timer ticks its clock
        jumped over) only the last goes out. A lock-step vehicle takes the first command
        after its fix as the fix's answer, so the superseded ones must not reach it.
        ``arrival_s``: the perf_counter time (s) of the fix this answers, for the latency."""
        if values is None or self.output is None:
            return
        if self._outbox is None and not self.reading:
            asyncio.get_running_loop().call_soon(self.flush)
        self._outbox = values
        if self._outbox_arrival_s is None:
            self._outbox_arrival_s = arrival_s
        if arrival_s is not None and self._fix_unanswered and self.reading:
            # a fix's answer goes at once (what was decided before it in this read with it),
            # not after the rest of the read: the fix → override latency is the answer's
            self.flush()
            self._answered = values

    def batch_end(self) -> None:
        """The link's messages of one read are handled: send what they decided now (the
        link's ``on_batch_end``), not one event-loop turn later (a turn costs as much CPU
        as the navigator's fix). A command equal to the answer already sent in this read
        decides nothing new and stays unsent."""
        self.reading = False
        answered, self._answered = self._answered, None
        if answered is not None and self._outbox == answered:
            self._outbox = self._outbox_arrival_s = None
        self.flush()

    def fix_read(self) -> None:
        """A fix was read: the next command to go out answers it (SteeringOutput.send)."""
        self._fix_unanswered = True

    def flush(self) -> None:
        """Send the command ``send`` left (if any) and count it."""
        values, self._outbox = self._outbox, None
        arrival_s, self._outbox_arrival_s = self._outbox_arrival_s, None
        if values is None or self.output is None:
            return
        self.stop_centred()  # the navigator drives from now on
        answer, self._fix_unanswered = self._fix_unanswered, False
        if self.output.send(values, answer):
            self.record.overrides_sent += 1
            self.ever_sent = True
        if arrival_s is not None:
            self.record.latency.add(time.perf_counter() - arrival_s)

    def hold_centred(self, period_s: float) -> None:
        """PX4 arms and enters a stick mode only while it has stick input: a centred stick
        (throttle 1500 µs, zero thrust) every ``period_s`` s until the navigator drives."""
        self._centred = asyncio.create_task(self._centred_stick(period_s))

    def stop_centred(self) -> None:
        """No more centred stick (the navigator drives, or the run ends)."""
        if self._centred is not None:
            self._centred.cancel()
            self._centred = None

    async def _centred_stick(self, period_s: float) -> None:
        assert self.output is not None
        centred = Command(NEUTRAL_BYTE, NEUTRAL_THROTTLE_US)
        while True:
            if self.output.send(centred):
                self.ever_sent = True  # an RC override is released at exit
            await asyncio.sleep(period_s)

    async def release(self, values: Command, repeats: int, spacing_s: float) -> None:
        """Hand every driven channel back: ``values`` ``repeats`` times, ``spacing_s`` s
        apart. MANUAL_CONTROL is released by silence (PX4's stick-loss failsafe)."""
        self.stop_centred()
        if isinstance(self.output, ManualControlOutput):
            log.info("manual-control released: no more MANUAL_CONTROL (PX4's stick-loss failsafe)")
        elif self.output is not None and self.ever_sent:
            for i in range(repeats):
                if i:
                    await asyncio.sleep(spacing_s)
                self.send(values)
                self.flush()
            log.info("%s released (%d times)", self.output.name, repeats)
