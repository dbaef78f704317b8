"""A corner cut on a bank stick flown as one turn at the bank limit (gpsnav.guidance.track_turn):
the roll-in at the fix nearest the one whose turn reaches the aimed pass, the limit held, the
roll-out θ_out short of the exit course, the pass measured and taught; and the roll-out's own
time (gpsnav.guidance.track_roll ``roll_out_s``).

Sketch (a right turn at W, north then east; o the outward bisector, P the aimed pass):

        leg in ↑      ╭──→ leg out           the fixes come up the moved line (x = s);
               │    ╭╯                       the turn begins where w = (p − W) · o
        o ↖ W ·│  ╯ P                         reaches −p* − E
"""

from __future__ import annotations

import math

import pytest

from gpsnav.guidance.geodesy import enu_offset_m
from gpsnav.guidance.track_follow import Path, follow, shift
from gpsnav.guidance.track_hold import Rudder
from gpsnav.guidance.track_inset import plan_corner
from gpsnav.guidance.track_params import TrackParams
from gpsnav.guidance.track_radius import GRAVITY_MPS2
from gpsnav.guidance.track_roll import Lead, RollResponse, course_delay_s, roll_out_s
from gpsnav.guidance.track_turn import (
    FIRST_MARGIN_M,
    FIRST_TURNS,
    PASS_MARGIN_M,
    ROLL_IN_GAIN,
    CornerTurn,
)

SITL_ROLL = RollResponse(0.25, 90.0)
"""ArduPlane SITL's plane.parm: RLL2SRV_TCONST 0.25 s, RLL2SRV_RMAX 90 °/s."""
W = (15.5, 32.53)
"""W_k (lat, lon): the corner."""
V_MPS = 22.9
R_P = 36.0
LIMIT = 117


def test_a_roll_out_turns_less_than_a_roll_in_lags() -> None:
    # first order with no rate limit: ≈ τ either way (tan φ ≈ φ at a small bank)
    assert roll_out_s(RollResponse(0.3), 2.0) == pytest.approx(0.3, rel=0.01)
    # rate-limited from 60°: the roll-out from the steepest tan turns 0.28 s of the limit's
    # turn, where the roll-in lags it by 0.50 s
    assert roll_out_s(SITL_ROLL, 59.9) == pytest.approx(0.283, abs=0.005)
    assert course_delay_s(SITL_ROLL, 59.9) == pytest.approx(0.505, abs=0.005)
    assert roll_out_s(SITL_ROLL, 0.0) == 0.0


def test_the_lead_knows_its_roll_out_time() -> None:
    lead = Lead(0.2)
    assert lead.out_s == 0.2  # a rudder's: lead_s alone
    lead.set_roll(59.9, SITL_ROLL)
    assert lead.out_s == pytest.approx(0.2 + roll_out_s(SITL_ROLL, 59.9))
    assert lead.horizon_s == pytest.approx(0.2 + course_delay_s(SITL_ROLL, 59.9))


def corner_turn(within_m: float | None = 8.0) -> tuple[CornerTurn, Path]:
    """A CornerTurn on a 60° bank stick and the path into a 90° right corner (north, then
    east) cut within 8 m at r_p 36 m, from 300 m south of it on its moved line."""
    rudder = Rudder(TrackParams(), LIMIT)
    rudder.bank_deg = 59.9
    lead = Lead(0.2)
    lead.set_roll(59.9, SITL_ROLL)
    track = TrackParams(cut_within_m=8.0)
    leg = plan_corner((0.0, -300.0), 0.0, None, (0.0, -1000.0), (1000.0, 0.0), R_P, track,
                      R_P, 0.0)  # fmt: skip
    assert leg is not None and leg.holds_line
    plan = Path(W, leg.segments, leg.cut_miss_m, leg.holds_line, corner=True)
    return CornerTurn(within_m, lead, rudder), plan


def at(e_m: float, n_m: float) -> tuple[float, float]:
    return shift(*W, e_m, n_m)


def test_the_turn_begins_at_the_fix_nearest_its_roll_in_and_holds_the_limit() -> None:
    turn, plan = corner_turn()
    line_e = plan.segments[-2].start_e  # the moved line (x = s, west of W: outward)
    assert line_e < 0.0
    aim = 8.0 - PASS_MARGIN_M - FIRST_MARGIN_M
    assert turn.target_m() == aim
    # the pass of a turn begun at (line_e, n) going north: the lead straight, then the
    # coordinated turn's circle, its centre r_c to the right
    r_c = V_MPS**2 / (GRAVITY_MPS2 * math.tan(math.radians(59.9)))
    lag = V_MPS * turn.lead.horizon_s

    def predicted(n: float) -> float:
        return math.hypot(line_e + r_c, n + lag) - r_c

    assert turn.predicted_pass_m(plan, at(line_e, -40.0), 0.0, V_MPS) == pytest.approx(
        predicted(-40.0), abs=0.01
    )
    fired = None
    for i in range(200):
        n = -120.0 + 4.58 * i  # 5 Hz at 22.9 m/s
        follow(plan, *at(line_e, n))
        steps = turn.steps(plan, 3.0, None, (*at(line_e, n), 0.0), (V_MPS, 40.0))
        if turn.side:
            fired = n
            assert steps == turn.rudder.span  # the limit, toward the turn (right)
            break
        # before it: nothing toward the turn once the led fix is on the arc
        assert steps in (0.0, 3.0)
    assert fired is not None
    # the nearest fix: within half a fix's change of the predicted pass of the aim
    step_m = predicted(fired - 4.58) - predicted(fired)
    assert abs(predicted(fired) - aim) <= 0.5 * step_m + 1e-6
    assert turn.exit_deg == pytest.approx(90.0, abs=0.5)
    # held whatever the follower asks, until the course is θ_out short of the exit course
    theta_out = math.degrees(V_MPS / 40.0 * turn.lead.out_s)
    fix = at(line_e, fired)
    for course in (10.0, 30.0, 50.0, 90.0 - theta_out - 8.0):
        assert turn.steps(plan, -50.0, None, (*fix, course), (V_MPS, 40.0)) == turn.rudder.span
    rolled = turn.steps(plan, -50.0, None, (*fix, 90.0 - theta_out), (V_MPS, 40.0))
    assert rolled == -50.0  # rolled out: the follower's byte again
    assert turn.side == 0


def test_on_the_autopilots_positions_the_turn_begins_at_the_one_nearest_its_roll_in() -> None:
    # the same approach, fixes at 5 Hz and the autopilot's positions at 25 Hz between them:
    # the fixes only arm the turn once positions come; the roll-in falls at the position
    # nearest it, predicted with the roll's delay alone as lead (the position is of now)
    turn, plan = corner_turn()
    line_e = plan.segments[-2].start_e
    aim = turn.target_m()
    r_c = V_MPS**2 / (GRAVITY_MPS2 * math.tan(math.radians(59.9)))
    lag = V_MPS * (turn.lead.horizon_s - turn.lead.lead_s)

    def predicted(n: float) -> float:
        return math.hypot(line_e + r_c, n + lag) - r_c

    fired = None
    for i in range(200):
        n = -120.0 + 4.58 * i
        follow(plan, *at(line_e, n))
        turn.steps(plan, 3.0, None, (*at(line_e, n), 0.0), (V_MPS, 40.0))
        assert turn.side == 0 or fired is not None  # a fix never begins it once positions came
        begun = None
        for k in range(5):
            n_k = n + V_MPS * 0.04 * k
            begun = turn.position((*at(line_e, n_k), V_MPS, 0.0))  # due north
            if begun is not None:
                fired = n_k
                break
        if begun is not None:
            assert begun == (turn.rudder.span, 40.0)  # the limit, right; at r_g
            break
    assert fired is not None and turn.side == 1
    sample_m = predicted(fired - V_MPS * 0.04) - predicted(fired)
    assert abs(predicted(fired) - aim) <= 0.5 * sample_m + 1e-6
    assert sample_m < 0.25 * (predicted(fired - 4.58) - predicted(fired))
    # begun: no second roll-in; the next fix holds the limit
    assert turn.position((*at(line_e, fired + 1.0), V_MPS, 0.8)) is None
    fix = (*at(line_e, fired + 2.0), 5.0)
    assert turn.steps(plan, -50.0, None, fix, (V_MPS, 40.0)) == turn.rudder.span


def test_no_position_begins_a_turn_no_fix_was_ahead_of() -> None:
    turn, plan = corner_turn()
    line_e = plan.segments[-2].start_e
    assert turn.position((*at(line_e, -40.0), V_MPS, 0.0)) is None  # no fix yet
    turn.steps(plan, 3.0, None, (*at(line_e, -900.0), 0.0), (V_MPS, 40.0))
    assert turn.position((*at(line_e, -899.0), V_MPS, 0.0)) is None  # far from it: ahead
    no_cut, plan = corner_turn(None)
    no_cut.steps(plan, 3.0, None, (*at(line_e, -40.0), 0.0), (V_MPS, 40.0))
    assert no_cut.position((*at(line_e, -40.0), V_MPS, 0.0)) is None


def test_a_pass_teaches_the_next_turns_lag() -> None:
    turn, plan = corner_turn()
    turn.side, turn.exit_deg = 1, 90.0
    turn._plan = plan  # (W_k: the plan's anchor, W)
    turn._predicted_m, turn._sin_half = 4.0, math.sin(math.radians(45.0))
    # the fixes pass W 3 m away (inside: south-east), where 4 m was predicted
    c, d = 3.0 / math.sqrt(2.0), 1.0 / math.sqrt(2.0)  # the nearest point, the line's way
    for t in (-20.0, -4.0, 12.0):
        turn._track(at(c + t * d, -c + t * d))
    assert turn.passes_m == []
    turn._end()
    assert turn.passes_m == [pytest.approx(3.0, abs=0.01)]
    # 1 m nearer than predicted: the straight before the turn 1 / sin 45° m longer, taught
    assert turn.shift_m == pytest.approx(ROLL_IN_GAIN * 1.0 / math.sin(math.radians(45.0)),
                                         abs=0.01)  # fmt: skip
    assert FIRST_TURNS == 1
    assert turn.target_m() == 8.0 - PASS_MARGIN_M  # taught: no first margin


def test_no_turn_without_a_cut_or_a_bank_stick_or_on_a_plan_made_past_its_roll_in() -> None:
    off, plan = corner_turn(None)
    follow(plan, *at(0.0, -20.0))
    assert off.steps(plan, 7.0, None, (*at(0.0, -20.0), 0.0), (V_MPS, 40.0)) == 7.0
    assert off.side == 0
    turn, plan = corner_turn()
    turn.rudder.bank_deg = None  # a rudder
    assert turn.steps(plan, 7.0, 2.0, (*at(0.0, -20.0), 0.0), (V_MPS, 40.0)) == 2.0  # held
    turn, plan = corner_turn()
    line_e = plan.segments[-2].start_e
    follow(plan, *at(line_e, -5.0))  # the first fix on this plan is well past the roll-in
    assert turn.steps(plan, 7.0, None, (*at(line_e, -5.0), 0.0), (V_MPS, 40.0)) == 7.0
    assert turn.side == 0  # the follower flies it


def test_the_reach_is_judged_once_the_turn_has_passed_the_waypoint() -> None:
    turn, plan = corner_turn()
    turn.side, turn._plan = 1, plan
    turn._track(at(-10.0, -10.0))
    assert turn.passing(plan, *at(-5.0, -5.0))  # nearer
    assert not turn.passing(plan, *at(-20.0, -20.0))  # further again
    e, n = enu_offset_m(*W, *at(-10.0, -10.0))
    assert math.hypot(e, n) == pytest.approx(math.hypot(10.0, 10.0), abs=1e-6)
    assert not turn.passing(Path(W, plan.segments), *at(-5.0, -5.0))  # another plan's
