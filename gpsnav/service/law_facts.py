"""What the vehicle told the navigator's law, kept to tell a new law the same; its estimates logged.

The service reads the vehicle's type, its bank-stick limit and roll response, its steering
dead zone and ArduPilot Rover's TURN_RADIUS once, at start (gpsnav.service.sessions,
gpsnav.service.startup), and tells the law. A new mission uploaded mid-run makes a new law
(Navigator.set_mission): ``LawFacts.renew`` tells it everything again, in the order it was
told. The law's turn radius and wind estimates are logged here as they move, so a log reads
how the estimate went (issue 21's "an estimate that converges" is judged from it).

No I/O but the log; the clock is a parameter.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable

from gpsnav.guidance.interface import Law
from gpsnav.guidance.track_roll import RollResponse
from gpsnav.guidance.turn_radius import radius_at_limit_m
from gpsnav.guidance.wind import WindFit
from gpsnav.pwm.servo import BYTE_MAX, ServoChannel

log = logging.getLogger("gpsnav.service")

RADIUS_LOG_FRACTION = 0.02
"""The turn radius is logged again when it moves by this fraction of the last one logged."""
WIND_LOG_FRACTION = 0.05
"""The wind is logged again when it moves by this fraction of the air speed."""


class LawFacts:
    """The navigator's law, what the vehicle told it, and the log of its estimates."""

    def __init__(self, law: Law) -> None:
        self.law = law
        self._facts: list[Callable[[], object]] = []  # each tells the law one fact again
        self._radius_logged_m: float | None = None
        self._wind_logged: WindFit | None = None

    def renew(self, law: Law) -> Law:
        """Take ``law`` (a new mission's) and tell it every fact the old one was told."""
        self.law = law
        facts, self._facts = self._facts, []
        for fact in facts:  # each tells the new law and is kept again
            fact()
        return law

    def vehicle_type(
        self,
        mav_type: int,
        stick: str | None = None,
        bank: tuple[int, float] | None = None,
        roll: RollResponse | None = None,
        l1_period_s: float | None = None,
    ) -> None:
        """The vehicle's HEARTBEAT type (and a plane's stick, "roll" or "rudder") is known:
        the law takes its prior turn radius; on a bank stick, ``bank`` (byte steps, the bank
        deg: vehicle_setup.bank_limit), ``roll`` and ``l1_period_s`` (s, roll_setup)."""
        self.law.set_vehicle_type(mav_type, stick)
        if bank is not None:
            self.law.set_bank_limit(*bank, roll, l1_period_s)
        self.log_turn_radius(None)
        self._facts.append(lambda: self.vehicle_type(mav_type, stick, bank, roll, l1_period_s))

    def steering_dead_zone(self, dead_zone_us: int, servo: ServoChannel) -> float:
        """The steering channel's dead zone (µs either side of trim, RCn_DZ) on ``servo``:
        the law's commands start at its edge. Returns it in byte steps (0: none, or a law
        without steering_facts)."""
        if not self.law.steering_facts or dead_zone_us <= 0:
            return 0.0
        right, left = (servo.us_to_steps(servo.trim_us + s * dead_zone_us) for s in (1, -1))
        steps = (abs(right) + abs(left)) / 2.0  # both sides' mean
        self.law.set_dead_zone(steps)
        self._facts.append(lambda: self.steering_dead_zone(dead_zone_us, servo))
        return steps

    def vehicle_turn_radius(
        self, full_lock_m: float, dead_zone_us: int, servo: ServoChannel
    ) -> float | None:
        """ArduPilot Rover's TURN_RADIUS (m, at 100 % steering) → the track law's prior at its
        deflection limit on ``servo`` beyond the dead zone (µs); None when not taken (a law
        without steering_facts, a configured radius, a turn already measured, or no steering
        left)."""
        law = self.law
        if not law.steering_facts or not full_lock_m > 0.0:
            return None
        us_per_step = (servo.max_us - servo.min_us) / BYTE_MAX
        full_us = 0.5 * (servo.max_us - servo.min_us) - dead_zone_us
        limit_us = law.params.limit * us_per_step - dead_zone_us
        if full_us <= 0.0 or limit_us <= 0.0:
            return None
        before = law.turn_radius_m
        law.set_vehicle_radius(radius_at_limit_m(full_lock_m, min(1.0, limit_us / full_us)))
        self._facts.append(lambda: self.vehicle_turn_radius(full_lock_m, dead_zone_us, servo))
        if law.turn_radius_m == before:
            return None
        self.log_turn_radius(None)
        return law.turn_radius_m

    def log_turn_radius(self, now_s: float | None) -> None:
        """Log the law's turn radius (m) at ``now_s`` (s; None: at start, no time) when it
        first appears or moves by RADIUS_LOG_FRACTION."""
        r = self.law.turn_radius_m
        if r is None:
            return
        last = self._radius_logged_m
        if last is None or abs(r - last) >= RADIUS_LOG_FRACTION * last:
            self._radius_logged_m = r
            st = self.law.status()
            when = "" if now_s is None else f"{now_s:.2f} s: "
            how = f"measured over {st.turned_deg:.0f}° of turns" if st and st.samples else "prior"
            log.info("%sturn radius %.1f m at the deflection limit (%s)", when, r, how)

    def log_wind(self, now_s: float) -> None:
        """Log the track law's wind at ``now_s`` (s) when it is first measured or moves by
        WIND_LOG_FRACTION of the air speed."""
        w = self.law.wind
        last = self._wind_logged
        if w is None or (last is None and w.speed_mps == 0.0):
            return
        moved_mps = math.inf if last is None else (
            math.hypot(w.east_mps - last.east_mps, w.north_mps - last.north_mps)
        )  # fmt: skip
        if moved_mps < WIND_LOG_FRACTION * w.air_speed_mps:
            return
        self._wind_logged = w
        if w.speed_mps == 0.0:
            log.info("%.2f s: wind below the dead band: planned and steered as calm", now_s)
            return
        log.info(
            "%.2f s: wind %.1f m/s from %.0f° (air speed %.1f m/s), planned and steered with",
            now_s, w.speed_mps, w.from_deg, w.air_speed_mps,
        )  # fmt: skip
