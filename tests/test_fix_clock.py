"""The law's time is the fixes' own time stamps (FixClock): SITL's GPS time runs faster than
the wall, and the track law integrates speed over it."""

from __future__ import annotations

import itertools

from pymavlink.dialects.v20 import ardupilotmega as mav2
from pytest import approx

from gpsnav.config import Config
from gpsnav.guidance.geodesy import destination
from gpsnav.guidance.mission import Mission, Waypoint
from gpsnav.link.fix import Fix
from gpsnav.link.gps import fix_from_gps_raw_int
from gpsnav.service.navigator import FixClock, Navigator

HOME = (15.5, 32.53)
P, Q = (15.5, 32.53), (15.5001, 32.53)


def test_stamps_twenty_times_faster_than_the_service_clock_are_the_law_time() -> None:
    clock = FixClock()
    times = [clock.time_s(100.0 + 0.2 * i, 5.0 + 0.01 * i, (i, 0)) for i in range(6)]
    assert times[0] == 5.0  # counted on from the service clock at the first fix
    assert [round(b - a, 9) for a, b in itertools.pairwise(times)] == [0.2] * 5


def test_the_same_sample_again_takes_no_time() -> None:
    clock = FixClock()
    clock.time_s(10.0, 0.0, P)
    assert clock.time_s(10.0, 0.01, P) == 0.0  # an autopilot sent its last sample twice
    assert clock.time_s(10.2, 0.02, Q) == approx(0.2)  # and stamps are still believed


def test_one_stamp_on_two_positions_is_never_trusted_again() -> None:
    clock = FixClock()
    clock.time_s(10.0, 0.0, P)
    assert clock.time_s(10.0, 0.2, Q) == 0.2  # whole-second stamps at 5 Hz: the service clock
    assert clock.time_s(11.0, 0.4, P) == 0.4  # and from then on, though this one moved on


def test_a_stamp_that_jumps_back_or_far_steps_by_the_service_clock() -> None:
    clock = FixClock(max_step_s=5.0)
    clock.time_s(50.0, 0.0, P)
    assert clock.time_s(1.0, 0.5, Q) == 0.5  # the autopilot rebooted: boot time restarted
    assert clock.time_s(1.2, 0.51, P) == approx(0.7)  # stamps again
    assert clock.time_s(100.0, 0.52, Q) == approx(0.71)  # a 99 s jump is not believed
    assert clock.time_s(None, 0.62, P) == approx(0.81)  # no stamp: the service clock


def test_gps_raw_int_boot_time_is_a_stamp_not_a_utc_time() -> None:
    boot = mav2.MAVLink_gps_raw_int_message(10_035_000, 6, 155e6, 325e6, 0, 100, 100, 500, 0, 9)
    fix = fix_from_gps_raw_int(boot)
    assert fix.time is None and fix.stamp_s == 10.035  # ArduPilot SITL: boot time, µs
    unix = mav2.MAVLink_gps_raw_int_message(
        1_797_470_251_016_690, 6, 155e6, 325e6, 0, 100, 100, 500, 0, 9
    )
    fix = fix_from_gps_raw_int(unix)
    assert fix.time is not None and fix.stamp_s == fix.time.timestamp()
    none = mav2.MAVLink_gps_raw_int_message(0, 6, 155e6, 325e6, 0, 100, 100, 500, 0, 9)
    assert fix_from_gps_raw_int(none).stamp_s is None


def test_the_navigator_gives_the_law_the_fixes_stamps() -> None:
    lat, lon = destination(*HOME, 90.0, 60.0)
    nav = Navigator(Config(), Mission((Waypoint(lat, lon),), home=Waypoint(*HOME)))
    nav.on_heartbeat(0.0)
    for i in range(400):  # 10 m/s due east, a fix every 0.2 s of GPS time, 0.01 s of wall
        p = destination(*HOME, 90.0, 2.0 * i)
        nav.on_fix(Fix(*p, 90.0, 10.0, None, True, 7.0 + 0.2 * i), 0.01 * i)
        nav.on_heartbeat(0.01 * i)
        if nav.law.reached:
            break
    (r,) = nav.law.reached
    assert 5.4 <= r.time_s <= 6.0  # 57-60 m at 10 m/s in GPS time, not 0.3 s of wall


def test_a_fix_only_looked_at_leaves_the_clock_as_it_was() -> None:
    clock = FixClock()
    clock.time_s(10.0, 0.0, P)
    assert clock.time_s(10.0, 0.1, Q, take=False) == 0.1  # would untrust the stamps if taken
    assert clock.time_s(10.4, 0.2, Q) == approx(0.4)  # the gate refused it: stamps still good
