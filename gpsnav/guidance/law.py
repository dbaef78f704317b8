"""The paper's guidance law: fix → target heading → shortest turn → rudder duty byte.

One controller, fed one GPS fix after another (the positioning MCU of the paper):

1. Reaching area (eq. 4, Algorithm 2): inside radius R of the active target (circle, or the
   paper's box) — or past the line through it perpendicular to the leg — the target is
   reached and the next one becomes active ("for all targets").
2. Target heading (SPEC §1.5): bearing from the fix to the active target, by the chosen
   method (great-circle by default; the paper's flat formula on request).
3. Shortest turn (SPEC §1.6): error = wrap180(target − true course), positive = turn right;
   near ±180° the turn direction already chosen is kept until the error is clearly on the
   other side, so GPS noise cannot flip the turn from fix to fix.
4. Proportional rudder with deflection limits (eq. 5, SPEC §1.7–1.8): duty = 127 − K · error,
   clamped to 127 ± limit; inside a small dead band the rudder stays neutral.

No I/O and no clock (time is only carried into the reach records), but not stateless: as
ArduPilot's AP_L1_Control keeps ``_last_Nu`` between updates, ``GuidanceLaw`` keeps the
active target (``index``), the targets ``reached``, the active leg's start (``leg_start``)
and vector (``_leg``, ``_prev_leg``), where the first fix was (``origin``) and the turn
direction chosen near ±180° (``_turn_sign``); the same fixes in the same order give the
same steps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, NamedTuple

from gpsnav.guidance.geodesy import (
    bearing_deg,
    distance_m,
    heading_error_deg,
)
from gpsnav.guidance.law_params import GuidanceParams as GuidanceParams
from gpsnav.guidance.mission import Waypoint
from gpsnav.guidance.reach import along_leg_m, in_reach_box, leg_vector_m
from gpsnav.pwm.duty import NEUTRAL_BYTE, duty_byte

ReachHow = Literal["area", "passed", "cut"]
StepStatus = Literal["steer", "dead-band", "slow", "no-course", "done"]


@dataclass(frozen=True)
class Reached:
    """A target reached: its index, how ("area", "passed", or "cut" by the track law's
    --cut-corners), when (s) and where (deg); a cut one also says by how much it was missed."""

    index: int
    how: ReachHow
    time_s: float
    lat_deg: float
    lon_deg: float
    miss_m: float | None = None
    """"cut": the distance (m) from the waypoint to the turn that cut it; else None."""


class Step(NamedTuple):
    """What the law decided for one fix (immutable; a NamedTuple, as it is built per fix and
    a frozen dataclass costs a third of the law's time to construct)."""

    status: StepStatus
    wp_index: int | None
    """Active target after this fix; None once the mission is complete."""
    target_deg: float | None
    """Target heading (deg, (−180, 180]); None when done."""
    dist_m: float | None
    """Distance to the active target (m); None when done."""
    error_deg: float | None
    """Shortest-turn heading error (deg, (−180, 180], + = right); None without a course."""
    turn_deg: float
    """Error the byte was computed from (deg): after the ±180° guard, 0 when held neutral."""
    duty: int
    """Rudder duty byte (eq. 5 with limits): 127 neutral, below = turn right."""
    reached: tuple[Reached, ...] = ()


class GuidanceLaw:
    """The paper's law over a list of targets; ``update`` once per fix (state: module doc)."""

    def __init__(
        self,
        waypoints: Sequence[Waypoint],
        params: GuidanceParams | None = None,
        start: Waypoint | None = None,
    ) -> None:
        if not waypoints:
            raise ValueError("no waypoints to steer to")
        self.params = params or GuidanceParams()
        self.waypoints: tuple[Waypoint, ...] = tuple(waypoints)
        self.index = 0
        self.reached: list[Reached] = []
        self._leg_start: tuple[float, float] | None = (
            (start.lat_deg, start.lon_deg) if start is not None else None
        )
        self.origin: tuple[float, float] | None = None
        """Where the first fix was (lat_deg, lon_deg); None before it."""
        self._turn_sign = 0.0
        self._leg: tuple[float, float, float] | None = None  # leg_vector_m of the active leg
        self._prev_leg: tuple[float, float, float] | None = None  # the last leg of length > 0

    @property
    def done(self) -> bool:
        """True once every target has been reached."""
        return self.index >= len(self.waypoints)

    def update(
        self,
        lat_deg: float,
        lon_deg: float,
        course_deg: float | None,
        speed_mps: float,
        time_s: float,
    ) -> Step:
        """One fix (deg, deg, deg or None, m/s, s) → the step: target, error, duty byte."""
        p = self.params
        if self.origin is None:
            self.origin = (lat_deg, lon_deg)
        if self._leg_start is None:
            self._leg_start = (lat_deg, lon_deg)  # the first leg starts where the vehicle is
        reached, dist = self._advance(lat_deg, lon_deg, course_deg, time_s)
        if self.index >= len(self.waypoints):  # done (inlined: this runs once per fix)
            return Step("done", None, None, None, None, 0.0, NEUTRAL_BYTE, reached)

        wp = self.waypoints[self.index]
        target = bearing_deg(lat_deg, lon_deg, wp.lat_deg, wp.lon_deg, p.bearing)
        if course_deg is None:
            return Step("no-course", self.index, target, dist, None, 0.0, NEUTRAL_BYTE, reached)
        error = heading_error_deg(target, course_deg)
        if speed_mps < p.min_speed_mps:
            return Step("slow", self.index, target, dist, error, 0.0, NEUTRAL_BYTE, reached)

        turn = error
        # ±180° indecision (SPEC §1.6): target almost behind and the sign flipped → keep turning
        # the way already chosen; the turn then reads > 180° the same way round.
        if abs(error) > p.indecision_deg and error * self._turn_sign < 0.0:
            turn = error + 360.0 if error < 0.0 else error - 360.0
        if abs(turn) < p.dead_band_deg:
            return Step("dead-band", self.index, target, dist, error, 0.0, NEUTRAL_BYTE, reached)
        self._turn_sign = 1.0 if turn > 0.0 else -1.0
        duty = duty_byte(turn, p.gain, p.limit)
        return Step("steer", self.index, target, dist, error, turn, duty, reached)

    def position(self, pose: tuple[float, float, float, float]) -> int | None:
        """None: the paper's law steers on its fixes alone."""
        return None

    def _advance(
        self, lat: float, lon: float, course_deg: float | None, time_s: float
    ) -> tuple[tuple[Reached, ...], float]:
        """Mark every target this fix reaches (area first, then passed).

        Returns them and the distance (m) to the target left active (0 when done).
        """
        p = self.params
        waypoints = self.waypoints
        out: tuple[Reached, ...] = ()
        dist = 0.0
        while self.index < len(waypoints):
            wp = waypoints[self.index]
            dist = distance_m(lat, lon, wp.lat_deg, wp.lon_deg)
            if p.reach_area == "circle":
                inside = dist < p.reach_radius_m
            else:
                inside = in_reach_box(lat, lon, wp.lat_deg, wp.lon_deg, p.reach_radius_m)
            how: ReachHow
            if inside:
                how = "area"
            elif p.reach_by_passing and self._leg_start is not None:
                # the leg's vector is the same for every fix of the leg: computed once
                if self._leg is None:
                    start_lat, start_lon = self._leg_start
                    self._leg = leg_vector_m(start_lat, start_lon, wp.lat_deg, wp.lon_deg)
                leg = self._leg if self._leg[2] > 0.0 else self._zero_leg(course_deg)
                if leg is None or not along_leg_m(leg, wp.lat_deg, wp.lon_deg, lat, lon) > 0.0:
                    break  # not past the target (written so that NaN is not past either)
                how = "passed"
            else:
                break
            reached = Reached(self.index, how, time_s, lat, lon)
            out += (reached,)
            self.reached.append(reached)
            self._next_leg((wp.lat_deg, wp.lon_deg))
        return out, dist

    def _zero_leg(self, course_deg: float | None) -> tuple[float, float, float] | None:
        """The passed line of a leg of zero length (a waypoint repeated, or the first fix on
        the first waypoint): across the leg before, else across the vehicle's course; None
        (no passing) with neither. Without it "passed" never fires there and the vehicle
        circles a target it cannot enter the reaching area of."""
        if self._prev_leg is not None:
            return self._prev_leg
        if course_deg is None:
            return None
        rad = math.radians(course_deg)  # leg vectors point from the target back to the start
        return -math.sin(rad), -math.cos(rad), 1.0

    def _next_leg(self, start: tuple[float, float]) -> None:
        """The active target is done: the next leg starts at ``start`` (lat_deg, lon_deg)."""
        if self._leg is not None and self._leg[2] > 0.0:
            self._prev_leg = self._leg
        self._leg_start = start
        self._leg = None
        self.index += 1

    def skip_target(self, lat_deg: float, lon_deg: float) -> int:
        """Give up the active target unreached (the navigator's orbit guard): the next leg
        starts where the vehicle is (deg). Returns the index given up."""
        index = self.index
        self._leg = None  # the leg from here to the next target, not the one given up
        self._next_leg((lat_deg, lon_deg))
        return index

    def go_to(self, index: int, lat_deg: float, lon_deg: float) -> None:
        """Make target ``index`` the active one now, unreached (the pilot chose it on the
        ground station): the leg to it starts where the vehicle is (deg)."""
        if not 0 <= index < len(self.waypoints):
            raise ValueError(f"target {index} outside 0..{len(self.waypoints) - 1}")
        self._leg = None
        self._next_leg((lat_deg, lon_deg))
        self.index = index

    @property
    def leg_start(self) -> tuple[float, float] | None:
        """Start of the active leg (lat_deg, lon_deg): previous target, or the first fix."""
        return self._leg_start

    # --- the rest of the Law interface (gpsnav.guidance.interface): nothing to model ------

    steering_facts = False
    """The paper's law points at the target with eq. 5: the steering's dead zone and turn
    radius change nothing it does, so they are not read for it."""

    def set_vehicle_type(self, mav_type: int, stick: str | None = None) -> None:
        """The vehicle's type: eq. 5 is the same on every vehicle (a no-op)."""

    def set_bank_limit(
        self, steps: int, bank_deg: float, roll: object = None, min_period_s: float | None = None
    ) -> None:
        """A bank-commanding stick (its roll response, its autopilot's tracking period): the
        paper's limit stays ``limit`` (a no-op)."""

    def set_dead_zone(self, steps: float) -> None:
        """The steering's dead zone: eq. 5 does not start at its edge (a no-op)."""

    def set_air_speed(self, air_speed_mps: float, time_s: float) -> None:
        """A measured air speed: the paper's law fits no wind (a no-op)."""

    def set_vehicle_radius(self, radius_m: float) -> None:
        """A turn radius: the paper's law plans no turns (a no-op)."""

    @property
    def turn_radius_m(self) -> None:
        """None: the paper's law uses no turn radius."""
        return None

    @property
    def wind(self) -> None:
        """None: the paper's law measures no wind."""
        return None

    @property
    def loop_backs(self) -> int:
        """0: the paper's law never flies back to a target (it reaches it by passing)."""
        return 0

    @property
    def plans(self) -> list[list[tuple[float, float]]]:
        """[]: the paper's law plans no path."""
        return []

    def status(self) -> None:
        """None: the paper's law models nothing of the vehicle."""
        return None
