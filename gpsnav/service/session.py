"""A run's phases, and what the vehicle decided at configuration (kept apart from ``Config``).

``Config`` is what the user asked, and it does not change during a run. What the vehicle
decided once it was configured — the steering channel and its limits, the throttle channel,
the output that carries the commands, a plane's stick — is a ``SetUp``, built once and
frozen; the navigator drives the channels of ``SetUp.drive(config)``.
"""

from __future__ import annotations

import asyncio
import contextlib
import signal
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Literal

from gpsnav.config import Config
from gpsnav.link.output import SteeringOutput
from gpsnav.pwm.servo import ServoChannel

Phase = Literal["connecting", "configuring", "navigating", "stopping"]
"""Where a run is, in order: the output opening and the vehicle awaited (connecting); the
vehicle heard, its mission and outputs read (configuring); configured, steering from the
first fix on (navigating); a stop asked, nothing more steered, the release the last word
(stopping)."""


@dataclass(frozen=True)
class SetUp:
    """What the vehicle decided: the steering ``channel`` (1-based) and its ``servo`` limits
    (µs), the ``throttle_channel`` (None: not driven), the ``output`` the commands go to, and
    a plane's ``stick`` ("roll" or "rudder"; None otherwise)."""

    channel: int
    servo: ServoChannel
    throttle_channel: int | None
    output: SteeringOutput
    stick: str | None = None

    @classmethod
    def from_config(cls, config: Config, output: SteeringOutput) -> SetUp:
        """No vehicle to ask (the duty-serial controller): the config's channels, the
        defaults where it names none."""
        c = config.with_output_defaults()
        assert c.channel is not None and c.servo is not None
        return cls(c.channel, c.servo, c.throttle_channel, output)

    def drive(self, config: Config) -> Config:
        """``config`` on this set-up's channels: what the navigator drives."""
        return replace(
            config, channel=self.channel, servo=self.servo, throttle_channel=self.throttle_channel
        )


def stop_on_signals(stop: Callable[[str], None], install: bool) -> None:
    """SIGINT and SIGTERM call ``stop`` with the signal's name (``install``), or no longer do."""
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        # (where asyncio has no signal support it raises a subclass of RuntimeError)
        with contextlib.suppress(RuntimeError, ValueError):
            if install:
                loop.add_signal_handler(sig, stop, f"signal {signal.Signals(sig).name}")
            else:
                loop.remove_signal_handler(sig)
