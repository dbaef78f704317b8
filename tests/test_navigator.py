"""The navigator's state machine, driven on its own clock (no I/O in it to mock)."""

from __future__ import annotations

from gpsnav.config import Config
from gpsnav.guidance.geodesy import destination
from gpsnav.guidance.mission import Mission, Waypoint
from gpsnav.link.fix import Fix
from gpsnav.link.output import RELEASE, Command
from gpsnav.service.navigator import Navigator

HOME = (15.5, 32.53)


def mission() -> Mission:
    lat, lon = destination(*HOME, 90.0, 300.0)
    return Mission((Waypoint(lat, lon),), home=Waypoint(*HOME))


def fix(valid: bool = True, course: float | None = 0.0, speed: float = 8.0) -> Fix:
    return Fix(HOME[0], HOME[1], course, speed, None, valid)


def started(config: Config | None = None) -> Navigator:
    nav = Navigator(config or Config(), mission())
    assert nav.on_heartbeat(0.0) is None
    assert nav.state == "waiting"
    return nav


def test_steers_at_once_and_refreshes_at_rate() -> None:
    nav = started()
    out = nav.on_fix(fix(), 0.0)
    assert out is not None and nav.state == "steering"
    assert out == Command(107)  # target due east, course north: full right (byte 107)
    assert nav.tick(0.05) is None  # not yet due at 10 Hz
    assert nav.tick(0.10) == out  # refreshed
    assert nav.tick(0.15) is None


def test_fix_lost_neutral_then_release_then_resume() -> None:
    nav = started()
    nav.on_fix(fix(), 0.0)
    assert nav.on_heartbeat(0.9) is not None  # any input may carry a due refresh
    assert nav.state == "steering"
    held = nav.tick(1.05)  # no fix for > 1 s
    assert nav.state == "holding" and "no fix" in nav.reason
    assert held is not None and held == Command(127)  # neutral
    nav.on_heartbeat(1.9)
    released = nav.tick(2.05)  # a further second
    assert nav.state == "released"
    assert released is not None and released == RELEASE
    back = nav.on_fix(fix(), 2.2)
    assert nav.state == "steering" and back is not None and back == Command(107)


def test_invalid_fix_holds_neutral_and_is_answered() -> None:
    nav = started()
    nav.on_fix(fix(), 0.0)
    out = nav.on_fix(fix(valid=False), 0.2)
    assert nav.state == "holding" and out == Command(127)
    nav.on_heartbeat(1.0)
    assert nav.on_fix(fix(valid=False), 1.2) == RELEASE
    assert nav.state == "released"


def test_slow_holds_neutral() -> None:
    nav = started()
    out = nav.on_fix(fix(speed=0.3), 0.0)
    assert nav.state == "holding" and "slow" in nav.reason
    assert out == Command(127)


def test_manual_takeover_releases_and_resumes() -> None:
    nav = started()
    nav.on_rc_channels(1000, 0.0)
    nav.on_fix(fix(), 0.0)
    out = nav.on_rc_channels(1900, 0.05)
    assert nav.state == "released" and out == RELEASE
    assert nav.tick(0.5) is None  # no refresh while released
    nav.on_rc_channels(1000, 0.6)
    assert nav.state == "steering"
    assert nav.on_fix(fix(), 0.6) == Command(107)


def test_a_switch_high_before_it_was_ever_seen_low_is_no_takeover() -> None:
    nav = started(Config(switch_channel=7))
    assert nav.on_fix(fix(), 0.0) is None  # the switch's state is not known yet
    assert nav.state == "waiting" and "waiting for RC_CHANNELS" in nav.reason
    assert nav.on_rc_channels(1800, 0.0) is None  # high from the start (SITL's ch5 / ch8)
    assert nav.on_fix(fix(), 0.05) is None  # nothing steered, nothing released
    assert nav.state == "standby" and "reads high (1800 µs) and was never seen low" in nav.reason
    nav.on_rc_channels(1000, 0.1)  # the pilot hands over by moving it low
    assert nav.on_fix(fix(), 0.15) == Command(107)
    out = nav.on_rc_channels(1800, 0.2)  # and high again is a takeover
    assert nav.state == "released" and "pilot took over" in nav.reason
    assert out == RELEASE


def test_no_resume_stops_for_good() -> None:
    nav = started(Config(resume=False))
    nav.on_rc_channels(1000, 0.0)
    nav.on_fix(fix(), 0.0)
    out = nav.on_rc_channels(1900, 0.05)
    assert nav.done and out == RELEASE
    nav.on_rc_channels(1000, 0.1)
    assert nav.done


def test_link_lost_stops_sending_and_resumes() -> None:
    nav = started()
    nav.on_fix(fix(), 0.0)
    assert nav.tick(3.05) is None
    assert nav.state == "link-lost"
    assert nav.on_fix(fix(), 3.1) is None
    nav.on_heartbeat(4.0)
    assert nav.state == "steering"


def test_throttle_goes_with_steering_and_is_released_with_it() -> None:
    nav = started(Config(throttle_channel=3, throttle_pwm_us=1650))
    out = nav.on_fix(fix(), 0.0)
    assert out == Command(107, 1650)
    assert nav.on_rc_channels(1900, 0.1) == RELEASE


def test_mission_complete_releases() -> None:
    nav = started()
    m = mission().waypoints[0]
    out = nav.on_fix(Fix(m.lat_deg, m.lon_deg, 90.0, 8.0, None, True), 0.0)
    assert nav.done and out == RELEASE
    assert [t.new for t in nav.transitions][-1] == "done"


def test_an_impossible_jump_is_counted_and_never_steered_on() -> None:
    nav = started()
    good = nav.on_fix(fix(), 0.0)
    assert good == Command(107)
    far = Fix(HOME[0], 0.0, 0.0, 8.0, None, True)  # lon ≈ 0: SITL at the antimeridian
    assert nav.on_fix(far, 0.2) == good  # the last command, not one steered on the jump
    assert nav.gate.rejected == 1 and nav.state == "steering"
    assert nav.on_fix(fix(), 0.4) == good  # the next good fix goes on
    fast = Fix(HOME[0], HOME[1], 0.0, 250.0, None, True)  # an impossible speed
    nav.on_fix(fast, 0.6)
    assert nav.gate.rejected == 2


def test_the_gate_believes_a_consistent_new_position() -> None:
    from gpsnav.guidance.plausibility import CONFIRM_FIXES, FixGate, Seen

    gate = FixGate(100.0)
    assert gate.check(Seen(15.5, 32.53, 0.0), 5.0) is None
    moved = [Seen(15.6, 32.53, 0.2 * i) for i in range(1, CONFIRM_FIXES + 1)]  # 11 km away
    verdicts = [gate.check(s, 5.0) for s in moved]
    assert all(v is not None and "m from the last good fix" in v for v in verdicts[:-1])
    assert verdicts[-1] is None and gate.rejected == CONFIRM_FIXES - 1
