"""The track-following law: L1 lateral guidance on a planned path through every waypoint.

A second law beside the paper's (gpsnav.guidance.law), with the same inputs (one GPS fix
after another: position, course over ground, speed) and the same output (the rudder duty
byte, 127 ± limit). Where the paper's law points at the waypoint, this one follows a path:

1. Plan (when a waypoint becomes active). In a flat east/north frame (m) at the active
   waypoint W_k: the leg line runs from the previous waypoint (or the start; with none
   given, the first fix as the fixes until the first plan place it, each less its
   dead-reckoned travel since) to W_k on course c_k. With r_p = (1 + radius_margin) · r
   (r = turn radius at the deflection limit, measured online: gpsnav.guidance.turn_radius)
   the path is

   - a leg of at least ``line_min_r`` · r_p: a Dubins path (gpsnav.guidance.dubins) from
     the vehicle's pose onto the leg line (none from a pose on it within replan_m and
     ON_LINE_DEG), the line itself, and a Dubins path from the line
     (``line_join_r`` · r_p before W_k) into W_k on the arrival course ψ_k;
   - a shorter leg (points closer than the turn circle): one Dubins path from the pose into
     W_k on ψ_k — a loop the vehicle can fly when W_k is inside its turn circle — with
     arcs of (1 + short_margin) · r (nearly all of it is arc: a narrower margin).

   ψ_k minimises the length into W_k plus the length of the next leg's first piece (the
   Dubins path onto the next leg line, or to the next waypoint, that one costed at
   (1 + lookahead_margin) · r_p so that W_k+1 is not left on the turn circle's edge, where
   an arrival a little off needs a loop); the last waypoint is
   reached along its leg. With ``cut_corners`` (ArduPilot's behaviour) a corner between two
   long legs is an arc of r_p tangent to both lines instead: the turn starts d = r_p ·
   tan(|Δc| / 2) before W_k, which counts as reached there ("cut"), missed by
   r_p · (1 / cos(Δc / 2) − 1).
   In wind or current (``estimate_wind``: W and the air speed V_a fitted to the ground
   velocities, gpsnav.guidance.wind; never on a ground rover, NO_DRIFT_TYPES) an arc of
   ground radius ρ on the ground course χ is flyable only if ρ ≥ r_g(χ) = f(χ) · r,
   f = (1 + W/V_a)² downwind: the plan is made again with r_p = (1 + radius_margin) · r ·
   max f over the courses its arcs sweep (at least r, at most (1 + W/V_a)² r) until its
   arcs are flyable; a plan that the first measured wind makes unflyable is replaced from
   where the vehicle is, unless the new one is a loop.
   A leg's first plan (the mission's start) waits, the rudder neutral, until the position
   filter has averaged ``start_fixes`` fixes when the vehicle is on the leg line already.
2. Position. The fix is filtered (first order, velocity-aided: p̂ += v Δt + (Δt / τ) ·
   (p − p̂ − v Δt), τ = ``position_tau_s``) against the GPS noise, and led by ``lead_s``
   (GPS latency + servo lag): p_c = p̂ + v · lead_s.
3. Lateral guidance (Park, Deyst & How 2004; ArduPilot's AP_L1_Control). On the current
   segment (line or arc) of the path: cross-track e (m, + = right of the path), path course
   χ_p and curvature κ_p (1/m, + = right). With the ground speed V and course χ (so a
   crosswind or current is crabbed into automatically), L1 = ζ · T · V / π (m),
   Nu1 = asin(clamp(e / L1, ±sin 45°)) (the capture angle), Nu2 = χ − χ_p, and
   η = −(Nu1 + Nu2) (+ = turn right; the ±180° guard of the paper keeps the turn side when
   |η| > indecision_deg), the commanded curvature is

       κ = 4 ζ² / L1 · sin(clamp(η, ±90°)) + κ̄_p   [1/m],

   κ̄_p the path's mean curvature over the V · Δt (Δt: the fix interval, for which the byte
   is held) ahead of the led point: an arc that ends within a fix is commanded for its part
   of it, not for the whole (which left the vehicle up to 3° over-rotated after each join,
   and a one-step correction the other way). Once the vehicle has settled on a line
   (``settle_s``) it is held instead (``line_hold``): the rudder neutral, the heading
   trimmed by pulses of one step for n fixes, n = |Δψ| · span · r_g / (V Δt), Δψ =
   −atan(e / D) − mean(χ_GPS − χ_p) over ``trim_fixes`` fixes, D the line still ahead: it
   aims at the line's end, |Δψ| less ``trim_under`` standard errors of the mean (so what is
   left is trimmed the same way); a trim that would take the leg over ``leg_reversals``
   rudder reversals (made, this one, the plan's arcs') waits until the drift would miss that
   end by ``trim_reverse_m``. A start on the line (the start hold) and a long line joined
   near it (``join_l1``) are held at once.

4. Byte. κ is normalised by the vehicle's maximum ground curvature on its course χ,
   κ_max = 1 / r_g(χ) (= 1 / r in calm; step 1): x = κ · r_g ∈ (−∞, ∞) → byte offset
   x · limit → duty = 127 − round(x · limit), clamped to 127 ± limit by
   gpsnav.pwm.duty_byte (gain 1 step per step): the same byte and limits as the paper.
   A command under ``dead_band_steps`` is neutral, and one to the other side of the last
   byte off neutral is neutral under ``reverse_steps`` (a hysteresis against noise flips).
   With a steering dead zone of z steps (ArduPilot's RCn_DZ, read from the vehicle: offsets
   within it do not turn it) the offset is sign(x) · (z + |x| · (limit − z)).
5. Reached. A waypoint is reached ("area") when the path's end has been passed and the
   vehicle came inside the reach area (radius R) on the way; if it did not, the path is
   planned again from where the vehicle is (a loop back), at most ``max_misses`` times,
   then it counts as "passed". A waypoint whose area the vehicle is already inside when it
   becomes active (a duplicate) is reached at once.

State (named, as AP_L1 names its own): the active index and its plan (segments, current
segment, swept angle), ``_last_Nu`` (the last η, for the ±180° guard), the filtered
position, and the turn-radius estimate. Pure: numbers in, numbers out.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import pairwise

from gpsnav.guidance.dubins import (
    Segment,
    dubins_length_m,
    dubins_path,
    dubins_path_free_course,
    line_segment,
    path_length_m,
)
from gpsnav.guidance.geodesy import (
    EARTH_RADIUS_M,
    bearing_deg,
    distance_m,
    enu_offset_m,
    wrap180,
    wrap360,
)
from gpsnav.guidance.law import GuidanceParams, Reached, ReachHow, Step, StepStatus
from gpsnav.guidance.mission import Waypoint
from gpsnav.guidance.reach import in_reach_box
from gpsnav.guidance.turn_radius import TurnRadiusEstimate
from gpsnav.guidance.wind import WindEstimate, WindFit
from gpsnav.pwm.duty import NEUTRAL_BYTE, duty_byte
from gpsnav.tunable import check_ranges, tunable

TURN_RADIUS_PRIOR_M: dict[int, float] = {10: 27.0, 1: 61.0, 11: 21.0}
"""Prior turn radius (m) at the ±20 limit by MAV_TYPE (10 rover, 1 fixed wing, 11 boat):
the bundled fake vehicle's (a small car, the paper's rudder-only plane, a survey boat)."""
ROLL_STICK_RADIUS_PRIOR_M = 300.0
"""Prior turn radius (m) of a fixed wing steered on the roll stick (ArduPlane FBWA, FBWB,
CRUISE: the stick commands the bank, ±20 of the byte ≈ 16 % of ROLL_LIMIT_DEG): a 7–10°
bank at 15–22 m/s turns on 190–400 m; measured on ArduPlane SITL 390 m at 22 m/s."""
NO_DRIFT_TYPES = frozenset({10})
"""MAV_TYPEs whose track no wind or current moves (10 ground rover: its tyres hold the road), so
no wind is fitted: SITL's Rover, slowing in its turns, fitted a 0.2 m/s "wind" to the ground
speeds, and the radius estimate restarted from the prior for it (a loop at the next corner)."""
DEFAULT_TURN_RADIUS_M = 27.0
"""Prior (m) until the vehicle's type is known, or for another type: the rover's."""
L1_MAX_PERIOD_S: dict[int, float] = {1: 20.0}
"""Longest default L1 period (s) by MAV_TYPE: a fixed wing's is ArduPlane's NAVL1_PERIOD
default. With no period set, L1 is the turn radius, which for ArduPlane steered on the roll
stick is ~390 m (a 7° bank at the ±20 limit, 22 m/s): a 75 s period, far slower than the
plane answers, that missed SITL corners by 5–15 m and looped back; capped, within 1 m."""
REPLAN_RADIUS_CHANGE = 0.5
"""A plan whose radius is this far (fraction) from the estimate now is planned again: a
first plan made with a prior 6× too small chose an arrival course only that radius flies.
(0.25 also re-planned a 300 m prior's path when the estimate reached 375 m, near the first
corner of the SITL square: a loop there, in 2 runs of 5.)"""

ON_LINE_DEG = 10.0
"""A pose within replan_m of a leg line and this close (deg) to its course joins it by the line
itself (L1), not by a Dubins S-turn. Measured (closed loop, 8 missions × 3 profiles × seeds
1–3): reversals above 2 a leg, summed, rover 35 → 26, plane 19 → 13, boat 69 → 60 (the first
legs: a start on the line), path unchanged; the joins after a corner are further off."""

_COARSE_DEG = 10.0
"""Arrival courses tried first (deg apart) for ψ_k; then _ARRIVAL_GRID_DEG, then 1°."""
_KEEP = 3
"""Coarse courses whose neighbourhoods are searched at _ARRIVAL_GRID_DEG."""
_ARRIVAL_GRID_DEG = 5.0
"""The middle grid (deg) of the search for ψ_k."""
_JOIN_STEP_R = 0.25
"""Join points on the leg line tried (in r_p apart)."""
UNFLYABLE_MARGIN = 0.15
"""A plan whose arcs need a radius this much (-) wider than planned misses its waypoint by
more than the reach radius: it is replaced when the wind is measured, even by a loop."""
_WIND_PLAN_STEPS = 3
"""Plans tried in wind, each as wide as the last one's arcs need, before the widest."""
_SAMPLE_M = 2.0
"""Spacing (m) of the points of a plan kept for plots."""


GROUP = "track law (--law track)"
"""--help section of the track law's flags."""
_IN_CONFIG = "a [track] key in --config"


@dataclass(frozen=True)
class TrackParams:
    """The track law's own knobs, with units, defaults and ranges (the ``[track]`` table);
    reach radius, limit, min speed and the ±180° threshold are the paper's (GuidanceParams)."""

    period_s: float | None = tunable(
        None, help="L1 period T: the tracking loop's natural period", units="s", min=0,
        min_open=True, flag="--l1-period", metavar="S", group=GROUP,
        default_text="the period whose L1 distance is the turn radius",
    )  # fmt: skip
    """L1 period T (s): the tracking loop's natural period (its frequency is 2π / T).
    None = T = π · r / (ζ · V), the period whose L1 distance is the turn radius r."""
    damping: float = tunable(
        0.75, help="L1 damping ratio ζ (ArduPilot NAVL1_DAMPING)", min=0.1, max=2.0,
        flag="--l1-damping", metavar="ZETA", group=GROUP,
    )  # fmt: skip
    """L1 damping ratio ζ (ArduPilot NAVL1_DAMPING's default); 0.6 … 1.0 usual."""
    turn_radius_m: float | None = tunable(
        None, help="prior turn radius at the deflection limit (measured online from it)",
        units="m", min=0, min_open=True, flag="--turn-radius", metavar="M", group=GROUP,
        default_text="by vehicle type: rover 27, plane 61 (300 on the roll stick), boat 21 m",
    )  # fmt: skip
    """Prior turn radius (m) at the deflection limit; None = by vehicle type
    (TURN_RADIUS_PRIOR_M). The law measures it online from the vehicle's own turns."""
    estimate_radius: bool = tunable(
        True, help="measure the turn radius online", flag="--no-estimate-radius", group=GROUP,
    )  # fmt: skip
    """Measure the turn radius online (gpsnav.guidance.turn_radius); False = keep the prior."""
    cut_corners: bool = tunable(
        False, help="start each turn early (ArduPilot's AUTO); the waypoint counts as cut",
        flag="--cut-corners", group=GROUP,
    )  # fmt: skip
    """Start each turn early and roll out on the next leg (the waypoint counts as "cut")."""
    radius_margin: float = tunable(
        0.05, help="arcs are planned this much wider than the turn radius", min=0, max=1,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """Arcs are planned at (1 + margin) · r, so the law keeps authority to correct on them."""
    short_margin: float = tunable(
        0.02, help="the same on a leg too short to hold its line (one Dubins path)", min=0,
        max=1, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """``radius_margin`` of a plan on a leg that holds no line (shorter than ``line_min_r``
    planning radii: one Dubins path into W_k, a loop when W_k is inside the turn circle),
    nearly all arc. Measured ("inside" mission, tests/test_track.py's closed loop, 48
    seeds, with ``lookahead_margin``, and arc ends commanded for their part of a fix): 5 %
    flies 1.04–1.06 × opt; 2 % ≤ 1.02 (rover, plane), 0 loop-backs; 0 % lost the authority
    to correct and looped back (an arc switched a fix late: ~3° no arc at r corrects)."""
    lookahead_margin: float = tunable(
        0.06, help="the next short leg is costed this much wider when choosing ψ_k", min=0,
        max=1, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """In the choice of the arrival course ψ_k, a next leg that holds no line is costed with
    arcs this much (-) wider than the plan's: the cheapest ψ_k puts W_k+1 just on the turn
    circle, and an arrival a little off then needs a loop to it (1.4–1.5 × opt, 5–12 runs in
    48 at a 2 % margin); 6 %: none in 48 (3 % still 1 in 48, rover)."""
    line_min_r: float = tunable(
        6.0, help="legs of at least this many planning radii hold their line", min=0,
        min_open=True, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """Legs of at least this many planning radii hold their leg line; shorter are one Dubins."""
    line_join_r: float = tunable(
        3.0, help="a held line is left at most this many planning radii before W_k", min=0,
        min_open=True, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """A held line is left at most this many planning radii (and half the leg) before W_k."""
    join_slack_r: float = tunable(
        0.05, help="join the line where the path is within this (× r) of the shortest", min=0,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """Join the line at the first point whose path is within this (× r_p) of the shortest."""
    capture_deg: float = tunable(
        45.0, help="largest angle at which the track is approached", units="deg", min=0,
        max=90, min_open=True, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """Largest angle (deg) at which the track is approached from far away (Nu1's clamp)."""
    position_tau_s: float = tunable(
        8.0, help="time constant of the velocity-aided position filter (0 = raw fixes)",
        units="s", min=0, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """Time constant (s) of the velocity-aided position filter; 0 = raw fixes."""
    course_tau_m2ps: float = tunable(
        8.0, help="the GPS course is filtered with τ = this / speed² (its noise is k / speed)",
        units="m²/s", min=0, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """Course filter τ = course_tau_m2ps / V² (s): 2 s for the 2 m/s boat, whose Doppler
    course is noisiest (σ ≈ 1° a fix), 0.13 s for the rover, nothing for the plane; the
    filter predicts with the curvature last commanded, so a steady turn is not lagged.
    (τ ∝ 1 / V lagged the rover enough to miss tight waypoints.) 0 = raw courses."""
    lead_s: float = tunable(
        0.2, help="lead of the position and course: GPS latency plus servo lag", units="s",
        min=0, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """The position is led by this (s): GPS latency plus the servo's lag."""
    max_misses: int = tunable(
        2, help="loops back to a missed waypoint before it counts as passed", min=0,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """Replans of one waypoint before it counts as "passed"."""
    replan_m: float = tunable(
        1.5, help="further than this from the path, plan again from where the vehicle is",
        units="m", min=0, min_open=True, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """Further than this (m) from the path, it is planned again from where the vehicle is."""
    max_replans: int = tunable(
        3, help="such replans per waypoint", min=0, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """Such replans per waypoint (then the path is followed back as it is)."""
    final_s: float = tunable(
        0.0, help="each path into a waypoint ends with this much straight", units="s", min=0,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """Every path into a waypoint ends with this much (s at the current speed) of straight.
    0: measured, a straight costs more (loops on points inside the turn circle) than it helps."""
    dead_band_steps: float = tunable(
        0.5, help="rudder neutral below this |byte offset|", units="steps", min=0,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """|commanded byte offset| below this (byte steps) keeps the rudder neutral: GPS noise
    left after the filter no longer flips the rudder on a straight (0.5 = rounding only)."""

    reverse_steps: float = tunable(
        1.0, help="a command to the rudder's other side moves it from this |byte offset|",
        units="steps", min=0, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """A command to the other side of the last byte off neutral moves the rudder only from
    this |offset| (byte steps) on; below, it stays neutral. Measured (fake vehicle, calm,
    3 seeds): GPS noise left after the filters flipped the rudder on straights; 1.0 halves the
    reversals per leg (rover straight 12 → 6) at the same cross-track, 1.5 costs cross-track."""
    settle_s: float = tunable(
        3.0, help="a line is settled on after this long within settle_xt_m and settle_deg",
        units="s", min=0, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """Time (s) on a line segment within ``settle_xt_m`` and ``settle_deg`` of it, with the
    rudder within 20 % of the limit, before the line is held (``line_hold``): entered with
    at least 2 L1 of the line ahead, held to its end (on a plan that holds its leg line), left
    at twice either threshold. Measured 1–6 s alike."""
    settle_xt_m: float = tunable(
        1.0, help="settled: |cross-track| under this", units="m", min=0, min_open=True,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """|Cross-track| (m) under which the line counts as settled on (restored at twice it)."""
    settle_deg: float = tunable(
        3.0, help="settled: |course − line| under this", units="deg", min=0, min_open=True,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """|Course − line course| (deg) under which the line counts as settled on (restored at
    twice it)."""
    line_hold: bool = tunable(
        True, help="hold a settled line by measured heading trims, not by L1", no_flag=_IN_CONFIG,
    )  # fmt: skip
    """On a line the vehicle has settled on (``settle_s``) the rudder is held neutral and the
    heading trimmed by short one-step pulses (``trim_*``), each from the mean GPS course of
    ``trim_fixes`` fixes, to aim at the line's end: L1 with the byte's dead band let about
    1° of heading error stand (0.6–1.2° of η per half step) and then corrected it as an
    S-turn (two reversals): a through-every-point corner is L-R-L, so a leg has its 2
    reversals by design. A trim over the leg's ``leg_reversals`` is made only when the drift
    would put the vehicle ``trim_reverse_m`` off at the line's end; the arc after the line
    takes up less. Measured (closed loop, 8 missions × 3 profiles, tests/test_track.py's
    model), against the lengthened L1 it replaced: reversals above 2 a leg, summed, seeds
    1–3 rover 19 → 0, plane 1 → 1, boat 56 → 0 (seeds 4–9: 62 → 4, 22 → 2, 120 → 6); worst
    straight-leg cross-track RMS 0.71 / 0.71 / 0.94 → 0.53 / 0.81 / 0.70 m. False = L1 all
    along the line."""
    join_l1: float = tunable(
        4.0, help="a held line this many L1 long is held from where it is joined", min=0,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """A held leg line at least this many (usual) L1 long is held from where its arc ends,
    if within twice ``settle_xt_m`` and ``settle_deg`` (where a held line is left): L1 took
    a join's 1 m, 3° up as an S (turn on, then back). Shorter lines wait ``settle_s``.
    Measured (closed loop, seeds 1–9): boat legs over 2 reversals 11 → 4 at 4 L1 (the boat's
    square lines are 5.7 L1); 8 L1 did not reach them."""
    trim_min_fixes: int = tunable(
        8, help="fixes of GPS course averaged at least before a heading trim", min=2,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """GPS courses (fixes) averaged at least, the rudder neutral, before a trim is judged;
    more until the mean's standard error is ``trim_sem_deg``, at most ``trim_fixes``."""
    trim_sem_deg: float = tunable(
        0.15, help="a trim waits until the mean course is this sure", units="deg", min=0,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """Standard error (deg) of the mean course a trim waits for (up to ``trim_fixes``): the
    rover's and plane's courses (σ 0.13–0.25° a fix) in 8 fixes, the boat's (1°) in 25. A
    fixed 25 left the plane 4 s on a join's 2° error: past replan_m, a Dubins S-turn."""
    trim_fixes: int = tunable(
        25, help="fixes of GPS course averaged at most before a heading trim", min=2,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """At most this many fixes are averaged before a trim: 25 (5 s at 5 Hz) puts the boat's
    (σ ≈ 1° a fix) mean within 0.2°; 10–20 trimmed on noise (boat reversals 4 → 9–10)."""
    trim_under: float = tunable(
        1.0, help="a trim turns this many standard errors short of the heading error",
        min=0, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """A trim turns |Δψ| less this many standard errors of the mean course, so what is left
    is most likely on the same side and its trim the same way (no reversal): 0 overshot
    (boat legs over 2 reversals 2 → 0 at 1; 2 was slower to the line)."""
    trim_min_deg: float = tunable(
        0.2, help="smallest heading trim", units="deg", min=0, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """A heading error (deg) under this, or under ``trim_z`` standard errors of its mean, is
    left alone: one step for one fix turns 0.05–0.17° (boat, rover)."""
    trim_z: float = tunable(
        2.5, help="a trim needs this many standard errors of the mean course", min=0,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """A trim is made when the heading error exceeds this many standard errors of the mean
    course (the courses' own scatter over √n)."""
    trim_pulse_fixes: int = tunable(
        10, help="a trim longer than this many fixes at one step uses more steps", min=1,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """A trim is a pulse of one byte step for as many fixes as its angle needs, more steps
    when that is over this many fixes."""
    trim_wait_fixes: int = tunable(
        3, help="fixes after a trim before the course is averaged again", min=0,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """Fixes after a trim before its courses are averaged again (servo lag, GPS latency)."""
    trim_reverse_m: float = tunable(
        1.5, help="a trim over the leg's reversals waits until the line's end is this far off",
        units="m", min=0, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """A trim that would take the leg over ``leg_reversals`` is made only once the drift would
    leave the vehicle this far (m) off at the line's end: less, the arc after the line takes
    up (a correction on an arc only changes how hard it turns). Measured with the rule "a
    reversal the path does not make" in place of the count: 1.0 m, boat reversals above 2
    a leg 4 → 22; 1.5 m keeps straight-leg cross-track ≤ 0.74 m RMS."""
    leg_reversals: int = tunable(
        2, help="rudder reversals a leg may make before a trim that reverses waits",
        min=0, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """A trim that would take the leg's rudder reversals (made so far, this one, and those
    of the plan's arcs ahead) over this many waits until the drift would leave the vehicle
    ``trim_reverse_m`` off at the line's end (issue 12's goal: ≤ 2 a leg)."""
    trim_end_m: float = tunable(
        1.0, help="the same on a line into the path's end", units="m", min=0,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """``trim_reverse_m`` on a line no arc follows (into the last waypoint): what is left at
    its end is the waypoint's miss. Rover SITL's README mission missed its last by 1.1 m at
    1.5 m, 0.0–0.29 m at 1.0 (3 runs); closed loop, seeds 1–9, boat legs over 2 reversals
    4 at 1.5, 6 at 1.0, 21 at 0.5."""
    trim_aim_l1: float = tunable(
        2.0, help="trims aim at the line's end, at least this many L1 ahead", min=0,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """A trim aims at the line's end, or at this many (usual) L1 ahead when it is nearer,
    so the cross-track noise near the end is not steered."""
    trim_stop_l1: float = tunable(
        0.5, help="no trim within this many L1 of the line's end", min=0, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """No trim within this many (usual) L1 of the line's end: the arc after it is near."""
    start_fixes: int = tunable(
        10, help="a leg's first path is planned once the position filter has this many fixes",
        min=0, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """When a leg starts with no path to go on from (the mission's start, a skipped waypoint)
    and the vehicle is on its line (within 2 · replan_m and capture_deg), it is held neutral
    until the position filter has averaged this many fixes (10 = 2 s at 5 Hz; it speeds up
    meanwhile). Measured (closed loop, 8 missions × 3 profiles × seeds 1–3): reversals above 2
    a leg, summed, rover 57 → 35, plane 26 → 19, boat 70 → 69, path unchanged; held off the
    line too (the U-turn's waypoint behind) it cost 1.02 → 1.04–1.11 × opt. 0 = plan at once."""
    estimate_wind: bool = tunable(
        True, help="measure the wind / current from the GPS and plan and steer with it",
        flag="--no-estimate-wind", group=GROUP,
    )  # fmt: skip
    """Fit the wind (current) to the ground velocities (gpsnav.guidance.wind): arcs are then
    planned at the ground radius the vehicle can fly downwind, (1 + W/V_a)² · r, and the
    byte of a ground curvature is scaled by r_g(χ) / r. False = still air (water)."""
    wind_window_s: float = tunable(
        90.0, help="the wind is fitted to the ground velocities of this long", units="s",
        min=0, min_open=True, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """The wind is fitted to the last this many seconds of ground velocities (s)."""
    wind_min_span_deg: float = tunable(
        60.0, help="a wind fit needs headings spanning this much (a turn)", units="deg",
        min=0, max=360, min_open=True, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """A wind fit is taken once the air headings in the window span this (deg)."""
    wind_max_residual_mps: float = tunable(
        0.15, help="a wind fit's RMS speed residual at most this", units="m/s", min=0,
        min_open=True, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """A fit whose RMS speed residual exceeds this (m/s: a speed change, a gust) is refused,
    and the older half of its window dropped."""
    wind_max_error: float = tunable(
        0.02, help="a wind fit's standard error at most this × air speed", min=0,
        min_open=True, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """A fit whose centre's standard error exceeds this × V_a (too short an arc for the
    GPS velocity noise) is not taken yet (-)."""
    wind_settle_s: float = tunable(
        15.0, help="ground velocities this long after moving off are not fitted", units="s",
        min=0, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """After the vehicle starts moving (or stops being slow) its ground velocities are not
    fitted for this long (s): it is still reaching its air (water) speed (the fake boat's
    τ = 3 s: 5 τ). A turn flown sooner is not seen (the plane's 180° U-turn at the start)."""
    wind_dead_fraction: float = tunable(
        0.03, help="a fitted wind below this × air speed counts as calm", min=0, max=1,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """A fitted wind below this × V_a is taken as calm (the fit's own bias): a calm run plans
    and steers exactly as with ``estimate_wind`` off (-)."""

    def __post_init__(self) -> None:
        check_ranges(self)


@dataclass
class _Hold:
    """A held line's GPS course errors since the last trim (deg) and the trim pulse going on."""

    n: int = 0
    sum_deg: float = 0.0
    sum_sq: float = 0.0
    wait_fixes: int = 0
    """Fixes still to pass before courses are averaged (after a trim)."""
    pulse_fixes: int = 0
    """Fixes of the trim pulse still to come."""
    pulse_steps: float = 0.0
    """The trim pulse's byte offset (steps, + = right)."""

    def add(self, err_deg: float) -> None:
        """One fix's course error (deg)."""
        self.n += 1
        self.sum_deg += err_deg
        self.sum_sq += err_deg * err_deg

    def mean_deg(self) -> float:
        """The mean course error (deg)."""
        return self.sum_deg / self.n

    def sem_deg(self) -> float:
        """The standard error (deg) of the mean: the courses' scatter over √n (n ≥ 2)."""
        mean = self.mean_deg()
        var = max(0.0, self.sum_sq / self.n - mean * mean) * self.n / (self.n - 1)
        return math.sqrt(var / self.n)


@dataclass
class _Plan:
    """The path to the active waypoint in the frame at ``anchor`` (its lat, lon)."""

    anchor: tuple[float, float]
    segments: list[Segment]
    cut_miss_m: float | None = None
    """Set when the path ends where a cut corner's turn begins: the planned miss (m)."""
    holds_line: bool = False
    """The plan holds the leg line (a leg of at least line_min_r planning radii)."""
    joined: int = -1
    """The last segment whose start the line hold judged (``join_l1``)."""
    ground_radius_m: float = 0.0
    """The ground radius (m) its arcs were planned with (r_p; wider in wind)."""
    index: int = 0
    swept_rad: float = 0.0
    over: bool = False
    closest_m: float = math.inf
    """Closest approach (m) to the waypoint so far, between fixes too."""
    last_en: tuple[float, float] | None = None
    """The last filtered position (m) in this frame."""

    progress_m: float = 0.0
    """How far along the current segment (m)."""
    radius_m: float = math.inf
    """The turn-radius estimate (m) when the plan was made."""

    def remaining_m(self) -> float:
        """Length (m) of the path still ahead."""
        ahead = sum(s.length_m for s in self.segments[self.index + 1 :])
        if not self.segments:
            return 0.0
        return ahead + max(0.0, self.segments[self.index].length_m - self.progress_m)

    def end_pose(self) -> tuple[float, float, float] | None:
        """(lat_deg, lon_deg, course_deg) where the path ends, None for an empty path."""
        if not self.segments:
            return None
        e, n = self.segments[-1].end
        lat, lon = TrackLaw._shift(self.anchor[0], self.anchor[1], e, n)
        return lat, lon, wrap360(self.segments[-1].end_course_deg)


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
        self.track = track or TrackParams()
        self.waypoints: tuple[Waypoint, ...] = tuple(waypoints)
        self.index = 0
        self.reached: list[Reached] = []
        self._planned: list[_Plan] = []  # every plan made, for ``plans``
        self.loop_backs = 0
        """Waypoints missed and planned again from where the vehicle was (loops back)."""
        self._leg_start: tuple[float, float] | None = (
            (start.lat_deg, start.lon_deg) if start is not None else None
        )
        self._leg_from_fix = start is None  # the first leg starts at the first fix (unplanned)
        # the first fix's position from the fixes until the first plan (``_estimate_start``):
        self._start_sum = (0.0, 0.0, 0)  # Σ (fix − travel since the first) east, north m; n
        self._start_travel = (0.0, 0.0)  # travel (m east, north) since the first fix
        self._start_fix_s: float | None = None  # time (s) of the last fix in it
        self.origin: tuple[float, float] | None = None
        """Where the first fix was (lat_deg, lon_deg); None before it."""
        self.xtrack_m: float | None = None
        """Cross-track (m, + = right) from the planned path at the last steering fix."""
        self._plan: _Plan | None = None
        self._resume: tuple[float, float, float] | None = None  # next plan starts here
        self._misses = 0
        self._replans = 0
        self._course: tuple[float, float] | None = None  # filtered (time_s, course_deg)
        self._last_r_p: float | None = None  # the planning radius (m) of the last plan
        self._final_m = 0.0  # straight (m) into each waypoint of the plan being made
        self._speed_mps = 0.0  # the last ground speed (m/s)
        self._last_kappa = 0.0  # curvature (1/m, + = right) the last byte commands
        self._settled_s = 0.0  # how long (s) on a line within settle_xt_m and settle_deg
        self._settled = False  # settled on a line: it is held (``_settle``, ``_line_hold``)
        self._fix_s: float | None = None  # time (s) of the last steering fix
        self._hold = _Hold()  # the line hold's mean course and trim pulse (``_line_hold``)
        self._interval_s = 0.2  # the last interval (s) between fixes (5 Hz until measured)
        self._last_side = 0.0  # side of the last byte off neutral: +1 right, −1 left, 0 none
        self._leg_index = 0  # the leg (active index) _leg_reversals counts on
        self._leg_reversals = 0  # rudder reversals made on it
        self._last_Nu = 0.0  # noqa: N815 - AP_L1's name for the last η (rad), the ±180° guard
        self._pos: tuple[float, float, float, float, float] | None = None
        # filtered fix: (time_s, lat_deg, lon_deg, course_deg, speed_mps)
        self._pos_n = 0  # fixes in the filtered position since it (re)started
        self._dead_zone_steps = 0.0  # steering offsets (byte steps) that do not turn it
        self._radius = self._estimator(self.track.turn_radius_m or DEFAULT_TURN_RADIUS_M)
        self._max_period_s: float | None = None  # L1_MAX_PERIOD_S of the vehicle's type
        self._told = False  # the prior radius is the vehicle's own (set_vehicle_radius)
        t = self.track
        self._drifts = True  # wind or current can move the track (not NO_DRIFT_TYPES)
        self._wind_known = False  # a wind has been measured (the radius estimate restarted)
        self._wind = WindEstimate(
            window_s=t.wind_window_s, min_span_deg=t.wind_min_span_deg,
            max_residual_mps=t.wind_max_residual_mps, max_error=t.wind_max_error,
            dead_fraction=t.wind_dead_fraction, settle_s=t.wind_settle_s,
        )  # fmt: skip

    # --- the interface the navigator uses (as GuidanceLaw's) -------------------------------

    @property
    def plans(self) -> list[list[tuple[float, float]]]:
        """Every path planned, as (lat_deg, lon_deg) points every ~2 m (for plots; sampled
        when asked, not while planning: it was a quarter of a plan's time)."""
        return [self._sampled(plan) for plan in self._planned]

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
    def radius_estimate(self) -> TurnRadiusEstimate:
        """The online estimate (samples, turning measured)."""
        return self._radius

    @property
    def turn_radius_m(self) -> float:
        """The turn radius (m) at the deflection limit the law uses now (prior or measured)."""
        return self._radius.radius_m

    @property
    def wind(self) -> WindFit:
        """The wind (current) the law plans and steers with now (gpsnav.guidance.wind)."""
        return self._wind.fit

    def flyable_radius_m(self) -> float:
        """The smallest ground radius (m) the vehicle can fly on every course: r in calm,
        (1 + W/V_a)² · r in wind (the downwind ground radius, gpsnav.guidance.wind)."""
        return self.turn_radius_m * self.wind.max_radius_factor()

    def set_vehicle_type(self, mav_type: int, stick: str | None = None) -> None:
        """The vehicle's MAV_TYPE (and a plane's ``stick``, "roll" or "rudder") is known: its
        prior radius, unless one was configured."""
        if self.track.turn_radius_m is None and self._radius.samples == 0 and not self._told:
            prior = TURN_RADIUS_PRIOR_M.get(mav_type, self.turn_radius_m)
            if mav_type == 1 and stick == "roll":
                prior = ROLL_STICK_RADIUS_PRIOR_M
            self._radius = self._estimator(prior)
        self._max_period_s = L1_MAX_PERIOD_S.get(mav_type)
        self._drifts = mav_type not in NO_DRIFT_TYPES

    def set_vehicle_radius(self, radius_m: float) -> None:
        """A prior turn radius (m) at the deflection limit from the vehicle's own parameters
        (ArduPilot Rover's TURN_RADIUS, scaled: gpsnav.guidance.turn_radius.radius_at_limit_m),
        unless one was configured or a turn was measured. A plan made with the type's prior is
        made again (unless that is a loop)."""
        if self.track.turn_radius_m is not None or self._radius.samples > 0:
            return
        self._radius = self._estimator(radius_m)
        self._told = True
        self._last_r_p = None  # not the type prior's radius again (_make_plan)
        if self._plan is not None:
            self._plan.radius_m = math.inf  # _radius_moved: planned again at the next fix

    def set_dead_zone(self, steps: float) -> None:
        """The steering's dead zone (byte steps either side of 127; ArduPilot's RCn_DZ, 30 µs
        = 7.6 steps on SITL's Rover): offsets inside it do not turn the vehicle, so a
        command starts at its edge (step 4) and the radius is measured beyond it."""
        zone = max(0.0, min(steps, self.params.limit - 1.0))
        if zone != self._dead_zone_steps:  # the samples so far were taken on the old model
            self._dead_zone_steps = zone
            self._radius = self._estimator(self._radius.prior_m)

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
            self._estimate_start(lat_deg, lon_deg, course_deg, speed_mps, time_s)
        wind_changed = (
            t.estimate_wind and self._drifts and self._wind.update(time_s, course_deg, speed_mps)
        )
        if wind_changed and not self._wind_known and self.wind.fraction > 0.0:
            # the radius learnt so far is the ground track's: learn the air radius from now,
            # from what was learnt (the configured prior can be 3× off: 27 m on an 8 m rover)
            self._wind_known = True
            self._radius = self._estimator(self._radius.radius_m)
        lat, lon = self._filter(lat_deg, lon_deg, course_deg, speed_mps, time_s)
        steerable = course_deg is not None and speed_mps >= p.min_speed_mps
        self._speed_mps = speed_mps
        raw_deg, course_deg = course_deg, self._filter_course(course_deg, speed_mps, time_s)
        lead = lat, lon
        lead_deg = course_deg
        if course_deg is not None:  # on the arc the last byte commands, lead_s ahead
            turn_deg = math.degrees(self._last_kappa * speed_mps * t.lead_s)
            lead = self._offset(lat, lon, course_deg + 0.5 * turn_deg, speed_mps * t.lead_s)
            lead_deg = course_deg + turn_deg
        followed = self._follow(*lead) if self._plan is not None and steerable else None
        reached = self._advance(lat, lon, time_s, lead)
        if self.done:
            self._last_kappa = 0.0
            self._radius_update(time_s, raw_deg, speed_mps, None)
            return Step("done", None, None, None, None, 0.0, NEUTRAL_BYTE, reached)
        wp = self.waypoints[self.index]
        target = bearing_deg(lat, lon, wp.lat_deg, wp.lon_deg, p.bearing)
        dist = distance_m(lat, lon, wp.lat_deg, wp.lon_deg)
        if lead_deg is None or not steerable:
            self._last_kappa = 0.0
            self._radius_update(time_s, raw_deg, speed_mps, None)
            status: StepStatus = "no-course" if course_deg is None else "slow"
            return Step(status, self.index, target, dist, None, 0.0, NEUTRAL_BYTE, reached)
        if self._start_hold(lat, lon, lead_deg):  # on the line already: no plan from a noisy fix
            self._settled_s = t.settle_s  # ... and it is held from the first plan (line_hold)
            self._last_kappa = 0.0
            self._radius_update(time_s, raw_deg, speed_mps, NEUTRAL_BYTE)
            error = wrap180(target - lead_deg)
            return Step("dead-band", self.index, target, dist, error, 0.0, NEUTRAL_BYTE, reached)
        if self._plan is not None and self._radius_moved():  # again, with the radius of now
            old = self._plan
            new = self._make_plan(*lead, lead_deg)
            # a smaller radius leaves the old path flyable: keep it rather than take a loop
            # (half a circle longer) it is not: Rover SITL's first corner, planned from a 27 m
            # prior for 8.1 m, was re-planned mid-turn into a full circle in 1 run of 4
            longer_m = path_length_m(new.segments) - old.remaining_m()
            loop = longer_m > math.pi * self.turn_radius_m
            if self.turn_radius_m < old.radius_m and loop:
                old.radius_m = self.turn_radius_m  # moved on from here
            else:
                new.closest_m = old.closest_m
                self._plan = new
                followed = self._follow(*lead)
        if self._plan is None or followed is None:
            if self._plan is None:
                resume, self._resume = self._resume, None
                if self._leg_from_fix and resume is None:
                    # the first leg starts at the first fix as the fixes so far place it, not
                    # at that raw fix (1.5 m σ): on the link a first fix 3 m off put the whole
                    # first leg's line 3 m off the true one (seed 3: 1.7 m RMS on it)
                    self._leg_start = self._start_estimate()
                self._leg_from_fix = False
                pose = resume or (*lead, lead_deg)
                self._plan = self._make_plan(*pose)
                self._approach(self._plan, lat, lon, wp, lead)
            followed = self._follow(*lead)
        ahead = self._plan.segments[self._plan.index :]
        if (
            wind_changed
            and not self._plan.over
            and self._needed_radius_m(ahead) > self._plan.ground_radius_m
        ):
            # unflyable in this wind: a new plan, unless that is a loop the old one is not and
            # the old one's arcs are nearly flyable (within UNFLYABLE_MARGIN)
            new = self._make_plan(*lead, lead_deg)
            sure_miss = (
                self._needed_radius_m(ahead) > (1.0 + UNFLYABLE_MARGIN) * self._plan.ground_radius_m
            )
            no_loop = (
                path_length_m(new.segments) <= self._plan.remaining_m() + 0.5 * self.turn_radius_m
            )
            if sure_miss or no_loop:
                new.closest_m = self._plan.closest_m
                self._plan = new
                followed = self._follow(*lead)
        xt_m, path_deg, kappa_path = followed
        if abs(xt_m) > t.replan_m and self._replans < t.max_replans and not self._plan.over:
            # off the path: a new one from here, unless that is a loop the old one is not
            self._replans += 1
            old = self._plan
            new = self._make_plan(*lead, lead_deg)
            if path_length_m(new.segments) <= old.remaining_m() + 0.5 * self.turn_radius_m:
                new.closest_m = old.closest_m
                self._plan = new
                xt_m, path_deg, kappa_path = self._follow(*lead)
        self.xtrack_m = xt_m
        hold_s = self._hold_s(time_s)
        kappa_path = self._mean_curvature(kappa_path, speed_mps * hold_s)
        self._settle(xt_m, lead_deg, path_deg, hold_s)
        eta = self._l1_angle(xt_m, lead_deg, path_deg, speed_mps)
        kappa = self._l1_gain(speed_mps) * math.sin(max(-0.5 * math.pi, min(0.5 * math.pi, eta)))
        r_g = self.turn_radius_m * self.wind.radius_factor(lead_deg)  # ground radius at the limit
        x = (kappa + kappa_path) * r_g
        zone = self._dead_zone_steps
        span = p.limit - zone  # the offsets beyond the dead zone, up to the limit
        steps = max(-1e3, min(1e3, x * span))
        held = self._line_hold(xt_m, raw_deg, path_deg, speed_mps, hold_s, span * r_g)
        if held is not None:
            steps = held
        # to move the rudder to the other side takes reverse_steps; to its side, rounding
        band = t.reverse_steps if steps * self._last_side < 0.0 else t.dead_band_steps
        duty = NEUTRAL_BYTE
        if abs(steps) >= band:
            duty = duty_byte(steps + math.copysign(zone, steps), 1.0, p.limit)
        if duty != NEUTRAL_BYTE:
            side = 1.0 if duty < NEUTRAL_BYTE else -1.0
            if self._leg_index != self.index:
                self._leg_index, self._leg_reversals = self.index, 0
            self._leg_reversals += self._last_side * side < 0.0
            self._last_side = side
        offset = NEUTRAL_BYTE - duty
        turning = math.copysign(max(0.0, abs(offset) - zone), offset)
        self._last_kappa = turning / (span * r_g)
        self._radius_update(time_s, raw_deg, speed_mps, duty)
        eta_deg = math.degrees(eta)
        status = "steer" if duty != NEUTRAL_BYTE else "dead-band"
        return Step(status, self.index, target, dist, wrap180(eta_deg), eta_deg, duty, reached)

    def _settle(self, xt_m: float, course_deg: float, path_deg: float, hold_s: float) -> None:
        """Whether the vehicle has settled on a line (``settle_s``), for ``_line_hold``: on a
        line segment with at least 2 (usual) L1 of it ahead, the rudder within 20 % of the limit
        (a trim's pulse aside); once held, to the line's end; a long one from its join."""
        t, plan = self.track, self._plan
        on_line = False
        err_deg = abs(wrap180(course_deg - path_deg))
        trimming = t.line_hold and self._settled  # a trim pulse's byte keeps it settled
        steady = trimming or abs(self._last_kappa) * self.turn_radius_m < 0.2
        if plan is not None and plan.segments and steady:
            seg = plan.segments[plan.index]
            ahead_m = seg.length_m - plan.progress_m if not plan.over else math.inf
            near_m = 2.0 * self._l1_dist_m(self._speed_mps)
            stay = t.line_hold and (self._settled or plan.holds_line)
            on_line = seg.turn == 0 and (ahead_m > near_m or stay)
            if on_line and plan.joined != plan.index and plan.holds_line and t.line_hold:
                plan.joined = plan.index  # onto a line: held at once if long, and near it
                long_m = t.join_l1 * self._l1_dist_m(self._speed_mps)
                after_arc = plan.index > 0 and plan.segments[plan.index - 1].turn != 0
                near = abs(xt_m) < 2.0 * t.settle_xt_m and err_deg < 2.0 * t.settle_deg
                if seg.length_m >= long_m and after_arc and near:
                    self._settled_s = t.settle_s
        if on_line and abs(xt_m) < t.settle_xt_m and err_deg < t.settle_deg:
            self._settled_s += hold_s
        elif not on_line or abs(xt_m) > 2.0 * t.settle_xt_m or err_deg > 2.0 * t.settle_deg:
            self._settled_s = 0.0
        self._settled = self._settled_s >= t.settle_s

    def _line_hold(
        self,
        xt_m: float,
        raw_deg: float | None,
        path_deg: float,
        speed_mps: float,
        hold_s: float,
        m_per_step: float,
    ) -> float | None:
        """The byte offset (steps, + = right) holding a settled line (``line_hold``), None off
        one: neutral while the mean GPS course aims near enough at the line's end, else a
        trim pulse of one step (or more) for as many fixes as the angle needs. ``m_per_step``:
        the path length (m) over which one step turns one radian (span · r_g)."""
        t, h, plan = self.track, self._hold, self._plan
        if not t.line_hold or not self._settled or raw_deg is None or plan is None:
            if h.n or h.wait_fixes or h.pulse_fixes:  # (not a new one every fix off a line)
                self._hold = _Hold()
            return None
        if h.pulse_fixes > 0:
            h.pulse_fixes -= 1
            return h.pulse_steps
        if h.wait_fixes > 0:
            h.wait_fixes -= 1
            return 0.0
        h.add(wrap180(raw_deg - path_deg))
        seg = plan.segments[plan.index]
        ahead_m = seg.length_m - plan.progress_m
        l1_m = self._l1_dist_m(speed_mps)
        if h.n < t.trim_min_fixes or ahead_m < t.trim_stop_l1 * l1_m:
            return 0.0
        mean_deg, sem_deg = h.mean_deg(), h.sem_deg()
        aim_deg = -math.degrees(math.atan2(xt_m, max(ahead_m, t.trim_aim_l1 * l1_m)))
        delta_deg = aim_deg - mean_deg  # the heading change (deg, + = right) the trim makes
        if h.n < t.trim_fixes and sem_deg > t.trim_sem_deg:
            return 0.0
        if abs(delta_deg) < max(t.trim_min_deg, t.trim_z * sem_deg):
            return 0.0
        side = math.copysign(1.0, delta_deg)
        if self._reversals_after(side) > t.leg_reversals:  # over the leg's budget: wait
            end_m = xt_m + ahead_m * math.sin(math.radians(mean_deg))
            # (into the path's end no arc takes up what is left: it is the miss)
            arc_next = plan.index + 1 < len(plan.segments)
            if abs(end_m) < (t.trim_reverse_m if arc_next else t.trim_end_m):
                return 0.0
        # one step for one fix turns V Δt / m_per_step rad
        turn_deg = abs(delta_deg) - t.trim_under * sem_deg
        step_fixes = math.radians(max(0.0, turn_deg)) * m_per_step / (speed_mps * hold_s)
        steps = max(1, math.ceil(step_fixes / t.trim_pulse_fixes))
        fixes = round(step_fixes / steps)
        if fixes == 0:
            return 0.0
        self._hold = _Hold(
            wait_fixes=t.trim_wait_fixes, pulse_fixes=fixes - 1, pulse_steps=side * steps
        )
        return side * steps

    def _reversals_after(self, side: float) -> int:
        """The rudder reversals this leg makes in all if the rudder goes to ``side`` now and
        then follows the plan's arcs: made so far, this one, and the arcs' own."""
        plan = self._plan
        assert plan is not None
        made = self._leg_reversals if self._leg_index == self.index else 0
        sides = [side, *(float(g.turn) for g in plan.segments[plan.index + 1 :] if g.turn)]
        count = made + (self._last_side * side < 0.0)
        return count + sum(a != b for a, b in pairwise(sides))

    def _hold_s(self, time_s: float) -> float:
        """How long (s) this fix's byte will be held: the last interval between fixes."""
        last, self._fix_s = self._fix_s, time_s
        if last is not None and 0.0 < time_s - last <= 1.0:
            self._interval_s = time_s - last
        return self._interval_s

    def _mean_curvature(self, kappa_now: float, ahead_m: float) -> float:
        """The path's mean curvature (1/m) over the next ``ahead_m`` from the led point: the
        byte is held that long, so an arc that ends (or begins) within it is commanded only
        for its part of it; beyond the plan's end its last curvature goes on."""
        plan = self._plan
        if plan is None or plan.over or ahead_m <= 0.0 or not plan.segments:
            return kappa_now
        total, left, start = 0.0, ahead_m, plan.progress_m
        for seg in plan.segments[plan.index :]:
            kappa = seg.turn / seg.radius_m if seg.turn else 0.0
            run = min(left, max(0.0, seg.length_m - start))
            total += kappa * run
            left -= run
            start = 0.0
            if left <= 0.0:
                break
        if left > 0.0:
            total += kappa * left
        return total / ahead_m

    def _start_hold(self, lat: float, lon: float, course_deg: float) -> bool:
        """Hold neutral before a leg's first plan (not a resumed one) until the position filter
        has averaged ``start_fixes`` fixes, if the vehicle is on the leg line already (within
        2 · replan_m and capture_deg of it): a plan from a fix or two is a full-lock S-turn
        onto a line that is only the GPS noise away."""
        t = self.track
        if self._plan is not None or self._resume is not None or self._pos_n >= t.start_fixes:
            return False
        assert self._leg_start is not None
        wp = self.waypoints[self.index]
        leg_start = self._start_estimate() if self._leg_from_fix else self._leg_start
        start = enu_offset_m(wp.lat_deg, wp.lon_deg, *leg_start)
        if math.hypot(*start) < 2.0 * t.replan_m:
            return False
        here = enu_offset_m(wp.lat_deg, wp.lon_deg, lat, lon)
        line_deg = _course(start, (0.0, 0.0))
        ue, un = _u(line_deg)
        xt_m = (here[0] - start[0]) * un - (here[1] - start[1]) * ue
        on_line = abs(xt_m) < 2.0 * t.replan_m
        return on_line and abs(wrap180(course_deg - line_deg)) < t.capture_deg

    def _estimate_start(
        self, lat: float, lon: float, course_deg: float | None, speed_mps: float, time_s: float
    ) -> None:
        """One fix (deg, deg, deg or None, m/s, s) for the estimate of the first fix's position:
        this fix less the travel since the first, dead-reckoned on the GPS velocities (a slow
        fix's as standing; in wind the drift is in them)."""
        assert self._leg_start is not None
        te, tn = self._start_travel
        last, self._start_fix_s = self._start_fix_s, time_s
        if last is not None and course_deg is not None and 0.0 < time_s - last <= 1.0:
            ue, un = _u(course_deg)
            ds = speed_mps * (time_s - last)
            te, tn = te + ds * ue, tn + ds * un
            self._start_travel = (te, tn)
        e, n = enu_offset_m(*self._leg_start, lat, lon)
        se, sn, count = self._start_sum
        self._start_sum = (se + e - te, sn + n - tn, count + 1)

    def _start_estimate(self) -> tuple[float, float]:
        """The first fix's position (deg) as the mean of the fixes so far places it."""
        assert self._leg_start is not None
        se, sn, count = self._start_sum
        if count == 0:
            return self._leg_start
        return self._shift(*self._leg_start, se / count, sn / count)

    def _radius_moved(self) -> bool:
        """The estimate has moved more than REPLAN_RADIUS_CHANGE from the plan's."""
        plan = self._plan
        if plan is None or plan.over:
            return False
        return abs(self.turn_radius_m / plan.radius_m - 1.0) > REPLAN_RADIUS_CHANGE

    # --- L1 --------------------------------------------------------------------------------

    def _l1_dist_m(self, speed_mps: float) -> float:
        """L1 = ζ T V / π (m); with no period set, the turn radius, at most the L1 distance
        of the vehicle type's longest period (L1_MAX_PERIOD_S)."""
        t = self.track
        if t.period_s is None:
            if self._max_period_s is None:
                return self.turn_radius_m
            cap_m = t.damping * self._max_period_s * speed_mps / math.pi
            return max(1.0, min(self.turn_radius_m, cap_m))
        return max(1.0, t.damping * t.period_s * speed_mps / math.pi)

    def _l1_gain(self, speed_mps: float) -> float:
        """4 ζ² / L1 (1/m): the curvature commanded per unit sin(η)."""
        return 4.0 * self.track.damping**2 / self._l1_dist_m(speed_mps)

    def _l1_angle(self, xt_m: float, course_deg: float, path_deg: float, speed_mps: float) -> float:
        """η (rad, + = turn right) from the cross-track and the course error, guarded."""
        s1 = max(-1.0, min(1.0, xt_m / self._l1_dist_m(speed_mps)))
        cap = math.sin(math.radians(self.track.capture_deg))
        nu1 = math.asin(max(-cap, min(cap, s1)))
        nu2 = math.radians(wrap180(course_deg - path_deg))
        eta = math.radians(wrap180(-math.degrees(nu1 + nu2)))
        eta = self._prevent_indecision(eta)
        self._last_Nu = eta
        return eta

    def _prevent_indecision(self, eta: float) -> float:
        """The paper's ±180° guard (AP_L1's _prevent_indecision): with the path almost
        behind, a flip of the turn side is refused; the angle then reads > 180° that way."""
        limit = math.radians(self.params.indecision_deg)
        if abs(eta) > limit and eta * self._last_Nu < 0.0:
            return eta + 2.0 * math.pi if eta < 0.0 else eta - 2.0 * math.pi
        return eta

    # --- position --------------------------------------------------------------------------

    def _filter(
        self, lat: float, lon: float, course_deg: float | None, speed_mps: float, time_s: float
    ) -> tuple[float, float]:
        """Velocity-aided first-order filter of the fix (see module doc, 2)."""
        tau = self.track.position_tau_s
        last = self._pos
        self._pos = None if course_deg is None else (time_s, lat, lon, course_deg, speed_mps)
        dt = math.inf if last is None else time_s - last[0]
        if last is None or tau <= 0.0 or course_deg is None or not 0.0 < dt <= 1.0:
            self._pos_n = 1
            return lat, lon
        # predicted with the mean of the two velocities (a turn's chord, not its tangent)
        mean_deg = last[3] + 0.5 * wrap180(course_deg - last[3])
        ds = 0.5 * (speed_mps + last[4]) * dt
        pred_lat, pred_lon = self._offset(last[1], last[2], mean_deg, ds)
        de, dn = enu_offset_m(pred_lat, pred_lon, lat, lon)
        # a growing mean until n fixes span τ: from a start the estimate is the mean of the
        # fixes so far, not the first fix's error decaying with τ (seed 3's plane chased a
        # 2-3 m first fix for 8 s: straight-leg RMS 1.6 m on its first leg, 0.5 m on others)
        self._pos_n += 1
        a = min(1.0, max(dt / tau, 1.0 / self._pos_n))
        flat, flon = self._shift(pred_lat, pred_lon, a * de, a * dn)
        self._pos = (time_s, flat, flon, course_deg, speed_mps)
        return flat, flon

    def _filter_course(
        self, course_deg: float | None, speed_mps: float, time_s: float
    ) -> float | None:
        """First-order filter of the course, τ = course_tau_m2ps / V², predicted on the arc
        the last byte commands (see ``course_tau_m2ps``)."""
        last = self._course
        self._course = None if course_deg is None else (time_s, course_deg)
        c = self.track.course_tau_m2ps
        if course_deg is None or last is None or c <= 0.0 or speed_mps <= 0.0:
            return course_deg
        dt = time_s - last[0]
        if not 0.0 < dt <= 1.0:
            return course_deg
        pred = last[1] + math.degrees(self._last_kappa * speed_mps * dt)
        a = min(1.0, dt * speed_mps * speed_mps / c)
        out = wrap360(pred + a * wrap180(course_deg - pred))
        self._course = (time_s, out)
        return out

    @staticmethod
    def _shift(lat: float, lon: float, de_m: float, dn_m: float) -> tuple[float, float]:
        """The point (deg) de_m east and dn_m north: the inverse of ``enu_offset_m``."""
        new_lat = lat + math.degrees(dn_m / EARTH_RADIUS_M)
        new_lon = lon + math.degrees(de_m / (EARTH_RADIUS_M * math.cos(math.radians(lat))))
        return new_lat, wrap180(new_lon)

    @classmethod
    def _offset(
        cls, lat: float, lon: float, course_deg: float, dist_m: float
    ) -> tuple[float, float]:
        """The point (deg) dist_m along course_deg (flat, over a few metres)."""
        c = math.radians(course_deg)
        return cls._shift(lat, lon, dist_m * math.sin(c), dist_m * math.cos(c))

    # --- turn radius ---------------------------------------------------------------------------

    def _estimator(self, prior_m: float) -> TurnRadiusEstimate:
        return TurnRadiusEstimate(prior_m, self.params.limit, dead_zone_steps=self._dead_zone_steps)

    def _radius_update(
        self, time_s: float, course_deg: float | None, speed_mps: float, duty: int | None
    ) -> None:
        """One sample for the estimate, on the raw GPS course: the filtered one predicts with
        the commanded curvature (the estimate itself) and lags at a turn's start, so short
        turns read wide (the boat's estimate ended 2.7 % high on the square, 0.6 % raw).
        In wind it gets the air (water) heading and speed (u − w), so it learns the air radius."""
        if self.track.estimate_radius:
            if course_deg is not None and self.wind.fraction > 0.0:
                course_deg, speed_mps = self.wind.air(course_deg, speed_mps)
            self._radius.update(time_s, course_deg, speed_mps, duty)

    # --- reaching --------------------------------------------------------------------------

    def _inside(self, lat: float, lon: float, wp: Waypoint) -> bool:
        p = self.params
        if p.reach_area == "box":
            return in_reach_box(lat, lon, wp.lat_deg, wp.lon_deg, p.reach_radius_m)
        return distance_m(lat, lon, wp.lat_deg, wp.lon_deg) < p.reach_radius_m

    def _approach(
        self, plan: _Plan, lat: float, lon: float, wp: Waypoint, lead: tuple[float, float]
    ) -> bool:
        """Track the closest approach to the waypoint (the plan's origin), between fixes too
        (a plane at 15 m/s moves 3 m a fix) and on to the led point (the path's end is
        judged there); True once it came inside the reach area."""
        en = enu_offset_m(plan.anchor[0], plan.anchor[1], lat, lon)
        ahead = enu_offset_m(plan.anchor[0], plan.anchor[1], *lead)
        if self.params.reach_area == "box":
            if self._inside(lat, lon, wp) or self._inside(*lead, wp):
                plan.closest_m = 0.0
        else:
            a = plan.last_en or en
            near = min(_dist_to_chord_m(a, en), _dist_to_chord_m(en, ahead))
            plan.closest_m = min(plan.closest_m, near)
        plan.last_en = en
        return plan.closest_m < self.params.reach_radius_m

    def _advance(
        self, lat: float, lon: float, time_s: float, lead: tuple[float, float]
    ) -> tuple[Reached, ...]:
        """Mark every waypoint this fix reaches (see module doc, 5)."""
        out: tuple[Reached, ...] = ()
        while not self.done:
            wp = self.waypoints[self.index]
            plan = self._plan
            how: ReachHow
            miss: float | None = None
            if plan is None:
                if not self._inside(lat, lon, wp):
                    break
                how = "area"  # inside at activation: a duplicate, or the start
            elif not plan.over:
                self._approach(plan, lat, lon, wp, lead)
                break
            elif plan.cut_miss_m is not None:
                how, miss = "cut", plan.cut_miss_m
            elif self._approach(plan, lat, lon, wp, lead):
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

    # --- following the plan ----------------------------------------------------------------

    def _follow(self, lat: float, lon: float) -> tuple[float, float, float]:
        """Project onto the plan: (cross-track m + = right, path course deg, curvature 1/m).

        Moves to the next segment once past the end of this one; past the end of the last,
        the plan is over (its line, or its arc's tangent line, still steers)."""
        plan = self._plan
        assert plan is not None
        e, n = enu_offset_m(plan.anchor[0], plan.anchor[1], lat, lon)
        if not plan.segments:
            plan.over = True
            return 0.0, 0.0, 0.0
        while True:
            seg = plan.segments[plan.index]
            xt, course, kappa, progress = self._project(seg, plan, e, n)
            plan.progress_m = progress
            if progress < seg.length_m:
                return xt, course, kappa
            if plan.index + 1 < len(plan.segments):
                plan.index += 1
                plan.swept_rad = 0.0
                continue
            plan.over = True
            if seg.turn != 0:  # past the end of an arc: its tangent line steers
                end = seg.end
                return self._project(line_segment(end, seg.end_course_deg, 0.0), plan, e, n)[:3]
            return xt, course, kappa

    @staticmethod
    def _project(
        seg: Segment, plan: _Plan, e: float, n: float
    ) -> tuple[float, float, float, float]:
        """(cross-track m, course deg, curvature 1/m, progress m) of (e, n) on a segment."""
        if seg.turn == 0:
            c = math.radians(seg.course_deg)
            de, dn = e - seg.start_e, n - seg.start_n
            along = de * math.sin(c) + dn * math.cos(c)
            xt = de * math.cos(c) - dn * math.sin(c)  # · u(ψ + 90°): + = right
            return xt, seg.course_deg, 0.0, along
        ve, vn = e - seg.centre_e, n - seg.centre_n
        dist = math.hypot(ve, vn)
        course = math.degrees(math.atan2(ve, vn)) + 90.0 * seg.turn
        raw_deg = seg.turn * (course - seg.course_deg) - math.degrees(plan.swept_rad)
        plan.swept_rad += math.radians(wrap180(raw_deg))
        xt = seg.turn * (seg.radius_m - dist)
        return xt, course, seg.turn / seg.radius_m, plan.swept_rad * seg.radius_m

    # --- planning --------------------------------------------------------------------------

    def _make_plan(self, lat: float, lon: float, course_deg: float) -> _Plan:
        """The path from this pose to the active waypoint (see module doc, 1), at the planning
        radius of now and, if it is still flyable, at the one the last plan used (its arrival
        course was chosen for that radius): the shorter. A measured radius a few % off the
        last one can otherwise turn a tight path it chose into a loop."""
        t = self.track
        line_scale = 1.0  # hold the line as at radius_margin, whichever margin the arcs get
        m = 1.0 + t.radius_margin
        if self._leg_m() < t.line_min_r * m * self.turn_radius_m:
            line_scale = m / (1.0 + t.short_margin)
            m = 1.0 + t.short_margin
        r_p = m * self.turn_radius_m
        plan = self._plan_at(lat, lon, course_deg, r_p, line_scale)
        for _ in range(_WIND_PLAN_STEPS):  # in wind: as wide as its arcs need (module doc, 1)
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
        if last is not None and last != r_p and last >= self.turn_radius_m:
            other = self._plan_at(lat, lon, course_deg, last, line_scale * r_p / last)
            shorter = path_length_m(other.segments) < path_length_m(plan.segments)
            if shorter and self._needed_radius_m(other.segments) <= last:
                plan, r_p = other, last
        self._last_r_p = plan.ground_radius_m = r_p
        plan.radius_m = self.turn_radius_m
        self._planned.append(plan)
        return plan

    def _leg_m(self) -> float:
        """Length (m) of the active leg: from its start to W_k."""
        assert self._leg_start is not None
        wp = self.waypoints[self.index]
        return distance_m(*self._leg_start, wp.lat_deg, wp.lon_deg)

    def _needed_radius_m(self, segments: Sequence[Segment]) -> float:
        """The radius (m) arcs like these can be flown at: r times the largest f(χ) over the
        courses they sweep (gpsnav.guidance.wind), at least r. r itself in calm."""
        w = self.wind
        f = max(
            (w.arc_factor(s.course_deg, s.turn * math.degrees(s.length_m / s.radius_m))
             for s in segments if s.turn != 0),
            default=1.0,
        )  # fmt: skip
        return self.turn_radius_m * max(1.0, f)

    def _plan_at(
        self, lat: float, lon: float, course_deg: float, r_p: float, line_scale: float = 1.0
    ) -> _Plan:
        """The path from this pose to the active waypoint with arcs of r_p (m); which legs
        hold their line is decided at line_scale · r_p (the radius_margin's radius)."""
        t = self.track
        self._final_m = t.final_s * max(self._speed_mps, self.params.min_speed_mps)
        k = self.index
        wp = self.waypoints[k]
        anchor = (wp.lat_deg, wp.lon_deg)

        def en(point: tuple[float, float]) -> tuple[float, float]:
            return enu_offset_m(anchor[0], anchor[1], point[0], point[1])

        p0 = en((lat, lon))
        assert self._leg_start is not None
        prev = en(self._leg_start)
        leg_m = math.hypot(prev[0], prev[1])
        c_k = _course(prev, (0.0, 0.0)) if leg_m > 0.0 else course_deg
        line_r_p = line_scale * r_p
        hold = leg_m >= t.line_min_r * line_r_p
        a_k = min(t.line_join_r * r_p, leg_m / 2.0)
        nxt = None
        if k + 1 < len(self.waypoints):
            nxt = en((self.waypoints[k + 1].lat_deg, self.waypoints[k + 1].lon_deg))
        cut_miss: float | None = None
        leave_m = 0.0  # distance before W_k where the held line ends
        psi: float | None = None
        if nxt is not None:
            next_m = math.hypot(*nxt)
            c_next = _course((0.0, 0.0), nxt) if next_m > 0.0 else c_k
            hold_next = next_m >= t.line_min_r * line_r_p
            turn = wrap180(c_next - c_k)
            d_cut = r_p * math.tan(math.radians(abs(turn)) / 2.0) if abs(turn) < 179.0 else math.inf
            fits = d_cut <= min(leg_m - a_k, next_m / 2.0)
            if t.cut_corners and hold and hold_next and fits and d_cut > self.params.reach_radius_m:
                leave_m = d_cut
                cut_miss = r_p * (1.0 / math.cos(math.radians(turn) / 2.0) - 1.0)
            if cut_miss is None:
                # (one step ahead: two steps was measured worse on points inside the turn
                # circle, 1.39 × opt against 1.035, as each step re-plans the next anyway)
                psi, leave_m = self._corner(
                    p0, course_deg, hold, c_k, a_k, nxt, c_next, r_p, line_r_p
                )
                leave_m = leave_m if hold else 0.0
        segments: list[Segment] = []
        if hold:
            segments = self._line_plan(p0, course_deg, prev, c_k, leg_m, leave_m, psi, r_p)
        held = bool(segments)
        if not segments:  # a short leg, or too far along it: one Dubins path through W_k
            if psi is None:
                segments = dubins_path(p0, course_deg, (0.0, 0.0), None, r_p)
            else:
                segments = _into(p0, course_deg, psi, r_p, self._final_m)
            cut_miss = None
        return _Plan(anchor, segments, cut_miss, holds_line=held)

    def _corner(
        self,
        p0: tuple[float, float],
        course_deg: float,
        hold: bool,
        c_k: float,
        a_max: float,
        nxt: tuple[float, float],
        c_next: float,
        r_p: float,
        line_r_p: float,
    ) -> tuple[float, float]:
        """Arrival course ψ_k (deg) and where the held line is left (m before W_k).

        Minimises (into W_k) + (the next leg's first piece), each less the line it replaces:
        into W_k from the held line left a before it (a on a grid up to ``a_max``), or from
        the pose when the line is not held; then onto the next line b after W_k when that is
        held, or to the next waypoint (at ``lookahead_margin`` wider arcs: robust to an
        arrival a little off). a is the shortest within ``join_slack_r`` of the best.

        Each piece less its line is non-increasing in a (in b): from further back the path
        can follow the line to where a shorter one starts (Dubins paths are shortest), so
        the course's cost takes the largest a and b, two lengths a course instead of one per
        a and b (the grid of a is searched once, for ψ_k's own a).
        """
        t = self.track
        next_m = math.hypot(*nxt)
        hold_next = next_m >= t.line_min_r * line_r_p
        r_next = r_p * (1.0 + t.lookahead_margin)
        step = _JOIN_STEP_R * 2.0 * r_p
        a_grid = [min(a_max, step * (i + 1)) for i in range(max(1, math.ceil(a_max / step)))]
        b_max = min(t.line_join_r * r_p, next_m / 2.0) if hold_next else 0.0
        ue, un = _u(c_k)
        ve, vn = _u(c_next)

        def into(psi_deg: float, a: float) -> float:
            if not hold:
                return _into_m(p0, course_deg, psi_deg, r_p, self._final_m)
            return _into_m((-a * ue, -a * un), c_k, psi_deg, r_p, self._final_m) - a

        def out(psi_deg: float) -> float:
            if not hold_next:
                return dubins_path_free_course(0.0, 0.0, psi_deg, *nxt, r_next)[0]
            return dubins_length_m(0.0, 0.0, psi_deg, b_max * ve, b_max * vn, c_next, r_p) - b_max

        def cost(psi_deg: float) -> float:
            return into(psi_deg, a_grid[-1]) + out(psi_deg)

        psi = _argmin_course(cost)
        extras = [into(psi, a) for a in a_grid]
        best = min(extras)
        a = next(a for a, x in zip(a_grid, extras, strict=True) if x <= best + t.join_slack_r * r_p)
        return psi, a

    def _line_plan(
        self,
        p0: tuple[float, float],
        course_deg: float,
        prev: tuple[float, float],
        c_k: float,
        leg_m: float,
        leave_m: float,
        psi: float | None,
        r_p: float,
    ) -> list[Segment]:
        """Onto the leg line, along it, and off it ``leave_m`` before W_k into ψ (None: along
        the line to W_k). Empty when the vehicle is too far along the leg for that."""
        ue, un = _u(c_k)
        s0 = (p0[0] - prev[0]) * ue + (p0[1] - prev[1]) * un  # vehicle's position along
        s_max = leg_m - leave_m
        s_lo = max(s0, 0.0) + _JOIN_STEP_R * r_p
        if s_lo > s_max:
            return []

        def at(s: float) -> tuple[float, float]:
            return prev[0] + s * ue, prev[1] + s * un

        # on the line already, within the GPS noise: the line itself (L1 converges with a step
        # or two), not a full-lock S-turn onto it (2 reversals, and the noise followed)
        off_m = (p0[0] - prev[0]) * un - (p0[1] - prev[1]) * ue
        if abs(off_m) < self.track.replan_m and abs(wrap180(course_deg - c_k)) < ON_LINE_DEG:
            s_on = max(s0, 0.0)
            segments = [line_segment(at(s_on), c_k, s_max - s_on)]
            if psi is not None:
                segments += _into(at(s_max), c_k, psi, r_p, self._final_m)
            return segments

        steps = max(1, math.ceil((s_max - s_lo) / (_JOIN_STEP_R * r_p)))
        cands = [s_lo + (s_max - s_lo) * i / steps for i in range(steps + 1)]
        for turn in (1, -1):  # one arc from the pose tangent to the line (a cut corner's)
            ce, cn = (
                p0[0] + r_p * _u(course_deg + 90 * turn)[0],
                p0[1] + r_p * _u(course_deg + 90 * turn)[1],
            )
            off = (ce - prev[0]) * un - (cn - prev[1]) * ue  # centre right of the line (m)
            s_t = (ce - prev[0]) * ue + (cn - prev[1]) * un
            if abs(abs(off) - r_p) < 0.02 * r_p and s_lo - _JOIN_STEP_R * r_p <= s_t <= s_max:
                cands = sorted({*cands, max(s_t, 0.0)})

        def extra(s: float) -> float:  # the join to s, less the line it replaces
            return dubins_length_m(*p0, course_deg, *at(s), c_k, r_p) - (s - s0)

        # non-increasing in s (a later join can follow an earlier one and the line), so the
        # best is the last and the first within join_slack_r of it is found by bisection
        limit = extra(cands[-1]) + self.track.join_slack_r * r_p
        lo, hi = 0, len(cands) - 1
        while lo < hi:
            mid = (lo + hi) // 2
            lo, hi = (lo, mid) if extra(cands[mid]) <= limit else (mid + 1, hi)
        s_join = cands[lo]
        segments = dubins_path(p0, course_deg, at(s_join), c_k, r_p)
        if s_max - s_join > 1e-6:
            segments.append(line_segment(at(s_join), c_k, s_max - s_join))
        if psi is not None:
            segments += _into(at(s_max), c_k, psi, r_p, self._final_m)
        return segments

    def _sampled(self, plan: _Plan) -> list[tuple[float, float]]:
        """The plan as (lat, lon) points every ~_SAMPLE_M."""
        out = []
        for seg in plan.segments:
            n = max(1, math.ceil(seg.length_m / _SAMPLE_M))
            for i in range(n + 1):
                e, nn = _point_on(seg, seg.length_m * i / n)
                out.append(self._shift(plan.anchor[0], plan.anchor[1], e, nn))
        return out


def _into(
    start: tuple[float, float], course_deg: float, psi_deg: float, r_p: float, final_m: float
) -> list[Segment]:
    """A Dubins path from a pose to the origin arriving on ψ, its last ``final_m`` straight."""
    ue, un = _u(psi_deg)
    pre = (-final_m * ue, -final_m * un)
    return [*dubins_path(start, course_deg, pre, psi_deg, r_p), line_segment(pre, psi_deg, final_m)]


def _into_m(
    start: tuple[float, float], course_deg: float, psi_deg: float, r_p: float, final_m: float
) -> float:
    """Length (m) of ``_into``."""
    ue, un = _u(psi_deg)
    return dubins_length_m(*start, course_deg, -final_m * ue, -final_m * un, psi_deg, r_p) + final_m


def _dist_to_chord_m(a: tuple[float, float], b: tuple[float, float]) -> float:
    """Distance (m) from the origin to the segment a–b (m)."""
    de, dn = b[0] - a[0], b[1] - a[1]
    span = de * de + dn * dn
    f = 0.0 if span == 0.0 else max(0.0, min(1.0, -(a[0] * de + a[1] * dn) / span))
    return math.hypot(a[0] + f * de, a[1] + f * dn)


def _u(course_deg: float) -> tuple[float, float]:
    c = math.radians(course_deg)
    return math.sin(c), math.cos(c)


def _course(a: tuple[float, float], b: tuple[float, float]) -> float:
    """Course (deg, [0, 360)) of a → b in the flat frame."""
    return wrap360(math.degrees(math.atan2(b[0] - a[0], b[1] - a[1])))


def _point_on(seg: Segment, s_m: float) -> tuple[float, float]:
    """The point (m) s_m along a segment."""
    if seg.turn == 0:
        ue, un = _u(seg.course_deg)
        return seg.start_e + s_m * ue, seg.start_n + s_m * un
    course = seg.course_deg + seg.turn * math.degrees(s_m / seg.radius_m)
    oe, on = _u(course + 90.0 * seg.turn)
    return seg.centre_e - seg.radius_m * oe, seg.centre_n - seg.radius_m * on


def _argmin_course(cost: Callable[[float], float]) -> float:
    """The course (deg) of least cost: a _COARSE_DEG grid, then _ARRIVAL_GRID_DEG around its
    _KEEP best (cost has more than one valley: loops either way), then 1° around the best.
    (The whole 5° grid cost 81 evaluations a corner, 50–120 ms a plan; this ~45.)"""
    seen: dict[float, float] = {}

    def c(course: float) -> float:
        key = round(course % 360.0, 6)
        if key not in seen:
            seen[key] = cost(key)
        return seen[key]

    coarse = sorted((i * _COARSE_DEG for i in range(round(360.0 / _COARSE_DEG))), key=c)
    steps = round(_COARSE_DEG / _ARRIVAL_GRID_DEG)
    mid = [b + k * _ARRIVAL_GRID_DEG for b in coarse[:_KEEP] for k in range(-steps + 1, steps)]
    best = min(mid, key=c)
    return wrap360(min((best + d for d in range(-4, 5)), key=c))
