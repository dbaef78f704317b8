"""How the service's time runs: the one seam between the service and a simulator.

``gpsnav run`` paces by the wall clock (``RealTime``: it does nothing but hand out the
monotonic clock). ``gpsnav sim`` passes ``gpsnav.sim.SimPacing``: the vehicle's clock, its
timers run through the clock's jumps, and lock-step bookkeeping of unanswered fixes.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Protocol

from gpsnav.service.clock import Clock, MonotonicClock


class Pacing(Protocol):
    """What the service asks of its pacing (see the module doc)."""

    clock: Clock
    """The service's "now" (s)."""
    unsolicited_to_all: bool
    """Send what answers no fix to all components (RcOverrideOutput): a lock-step vehicle
    takes the first override after its fix for the answer, unless it is addressed so."""
    refresh_between_fixes: bool
    """Whether the navigator refreshes its override between fixes (False: each fix's
    answer is the refresh, as a lock-step vehicle takes any override as the answer)."""
    facts_before_steering: bool
    """Read the steering parameters (RCn_DZ, TURN_RADIUS) before the first fix is answered
    (True: a lock-step vehicle, whose fixes wait for that answer, so the track law has them
    from its first fix on in every run) instead of beside steering (False: the wall clock,
    where the vehicle does not wait and steering must not either)."""

    def timers_due(self) -> bool:
        """True when the ticker should run the navigator's timers now."""
        ...

    def skipped_ticks(self, before_s: float, now_s: float, period_s: float) -> Iterator[float]:
        """Times (s) of the timer ticks a jump of the clock from ``before_s`` to ``now_s``
        went over, to run in order."""
        ...

    def fix_owed(self, owed: bool) -> None:
        """The last fix was left unanswered (True) or answered (False)."""
        ...


class RealTime:
    """``gpsnav run``: the monotonic clock; the ticker runs the timers; nothing else."""

    unsolicited_to_all = False
    refresh_between_fixes = True
    facts_before_steering = False

    def __init__(self, clock: Clock | None = None) -> None:
        self.clock: Clock = clock or MonotonicClock()

    def timers_due(self) -> bool:
        """Always: the wall clock runs between messages."""
        return True

    def skipped_ticks(self, before_s: float, now_s: float, period_s: float) -> Iterator[float]:
        """None: the wall clock does not jump."""
        return iter(())

    def fix_owed(self, owed: bool) -> None:
        """Nobody waits for our answer."""
        return None
