"""What gpsnav tells the ground station: the navigator's changes and target events in words."""

from __future__ import annotations

from gpsnav.config import Config
from gpsnav.guidance.geodesy import destination
from gpsnav.guidance.law import Reached
from gpsnav.guidance.mission import Mission, Waypoint
from gpsnav.link.fix import Fix
from gpsnav.link.transport import mavlink2
from gpsnav.service.gcs_report import GcsReport, event_text, transition_text
from gpsnav.service.navigator import GivenUp, Navigator, Transition

HOME = (15.5, 32.53)
NOTICE, INFO = mavlink2.MAV_SEVERITY_NOTICE, mavlink2.MAV_SEVERITY_INFO
WARNING, ERROR = mavlink2.MAV_SEVERITY_WARNING, mavlink2.MAV_SEVERITY_ERROR


def mission(dist_m: float = 300.0) -> Mission:
    wp = Waypoint(*destination(*HOME, 90.0, dist_m))
    return Mission((wp,), home=Waypoint(*HOME))


def fix(lat: float = HOME[0], lon: float = HOME[1], valid: bool = True) -> Fix:
    return Fix(lat, lon, 90.0, 8.0, None, valid)


def wired(m: Mission, config: Config | None = None) -> tuple[Navigator, list[tuple[int, str]]]:
    """A navigator whose report says into a list, as the service wires them."""
    said: list[tuple[int, str]] = []
    nav: Navigator
    report = GcsReport(m, lambda: None if nav.law.done else nav.law.index)
    report.say = lambda sev, text: said.append((sev, text))
    nav = Navigator(config or Config(), m, on_transition=report.transition, on_event=report.event)
    return nav, said


def test_a_run_told_step_by_step() -> None:
    m = mission(20.0)
    nav, said = wired(m)
    nav.on_heartbeat(0.0)
    nav.on_fix(fix(), 0.0)
    nav.on_heartbeat(0.9)
    nav.tick(1.05)  # no fix for > 1 s: holding
    nav.on_heartbeat(1.9)
    nav.tick(2.05)  # a further second: released
    nav.on_fix(fix(), 2.1)  # the fix is back
    wp = m.waypoints[0]
    nav.on_fix(fix(wp.lat_deg, wp.lon_deg), 4.0)  # at the waypoint
    assert said == [
        (INFO, "waiting for the first valid fix"),
        (NOTICE, "steering to #1"),
        (WARNING, "fix lost (no fix for 1 s): rudder neutral"),
        (WARNING, "released to the pilot: fix lost (no fix for 1 s)"),
        (NOTICE, "fix back, steering to #1"),
        (INFO, "waypoint #1 reached (area)"),
        (NOTICE, "mission complete, servo released"),
    ]


def test_far_start_is_an_error() -> None:
    nav, said = wired(mission(50_000.0))
    nav.on_heartbeat(0.0)
    nav.on_fix(fix(), 0.0)
    assert said[-1][0] == ERROR and said[-1][1].startswith("refused: ")


def test_takeover_and_hand_back() -> None:
    nav, said = wired(mission(), Config(switch_channel=7))
    nav.on_heartbeat(0.0)
    nav.on_rc_channels(1000, 0.0)
    nav.on_fix(fix(), 0.0)
    nav.on_rc_channels(1900, 0.1)
    nav.on_rc_channels(1000, 0.2)
    assert said[-3:] == [
        (NOTICE, "steering to #1"),
        (NOTICE, "released: pilot took over"),
        (NOTICE, "pilot handed back, steering to #1"),
    ]


def test_link_lost_and_back() -> None:
    nav, said = wired(mission())
    nav.on_heartbeat(0.0)
    for i in range(36):  # fixes, no heartbeat: the link is judged lost after 3 s
        nav.on_fix(fix(), 0.1 * i)
    nav.on_heartbeat(3.6)
    nav.on_fix(fix(), 3.6)
    assert said[-2:] == [
        (WARNING, "link lost: no heartbeat for 3 s, back 0.5 s later"),
        (NOTICE, "link back, steering to #1"),
    ]


def test_no_link_news_at_the_start_nor_without_a_link() -> None:
    m = mission()
    start = Transition(0.0, "link-lost", "waiting", "waiting for the first valid fix")
    assert transition_text(start, "no heartbeat yet", m, 0) == (INFO, start.reason)
    report = GcsReport(m, lambda: 0)  # say None: duty-serial, nobody to tell
    report.transition(start)
    report.event(Reached(0, "area", 1.0, *HOME))  # nothing raised, nothing said


def test_event_words() -> None:
    m = mission()
    assert event_text(Reached(0, "passed", 1.0, *HOME), m) == (INFO, "waypoint #1 reached (passed)")
    cut = Reached(0, "cut", 1.0, *HOME, miss_m=7.4)
    assert event_text(cut, m) == (INFO, "waypoint #1 reached (cut, 7 m off)")
    given = GivenUp(0, 5.0, *HOME, 23.6)
    assert event_text(given, m) == (WARNING, "gave up #1: circled without closing in, 24 m to go")
