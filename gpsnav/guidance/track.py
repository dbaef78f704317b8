"""The track-following law: L1 lateral guidance on a planned path through every waypoint.

A second law beside the paper's (gpsnav.guidance.law), with the same inputs (one GPS fix
after another: position, course over ground, speed) and the same output (the rudder duty
byte, 127 ± limit). Where the paper's law points at the waypoint, this one follows a path.
``TrackLaw.update`` does, once per fix:

1. Estimate. The wind (current) is fitted to the ground velocities (``estimate_wind``,
   gpsnav.guidance.wind; never on a ground rover, NO_DRIFT_TYPES) and the turn radius r at
   the deflection limit is measured from the vehicle's own turns (gpsnav.guidance.turn_radius;
   its prior, and on a stick that commands a bank its V² with the speed of now:
   gpsnav.guidance.track_radius).
2. Filter (gpsnav.guidance.track_filter). The fix is filtered against the GPS noise and led
   on the arc the last byte commands by ``lead_s`` (GPS latency + servo lag), on a stick
   that commands a bank by its roll's course delay more (gpsnav.guidance.track_roll). Below
   ``min_speed_mps`` the rudder is neutral, except for a vehicle moving off once its filtered
   course is as sure as one fix's at that speed (``FixFilter.start_sure``).
3. Reach (module doc of ``_advance``). A waypoint is reached ("area") when the path's end
   has been passed and the vehicle came inside the reach area (radius R) on the way; if it
   did not, the path is planned again from where the vehicle is (a loop back), at most
   ``max_misses`` times, then it counts as "passed". A waypoint whose area the vehicle is
   already inside when it becomes active (a duplicate) is reached at once.
4. Plan (gpsnav.guidance.track_planner, gpsnav.guidance.track_mission). When a waypoint
   becomes active: the path from the pose into W_k, its arcs of r_p = (1 + radius_margin) · r
   ((1 + short_margin) · r on a leg too short to hold its line), on the arrival course that
   is best for the legs after it too (the whole mission's dynamic programme, over
   ``plan_legs`` legs). In wind an arc of ground radius ρ on course χ is flyable only if
   ρ ≥ r_g(χ) = f(χ) · r: the plan is made again as wide as its arcs need. Replanned
   (``_replan``) when the radius estimate moves by REPLAN_RADIUS_CHANGE, when the first
   measured wind makes the path unflyable, and when the vehicle is ``replan_m`` off it,
   unless the new path is a loop the old one is not; every plan uses the radius and wind
   of now. A leg's first plan (the mission's start) waits, the rudder neutral, until the
   position filter has averaged ``start_fixes`` fixes when the vehicle is on the line of a
   leg that holds it. The mission's first plan is made again from every fix until the
   filter has averaged START_PLACE_FIXES (not on a bank stick), and taken where it arrives
   on the same course and is no longer than the rest of the old one (``Path.placed_again``):
   a start from n fixes is σ / √n off, and a vehicle outside a full-lock arc cannot come
   back onto it before the arc ends.
5. Follow (gpsnav.guidance.track_follow). L1 onto the current segment:
   κ = 4 ζ² / L1 · sin(clamp(η, ±90°)) + κ̄_p [1/m]; a settled line is held by heading
   trims instead (gpsnav.guidance.track_hold).
6. Byte (gpsnav.guidance.track_hold ``Rudder``). x = κ · r_g → duty = 127 − round(x · span)
   past the dead zone, with a dead band and a reversal hysteresis; the same byte and limits
   as the paper.

State (named, as AP_L1 names its own): the active index and its path (``Path``), the
filters, the L1 guard, the line hold, the rudder's last side, and the radius and wind
estimates. Pure: numbers in, numbers out.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

from gpsnav.guidance.dubins import Segment, path_length_m
from gpsnav.guidance.geodesy import bearing_deg, distance_m, enu_offset_m, wrap180
from gpsnav.guidance.interface import LawStatus
from gpsnav.guidance.law import GuidanceParams, Reached, ReachHow, Step, StepStatus
from gpsnav.guidance.mission import Waypoint
from gpsnav.guidance.track_filter import FixFilter, StartEstimate
from gpsnav.guidance.track_follow import (
    L1Lateral,
    Path,
    approach,
    follow,
    inside,
    mean_curvature,
)
from gpsnav.guidance.track_hold import LineHold, Rudder
from gpsnav.guidance.track_inset import corner_before, plan_corner
from gpsnav.guidance.track_mission import MissionPlan
from gpsnav.guidance.track_params import GROUP, TrackParams
from gpsnav.guidance.track_planner import After, needed_radius_m, plan_leg, start_hold_wanted
from gpsnav.guidance.track_radius import ROLL_STICK_RADIUS_PRIOR_M, TURN_RADIUS_PRIOR_M, TurnRadius
from gpsnav.guidance.track_roll import Lead, RollResponse
from gpsnav.guidance.track_turn import CornerTurn
from gpsnav.guidance.wind import WindEstimate, WindFit
from gpsnav.pwm.duty import NEUTRAL_BYTE

__all__ = [
    "GROUP",
    "ROLL_STICK_RADIUS_PRIOR_M",
    "TURN_RADIUS_PRIOR_M",
    "TrackLaw",
    "TrackParams",
]

NO_DRIFT_TYPES = frozenset({10})
"""MAV_TYPEs whose track no wind or current moves (10 ground rover: its tyres hold the
road), so no wind is fitted (a rover slowing in its turns would fit a "wind" to it)."""
L1_MAX_PERIOD_S: dict[int, float] = {1: 20.0}
"""Longest default L1 period (s) by MAV_TYPE: a fixed wing's is ArduPlane's NAVL1_PERIOD
default (with no period set L1 is the turn radius, which on a wide-turning plane is a
period far slower than the plane answers)."""
REPLAN_RADIUS_CHANGE = 0.5
"""A plan whose radius is this far (fraction) from the estimate now is planned again (a
first plan made with a prior far too small chose an arrival course only that radius flies;
a smaller fraction re-plans near a corner, into a loop)."""
UNFLYABLE_MARGIN = 0.15
"""A plan whose arcs need a radius this much (-) wider than planned misses its waypoint by
more than the reach radius: it is replaced when the wind is measured, even by a loop."""
FINAL_M = 0.0
"""Straight (m) each path into a waypoint ends with: none (a straight before a waypoint
inside the turn circle costs a loop more often than it helps the arrival)."""
START_PLACE_FIXES = 25
"""The mission's first plan is made again from every fix until the position filter has
averaged this many (5 s of fixes with a course at 5 Hz: the start then 1.5 m / 5 = 0.3 m
off, against 0.9 m from the 3 fixes with a course a boat moving off has when it is first
steered). Not on a stick that commands a bank: a plane at cruise when the mission starts,
flying the cut square on the fake vehicle, looped back no less often with it."""
_WIND_PLAN_STEPS = 3
"""Plans tried in wind, each as wide as the last one's arcs need, before the widest."""


class TrackLaw:
    """The track law over a list of waypoints; ``update`` once per fix (see module doc)."""

    def __init__(
        self,
        waypoints: Sequence[Waypoint],
        params: GuidanceParams | None = None,
        track: TrackParams | None = None,
        start: Waypoint | None = None,
    ) -> None:
        if not waypoints:
            raise ValueError("no waypoints to steer to")
        self.params = params or GuidanceParams()
        self.track = t = track or TrackParams()
        self.waypoints: tuple[Waypoint, ...] = tuple(waypoints)
        self.index = 0
        self.reached: list[Reached] = []
        self._planned: list[Path] = []  # every plan followed, for ``plans``
        self.loop_backs = 0
        """Waypoints missed and planned again from where the vehicle was (loops back)."""
        self._leg_start: tuple[float, float] | None = (
            (start.lat_deg, start.lon_deg) if start is not None else None
        )
        self._leg_from_fix = start is None  # the first leg starts at the first fix (unplanned)
        self._start = StartEstimate()  # where the first fix was, until the first plan
        self.origin: tuple[float, float] | None = None
        """Where the first fix was (lat_deg, lon_deg); None before it."""
        self.xtrack_m: float | None = None
        """Cross-track (m, + = right) from the planned path at the last steering fix."""
        self._plan: Path | None = None
        self._resume: tuple[float, float, float] | None = None  # next plan starts here
        self._misses = self._replans = 0  # loop-backs and off-path replans on this leg
        self._last_r_p: float | None = None  # the planning radius (m) of the last plan
        self._last_kappa = 0.0  # curvature (1/m, + = right) the last byte commands
        self._fix_s: float | None = None  # time (s) of the last steering fix
        self._interval_s = 0.2  # the last interval (s) between fixes (5 Hz until measured)
        self._moving_off = True  # not yet at min_speed_mps since the first fix (start_sure)
        wps = [(w.lat_deg, w.lon_deg) for w in self.waypoints]  # arrival courses: track_mission
        self._mission = MissionPlan(wps, t.line_join_r, t.plan_legs) if t.plan_legs else None
        self._fixes = FixFilter(t.position_tau_s, t.course_tau_m2ps)
        self._l1 = L1Lateral(t, self.params.indecision_deg)
        self._line = LineHold(t)
        self._rudder = Rudder(t, self.params.limit)
        self._turn = CornerTurn(t.cut_within_m, Lead(t.lead_s), self._rudder)  # led fix, turns
        self._radius = TurnRadius(t.turn_radius_m, self._rudder)  # prior, estimate, speed
        self._drifts = True  # wind or current can move the track (not NO_DRIFT_TYPES)
        self._wind = WindEstimate(
            window_s=t.wind_window_s, min_span_deg=t.wind_min_span_deg,
            max_residual_mps=t.wind_max_residual_mps, max_error=t.wind_max_error,
            dead_fraction=t.wind_dead_fraction, settle_s=t.wind_settle_s,
            air_speed_age_s=t.wind_air_speed_age_s,
        )  # fmt: skip

    # --- the interface the navigator uses (as GuidanceLaw's) -------------------------------

    @property
    def plans(self) -> list[list[tuple[float, float]]]:
        """Every path followed, as (lat_deg, lon_deg) points every ~2 m (for plots; sampled
        when asked, not while planning). A replan's candidate that was not taken is not one."""
        return [plan.sampled() for plan in self._planned]

    @property
    def planned_radii_m(self) -> list[float]:
        """The radius (m) each plan followed had its arcs planned at, in order: the radius
        flown (not a rejected replan's: that path was never flown)."""
        return [plan.ground_radius_m for plan in self._planned]

    @property
    def done(self) -> bool:
        """True once every waypoint has been reached."""
        return self.index >= len(self.waypoints)

    @property
    def leg_start(self) -> tuple[float, float] | None:
        """Start of the active leg (lat_deg, lon_deg): previous waypoint, or the first fix
        (estimated from the fixes until the first plan)."""
        return self._leg_start

    @property
    def turn_radius_m(self) -> float:
        """The turn radius (m) at the deflection limit the law uses now (prior or measured)."""
        return self._radius.radius_m

    @property
    def wind(self) -> WindFit:
        """The wind (current) the law plans and steers with now (gpsnav.guidance.wind)."""
        return self._wind.fit

    steering_facts = True
    """The law models the steering: its dead zone and full-lock radius are read for it."""

    def status(self) -> LawStatus:
        """The turn radius and how it was found, the loop-backs, the wind, the corners' passes."""
        est, raw, passes = self._radius.estimate, self._wind.raw, tuple(self._turn.passes_m)
        r, n, turned = self.turn_radius_m, est.samples, est.turned_deg
        return LawStatus(r, n, turned, self.loop_backs, self.wind, raw, passes)

    def flyable_radius_m(self) -> float:
        """The smallest ground radius (m) the vehicle can fly on every course: r in calm,
        (1 + W/V_a)² · r in wind (the downwind ground radius, gpsnav.guidance.wind)."""
        return self.turn_radius_m * self.wind.max_radius_factor()

    def set_air_speed(self, air_speed_mps: float, time_s: float) -> None:
        """The vehicle's measured air speed (m/s; an airspeed sensor's, not an estimate) at
        ``time_s`` (s, the law's clock): the wind fit pairs the next fixes with it."""
        self._wind.air_speed(air_speed_mps, time_s)

    def set_vehicle_type(self, mav_type: int, stick: str | None = None) -> None:
        """The vehicle's MAV_TYPE (and a plane's ``stick``, "roll" or "rudder") is known: its
        prior radius, unless one was configured."""
        self._radius.set_type(mav_type, stick)
        self._l1.max_period_s = L1_MAX_PERIOD_S.get(mav_type)
        self._drifts = mav_type not in NO_DRIFT_TYPES

    def set_vehicle_radius(self, radius_m: float) -> None:
        """A prior turn radius (m) at the deflection limit from the vehicle's own parameters
        (ArduPilot Rover's TURN_RADIUS, scaled: gpsnav.guidance.turn_radius.radius_at_limit_m),
        unless one was configured or a turn was measured. A plan made with the type's prior is
        made again (unless that is a loop)."""
        if not self._radius.set_vehicle(radius_m):
            return
        self._last_r_p = None  # not the type prior's radius again (_make_plan)
        if self._plan is not None:
            self._plan.radius_m = math.inf  # _radius_moved: planned again at the next fix

    def set_bank_limit(
        self, steps: int, bank_deg: float, roll: RollResponse | None = None,
        min_period_s: float | None = None,
    ) -> None:  # fmt: skip
        """The stick commands a bank (a plane on its roll stick): the limit is ``steps`` byte
        steps, which bank it ``bank_deg``; it rolls as ``roll`` (the fix led on it:
        track_roll; None: a rudder's lead); L1's period is at least ``min_period_s`` (s, the
        autopilot's own). The prior radius is V² / (g tan φ) (track_radius)."""
        self._turn.lead.set_roll(bank_deg, roll)
        self._l1.min_period_s = min_period_s
        self.params = replace(self.params, limit=steps)
        self._rudder.limit = steps
        self._rudder.bank_deg = bank_deg
        self._radius.set_bank(bank_deg)  # (at the new limit)

    def set_dead_zone(self, steps: float) -> None:
        """The steering's dead zone (byte steps either side of 127; ArduPilot's RCn_DZ):
        offsets inside it do not turn the vehicle, so a command starts at its edge and the
        radius is measured beyond it."""
        zone = max(0.0, min(steps, self.params.limit - 1.0))
        if zone != self._rudder.dead_zone_steps:  # the samples so far: on the old model
            self._rudder.dead_zone_steps = zone
            self._radius.restart()

    def skip_target(self, lat_deg: float, lon_deg: float) -> int:
        """Give up the active waypoint unreached (the navigator's orbit guard): the next leg
        starts where the vehicle is (deg). Returns the index given up."""
        index = self.index
        self._leg_start = (lat_deg, lon_deg)
        self._plan = self._resume = None
        self._misses = self._replans = 0
        self.index += 1
        return index

    def go_to(self, index: int, lat_deg: float, lon_deg: float) -> None:
        """Make waypoint ``index`` the active one now, unreached (the pilot chose it on the
        ground station): the next plan starts where the vehicle is (deg)."""
        if not 0 <= index < len(self.waypoints):
            raise ValueError(f"waypoint {index} outside 0..{len(self.waypoints) - 1}")
        self.skip_target(lat_deg, lon_deg)
        self.index = index

    def update(
        self,
        lat_deg: float,
        lon_deg: float,
        course_deg: float | None,
        speed_mps: float,
        time_s: float,
    ) -> Step:
        """One fix (deg, deg, deg or None, m/s, s) → the step: target, L1 angle, duty byte."""
        p, t = self.params, self.track
        if self.origin is None:
            self.origin = (lat_deg, lon_deg)
        if self._leg_start is None:
            self._leg_start = (lat_deg, lon_deg)
        if self._leg_from_fix:
            self._start.add(lat_deg, lon_deg, course_deg, speed_mps, time_s)
        wind_changed = self._estimate_wind(time_s, course_deg, speed_mps)  # 1. estimate
        lat, lon = self._fixes.position(lat_deg, lon_deg, course_deg, speed_mps, time_s)  # 2.
        steerable = course_deg is not None and speed_mps >= p.min_speed_mps
        if steerable and course_deg is not None:  # a bank stick's radius: at the speed of now
            self._radius.speed(time_s, course_deg, speed_mps, self.wind)
        raw_deg = course_deg
        course_deg = self._fixes.course(course_deg, speed_mps, time_s, self._last_kappa)
        self._moving_off = self._moving_off and not steerable
        steerable = (
            steerable
            or self._moving_off
            and self._fixes.start_sure(course_deg, self.track.start_fixes, p.min_speed_mps)
        )
        lead, lead_deg = (lat, lon), course_deg
        if course_deg is not None:  # on the arc the last byte commands (track_roll)
            lead, lead_deg = self._turn.lead.at(lat, lon, course_deg, speed_mps, self._last_kappa)
        followed = follow(self._plan, *lead) if self._plan is not None and steerable else None
        reached = self._advance(lat, lon, time_s, lead)  # 3. reach
        if self.done:
            return self._neutral("done", None, time_s, raw_deg, speed_mps, reached)
        wp = self.waypoints[self.index]
        target = bearing_deg(lat, lon, wp.lat_deg, wp.lon_deg, p.bearing)
        dist = distance_m(lat, lon, wp.lat_deg, wp.lon_deg)
        if lead_deg is None or not steerable:
            status: StepStatus = "no-course" if course_deg is None else "slow"
            return self._neutral(status, (target, dist), time_s, raw_deg, speed_mps, reached)
        if self._start_hold(lat, lon, lead_deg):  # on the line already: no plan from a noisy fix
            self._line.settled_s = t.settle_s  # ... and it is held from the first plan
            self._last_kappa = 0.0
            self._radius_update(time_s, raw_deg, speed_mps, NEUTRAL_BYTE)
            error = wrap180(target - lead_deg)
            return Step("dead-band", self.index, target, dist, error, 0.0, NEUTRAL_BYTE, reached)
        plan, followed = self._replan(lead, lead_deg, followed, wind_changed, lat, lon)  # 4.
        if not self._planned or self._planned[-1] is not plan:
            self._planned.append(plan)
        xt_m, path_deg, kappa_path = followed
        self.xtrack_m = xt_m
        hold_s = self._hold_s(time_s)  # 5. follow
        kappa_path = mean_curvature(plan, kappa_path, speed_mps * hold_s)
        r = self.turn_radius_m
        l1_m = self._l1.dist_m(speed_mps, r)
        steady = abs(self._last_kappa) * r < 0.2
        err_deg = abs(wrap180(lead_deg - path_deg))
        self._line.settle(plan, xt_m, err_deg, hold_s, steady, l1_m)
        eta = self._l1.angle(xt_m, lead_deg, path_deg, speed_mps, r)
        kappa = self._l1.gain(speed_mps, r) * math.sin(max(-0.5 * math.pi, min(0.5 * math.pi, eta)))
        r_g = r * self.wind.radius_factor(lead_deg)  # ground radius at the limit
        rudder = self._rudder  # 6. byte
        steps = rudder.steps((kappa + kappa_path) * r_g)
        raw_err = None if raw_deg is None else wrap180(raw_deg - path_deg)
        held = self._line.offset(
            plan, xt_m, raw_err, speed_mps, hold_s, rudder.m_per_step(r_g), l1_m, rudder, self.index
        )
        steps = self._turn.steps(plan, steps, held, (lat, lon, course_deg), (speed_mps, r_g))
        duty = rudder.byte(steps, self.index)
        self._last_kappa = rudder.curvature(duty, r_g)
        self._radius_update(time_s, raw_deg, speed_mps, rudder.estimate_duty(duty))
        eta_deg = math.degrees(eta)
        status = "steer" if duty != NEUTRAL_BYTE else "dead-band"
        return Step(status, self.index, target, dist, wrap180(eta_deg), eta_deg, duty, reached)

    def position(self, pose: tuple[float, float, float, float]) -> int | None:
        """The autopilot's position estimate between fixes (deg, deg; north, east m/s): the
        duty byte of a corner's turn at the bank limit begun now (track_turn); None: none."""
        begun = self._turn.position(pose)
        if begun is None:
            return None
        duty = self._rudder.byte(begun[0], self.index)
        self._last_kappa = self._rudder.curvature(duty, begun[1])
        return duty

    # --- the steps -------------------------------------------------------------------------

    def _estimate_wind(self, time_s: float, course_deg: float | None, speed_mps: float) -> bool:
        """One ground velocity for the wind fit (none while a cut corner is turned at the bank
        limit: track_turn); True when the fit changed. The first wind measured restarts the
        radius estimate from what was learnt: the radius learnt so far is the ground track's,
        from now on the air (water) radius is learnt."""
        t = self.track
        drifts = self._drifts and not self._turn.side  # (none in a corner's turn: track_turn)
        changed = t.estimate_wind and drifts and self._wind.update(time_s, course_deg, speed_mps)
        if changed and self.wind.fraction > 0.0:
            self._radius.wind_measured()
        return changed

    def _neutral(
        self,
        status: StepStatus,
        target: tuple[float, float] | None,
        time_s: float,
        raw_deg: float | None,
        speed_mps: float,
        reached: tuple[Reached, ...],
    ) -> Step:
        """A step with the rudder neutral and nothing commanded (done, slow, no course)."""
        self._last_kappa = 0.0
        self._radius_update(time_s, raw_deg, speed_mps, None)
        if target is None:
            return Step(status, None, None, None, None, 0.0, NEUTRAL_BYTE, reached)
        return Step(status, self.index, target[0], target[1], None, 0.0, NEUTRAL_BYTE, reached)

    def _replan(
        self,
        lead: tuple[float, float],
        lead_deg: float,
        followed: tuple[float, float, float] | None,
        wind_changed: bool,
        lat: float,
        lon: float,
    ) -> tuple[Path, tuple[float, float, float]]:
        """The replan policy in one place (module doc, 4): the path to follow from this fix
        and where the led point is on it (cross-track m, path course deg, curvature 1/m)."""
        t = self.track
        old = self._plan
        if old is not None and old.radius_moved(self.turn_radius_m, REPLAN_RADIUS_CHANGE):
            new = self._make_plan(*lead, lead_deg)
            # keep the old path rather than take a loop (half a circle longer) it is not
            # where a smaller radius leaves it flyable, or where the vehicle has come inside
            # the waypoint's area on it (its end reaches the waypoint: a loop gains nothing)
            longer_m = path_length_m(new.segments) - old.remaining_m()
            loop = longer_m > math.pi * self.turn_radius_m
            smaller = self.turn_radius_m < old.radius_m
            if loop and (smaller or old.closest_m < self.params.reach_radius_m):
                old.radius_m = self.turn_radius_m  # moved on from here
            else:
                new.closest_m = old.closest_m
                self._plan = new
                followed = follow(new, *lead)
        if self._plan is None or followed is None:
            if self._plan is None:
                resume, self._resume = self._resume, None
                if self._leg_from_fix and resume is None:
                    # the first leg starts at the first fix as the fixes so far place it,
                    # not at that raw fix (the whole first leg's line would be as far off)
                    assert self._leg_start is not None
                    self._leg_start = self._start.estimate(self._leg_start)
                self._leg_from_fix = False
                pose = resume or (*lead, lead_deg)
                self._plan = self._make_plan(*pose)
                approach(self._plan, lat, lon, self.waypoints[self.index], lead, self.params)
            followed = follow(self._plan, *lead)
        plan = self._plan
        ahead = plan.segments[plan.index :]
        if wind_changed and not plan.over and self._needed_radius_m(ahead) > plan.ground_radius_m:
            # unflyable in this wind: a new plan, unless that is a loop the old one is not and
            # the old one's arcs are nearly flyable (within UNFLYABLE_MARGIN)
            new = self._make_plan(*lead, lead_deg)
            sure_miss = (
                self._needed_radius_m(ahead) > (1.0 + UNFLYABLE_MARGIN) * plan.ground_radius_m
            )
            no_loop = path_length_m(new.segments) <= plan.remaining_m() + 0.5 * self.turn_radius_m
            if sure_miss or no_loop:
                new.closest_m = plan.closest_m
                self._plan = plan = new
                followed = follow(plan, *lead)
        first = bool(self._planned) and plan is self._planned[0]
        if first and self._fixes.count <= START_PLACE_FIXES and self._rudder.bank_deg is None:
            new = self._make_plan(*lead, lead_deg)  # the start's plan, from a surer position
            if new.placed_again(plan):  # (still one plan followed)
                new.closest_m, new.last_en = plan.closest_m, plan.last_en
                self._planned[0] = self._plan = plan = new
                followed = follow(new, *lead)
        if abs(followed[0]) > t.replan_m and self._replans < t.max_replans and not plan.over:
            # off the path: a new one from here, unless that is a loop the old one is not
            self._replans += 1
            new = self._make_plan(*lead, lead_deg)
            if path_length_m(new.segments) <= plan.remaining_m() + 0.5 * self.turn_radius_m:
                new.closest_m = plan.closest_m
                self._plan = plan = new
                followed = follow(plan, *lead)
        return plan, followed

    def _hold_s(self, time_s: float) -> float:
        """How long (s) this fix's byte will be held: the last interval between fixes."""
        last, self._fix_s = self._fix_s, time_s
        if last is not None and 0.0 < time_s - last <= 1.0:
            self._interval_s = time_s - last
        return self._interval_s

    def _start_hold(self, lat: float, lon: float, course_deg: float) -> bool:
        """Hold neutral before a leg's first plan (not a resumed one) until the position filter
        has averaged ``start_fixes`` fixes, where ``start_hold_wanted`` (track_planner) says."""
        t = self.track
        if self._plan is not None or self._resume is not None or self._fixes.count >= t.start_fixes:
            return False
        assert self._leg_start is not None
        wp = self.waypoints[self.index]
        leg_start = self._start.estimate(self._leg_start) if self._leg_from_fix else self._leg_start
        start = enu_offset_m(wp.lat_deg, wp.lon_deg, *leg_start)
        here = enu_offset_m(wp.lat_deg, wp.lon_deg, lat, lon)
        line_m = t.line_min_r * (1.0 + t.radius_margin) * self.turn_radius_m
        return start_hold_wanted(start, here, course_deg, line_m, t)

    # --- turn radius ---------------------------------------------------------------------------

    def _radius_update(
        self, time_s: float, course_deg: float | None, speed_mps: float, duty: int | None
    ) -> None:
        """One sample for the radius estimate (gpsnav.guidance.track_radius)."""
        if self.track.estimate_radius:
            self._radius.update(time_s, course_deg, speed_mps, duty, self.wind)

    # --- reaching --------------------------------------------------------------------------

    def _advance(
        self, lat: float, lon: float, time_s: float, lead: tuple[float, float]
    ) -> tuple[Reached, ...]:
        """Mark every waypoint this fix reaches (see module doc, 3)."""
        out: tuple[Reached, ...] = ()
        while not self.done:
            wp = self.waypoints[self.index]
            plan = self._plan
            how: ReachHow
            miss: float | None = None
            if plan is None:
                if not inside(lat, lon, wp, self.params):
                    break
                how = "area"  # inside at activation: a duplicate, or the start
            elif not plan.over or self._turn.passing(plan, lat, lon):  # (or a corner's turn)
                approach(plan, lat, lon, wp, lead, self.params)
                break
            elif plan.cut_miss_m is not None:
                how, miss = "cut", plan.cut_miss_m
            elif approach(plan, lat, lon, wp, lead, self.params):
                how = "area"
            elif self._misses < self.track.max_misses:
                self._misses += 1
                self.loop_backs += 1
                self._plan = None  # loop back: planned again from here
                break
            else:
                how = "passed"
            r = Reached(self.index, how, time_s, lat, lon, miss)
            out += (r,)
            self.reached.append(r)
            self._leg_start = (wp.lat_deg, wp.lon_deg)
            # flown through (or cut): the next path goes on from where this one ended
            self._resume = plan.end_pose() if plan is not None and how != "passed" else None
            self._plan = None
            self._misses = self._replans = 0
            self.index += 1
        return out

    # --- planning --------------------------------------------------------------------------

    def _make_plan(self, lat: float, lon: float, course_deg: float) -> Path:
        """The path from this pose to the active waypoint (module doc, 4), at the planning
        radius of now and, if it is still flyable, at the one the last plan used (its arrival
        course was chosen for that radius): the shorter. A measured radius a few % off the
        last one can otherwise turn a tight path it chose into a loop. On a bank stick the
        last one must keep half its margin over the radius of now (the roll response needs
        it; a bank-steered plane's radius grows as it speeds up)."""
        t = self.track
        line_scale = 1.0  # hold the line as at radius_margin, whichever margin the arcs get
        bank = self._rudder.bank_deg is not None  # the roll response lags: a wider margin
        m = 1.0 + (t.bank_radius_margin if bank else t.radius_margin)
        assert self._leg_start is not None
        wp = self.waypoints[self.index]
        leg_m = distance_m(*self._leg_start, wp.lat_deg, wp.lon_deg)  # the active leg (m)
        if leg_m < t.line_min_r * m * self.turn_radius_m:
            short = t.bank_radius_margin if bank else t.short_margin
            line_scale = m / (1.0 + short)
            m = 1.0 + short
        r_p = m * self.turn_radius_m
        plan = self._plan_at(lat, lon, course_deg, r_p, line_scale)
        for _ in range(_WIND_PLAN_STEPS):  # in wind: as wide as its arcs need
            need_m = self._needed_radius_m(plan.segments)
            if m * need_m <= r_p * (1.0 + 1e-9):
                break
            r_p = m * min(need_m, self.flyable_radius_m())
            plan = self._plan_at(lat, lon, course_deg, r_p, line_scale)
        else:
            if m * self._needed_radius_m(plan.segments) > r_p * (1.0 + 1e-9):
                r_p = m * self.flyable_radius_m()  # flyable on every course
                plan = self._plan_at(lat, lon, course_deg, r_p, line_scale)
        last = self._last_r_p
        floor_m = self.turn_radius_m * (1.0 + 0.5 * (m - 1.0) if bank else 1.0)
        if last is not None and last != r_p and last >= floor_m:
            other = self._plan_at(lat, lon, course_deg, last, line_scale * r_p / last)
            shorter = path_length_m(other.segments) < path_length_m(plan.segments)
            if shorter and self._needed_radius_m(other.segments) <= last:
                plan, r_p = other, last
        self._last_r_p = plan.ground_radius_m = r_p
        plan.radius_m = self.turn_radius_m
        return plan

    def _needed_radius_m(self, segments: Sequence[Segment]) -> float:
        """The radius (m) these arcs can be flown at in the wind of now (track_planner)."""
        return needed_radius_m(segments, self.wind, self.turn_radius_m)

    def _plan_at(
        self, lat: float, lon: float, course_deg: float, r_p: float, line_scale: float = 1.0
    ) -> Path:
        """The path from this pose to the active waypoint with arcs of r_p (m), in the frame
        at the waypoint (gpsnav.guidance.track_planner.plan_leg)."""
        k = self.index
        wp = self.waypoints[k]
        anchor = (wp.lat_deg, wp.lon_deg)

        def en(point: tuple[float, float]) -> tuple[float, float]:
            return enu_offset_m(anchor[0], anchor[1], point[0], point[1])

        assert self._leg_start is not None
        nxt = None
        if k + 1 < len(self.waypoints):
            nxt = en((self.waypoints[k + 1].lat_deg, self.waypoints[k + 1].lon_deg))

        def tail(r_m: float, hold_m: float) -> After | None:
            return self._mission.tail(k, r_m, hold_m) if self._mission is not None else None

        p0, prev, t = en((lat, lon)), en(self._leg_start), self.track
        before = corner_before(self.origin, self.waypoints[max(0, k - 2) : k], self._leg_start, en)
        cut = plan_corner(p0, course_deg, before, prev, nxt, r_p, t, line_scale * r_p, FINAL_M)
        leg = cut or plan_leg(  # (a corner cut --cut-within where it qualifies, else as usual)
            p0, course_deg, prev, nxt, r_p, t, FINAL_M, self.params.reach_radius_m, line_scale, tail
        )  # fmt: skip
        return Path(anchor, leg.segments, leg.cut_miss_m, leg.holds_line, corner=cut is not None)
