"""The speed controller and its set-up, one rule at a time (gpsnav.pwm.speed,
gpsnav.service.speed_setup), and the DO_CHANGE_SPEED rules of the mission loader.

The controller is pure: these drive it with a first-order plant of their own (speed lags the
throttle's top speed × fraction with time constant TAU_S), one update per 0.2 s fix."""

from __future__ import annotations

import pytest

from gpsnav.config import Config, ConfigError
from gpsnav.link.mavlink import mavlink2
from gpsnav.link.missions import change_speed
from gpsnav.pwm.servo import ServoChannel
from gpsnav.pwm.speed import AirspeedStick, SpeedController, SpeedParams, ThrottleChannel
from gpsnav.service.speed_setup import choose
from gpsnav.service.vehicle_setup import Outputs

DT_S = 0.2
TAU_S = 1.5
CHANNEL = ThrottleChannel(1500, 2000, 30, 1000)
ROVER = mavlink2.MAV_TYPE_GROUND_ROVER
PLANE = mavlink2.MAV_TYPE_FIXED_WING
ARDUPILOT = mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA
PX4 = mavlink2.MAV_AUTOPILOT_PX4


def drive(
    ctl: SpeedController, demand_mps: float, top_mps: float, time_s: float, v: float = 0.0
) -> tuple[list[float], list[float]]:
    """``time_s`` of fixes against the plant; (speeds, fractions), one per fix."""
    speeds, fractions = [], []
    t = 0.0
    while t < time_s:
        us = ctl.update(demand_mps, v, t)
        u = CHANNEL.fraction(us)
        v += (top_mps * u - v) * DT_S / TAU_S
        speeds.append(v)
        fractions.append(ctl.fraction)
        t += DT_S
    return speeds, fractions


def test_throttle_channel_starts_at_the_dead_zone_edge_and_stops_at_trim() -> None:
    assert CHANNEL.us(0.0) == 1500  # stopped: trim, not the edge
    assert CHANNEL.us(1e-9) == 1530
    assert CHANNEL.us(1.0) == 2000 and CHANNEL.us(2.0) == 2000
    assert CHANNEL.us(-1.0) == 1500  # never reverse
    assert CHANNEL.fraction(1765) == pytest.approx(0.5)
    assert CHANNEL.fraction(1520) == 0.0
    with pytest.raises(ValueError, match="min ≤ trim"):
        ThrottleChannel(1500, 1520, 30)


def test_a_wrong_feed_forward_is_taken_up_by_the_integrator() -> None:
    # k_ff says 10 m/s at full throttle; this plant does 20: the P term alone would settle
    # far above; the integrator brings it to the demand
    ctl = SpeedController(SpeedParams(), CHANNEL, ff_per_mps=0.1)
    speeds, _ = drive(ctl, 3.0, top_mps=20.0, time_s=60.0)
    assert speeds[-1] == pytest.approx(3.0, abs=0.03)
    assert max(speeds) < 3.0 * 1.25


def test_the_demand_ramps_at_accel_max() -> None:
    ctl = SpeedController(SpeedParams(accel_max_mps2=1.0), CHANNEL, ff_per_mps=0.05)
    ctl.update(2.0, 2.0, 0.0)
    for k in range(1, 6):
        ctl.update(5.0, 2.0, k * DT_S)
    assert ctl.demand_mps == pytest.approx(3.0)  # 1 s at 1 m/s²
    at_once = SpeedController(SpeedParams(accel_max_mps2=0.0), CHANNEL, ff_per_mps=0.05)
    at_once.update(2.0, 2.0, 0.0)
    at_once.update(5.0, 2.0, DT_S)
    assert at_once.demand_mps == 5.0


def test_no_windup_at_full_throttle_below_an_unreachable_demand() -> None:
    # 8 m/s asked of a 6 m/s vehicle for a minute: full throttle, the integrator frozen;
    # then 3 m/s: it comes down at once, without the minute's error to unwind
    ctl = SpeedController(SpeedParams(), CHANNEL, ff_per_mps=0.1)
    speeds, fractions = drive(ctl, 8.0, top_mps=6.0, time_s=60.0)
    assert fractions[-1] == 1.0 and ctl.i < 0.5
    assert ctl.short_of(60.0)
    speeds, _ = drive(ctl, 3.0, top_mps=6.0, time_s=30.0, v=speeds[-1])
    assert speeds[-1] == pytest.approx(3.0, abs=0.05) and not ctl.short_of(30.0)
    settled = next(k for k, v in enumerate(speeds) if v < 3.3) * DT_S
    assert settled < 8.0, settled


def test_a_gap_between_fixes_restarts_the_integration() -> None:
    ctl = SpeedController(SpeedParams(), CHANNEL, ff_per_mps=0.1)
    ctl.update(3.0, 0.0, 0.0)
    ctl.update(3.0, 0.0, 5.0)  # a fix loss of 5 s: dt = 0, not 5
    assert ctl.i == 0.0


def test_airspeed_stick_reads_back_as_arduplane_reads_it() -> None:
    # plane.parm: AIRSPEED_MIN 10, MAX 30, RC3_MIN 1000, MAX 2000; Plane's RC3_DZ 30
    channel = ThrottleChannel(1000, 2000, 30, 1000)
    stick = AirspeedStick(10.0, 30.0, channel)
    span = 2000 - 1030

    def read_back(us: int) -> float:  # RC_Channel::pwm_to_range_dz, calc_airspeed_errors
        c = 100 * (us - 1030) // span if us > 1030 else 0
        return 10.0 + (30.0 - 10.0) * c / 100

    # measured on ArduPlane SITL FBWB: 1600 µs flew 21.57 m/s, 1620 µs 21.98 (21.6 and 22.0)
    assert read_back(1600) == pytest.approx(21.6) and read_back(1620) == pytest.approx(22.0)
    for tenth in range(100, 301):
        demand = tenth / 10.0
        us = stick.update(demand, 0.0, 0.0)
        assert read_back(us) == pytest.approx(stick.target_mps(demand))
        assert abs(stick.target_mps(demand) - demand) <= 0.1 + 1e-9
        # the middle of the band: a µs either side reads the same
        assert read_back(us - 1) == read_back(us) == read_back(us + 1) or us in (1030, 2000)
    assert stick.update(22.0, 0.0, 0.0) == 1616 and stick.target_mps(22.0) == 22.0
    assert stick.update(5.0, 0.0, 0.0) == 1030 and stick.update(40.0, 0.0, 0.0) == 2000
    assert stick.clamped(40.0) == 30.0 and stick.target_mps(40.0) == 30.0
    assert AirspeedStick(10.0, 30.0, channel, stall_mps=12.0).target_mps(10.0) == 12.0
    mirrored = AirspeedStick(10.0, 30.0, channel, reversed_=True)
    assert mirrored.update(22.0, 0.0, 0.0) == 2000 - (1616 - 1000)


def outputs(kind: str = "rc-override", throttle: int | None = 3) -> Outputs:
    return Outputs(1, ServoChannel(), throttle, (), kind=kind)


ROVER_PARAMS = {
    "RC3_MIN": 1000.0, "RC3_TRIM": 1500.0, "RC3_MAX": 2000.0, "RC3_DZ": 30.0,
    "CRUISE_SPEED": 5.0, "CRUISE_THROTTLE": 30.0,
}  # fmt: skip
"""Rover SITL's (rover.parm)."""


def test_ardupilot_rover_feed_forward_is_cruise_throttle_over_cruise_speed() -> None:
    hold, notes, warnings = choose(
        Config(speed_mps=3.0), ROVER, ARDUPILOT, outputs(), "MANUAL", ROVER_PARAMS
    )
    assert isinstance(hold, SpeedController) and not warnings
    assert hold.ff_per_mps == pytest.approx(0.06)
    assert hold.channel == ThrottleChannel(1500, 2000, 30, 1000)
    assert "CRUISE_THROTTLE 30 % / CRUISE_SPEED 5 m/s" in notes[0]


def test_throttle_pwm_with_speed_is_the_first_guess() -> None:
    config = Config(speed_mps=5.0, throttle_pwm_us=1650)
    hold, notes, _ = choose(config, ROVER, ARDUPILOT, outputs(), "MANUAL", ROVER_PARAMS)
    assert isinstance(hold, SpeedController)
    assert hold.ff_per_mps == pytest.approx(CHANNEL.fraction(1650) / 5.0)
    assert "--throttle-pwm 1650 µs taken for 5 m/s" in notes[0]
    assert hold.update(5.0, 5.0, 0.0) == 1650  # at the speed: that throttle


def test_the_config_feed_forward_wins_and_the_default_is_last() -> None:
    given = Config(speed_mps=3.0, speed=SpeedParams(ff_per_mps=0.2))
    hold, _, _ = choose(given, ROVER, ARDUPILOT, outputs(), "MANUAL", ROVER_PARAMS)
    assert isinstance(hold, SpeedController) and hold.ff_per_mps == 0.2
    hold, notes, _ = choose(Config(speed_mps=3.0), ROVER, ARDUPILOT, outputs(), "MANUAL", {})
    assert isinstance(hold, SpeedController) and hold.ff_per_mps == 0.1
    assert hold.channel == ThrottleChannel(1500, 1900, 30, 1100)  # ArduPilot's defaults
    assert "not read" in notes[0]


def test_px4_manual_control_holds_on_z_with_ro_max_thr_speed() -> None:
    params = {"RO_MAX_THR_SPEED": 3.2}
    hold, notes, _ = choose(
        Config(speed_mps=3.0), ROVER, PX4, outputs("manual-control", None), "MANUAL", params
    )
    assert isinstance(hold, SpeedController)
    assert hold.channel == ThrottleChannel(1500, 2000, 0, 1000)  # z 500..1000 as µs
    assert hold.ff_per_mps == pytest.approx(1 / 3.2)
    assert "1 / RO_MAX_THR_SPEED 3.2 m/s" in notes[0]


def test_ardupilot_plane_maps_the_speed_onto_the_airspeed_stick() -> None:
    params = {"AIRSPEED_MIN": 10.0, "AIRSPEED_MAX": 30.0, "RC3_MIN": 1000.0, "RC3_MAX": 2000.0,
              "RC3_TRIM": 1000.0}  # fmt: skip
    hold, notes, warnings = choose(
        Config(speed_mps=18.0), PLANE, ARDUPILOT, outputs(), "FBWB", params
    )
    assert isinstance(hold, AirspeedStick) and not warnings
    assert hold.update(18.0, 25.0, 0.0) == 1422  # RC3_DZ unread: Plane's default 30
    assert "held as airspeed 18 m/s at 1422 µs" in notes[0]
    _, _, warnings = choose(Config(speed_mps=40.0), PLANE, ARDUPILOT, outputs(), "FBWA", params)
    assert any("outside AIRSPEED_MIN/AIRSPEED_MAX" in w for w in warnings)
    assert any("mode FBWA" in w and "FBWB" in w for w in warnings)
    old = {"ARSPD_FBW_MIN": 9.0, "ARSPD_FBW_MAX": 22.0}  # before 4.5
    hold, _, _ = choose(Config(speed_mps=18.0), PLANE, ARDUPILOT, outputs(), "CRUISE", old)
    assert isinstance(hold, AirspeedStick) and (hold.min_mps, hold.max_mps) == (9.0, 22.0)


def test_planes_without_an_airspeed_range_and_px4_planes_are_refused() -> None:
    with pytest.raises(ConfigError, match="AIRSPEED_MIN"):
        choose(Config(speed_mps=18.0), PLANE, ARDUPILOT, outputs(), "FBWB", {})
    with pytest.raises(ConfigError, match="PX4 fixed wing"):
        choose(Config(speed_mps=18.0), PLANE, PX4, outputs(), "ALTCTL", {})


def test_config_rules_of_speed() -> None:
    assert Config(speed_mps=3.0).drives_throttle
    assert Config(throttle_pwm_us=1650).drives_throttle and not Config().drives_throttle
    Config(speed_mps=3.0, throttle_channel=3, channel=1)  # a throttle channel for --speed
    with pytest.raises(ConfigError, match="held in the turns too"):
        Config(speed_mps=3.0, throttle_pwm_us=1650, turn_throttle_pwm_us=1600)
    with pytest.raises(ConfigError, match="speed_mps cannot go out"):
        Config(speed_mps=3.0, output="duty-serial:/dev/null", gps="gpsd")
    with pytest.raises(ConfigError, match="speed_mps"):
        Config(speed_mps=0.0)


@pytest.mark.parametrize(
    ("params", "before", "after", "why"),
    [
        ((1.0, 2.5), None, 2.5, None),  # ground speed
        ((0.0, 4.0), 2.5, 4.0, None),  # airspeed: the speed gpsnav holds on a plane
        ((1.0, -1.0), 2.5, 2.5, "no change"),
        ((1.0, -2.0), 2.5, 2.5, "no change"),
        ((1.0, 0.0), 2.5, 2.5, "no change"),
        ((2.0, 1.0), 2.5, 2.5, "climb speed: not a speed gpsnav holds"),
        ((3.0, 1.0), None, None, "descent speed"),
    ],
)
def test_do_change_speed_rules(
    params: tuple[float, float], before: float | None, after: float | None, why: str | None
) -> None:
    speed, reason = change_speed(params, before)
    assert speed == after
    if why is None:
        assert reason is None
    else:
        assert reason is not None and why in reason


def test_px4_rc_override_holds_on_its_throttle_channel() -> None:
    params = {"RC3_MIN": 1000.0, "RC3_TRIM": 1500.0, "RC3_MAX": 2000.0, "RC3_DZ": 10.0}
    hold, notes, _ = choose(
        Config(speed_mps=3.0), ROVER, PX4, outputs("rc-override", 3), "MANUAL", params
    )
    assert isinstance(hold, SpeedController)
    assert hold.channel == ThrottleChannel(1500, 2000, 10, 1000)
    assert hold.ff_per_mps == 0.1 and "not read" in notes[0]  # no RO_MAX_THR_SPEED
