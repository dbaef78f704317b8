"""A bank stick's roll response (gpsnav.guidance.track_roll) and where gpsnav reads it
(gpsnav.service.roll_setup): the ramp at the roll rate limit, then exp(−t / τ); the course's
delay behind a step of the bank demand; the fix led by it on a bank stick, by lead_s alone
on a rudder; the parameters read and logged at start."""

from __future__ import annotations

import math

import pytest

from gpsnav.config import Config
from gpsnav.guidance.geodesy import destination, distance_m
from gpsnav.guidance.mission import Mission, Waypoint
from gpsnav.guidance.track import TrackLaw
from gpsnav.guidance.track_follow import L1Lateral
from gpsnav.guidance.track_params import TrackParams
from gpsnav.guidance.track_roll import Lead, RollResponse, course_delay_s
from gpsnav.service.navigator import Navigator
from gpsnav.service.roll_setup import ARDUPLANE, PX4
from gpsnav.service.vehicle_setup import choose_outputs, choose_px4_outputs

SITL_ROLL = RollResponse(0.25, 90.0)
"""ArduPlane SITL's plane.parm: RLL2SRV_TCONST 0.25 s, RLL2SRV_RMAX 90 °/s."""
PLANE = 1


def test_a_steep_step_is_a_ramp_at_the_rate_limit_then_the_time_constant() -> None:
    # 0 → 60°: at 90 °/s until the error is 90 · 0.25 = 22.5° (37.5° at 0.417 s), then
    # 22.5 · exp(−t / 0.25): 90 % (54°) at 0.417 + 0.25 ln(22.5 / 6) = 0.747 s
    ramp_s = 37.5 / 90.0
    assert SITL_ROLL.step(0.0, 60.0, ramp_s) == pytest.approx(37.5)
    assert SITL_ROLL.step(0.0, 60.0, 0.2) == pytest.approx(18.0)
    t90 = ramp_s + 0.25 * math.log(22.5 / 6.0)
    assert SITL_ROLL.step(0.0, 60.0, t90) == pytest.approx(54.0)
    assert SITL_ROLL.step(60.0, 0.0, t90) == pytest.approx(6.0)  # the roll-out alike
    # a step inside the rate limit, or no limit: first order
    assert SITL_ROLL.step(0.0, 10.0, 0.25) == pytest.approx(10.0 * (1 - math.exp(-1)))
    free = RollResponse(0.5)
    assert free.step(0.0, 60.0, 0.5) == pytest.approx(60.0 * (1 - math.exp(-1)))
    # steps compose: two halves are one whole
    half = SITL_ROLL.step(SITL_ROLL.step(0.0, 60.0, 0.3), 60.0, 0.3)
    assert half == pytest.approx(SITL_ROLL.step(0.0, 60.0, 0.6))


def test_the_courses_delay_is_tau_for_a_small_free_step_and_longer_for_a_steep_one() -> None:
    assert course_delay_s(RollResponse(0.5), 1.0) == pytest.approx(0.5, rel=0.01)
    # SITL's response: 0.50 s at 60° (SITL measured 0.39–0.52 s from the stick's step to the
    # course's steady turn), 0.28 s at 30° (SITL: 0.16 s; it overshoots the bank to 35°)
    assert course_delay_s(SITL_ROLL, 59.9) == pytest.approx(0.50, abs=0.01)
    assert course_delay_s(SITL_ROLL, 30.0) == pytest.approx(0.28, abs=0.01)
    assert course_delay_s(SITL_ROLL, 0.0) == 0.0
    with pytest.raises(ValueError, match="time constant"):
        RollResponse(0.0)
    with pytest.raises(ValueError, match="rate limit"):
        RollResponse(0.25, 0.0)


def test_the_fix_is_led_by_lead_s_on_a_rudder_and_by_the_rolls_delay_more_on_a_bank() -> None:
    rudder, bank = Lead(0.2), Lead(0.2)
    bank.set_roll(59.9, SITL_ROLL)
    assert rudder.horizon_s == 0.2
    assert bank.horizon_s == pytest.approx(0.2 + course_delay_s(SITL_ROLL, 59.9))
    (lat, lon), course = bank.at(15.5, 32.53, 90.0, 22.0, 0.0)
    assert course == 90.0
    assert distance_m(15.5, 32.53, lat, lon) == pytest.approx(22.0 * bank.horizon_s, rel=1e-6)
    kappa = 1.0 / 30.0  # on the arc the last byte commands: turned V t / r to the right
    _, course = rudder.at(15.5, 32.53, 90.0, 22.0, kappa)
    assert course == pytest.approx(90.0 + math.degrees(22.0 * 0.2 / 30.0))
    unknown = Lead(0.2)
    unknown.set_roll(59.9, None)
    assert unknown.horizon_s == 0.2


def test_arduplanes_roll_parameters_are_read_and_logged_with_the_lead_they_give() -> None:
    params = {"RCMAP_ROLL": 1.0, "ROLL_LIMIT_DEG": 65.0, "RLL2SRV_TCONST": 0.25}
    params["RLL2SRV_RMAX"] = 90.0
    out = choose_outputs(Config(law="track", bank_limit_deg=60.0), PLANE, params, "FBWB")
    assert out.roll == SITL_ROLL
    note = next(n for n in out.notes if n.startswith("roll response"))
    assert note == (
        "roll response τ 0.25 s (RLL2SRV_TCONST), roll rate 90 °/s (RLL2SRV_RMAX): the course "
        "lags a step to 59.9° by 0.50 s; the fix is led 0.2 + 0.50 s"
    )
    unread = choose_outputs(Config(law="track"), PLANE, {"ROLL_LIMIT_DEG": 65.0}, "FBWB")
    assert unread.roll == ARDUPLANE.default  # ArduPlane's defaults: 0.5 s, no limit
    assert any("RLL2SRV_TCONST default" in n for n in unread.notes)
    given = Config(law="track", track=TrackParams(roll_tau_s=0.4, roll_rate_max_dps=60.0))
    assert choose_outputs(given, PLANE, params, "FBWB").roll == RollResponse(0.4, 60.0)
    assert choose_outputs(Config(law="track"), PLANE, params, "MANUAL").roll is None  # rudder
    assert choose_outputs(Config(), PLANE, params, "FBWB").roll is None  # the paper's law


def test_px4s_roll_parameters_are_read_for_a_fixed_wing_in_altctl() -> None:
    params = {"FW_MAN_R_MAX": 45.0, "FW_R_LIM": 50.0, "FW_R_TC": 0.4, "FW_R_RMAX": 70.0}
    params.update({"COM_RC_IN_MODE": 1.0, "RC_CHAN_CNT": 0.0, "RC_MAP_ROLL": 0.0})
    out = choose_px4_outputs(Config(law="track"), PLANE, params, "ALTCTL")
    assert out.roll == RollResponse(0.4, 70.0)
    assert any(n.startswith("roll response τ 0.4 s (FW_R_TC)") for n in out.notes), out.notes
    unread = {k: v for k, v in params.items() if not k.startswith("FW_R_")}
    unread["FW_R_LIM"] = 50.0
    assert choose_px4_outputs(Config(law="track"), PLANE, unread, "ALTCTL").roll == (PX4.default)
    assert choose_px4_outputs(Config(law="track"), PLANE, params, "MANUAL").roll is None


def test_the_autopilots_own_tracking_period_is_read_and_floors_the_default_l1() -> None:
    params = {"RCMAP_ROLL": 1.0, "ROLL_LIMIT_DEG": 65.0, "NAVL1_PERIOD": 15.0}
    out = choose_outputs(Config(law="track", bank_limit_deg=60.0), PLANE, params, "FBWB")
    assert out.l1_period_s == 15.0
    assert any(n.startswith("L1 period at least 15 s (NAVL1_PERIOD") for n in out.notes)
    set_period = Config(law="track", track=TrackParams(period_s=10.0))
    assert choose_outputs(set_period, PLANE, params, "FBWB").l1_period_s is None  # given: kept
    px4 = {"FW_MAN_R_MAX": 45.0, "FW_R_LIM": 50.0, "NPFG_PERIOD": 10.0, "COM_RC_IN_MODE": 1.0}
    assert choose_px4_outputs(Config(law="track"), PLANE, px4, "ALTCTL").l1_period_s == 10.0
    l1 = L1Lateral(TrackParams(), indecision_deg=0.0)
    l1.max_period_s = 20.0
    r_m, v_mps = 35.0, 22.0  # a 60° bank's radius: its own period π r / (ζ V) is 6.7 s
    assert l1.dist_m(v_mps, r_m) == r_m
    l1.min_period_s = 15.0
    assert l1.dist_m(v_mps, r_m) == pytest.approx(0.75 * 15.0 * v_mps / math.pi)  # 78.8 m
    assert l1.dist_m(v_mps, 150.0) == pytest.approx(0.75 * 20.0 * v_mps / math.pi)  # the cap


def test_a_new_missions_law_is_told_the_bank_limit_roll_and_period_again() -> None:
    config = Config(law="track")
    home = Waypoint(15.5, 32.53)
    mission = Mission((Waypoint(*destination(15.5, 32.53, 0.0, 500.0)),), home=home)
    nav = Navigator(config, mission)
    nav.facts.vehicle_type(PLANE, "roll", (75, 59.9), SITL_ROLL, 15.0)
    nav.set_mission(Mission((Waypoint(*destination(15.5, 32.53, 90.0, 500.0)),), home=home), 0, 1.0)
    law = nav.law
    assert isinstance(law, TrackLaw)
    assert law.params.limit == 75  # the bank stick's, not the paper's ±20
    assert law._l1.min_period_s == 15.0
    assert law._turn.lead.horizon_s == pytest.approx(0.2 + course_delay_s(SITL_ROLL, 59.9))
