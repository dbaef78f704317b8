"""The track law's knobs (the ``[track]`` table of --config, a few as flags): one
``tunable(...)`` each, with its units, range and help beside it (gpsnav.tunable)."""

from __future__ import annotations

from dataclasses import dataclass

from gpsnav.tunable import check_ranges, tunable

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
    cut_within_m: float | None = tunable(
        None, help="cut each corner between two held legs on an arc that passes this close "
        "to the waypoint (inside its reach radius), at any turn radius", units="m", min=0,
        min_open=True, flag="--cut-within", metavar="M", group=GROUP, default_text="off",
    )  # fmt: skip
    """A corner between two held legs is flown on an arc of the planning radius through the
    point this far (m) from the waypoint on the bisector of the turn, inside it: the legs
    are moved out (or in) so that the arc tangent to them passes there
    (gpsnav.guidance.track_inset), and the waypoint is reached in its area, so this must be
    below the reach radius (--radius). The nearer to it, the more the corner is cut; the
    margin left is for the follower's error at the corner. None = through the waypoint
    (or --cut-corners' tangent arc, however far it passes)."""
    turn_tick_hz: float = tunable(
        25.0, help="a cut corner's roll-in on a bank stick timed between fixes, on the "
        "autopilot's position stream (GLOBAL_POSITION_INT) asked at this rate; 0 = at a fix",
        units="Hz", min=0, max=50, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """With ``cut_within_m`` on a bank stick, against an autopilot (not a lock-step
    vehicle), a corner's turn at the limit begins at the autopilot's own position estimate
    nearest its moment (gpsnav.guidance.track_turn ``position``), asked at this rate: at
    25 Hz a sample is 0.9 m of flight at 23 m/s, a fix at 5 Hz 4.6 m."""
    radius_margin: float = tunable(
        0.05, help="arcs are planned this much wider than the turn radius", min=0, max=1,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """Arcs are planned at (1 + margin) · r, so the law keeps authority to correct on them."""
    bank_radius_margin: float = tunable(
        0.15, help="radius_margin (and short_margin) where the stick commands a bank",
        min=0, max=1, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """``radius_margin`` and ``short_margin`` of a vehicle whose stick commands a bank (a plane
    on its roll stick, --bank-limit-deg): the bank follows the command with the roll
    controller's lag, so its arcs keep more authority to correct. Raise it if a plane loops
    back at corners; lower it for a shorter path (tests/test_sitl_plane_track.py)."""
    short_margin: float = tunable(
        0.02, help="the same on a leg too short to hold its line (one Dubins path)", min=0,
        max=1, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """``radius_margin`` of a plan on a leg that holds no line (shorter than ``line_min_r``
    planning radii: one Dubins path into W_k, a loop when W_k is inside the turn circle),
    nearly all arc. Raise it if such loops loop back (too little authority left to correct);
    lower it if they fly wide of the optimum (benchmarks.quality, the "inside" mission)."""
    plan_legs: int = tunable(
        8, help="legs after the active one whose arrival courses are planned together",
        min=0, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """Legs after the active waypoint whose arrival courses are chosen together with its
    own (dynamic programming, gpsnav.guidance.track_mission): a course that looks cheap one
    leg ahead can force a loop several short legs on (zigzags). 0 = one leg ahead only.
    Each leg costs plan time (benchmarks.track_plan); the second held leg ends the
    dependence (the courses after it are taken as free of those before; the first is not,
    as the follower may fly it as a direct path)."""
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
    """The position is led by this (s) on the arc the last byte commands: GPS latency plus
    the link's and the servo's lag. A stick that commands a bank adds its roll's course
    delay (``roll_tau_s``; gpsnav.guidance.track_roll)."""
    roll_tau_s: float = tunable(
        0.0, help="on a stick that commands a bank, its roll time constant (0: the "
        "autopilot's RLL2SRV_TCONST or FW_R_TC, read at start)", units="s", min=0,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """On a stick that commands a bank: the time constant τ (s) of the bank's approach to the
    demand, which with ``roll_rate_max_dps`` gives the course's delay D the fix is led by
    beyond ``lead_s`` (gpsnav.guidance.track_roll). 0 = the autopilot's own (ArduPlane
    RLL2SRV_TCONST, PX4 FW_R_TC), read at start, or its firmware default if not answered.
    Raise it if the plane rolls out of turns late and overshoots the next leg; lower it if
    it rolls out early and misses the corner's arc on the inside."""
    roll_rate_max_dps: float = tunable(
        0.0, help="on a stick that commands a bank, its largest roll rate (0: the "
        "autopilot's RLL2SRV_RMAX or FW_R_RMAX, read at start)", units="deg/s", min=0,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """On a stick that commands a bank: the largest roll rate (deg/s) its roll controller
    asks for (a step to a steep bank is a ramp at this rate first). 0 = the autopilot's own
    (ArduPlane RLL2SRV_RMAX, PX4 FW_R_RMAX, read at start; 0 there = no limit)."""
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
    this |offset| (byte steps) on; below, it stays neutral: a hysteresis against the GPS noise
    left after the filters. Raise it for fewer reversals on straights; it costs cross-track."""
    settle_s: float = tunable(
        3.0, help="a line is settled on after this long within settle_xt_m and settle_deg",
        units="s", min=0, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """Time (s) on a line segment within ``settle_xt_m`` and ``settle_deg`` of it, with the
    rudder within 20 % of the limit, before the line is held (``line_hold``): entered with
    at least 2 L1 of the line ahead, held to its end (on a plan that holds its leg line), left
    at twice either threshold."""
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
    up to ``trim_fixes`` fixes, to aim at the line's end (L1 with the byte's dead band lets
    about 1° of heading error stand and then corrects it as an S-turn, two reversals). A trim
    over the leg's ``leg_reversals`` is made only when the drift would put the vehicle
    ``trim_reverse_m`` off at the line's end. False = L1 all along the line."""
    join_l1: float = tunable(
        4.0, help="a held line this many L1 long is held from where it is joined", min=0,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """A held leg line at least this many (usual) L1 long is held from where its arc ends,
    if within twice ``settle_xt_m`` and ``settle_deg`` (L1 takes a join's last metre and
    degrees up as an S-turn). Shorter lines wait ``settle_s``."""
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
    rover's and plane's courses (σ 0.13–0.25° a fix) reach it in 8 fixes, the boat's (1°)
    in 25."""
    trim_fixes: int = tunable(
        25, help="fixes of GPS course averaged at most before a heading trim", min=2,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """At most this many fixes are averaged before a trim: 25 (5 s at 5 Hz) puts a course of
    σ ≈ 1° a fix within 0.2°. Lower trims on noise (more reversals)."""
    trim_under: float = tunable(
        1.0, help="a trim turns this many standard errors short of the heading error",
        min=0, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """A trim turns |Δψ| less this many standard errors of the mean course, so what is left
    is most likely on the same side and its trim the same way (no reversal). Lower
    overshoots; higher is slower to the line."""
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
    up. Lower makes more reversals; higher leaves more cross-track."""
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
    its end is the waypoint's miss. Lower misses less and reverses more."""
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
    until the position filter has averaged this many fixes (10 = 2 s at 5 Hz): a plan from
    a fix or two is a full-lock S-turn onto a line only the GPS noise away. 0 = plan at once."""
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
        20.0, help="ground velocities this long after moving off are not fitted", units="s",
        min=0, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """After the vehicle starts moving (or stops being slow) its ground velocities are not
    fitted for this long (s): it is still reaching its air (water) speed (the fake boat's
    τ = 3 s: 6.7 τ, 0.1 % short; at 5 τ, 0.7 % short, a speed still rising through the
    first turn fits as a current of several % of it). A turn flown sooner is not seen
    (the plane's 180° U-turn at the start)."""
    wind_air_speed_age_s: float = tunable(
        0.5, help="a fix is fitted with the air speed measured at most this long before it",
        units="s", min=0, no_flag=_IN_CONFIG,
    )  # fmt: skip
    """Where the vehicle measures its air speed (a plane's airspeed sensor, VFR_HUD), a fix's
    ground velocity is fitted with the latest air speed no older than this (s, on the fixes'
    clock, counted from the fix before it arrived: at most one fix interval more than its
    true age). 0.5 s is two intervals of the 5 Hz fixes and VFR_HUD asked for: one lost
    message is borne. Older (the stream stopped), or 0: the fit takes a constant air speed."""
    wind_dead_fraction: float = tunable(
        0.03, help="a fitted wind below this × air speed counts as calm", min=0, max=1,
        no_flag=_IN_CONFIG,
    )  # fmt: skip
    """A fitted wind below this × V_a is taken as calm (the fit's own bias): a calm run plans
    and steers exactly as with ``estimate_wind`` off (-)."""

    def __post_init__(self) -> None:
        check_ranges(self)
