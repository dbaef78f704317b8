"""The track law's turn radius r (m) at the deflection limit: its prior, its estimate, its speed.

The radius the law plans and steers with is measured from the vehicle's own turns
(gpsnav.guidance.turn_radius), from a prior, in order of precedence: the configured one
(``TrackParams.turn_radius_m``), else on a stick that commands a bank φ_m at the limit
(``set_bank``) the banked turn's V² / (g tan φ_m), else the vehicle's own parameters'
(ArduPilot Rover's TURN_RADIUS, ``set_vehicle``), else its type's (``TURN_RADIUS_PRIOR_M``).
A prior is not replaced once a turn has been measured.

A bicycle's radius (rover, boat) does not depend on its speed. A banked turn's does,
r = V² / (g tan φ) at a given bank, so on a bank stick the estimate is of the radius at
``REF_SPEED_MPS`` (TurnRadiusEstimate's ``ref_speed_mps``: each turn's path scaled by
(V_ref / V)²) and the radius used is that times (V / V_ref)² at the speed V of now
(smoothed over ``SPEED_TAU_S``; the air speed once a wind is measured, as the estimate
learns the air radius). A plane that speeds up after its take-off (PX4 SIH: 9 m/s at the
first fix, 12 at the first corner, 14 at the last) then plans with the radius it will fly,
not the one of the speed its first fix or its first turn saw.

State: the estimate, whether the prior is the vehicle's own, the bank, the smoothed speed,
whether a wind has been measured. Pure: numbers in, numbers out.
"""

from __future__ import annotations

import math

from gpsnav.guidance.track_hold import Rudder
from gpsnav.guidance.turn_radius import TurnRadiusEstimate
from gpsnav.guidance.wind import WindFit

TURN_RADIUS_PRIOR_M: dict[int, float] = {10: 27.0, 1: 61.0, 11: 21.0}
"""Prior turn radius (m) at the ±20 limit by MAV_TYPE (10 rover, 1 fixed wing, 11 boat):
the bundled fake vehicle's (a small car, the paper's rudder-only plane, a survey boat)."""
ROLL_STICK_RADIUS_PRIOR_M = 300.0
"""Prior turn radius (m) of a fixed wing steered on the roll stick (ArduPlane FBWA, FBWB,
CRUISE: the stick commands the bank, ±20 of the byte ≈ 16 % of ROLL_LIMIT_DEG, a 7–10°
bank: 190–400 m at 15–22 m/s)."""
DEFAULT_TURN_RADIUS_M = 27.0
"""Prior (m) until the vehicle's type is known, or for another type: the rover's."""
GRAVITY_MPS2 = 9.80665
"""g (m/s²), for a banked turn's radius V² / (g tan φ)."""
REF_SPEED_MPS = 10.0
"""The speed (m/s) a bank stick's radius estimate is kept at (any speed would do: it is
scaled by (V / V_ref)² to the speed of now)."""
SPEED_TAU_S = 1.0
"""Time constant (s) of the speed a bank stick's radius is scaled to: the GPS speed's noise
reads twice into r (V²), so it is smoothed over a few fixes, not more (a plane speeding up
after its take-off gains 3 m/s in a second)."""


class TurnRadius:
    """The turn radius (m) at the deflection limit (module doc). ``rudder`` gives the byte's
    limit and dead zone the estimate measures against."""

    def __init__(self, configured_m: float | None, rudder: Rudder) -> None:
        self.configured_m = configured_m
        self._rudder = rudder
        self._told = False  # the prior is the vehicle's own (set_vehicle)
        self._ref_speed_mps: float | None = None  # a bank stick: the estimate's speed (m/s)
        self._speed_mps: float | None = None  # the smoothed speed of now (m/s), a bank stick
        self._speed_s: float | None = None  # time (s) of the last speed
        self._wind_known = False  # a wind has been measured (the estimate restarted)
        self.estimate = self._estimator(configured_m or DEFAULT_TURN_RADIUS_M)
        """The online estimate (samples, turning measured); at ``REF_SPEED_MPS`` on a bank."""

    @property
    def radius_m(self) -> float:
        """The radius (m) at the deflection limit now: the estimate's, at the speed of now
        on a bank stick."""
        return self.estimate.radius_at_m(self._speed_mps)

    def _kept(self) -> bool:
        """A configured prior or a measured turn: no later prior replaces it."""
        return self.configured_m is not None or self.estimate.samples > 0

    def set_type(self, mav_type: int, stick: str | None) -> None:
        """The vehicle's MAV_TYPE (and a plane's ``stick``): its type's prior (and no bank's
        until ``set_bank``), unless one was configured, told or measured."""
        if not self._kept() and not self._told:
            prior = TURN_RADIUS_PRIOR_M.get(mav_type, self.radius_m)
            if mav_type == 1 and stick == "roll":
                prior = ROLL_STICK_RADIUS_PRIOR_M
            self._ref_speed_mps = self._speed_mps = None
            self.estimate = self._estimator(prior)

    def set_vehicle(self, radius_m: float) -> bool:
        """The vehicle's own prior (m), unless one was configured or a turn measured; True
        when it was taken."""
        if self._kept() or self._ref_speed_mps is not None:  # (a bank's prior is the better)
            return False
        self.estimate = self._estimator(radius_m)
        self._told = True
        return True

    def set_bank(self, bank_deg: float) -> None:
        """The limit commands a bank of ``bank_deg`` (deg): the radius V² / (g tan φ) at the
        speed of now, unless one was configured or a turn measured."""
        if self._kept():
            return
        self._ref_speed_mps = REF_SPEED_MPS
        prior_m = REF_SPEED_MPS**2 / (GRAVITY_MPS2 * math.tan(math.radians(bank_deg)))
        self.estimate = self._estimator(prior_m)

    def restart(self) -> None:
        """The estimate again from what it has learnt (the byte's model changed: a dead zone)."""
        self.estimate = self._estimator(self.estimate.prior_m)

    def speed(self, time_s: float, course_deg: float, speed_mps: float, wind: WindFit) -> None:
        """A steering fix's speed (s, deg, m/s): the speed a bank stick's radius is at."""
        if self._ref_speed_mps is None:
            return
        if wind.fraction > 0.0:
            speed_mps = wind.air(course_deg, speed_mps)[1]
        last_s, self._speed_s = self._speed_s, time_s
        if self._speed_mps is None or last_s is None or not 0.0 < time_s - last_s <= 1.0:
            self._speed_mps = speed_mps
            return
        a = 1.0 - math.exp(-(time_s - last_s) / SPEED_TAU_S)
        self._speed_mps += a * (speed_mps - self._speed_mps)

    def wind_measured(self) -> None:
        """The first wind is measured: the estimate restarts from what was learnt, the radius
        learnt so far being the ground track's; from now on the air (water) radius is."""
        if not self._wind_known:
            self._wind_known = True
            self.estimate = self._estimator(self.estimate.radius_m)

    def update(
        self,
        time_s: float,
        course_deg: float | None,
        speed_mps: float,
        duty: int | None,
        wind: WindFit,
    ) -> None:
        """One sample for the estimate, on the raw GPS course (the filtered one predicts with
        the commanded curvature, the estimate itself, and lags at a turn's start). In wind it
        gets the air (water) heading and speed (u − w), so it learns the air radius."""
        if course_deg is not None and wind.fraction > 0.0:
            course_deg, speed_mps = wind.air(course_deg, speed_mps)
        self.estimate.update(time_s, course_deg, speed_mps, duty)

    def _estimator(self, prior_m: float) -> TurnRadiusEstimate:
        return TurnRadiusEstimate(
            prior_m,
            self._rudder.limit,
            dead_zone_steps=self._rudder.dead_zone_steps,
            ref_speed_mps=self._ref_speed_mps,
        )
