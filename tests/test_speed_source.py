"""Which speed the speed hold runs on (gpsnav.service.speed_source): the autopilot's velocity
estimate where it is asked for and comes, else the fixes' GPS speed; and the navigator's
throttle answering each estimate at once while the fixes steer.

The last test drives the pure controller with a plant of its own, the shape of ArduPilot
SITL's motorboat (SIM_Sailboat: 2 kg, thrust 50 N per unit servo, hull drag 0.5 v²; the
servo is 0.8 of the throttle fraction): a boat that answers its throttle in about 0.7 s."""

from __future__ import annotations

from dataclasses import replace

import pytest

from gpsnav.config import Config
from gpsnav.guidance.geodesy import destination
from gpsnav.guidance.mission import Mission, Waypoint
from gpsnav.link.fix import Fix
from gpsnav.link.mavlink import mavlink2
from gpsnav.pwm.speed import SpeedController, SpeedParams, ThrottleChannel
from gpsnav.service.navigator import Navigator
from gpsnav.service.speed_source import VELOCITY_STALE_S, SpeedSource, velocity_rate_hz

HOME = (15.5, 32.53)
ROVER = mavlink2.MAV_TYPE_GROUND_ROVER
BOAT = mavlink2.MAV_TYPE_SURFACE_BOAT
PLANE = mavlink2.MAV_TYPE_FIXED_WING
AP = mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA
PX4 = mavlink2.MAV_AUTOPILOT_PX4
CHANNEL = ThrottleChannel(1500, 2000, 30, 1100)
"""ArduPilot SITL's RC3 (1100/1500/2000 µs, RC3_DZ 30)."""


def test_the_estimate_is_asked_of_ardupilot_rover_on_its_own_gps() -> None:
    config = Config(speed_mps=3.0)
    assert velocity_rate_hz(config, ROVER, AP, external_gps=False, lock_step=False) == 10.0
    assert velocity_rate_hz(config, BOAT, AP, external_gps=False, lock_step=False) == 10.0
    assert velocity_rate_hz(config, PLANE, AP, False, False) == 0.0  # the stick asks airspeed
    assert velocity_rate_hz(config, ROVER, PX4, False, False) == 0.0  # held better on fixes
    assert velocity_rate_hz(config, BOAT, AP, external_gps=True, lock_step=False) == 0.0
    assert velocity_rate_hz(config, BOAT, AP, external_gps=False, lock_step=True) == 0.0
    assert velocity_rate_hz(Config(), BOAT, AP, False, False) == 0.0  # no --speed
    off = replace(config, speed=SpeedParams(velocity_rate_hz=0.0))
    assert velocity_rate_hz(off, BOAT, AP, False, False) == 0.0


def test_the_estimate_drives_while_it_comes_often_enough() -> None:
    source = SpeedSource()
    assert not source.velocity(0.0)  # not asked for: ignored
    assert source.fixes_drive(0.0)
    source.use_velocity = True
    assert source.velocity(1.0) and source.fixes_drive(1.0)  # one alone proves no stream
    assert source.velocity(1.1) and not source.fixes_drive(1.2)
    assert source.fixes_drive(1.1 + VELOCITY_STALE_S + 0.01)  # stopped: the fixes again
    source.velocity(5.0)
    source.velocity(6.0)  # 1 Hz: slower than the fixes, so they drive
    assert source.fixes_drive(6.05)


def steering(config: Config) -> Navigator:
    lat, lon = destination(*HOME, 0.0, 300.0)
    nav = Navigator(config, Mission((Waypoint(lat, lon),), home=Waypoint(*HOME)))
    nav.speed_hold = SpeedController(config.speed, CHANNEL, 0.06)
    nav.speed_source.use_velocity = True
    nav.on_heartbeat(0.0)
    return nav


def test_each_estimate_answers_with_its_throttle_and_the_fixes_keep_it() -> None:
    nav = steering(Config(throttle_channel=3, speed_mps=3.0))
    first = nav.on_fix(Fix(*HOME, 0.0, 2.0, None, True), 0.0)
    assert first is not None and nav.state == "steering" and first.throttle_us is not None
    assert nav.on_velocity(2.0, 100.0, 0.05) is None  # same speed, same µs: nothing to send
    slow = nav.on_velocity(1.0, 100.1, 0.1)  # slower: more throttle, sent at once
    assert slow is not None and slow.throttle_us is not None
    assert slow.throttle_us > first.throttle_us and slow.steer_byte == first.steer_byte
    # a fix while the estimate comes steers and keeps the estimate's throttle
    fixed = nav.on_fix(Fix(*HOME, 0.0, 9.0, None, True), 0.15)
    assert fixed is not None and fixed.throttle_us == slow.throttle_us
    # the estimate stopped: the fix's GPS speed (9 m/s, far too fast) takes the throttle
    late = nav.on_fix(Fix(*HOME, 0.0, 9.0, None, True), 0.1 + VELOCITY_STALE_S + 0.1)
    assert late is not None and late.throttle_us == CHANNEL.trim_us


def boat_speeds(rate_hz: float, delay_s: float, time_s: float = 60.0) -> list[float]:
    """The motorboat-shaped plant (module doc) at 3 m/s demand, the controller updated at
    ``rate_hz`` on the true speed, its throttle applied ``delay_s`` later; the speeds (m/s)
    of the last half, every 10 ms."""
    ctl = SpeedController(SpeedParams(), CHANNEL, 0.06)
    dt, v, t, u = 0.001, 0.0, 0.0, 0.0
    queue: list[tuple[float, float]] = []
    next_s, out = 0.0, []
    for k in range(round(time_s / dt)):
        t = k * dt
        if t >= next_s:
            next_s += 1.0 / rate_hz
            queue.append((t + delay_s, CHANNEL.fraction(ctl.update(3.0, v, t))))
        while queue and queue[0][0] <= t:
            u = queue.pop(0)[1]
        v += (50.0 * 0.8 * u - 0.5 * v * abs(v)) / 2.0 * dt
        if t > time_s / 2 and k % 10 == 0:
            out.append(v)
    return out


@pytest.mark.parametrize("delay_s", [0.05, 0.15, 0.25])
def test_the_pi_holds_a_quick_boat_on_a_prompt_10_hz_speed(delay_s: float) -> None:
    speeds = boat_speeds(10.0, delay_s)
    assert max(abs(v - 3.0) for v in speeds) < 0.05, (min(speeds), max(speeds))


def test_the_same_boat_limit_cycles_on_a_speed_04_s_late_at_5_hz() -> None:
    # the CI failure's loop: GPS lag 0.1 s, 0.2–0.27 s on to the override, a fix's hold
    speeds = boat_speeds(5.0, 0.4)
    assert max(speeds) - min(speeds) > 1.0
    assert sum(speeds) / len(speeds) > 3.1  # the clamp at trim biases it up
