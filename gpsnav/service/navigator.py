"""The navigator's state over time: which waypoint, who has the servo, what to send.

A small state machine with the clock as a parameter (every input carries ``now_s``), so the
same code runs on the monotonic clock (``gpsnav run``) and on the simulation's clock
(``gpsnav sim``). It does no I/O: each input returns the Command (duty byte and throttle, or
release; gpsnav.link.output) to send now, or None. The state is derived from a few facts, in
this order of precedence:

    done        the mission is complete (or the pilot took over with resume off, or the
                first waypoint is implausibly far from the first fix: refused)
    link-lost   no heartbeat for link_timeout_s: send nothing
    standby     the vehicle cannot be steered yet (being configured, disarmed, a mode in
                which RC does not steer, the takeover switch high and never yet seen
                low): send nothing (a release once, if we drove it)
    waiting     no valid fix yet, or the takeover switch not yet heard: send nothing
    released    the pilot's switch is up, or the fix has been lost for release_after_s
    holding     the fix is lost (or too slow / no course): rudder neutral
    steering    the law (the paper's, or the track law with ``law = "track"``) drives
                the rudder

Every change of state is logged with its reason. A target circled without getting closer
(gpsnav.guidance.orbit) is given up, logged and listed in ``given_up``: never an endless orbit.
``on_transition`` hears each change, ``on_event`` each target reached or given up (the
service tells the ground station both: gcs_report.py).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from gpsnav.config import Config
from gpsnav.guidance.geodesy import distance_m
from gpsnav.guidance.interface import Law
from gpsnav.guidance.law import GuidanceLaw, Reached, Step
from gpsnav.guidance.mission import Mission
from gpsnav.guidance.orbit import OrbitGuard, OrbitParams
from gpsnav.guidance.plausibility import FixGate, Seen
from gpsnav.guidance.track import TrackLaw
from gpsnav.link.fix import Fix
from gpsnav.link.output import RELEASE, Command
from gpsnav.pwm.duty import NEUTRAL_BYTE
from gpsnav.pwm.speed import SpeedHold
from gpsnav.pwm.takeover import pilot_has_taken_over
from gpsnav.service.law_facts import LawFacts
from gpsnav.service.speed_source import SpeedSource, warn_unheld_speeds

log = logging.getLogger("gpsnav.service")

Values = Command
"""What the navigator asks of the steering output (gpsnav.link.output)."""
NavState = Literal["done", "link-lost", "standby", "waiting", "released", "holding", "steering"]
"""The navigator's states, in the precedence order of the module doc."""


@dataclass(frozen=True)
class Transition:
    """One change of state: when (s, service clock), from, to, and why."""

    time_s: float
    old: NavState
    new: NavState
    reason: str


@dataclass(frozen=True)
class GivenUp:
    """A target the orbit guard gave up: its index, when (s), where (deg), how far (m)."""

    index: int
    time_s: float
    lat_deg: float
    lon_deg: float
    dist_m: float


NavEvent = Reached | GivenUp
"""What happened to a target: reached (how: area, passed, cut) or given up by the orbit guard."""


class FixClock:
    """The laws' time (s): the fixes' own time stamps where the source gives them, counted on
    from the service clock at the first fix. A SITL's simulated GPS time runs faster than the
    wall (20× at the tests' speedup) and the track law integrates speed over time (its
    position filter, its turn-radius estimate): on the wall clock those would be off by the
    speedup. The same stamp and position again (an autopilot sending its last GPS sample
    twice) is no time at all. A step is the service clock's instead when a stamp is missing
    or jumps back or by more than ``max_step_s``; after one stamp on two positions (a
    receiver stamping whole seconds at 5 Hz) stamps are not trusted again. The plausibility
    gate judges fixes on this time too: a burst of fixes read at once, or a SITL's fixes 20×
    closer in wall time, are as far apart in time as their stamps say."""

    def __init__(self, max_step_s: float = 5.0) -> None:
        self.max_step_s = max_step_s
        self._last: tuple[float, float, float | None, tuple[float, float]] | None = None
        # (law s, service s, stamp s, position)
        self._trusted = True

    def time_s(
        self, stamp_s: float | None, now_s: float, where: tuple[float, float], take: bool = True
    ) -> float:
        """Law time (s) of a fix at ``where`` (deg) stamped ``stamp_s`` (s, None: none)
        arriving at ``now_s`` (s, service clock); ``take`` False: the time it would have,
        the clock counting on from the fix before it (a fix the gate may refuse)."""
        last = self._last
        trusted = self._trusted
        if last is None:
            law_s = now_s
        else:
            last_law_s, last_now_s, last_stamp_s, last_where = last
            step_s = None
            if stamp_s is not None and last_stamp_s is not None and trusted:
                step_s = stamp_s - last_stamp_s
                if step_s == 0.0 and where != last_where:
                    trusted = False
                    step_s = None
            if step_s is None or not 0.0 <= step_s <= self.max_step_s:
                step_s = max(0.0, now_s - last_now_s)
            law_s = last_law_s + step_s
        if take:
            self._last, self._trusted = (law_s, now_s, stamp_s, where), trusted
        return law_s

    @property
    def last_s(self) -> float | None:
        """The law time (s) of the last fix taken; None before the first."""
        return None if self._last is None else self._last[0]


class Navigator:
    """Fixes, heartbeats and pilot channels in; override values out (see module doc)."""

    def __init__(
        self,
        config: Config,
        mission: Mission,
        on_transition: Callable[[Transition], None] | None = None,
        refresh_between_fixes: bool = True,
        standby: str | None = None,
        on_event: Callable[[NavEvent], None] | None = None,
    ) -> None:
        self.mission = mission
        self.facts = LawFacts(_make_law(config, mission))
        """What the vehicle told the law (its type, bank limit, dead zone, TURN_RADIUS)."""
        self.law: Law = self.facts.law
        self._where: tuple[float, float] | None = None  # the last fix steered on (deg)
        self.orbit = OrbitGuard(OrbitParams(config.orbit_turn_deg, config.orbit_progress_m))
        self.given_up: list[GivenUp] = []
        self._refused: str | None = None  # why the mission may not start, once decided
        self.state: NavState = "link-lost"
        self.reason = "no heartbeat yet"
        self.transitions: list[Transition] = []
        self.gate = FixGate(config.fix_max_speed_mps)
        """Refuses fixes the vehicle could not have reached (``gate.rejected`` counts them)."""
        self.fix_clock = FixClock()
        """The time the law is given: the fixes' own time stamps (FixClock)."""
        self.last_step: Step | None = None
        self.refresh_period_s = config.refresh_period_s
        """Seconds (service clock) between refreshes; the service scales it for fast SITL."""
        self._on_transition = on_transition
        self._on_event = on_event  # a target reached or given up, as logged
        # Lock-step simulation: the answer to each fix is the refresh; a refresh of the old
        # command sent between fixes could be taken by the vehicle as the next fix's answer.
        self._refresh_between_fixes = refresh_between_fixes
        self._standby = standby  # why the vehicle cannot be steered now; None = it can
        self._pending_fix: tuple[Fix, float] | None = None  # last fix seen in standby
        self.speed_hold: SpeedHold | None = None
        """Holds ``speed_mps`` through the throttle (gpsnav.service.speed_setup); None: the
        throttle is open loop (``throttle_pwm_us``) or the pilot's."""
        self.speed_source = SpeedSource()
        """Whether the autopilot's velocity estimate or the fixes' speed drives it now."""
        self._speed_short = False  # the "cannot go that fast" warning given
        self.demand_mps: float | None = None
        """The speed held now (m/s): the active waypoint's (DO_CHANGE_SPEED) or speed_mps."""
        self.set_outputs(config)
        warn_unheld_speeds(self.mission, self.config)
        self._last_heartbeat_s: float | None = None
        self._last_fix_s: float | None = None
        self._fix_lost_s: float | None = None  # when the fix was lost; None while it is good
        self._fix_lost_why = ""
        self._manual = False
        self._switch_blocked_us: int | None = None  # switch high, never seen low yet
        self._switch_seen_low = False
        self._switch_heard = config.switch_channel is None  # its state known (RC_CHANNELS)
        self._stopped_by_pilot = False
        self._last_sent_s = float("-inf")
        self.hold_at_end = False
        """True: a complete mission is not released here; the service sets the end mode
        first, then releases (gpsnav.service.ending)."""

    def set_outputs(self, config: Config) -> None:
        """Drive the channels, limits and throttle of ``config`` (unset ones: the defaults).

        The service calls it with what it read from the vehicle, in standby, before any
        override has gone out on the channels of the first config."""
        self.config = config = config.with_output_defaults()
        assert config.channel is not None and config.servo is not None
        self.servo = config.servo
        self._release = RELEASE
        self.steer_byte = NEUTRAL_BYTE
        self.steer_us = config.servo.trim_us
        self.throttle_us = config.throttle_pwm_us
        self._drive = self._drive_command()

    # --- inputs ------------------------------------------------------------------------

    def on_heartbeat(self, now_s: float) -> Values | None:
        """The autopilot's heartbeat arrived."""
        self._last_heartbeat_s = now_s
        return self._update(now_s)

    def on_fix(self, fix: Fix, now_s: float) -> Values | None:
        """A GPS report arrived (valid or not). Returns the answer to send at once."""
        if not fix.valid:
            if self._fix_lost_s is None and self._last_fix_s is not None:
                self._fix_lost_s, self._fix_lost_why = now_s, "fix lost (receiver reports no fix)"
            return self._update(now_s, answer=True)
        # the law's time (the fixes' own stamps; NMEA: the RMC time) judges the fix too
        stamp_s = fix.stamp_s
        if stamp_s is None and fix.time is not None:
            stamp_s = fix.time.timestamp()
        where = (fix.lat_deg, fix.lon_deg)
        law_s = self.fix_clock.time_s(stamp_s, now_s, where, take=False)
        why = self.gate.check(Seen(*where, law_s), fix.speed_mps)
        if why is not None:
            log.warning(
                "%.2f s: implausible fix %.7f, %.7f ignored (%d so far): %s",
                now_s, fix.lat_deg, fix.lon_deg, self.gate.rejected, why,
            )  # fmt: skip
            return self._update(now_s, answer=True)
        law_s = self.fix_clock.time_s(stamp_s, now_s, where)
        self._last_fix_s = now_s
        self._fix_lost_s = None
        if self._standby is not None:
            self._pending_fix = (fix, now_s)
        elif self._refuse_far_start(fix):
            pass
        elif self._may_steer():
            self._where = where
            step = self.law.update(fix.lat_deg, fix.lon_deg, fix.course_deg, fix.speed_mps, law_s)
            for r in step.reached:
                self._log_reached(r)
            step = self._orbit_guard(step, fix, now_s, law_s)
            self.facts.log_turn_radius(now_s)
            self.facts.log_wind(now_s)
            self.last_step = step
            duty = step.duty if step.status in ("steer", "dead-band") else NEUTRAL_BYTE
            self.steer_byte, self.steer_us = duty, self.servo.byte_to_us(duty)
            if self.speed_source.fixes_drive(now_s):
                self.throttle_us = self._throttle_for(step, fix.speed_mps, law_s)
            self._drive = self._drive_command()
        return self._update(now_s, answer=True)

    def on_velocity(self, speed_mps: float, time_s: float, now_s: float) -> Values | None:
        """The autopilot's ground speed estimate (m/s at ``time_s``, its clock) arrived: while
        steering, the speed hold runs on it (gpsnav.service.speed_source); the timers run."""
        step = self.last_step
        if self.state != "steering" or step is None or not self.speed_source.velocity(now_s):
            return self._update(now_s)
        us = self._throttle_for(step, speed_mps, time_s)
        changed, self.throttle_us = us != self.throttle_us, us
        self._drive = self._drive_command()
        return self._update(now_s, answer=changed)

    def on_position(self, pose: tuple[float, float, float, float], now_s: float) -> Values | None:
        """The autopilot's own position estimate arrived (lat, lon deg; north, east m/s):
        while steering, the law may change the byte now (``Law.position``: a corner's
        roll-in, between fixes); the timers run. Not against a lock-step vehicle, which takes
        any override as its next fix's answer."""
        if self.state != "steering" or not self._refresh_between_fixes:
            return self._update(now_s)
        duty = self.law.position(pose)
        changed = duty is not None and duty != self.steer_byte
        if duty is not None and changed:
            self.steer_byte, self.steer_us = duty, self.servo.byte_to_us(duty)
            self._drive = self._drive_command()
        return self._update(now_s, answer=changed)

    def on_air_speed(self, air_speed_mps: float, now_s: float) -> Values | None:
        """The vehicle's airspeed sensor read ``air_speed_mps`` (m/s), for the law's wind fit,
        stamped with the last fix's law time (a SITL's speedup bends the wall's). Timers run."""
        law_s = self.fix_clock.last_s
        if law_s is not None:
            self.law.set_air_speed(air_speed_mps, law_s)
        return self._update(now_s)

    def on_rc_channels(self, switch_us: int, now_s: float) -> Values | None:
        """The pilot's receiver channels arrived; ``switch_us`` is the takeover switch (µs).

        The switch counts once it has been seen low: one that reads high from the start (a
        mode channel, a switch left up) is no takeover, gpsnav stands by until the pilot
        moves it low, which hands over."""
        manual = pilot_has_taken_over(switch_us, self.config.switch_threshold_us)
        self._switch_heard = True
        if not manual:
            self._switch_seen_low = True
        elif not self._switch_seen_low:
            self._switch_blocked_us = switch_us
            return self._update(now_s)
        self._switch_blocked_us = None
        if manual and not self.config.resume:
            self._stopped_by_pilot = True
        self._manual = manual
        return self._update(now_s)

    def heard(self, now_s: float) -> None:
        """Any message from the vehicle arrived: the link is alive (as MAVProxy judges it)."""
        self._last_heartbeat_s = now_s

    def standby(self, reason: str | None, now_s: float) -> Values | None:
        """The vehicle cannot be steered for ``reason`` (None: now it can). Leaving standby
        answers the last fix seen in it, if still fresh, so a lock-step vehicle goes on."""
        self._standby = reason
        pending, self._pending_fix = self._pending_fix, None
        if reason is None and pending is not None:
            fix, seen_s = pending
            if now_s - seen_s <= self.config.gps_timeout_s:
                return self.on_fix(fix, now_s)
        return self._update(now_s)

    def tick(self, now_s: float) -> Values | None:
        """Timers: GPS and link timeouts, neutral → release, the steady refresh."""
        return self._update(now_s)

    def release_values(self) -> Values:
        """The command that gives everything we drive back to the pilot."""
        return self._release

    def go_to(self, index: int, now_s: float, why: str) -> None:
        """Make target ``index`` the active one now, unreached, the leg from where the vehicle
        is (before the first fix: from the first fix); ``why`` is logged."""
        if self._where is None:
            self.law.index = index
        else:
            self.law.go_to(index, *self._where)
        self.orbit.reset()
        log.info("%.2f s: going to waypoint %s: %s", now_s, self.mission.label(index), why)

    def set_mission(self, mission: Mission, index: int, now_s: float) -> None:
        """Fly ``mission`` from target ``index`` instead (a new upload): a new law, told what
        the vehicle told the old one; the fix gate, the law's clock and the state go on."""
        self.mission = mission
        self.law = self.facts.renew(_make_law(self.config, mission))
        self.given_up = []
        self.go_to(index, now_s, f"new mission {mission.name} ({len(mission.waypoints)} waypoints)")

    # --- state ---------------------------------------------------------------------------

    @property
    def active_index(self) -> int | None:
        """The active target's index; None when none is left."""
        return None if self.law.done else self.law.index

    @property
    def done(self) -> bool:
        """True when the navigator has nothing more to do (mission complete or stopped)."""
        return self.state == "done"

    def _may_steer(self) -> bool:
        return not (
            self._manual
            or self.law.done
            or self._stopped_by_pilot
            or self._standby is not None
            or self._switch_blocked_us is not None
            or not self._switch_heard
        )

    def _refuse_far_start(self, fix: Fix) -> bool:
        """At the first fix steered: refuse a first waypoint implausibly far away (a lon/lat
        swap, the wrong file) unless ``allow_far_start``. True when refused."""
        c = self.config
        if self.last_step is None and self._refused is None and not c.allow_far_start:
            far = self.mission.far_start(fix.lat_deg, fix.lon_deg, c.far_start_m)
            if far is not None:
                self._refused = f"refused: {far}"
                log.warning("%s", self._refused)
        return self._refused is not None

    def _orbit_guard(self, step: Step, fix: Fix, now_s: float, law_s: float) -> Step:
        """Give up the active target when the vehicle circles it without getting closer
        (``law_s``: the fix's time for the law, FixClock)."""
        if step.wp_index is None:
            return step
        # the straight distance to the target, whatever the law's dist_m means (path to go)
        wp = self.mission.waypoints[step.wp_index]
        dist_m = distance_m(fix.lat_deg, fix.lon_deg, wp.lat_deg, wp.lon_deg)
        course = fix.course_deg if step.status in ("steer", "dead-band") else None
        if not self.orbit.update(step.wp_index, dist_m, course):
            return step
        g = GivenUp(step.wp_index, now_s, fix.lat_deg, fix.lon_deg, dist_m)
        self.given_up.append(g)
        self.law.skip_target(fix.lat_deg, fix.lon_deg)
        self.orbit.reset()
        log.warning(
            "%.2f s: waypoint %s given up: circled %.0f° without getting closer (%.1f m to go)",
            now_s,
            self.mission.label(g.index),
            self.orbit.params.max_turn_deg,
            g.dist_m,
        )
        if self._on_event is not None:
            self._on_event(g)
        # steer for the next target at once, from this same fix
        step = self.law.update(fix.lat_deg, fix.lon_deg, fix.course_deg, fix.speed_mps, law_s)
        for r in step.reached:
            self._log_reached(r)
        return step

    def _derive(self, now_s: float) -> tuple[NavState, str]:
        c = self.config
        if self._refused is not None:
            return "done", self._refused
        if self.law.done:
            return "done", "mission complete"
        if self._stopped_by_pilot:
            return "done", "pilot took over (resume is off)"
        hb = self._last_heartbeat_s
        if hb is None or now_s - hb > c.link_timeout_s:
            return "link-lost", "no heartbeat yet" if hb is None else (
                f"no heartbeat for {c.link_timeout_s:g} s"
            )
        if self._standby is not None:
            return "standby", self._standby
        if not self._switch_heard:
            return (
                "waiting",
                f"waiting for RC_CHANNELS (takeover switch channel {c.switch_channel})",
            )
        if self._switch_blocked_us is not None:
            return "standby", (
                f"takeover switch channel {c.switch_channel} reads high "
                f"({self._switch_blocked_us} µs) and was never seen low: move it low to hand over"
            )
        if self._last_fix_s is None:
            return "waiting", "waiting for the first valid fix"
        if self._fix_lost_s is None and now_s - self._last_fix_s > c.gps_timeout_s:
            self._fix_lost_s = self._last_fix_s + c.gps_timeout_s
            self._fix_lost_why = f"fix lost (no fix for {c.gps_timeout_s:g} s)"
        if self._manual:
            return "released", "pilot took over (switch channel high)"
        if self._fix_lost_s is not None:
            if now_s - self._fix_lost_s >= c.release_after_s:
                return "released", self._fix_lost_why
            return "holding", self._fix_lost_why
        step = self.last_step
        if step is not None and step.status == "slow":
            return "holding", f"too slow for a course (< {c.guidance.min_speed_mps:g} m/s)"
        if step is not None and step.status == "no-course":
            return "holding", "course unknown"
        return "steering", "navigating"

    def _update(self, now_s: float, answer: bool = False) -> Values | None:
        state, reason = self._derive(now_s)
        if (state, reason) != (self.state, self.reason):
            t = Transition(now_s, self.state, state, reason)
            self.transitions.append(t)
            log.info("%.2f s: %s → %s: %s", now_s, self.state, state, reason)
            if self._on_transition is not None:
                self._on_transition(t)
            entering = state != self.state
            self.state, self.reason = state, reason
            drove = self._last_sent_s > float("-inf")
            ending = state == "done" and self.hold_at_end and self.law.done
            if (
                entering
                and not ending
                and (state in ("released", "done") or (state == "standby" and drove))
            ):
                return self._sent(now_s, self._release)
        if state in ("steering", "holding"):
            if state == "holding" and self.steer_byte != NEUTRAL_BYTE:
                self.steer_byte, self.steer_us = NEUTRAL_BYTE, self.servo.trim_us
                self._drive = self._drive_command()
            due = now_s - self._last_sent_s >= self.refresh_period_s
            if due and not self._refresh_between_fixes:
                # only while fixes have stopped coming (they are the refresh otherwise)
                due = (
                    self._last_fix_s is None or now_s - self._last_fix_s > self.config.gps_timeout_s
                )
            if answer or due:
                return self._sent(now_s, self._drive)
        elif state == "released" and answer:
            return self._sent(now_s, self._release)
        return None

    def _sent(self, now_s: float, values: Values) -> Values:
        self._last_sent_s = now_s
        return values

    def _drive_command(self) -> Values:
        return Command(self.steer_byte, self.throttle_us)

    def _throttle_for(self, step: Step, speed_mps: float, law_s: float) -> int | None:
        """The speed hold's throttle (µs) for the active waypoint's speed at ground speed
        ``speed_mps`` (m/s) at ``law_s`` (s, FixClock); open loop: the cruise throttle, or
        the turn throttle while |heading error| ≥ turn_error_deg."""
        c = self.config
        if self.speed_hold is not None and c.speed_mps is not None:
            demand = self._speed_demand(step.wp_index, c.speed_mps, law_s)
            us = self.speed_hold.update(demand, speed_mps, law_s)
            if self.speed_hold.short_of(law_s) and not self._speed_short:
                self._speed_short = True
                log.warning(
                    "%.2f s: full throttle and %.2f m/s, short of the %g m/s asked: the "
                    "vehicle cannot go that fast (said once)", law_s, speed_mps, demand,
                )  # fmt: skip
            return us
        turning = step.error_deg is not None and abs(step.error_deg) >= c.turn_error_deg
        if turning and c.turn_throttle_pwm_us is not None:
            return c.turn_throttle_pwm_us
        return c.throttle_pwm_us

    def _speed_demand(self, wp_index: int | None, default_mps: float, now_s: float) -> float:
        """The speed (m/s) of the leg to waypoint ``wp_index``: its own (a DO_CHANGE_SPEED
        before it), else ``default_mps``; the last one once no waypoint is active. Logged
        when it changes."""
        demand = self.demand_mps if self.demand_mps is not None else default_mps
        if wp_index is not None:
            own = self.mission.waypoints[wp_index].speed_mps
            demand = default_mps if own is None else own
        if demand != self.demand_mps:
            where = "" if wp_index is None else f" on the leg to {self.mission.label(wp_index)}"
            log.info("%.2f s: speed %g m/s%s", now_s, demand, where)
            self.demand_mps = demand
        return demand

    def _log_reached(self, r: Reached) -> None:
        log.info(
            "%.2f s: waypoint %s reached (%s) at %.7f, %.7f",
            r.time_s,
            self.mission.label(r.index),
            r.how,
            r.lat_deg,
            r.lon_deg,
        )
        if self._on_event is not None:
            self._on_event(r)


def _make_law(config: Config, mission: Mission) -> Law:
    """The law of ``config`` over ``mission``; the first leg starts at the first fix, not at
    the file's home (it may be stale)."""
    if config.law == "track":
        return TrackLaw(mission.waypoints, config.guidance, config.track)
    return GuidanceLaw(mission.waypoints, config.guidance)
