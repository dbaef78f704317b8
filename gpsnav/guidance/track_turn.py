"""A corner cut on a bank stick flown as one turn at the bank limit: roll in, hold, roll out.

A corner cut through the point d = ``cut_within_m`` inside it (gpsnav.guidance.track_inset)
is planned as an arc of r_p = (1 + margin) · r. The follower flies it on its feed-forward
κ̄_p, a bank short of the limit (κ̄_p · r_g = 1 / (1 + margin) of it), led on the arc of
the byte it sends (gpsnav.guidance.track_roll), and so sees the plane on the arc while it
falls outside it. A banked turn is tightest at the limit; from 250 m before a 90° corner to
250 m after it the path is

    ℓ = 500 − √2 · p + (L − Δy − x_b)   [m]

for a pass p (m inside W_k), L the turn's path from its roll-in to the new course, Δy its
advance along the new course and x_b its furthest reach along the outward bisector, all from
the roll-in (an instant arc of r: r (π/2 − √2) = 0.157 r; the legs' offsets cost only a
second-order path). So the corner is flown as one turn at the limit (``CornerTurn``), and
the pass, not the arc, is what is aimed at:

1. Roll-in, at the sample nearest the moment whose turn at the limit would pass W_k at the
   aim p* = d − PASS_MARGIN_M (the first turn FIRST_MARGIN_M nearer again). A sample is a
   fix, or where the autopilot streams its own position estimate (GLOBAL_POSITION_INT),
   one of those between fixes (``position``: of now, at 25 Hz, so the roll-in falls within
   half a sample's flight of its moment, not half a fix's 2.3 m at 5 Hz and 23 m/s, and
   the fix's varying age in its stream is not in it). The turn is predicted from the
   sample as its lead (t_lead: its latencies and the roll's delay) flown straight,
   V · t_lead plus what the passes taught (``shift_m``), then a coordinated turn
   r_c = V² / (g tan φ_m) at the limit, whose circle passes W_k at |W_k − C| − r_c
   (``predicted_pass_m``; on a line moved out far, as after the radius estimate has grown,
   the turn's deepest point along the bisector is not its nearest to W_k). Until then the
   follower turns no further toward the arc.
2. Hold: the byte at the limit, through the path's end at P and the next path's first arc.
3. Roll-out, at the fix nearest where the course is θ_out = ω · t_out short of the exit
   course (the half arc's end course plus its sweep again: the halves are alike), ω = V / r_g
   the turn rate at the limit, t_out = ``lead_s`` plus the turn a roll-out still makes
   (gpsnav.guidance.track_roll ``roll_out_s``); then the follower's byte again.

The pass is measured from the fixes (their closest chord to W_k during the turn); the
model's error at the fix the turn began at lengthens (or shortens) the straight by
ROLL_IN_GAIN · error / sin(Δ/2) for the next corner. The waypoint's reach is judged once
the turn has passed W_k (``passing``): the led fix, turning at the limit, leaves the path's
end before the plane comes nearest. No ground velocity of the turn goes to the wind fit
(gpsnav.guidance.track.TrackLaw): in ArduPlane SITL's calm its roll-in at the limit read as
0.8–1.7 m/s of wind for a fix or two.

State: what was taught (m); the turn going on (side, exit course, W_k, the closest pass so
far, the last fix and course). Pure: numbers in, numbers out.
"""

from __future__ import annotations

import math

from gpsnav.guidance.geodesy import enu_offset_m, wrap180, wrap360
from gpsnav.guidance.track_follow import Path, dist_to_chord_m
from gpsnav.guidance.track_hold import Rudder
from gpsnav.guidance.track_planner import u
from gpsnav.guidance.track_radius import GRAVITY_MPS2
from gpsnav.guidance.track_roll import Lead

ROLL_IN_GAIN = 0.5
"""The fraction (-) of a pass's error (m) the next turn's reach is moved by (1: all of it;
less, a pass's noise moves it less)."""
PASS_MARGIN_M = 0.5
"""A turn aims this much (m) nearer W_k than ``cut_within_m``: a pass outside the reach area
is a loop back. ArduPlane SITL, begun on its 25 Hz positions: corners 2–4 −0.7 to +0.6 m
about the aim at --cut-within 8, −0.9 to +0.9 m at 9 (docs/quality.md)."""
FIRST_MARGIN_M = 1.5
"""The first FIRST_TURNS turns aim this much (m) nearer W_k again: the model is untaught."""
FIRST_TURNS = 1
LATE_M = 4.0
"""A corner plan made (a replan) this far (m, along the outward bisector) past its roll-in
still begins the turn at its first fix; later, the follower flies it."""
MAX_SHIFT_M = 15.0
"""What the passes teach moves the straight before a turn (``CornerTurn.shift_m``) at most
this far (m) either way."""


class CornerTurn:
    """A cut corner flown at the bank limit (module doc)."""

    def __init__(self, cut_within_m: float | None, lead: Lead, rudder: Rudder) -> None:
        self.cut_within_m = cut_within_m
        self.lead = lead
        """The fix's lead (gpsnav.guidance.track_roll); its ``out_s`` is t_out (s)."""
        self.rudder = rudder
        """The byte's limit (``span``) and whether the stick commands a bank (``bank_deg``)."""
        self.shift_m = 0.0
        """What the passes taught (m): added to the straight a turn's roll-in flies first."""
        self.side = 0
        """+1 a right turn at the limit going on, −1 left, 0 none."""
        self.exit_deg = 0.0
        """The course (deg) the turn going on ends on."""
        self.passes_m: list[float] = []
        """Each corner's pass (m from W_k, the fixes' closest chord), in order."""
        self._plan: Path | None = None  # the last corner plan a turn was begun for
        self._last_en: tuple[float, float] | None = None  # the last fix (m from W_k)
        self._pass_m = math.inf
        self._predicted_m = 0.0  # the pass (m) the turn going on was begun for
        self._sin_half = 1.0  # sin(Δ/2) of the turn going on
        self._w: tuple[Path, float] | None = None  # the last sample's predicted pass on a plan
        self._course_deg: float | None = None  # the last fix's course in the turn (deg)
        self._armed: tuple[Path, float] | None = None  # the plan a fix was ahead on, its r_g
        self._positions = False  # an autopilot's position came since the last fix
        self._verdict: bool | None = True  # the last position's ``_ahead`` on the armed plan

    def steps(
        self,
        plan: Path,
        steps: float,
        held: float | None,
        fix: tuple[float, float, float | None],
        motion: tuple[float, float],
    ) -> float:
        """The byte offset (steps, + = right) for this fix (lat, lon deg, filtered course deg
        or None; ``motion``: V m/s, r_g the ground radius at the limit m): the limit's
        through a corner's turn (module doc), else the follower's (``held`` by the line
        hold, else ``steps``)."""
        steps = steps if held is None else held
        if self.cut_within_m is None or self.rudder.bank_deg is None:
            return steps
        lat, lon, course_deg = fix
        speed_mps, r_g = motion
        begin = plan.corner and plan.holds_line and plan is not self._plan
        positions, self._positions, self._armed = self._positions, False, None
        if self.side == 0 and begin:
            ahead = self._maybe_begin(plan, (lat, lon), course_deg, motion, positions)
            if ahead and plan.index == len(plan.segments) - 1 and not plan.over:
                # on the arc before the roll-in: no turn toward it yet (only away from it)
                return 0.0 if plan.segments[-1].turn * steps > 0.0 else steps
        if self.side == 0:
            return steps
        self._track((lat, lon))
        if course_deg is not None and self._rolls_out(course_deg, speed_mps / max(r_g, 1.0)):
            self._end()
            return steps
        return self.side * max(self.side * steps, self.rudder.span)

    def _coordinated_m(self, speed_mps: float) -> float:
        """r_c (m): a coordinated turn's radius at the bank limit, V² / (g tan φ_m)."""
        bank = math.radians(self.rudder.bank_deg or 45.0)
        return speed_mps**2 / (GRAVITY_MPS2 * math.tan(bank))

    def _rolls_out(self, course_deg: float, rate_rps: float) -> bool:
        """The course (deg) is within θ_out = ω · t_out of the exit course (ω = ``rate_rps``,
        rad/s), to the nearest fix (half the last fix's turn before it)."""
        last, self._course_deg = self._course_deg, course_deg
        per_fix = 0.0 if last is None else max(0.0, self.side * wrap180(course_deg - last))
        to_go_deg = self.side * wrap180(self.exit_deg - course_deg) - 0.5 * per_fix
        return to_go_deg <= math.degrees(rate_rps * self.lead.out_s)

    def target_m(self) -> float:
        """p* (m inside W_k): the pass a turn is begun for, ``cut_within_m`` less
        PASS_MARGIN_M, the first FIRST_TURNS' FIRST_MARGIN_M less again."""
        assert self.cut_within_m is not None
        first = len(self.passes_m) < FIRST_TURNS
        return self.cut_within_m - PASS_MARGIN_M - (FIRST_MARGIN_M if first else 0.0)

    def predicted_pass_m(
        self,
        plan: Path,
        fix: tuple[float, float],
        course_deg: float,
        speed_mps: float,
        ahead_m: float = 0.0,
    ) -> float:
        """The pass (m from W_k, + inside) of a turn at the limit begun at this fix (lat,
        lon deg; ``ahead_m`` further on) on ``course_deg`` (deg) at V (m/s): the fix's lead
        flown straight, V · t_lead + ``shift_m``, then a coordinated turn r_c at the limit,
        its circle's centre C passing W_k at |W_k − C| − r_c (the near side of the circle is
        where the turn comes nearest W_k). r_c is the coordinated turn's, not the radius estimate:
        ArduPlane SITL's course runs ahead of its steady turn (0.75 of coordinated) in the
        first second of a steep bank, where the pass is made."""
        r_c = self._coordinated_m(speed_mps)
        e, n = enu_offset_m(plan.anchor[0], plan.anchor[1], fix[0], fix[1])
        lag_m = speed_mps * self.lead.horizon_s + self.shift_m + ahead_m
        ue, un = u(course_deg)
        ce, cn = u(course_deg + 90.0 * self.side_of(plan))
        return math.hypot(e + lag_m * ue + r_c * ce, n + lag_m * un + r_c * cn) - r_c

    @staticmethod
    def side_of(plan: Path) -> int:
        """The turn's side (+1 right, −1 left): the corner arc's (the plan's last segment)."""
        return plan.segments[-1].turn

    def position(self, pose: tuple[float, float, float, float]) -> tuple[float, float] | None:
        """The autopilot's own position estimate, between fixes (lat, lon deg; its velocity
        north, east m/s): (the byte offset at the limit, steps; r_g m) if the turn
        the last fix was ahead of begins now, else None. The estimate is of now (IMU-aided,
        without the GPS's latency or the fix's age in its stream, 0–0.2 s at 5 Hz: the
        spread of the passes begun at fixes), so its lead is the fix's less ``lead_s``; at
        25 Hz (TrackParams.turn_tick_hz) a roll-in falls within half a sample's flight of
        its moment. While they come, the fixes leave the roll-in to them."""
        self._positions = True
        if self._armed is None or self.side != 0:
            return None
        plan, r_g = self._armed
        lat, lon, north_mps, east_mps = pose
        course_deg = math.degrees(math.atan2(east_mps, north_mps))
        speed_mps = math.hypot(north_mps, east_mps)
        ahead_m = -speed_mps * self.lead.lead_s
        pass_m = self.predicted_pass_m(plan, (lat, lon), course_deg, speed_mps, ahead_m)
        self._verdict = self._ahead(plan, pass_m)
        if self._verdict is not False:
            return None
        self._armed = None
        return self.side * self.rudder.span, r_g

    def _maybe_begin(
        self,
        plan: Path,
        fix: tuple[float, float],
        course_deg: float | None,
        motion: tuple[float, float],
        positions: bool,
    ) -> bool:
        """Begin the turn at the fix (lat, lon deg; course deg or None; V m/s and r_g m)
        nearest the moment its turn at the limit passes W_k at the aim (``_ahead``); where
        the autopilot's positions came since the last fix, at one of them (``position``).
        True while that is still ahead (the plan is armed for them)."""
        arc = plan.segments[-1] if plan.segments else None
        if arc is None or arc.turn == 0 or self.cut_within_m is None:
            return False
        half_deg = math.degrees(arc.length_m / arc.radius_m)  # Δ / 2: the half arc's sweep
        if half_deg >= 90.0:
            return False
        if positions:  # their last verdict on this plan (none yet: ahead)
            ahead = self._verdict if self._w is not None and self._w[0] is plan else True
        else:
            if course_deg is None:
                course_deg = arc.end_course_deg - arc.turn * half_deg  # the line's course in
            ahead = self._ahead(plan, self.predicted_pass_m(plan, fix, course_deg, motion[0]))
        if ahead:
            self._armed = (plan, motion[1])
        return bool(ahead)

    def _ahead(self, plan: Path, pass_m: float) -> bool | None:
        """One sample (a fix, or an autopilot's position) of the pass (m) a turn begun now
        would make: True while its moment is still ahead (``predicted_pass_m`` above the
        aim ``target_m`` by more than half the last sample's change: to the nearest sample);
        False: the turn is begun now; None: past it at the sample before too, or a plan
        made (a replan) LATE_M past it, the follower's to fly."""
        last = self._w[1] if self._w is not None and self._w[0] is plan else None
        self._w = (plan, pass_m)
        aim_m = self.target_m()
        per_m = 0.0 if last is None else max(0.0, last - pass_m)  # to the nearest sample
        if pass_m - 0.5 * per_m > aim_m:
            return True
        if aim_m - pass_m > (LATE_M if last is None else per_m):
            return None  # (past it at the sample before too, or made late)
        arc = plan.segments[-1]
        half_deg = math.degrees(arc.length_m / arc.radius_m)
        self.side, self._plan = arc.turn, plan
        self._predicted_m, self._sin_half = pass_m, max(0.1, math.sin(math.radians(half_deg)))
        self.exit_deg = wrap360(arc.end_course_deg + arc.turn * half_deg)
        self._last_en, self._pass_m, self._course_deg = None, math.inf, None
        return False

    def passing(self, plan: Path, lat: float, lon: float) -> bool:
        """The turn begun for ``plan`` is still coming nearer its W_k (the fix at lat, lon
        deg; the last fix's distance): its pass is judged once it has passed it, not when
        the led fix, turning at the limit ahead of the path, leaves the path's end."""
        if self.side == 0 or plan is not self._plan or self._last_en is None:
            return False
        en = enu_offset_m(plan.anchor[0], plan.anchor[1], lat, lon)
        return math.hypot(*en) < math.hypot(*self._last_en)

    def _track(self, fix: tuple[float, float]) -> None:
        """The closest chord (m) of the fixes to W_k so far in this turn."""
        assert self._plan is not None
        en = enu_offset_m(self._plan.anchor[0], self._plan.anchor[1], fix[0], fix[1])
        if self._last_en is not None:
            self._pass_m = min(self._pass_m, dist_to_chord_m(self._last_en, en))
        self._last_en = en

    def _end(self) -> None:
        """The roll-out: the pass measured, the next corner's roll-in moved by its error."""
        self.side = 0
        if self.cut_within_m is None or not math.isfinite(self._pass_m):
            return
        # the model's error at the fix it began at: > 0, the turn came nearer W_k than it said
        error_m = self._predicted_m - self._pass_m
        self.passes_m.append(self._pass_m)
        shift = self.shift_m + ROLL_IN_GAIN * error_m / self._sin_half  # (∂p/∂lag = −sin Δ/2)
        self.shift_m = max(-MAX_SHIFT_M, min(MAX_SHIFT_M, shift))
