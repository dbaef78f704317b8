"""The orbit guard (law-agnostic) and the navigator giving up a circled target."""

from __future__ import annotations

import pytest

from gpsnav.config import Config
from gpsnav.guidance.geodesy import destination, wrap360
from gpsnav.guidance.law import GuidanceParams
from gpsnav.guidance.mission import Mission, Waypoint
from gpsnav.guidance.orbit import OrbitGuard, OrbitParams
from gpsnav.link.fix import Fix
from gpsnav.service.navigator import Navigator

HOME = (15.5, 32.53)


def circle(
    turns: float, radius_m: float = 20.0, step_deg: float = 10.0
) -> list[tuple[float, float, float]]:
    """(lat, lon, course) around HOME clockwise, ``turns`` times."""
    out = []
    for k in range(int(turns * 360 / step_deg) + 1):
        bearing = k * step_deg
        lat, lon = destination(*HOME, bearing, radius_m)
        out.append((lat, lon, wrap360(bearing + 90.0)))  # clockwise: course 90° right of radial
    return out


def test_circling_at_a_constant_distance_is_an_orbit_after_one_and_a_half_turns() -> None:
    guard = OrbitGuard()
    flags = [guard.update(0, 20.0, course) for _, _, course in circle(2.0)]
    first = flags.index(True)
    assert 540.0 < first * 10.0 <= 550.0
    assert guard.turned_deg > 540.0


def test_getting_closer_restarts_the_count_and_a_new_target_starts_afresh() -> None:
    guard = OrbitGuard()
    courses = [c for _, _, c in circle(2.0)]
    # a spiral in: 2 m closer per turn never counts as an orbit
    assert not any(guard.update(0, 50.0 - k * 2.0 / 36, c) for k, c in enumerate(courses))
    guard = OrbitGuard()
    assert not any(guard.update(0, 20.0, c) for c in courses[:50])  # 490°
    assert not any(guard.update(1, 20.0, c) for c in courses[50:])  # next target: afresh


def test_weaving_and_unknown_courses_are_not_turns() -> None:
    guard = OrbitGuard()
    weave = [0.0, 30.0, -30.0] * 100
    assert not any(guard.update(0, 20.0, c % 360) for c in weave)
    assert not any(guard.update(0, 20.0, None) for _ in range(100))
    with pytest.raises(ValueError):
        OrbitParams(max_turn_deg=180.0)


@pytest.mark.parametrize("law", ["paper", "track"])
def test_the_navigator_gives_up_a_circled_target_and_moves_on(law: str) -> None:
    # a target the reaching rules never mark: circled at 20 m (radius 3 m, no passing);
    # the guard is the navigator's, so every law gets it
    nxt = Waypoint(*destination(*HOME, 0.0, 500.0))
    mission = Mission((Waypoint(*HOME, seq=4), nxt), name="orbit")
    cfg = Config(law=law, guidance=GuidanceParams(reach_by_passing=False))
    nav = Navigator(cfg, mission)
    nav.on_heartbeat(0.0)
    for k, (lat, lon, course) in enumerate(circle(1.6)):
        nav.on_heartbeat(k * 0.2)
        nav.on_fix(Fix(lat, lon, course, 8.0, None, True), k * 0.2)
    assert [(g.index, round(g.dist_m)) for g in nav.given_up] == [(0, 20)]
    assert nav.law.index == 1 and nav.law.reached == []
    assert nav.state == "steering" and nav.last_step is not None and nav.last_step.wp_index == 1


def test_the_navigator_refuses_a_first_waypoint_far_away_unless_told() -> None:
    far = Mission((Waypoint(*destination(*HOME, 90.0, 60_000.0)),), name="far")
    fix = Fix(*HOME, 0.0, 8.0, None, True)
    nav = Navigator(Config(), far)
    nav.on_heartbeat(0.0)
    assert nav.on_fix(fix, 0.0) == nav.release_values()  # never steered; released
    assert nav.state == "done" and "60.0 km" in nav.reason and "allow_far_start" in nav.reason
    assert nav.last_step is None
    ok = Navigator(Config(allow_far_start=True), far)
    ok.on_heartbeat(0.0)
    assert ok.on_fix(fix, 0.0) is not None and ok.state == "steering"


def test_the_first_leg_starts_at_the_vehicle_not_at_a_stale_home_row() -> None:
    # ArduSub's mission: home row in Canberra, waypoints in California (as gpsnav run loads it)
    from gpsnav.service.runner import Service

    wp0 = (34.0, -118.0)
    wp1 = destination(*wp0, 0.0, 200.0)
    mission = Mission((Waypoint(*wp0), Waypoint(*wp1)), home=Waypoint(-35.3, 149.1))
    for heading in (0.0, 90.0, 180.0, 270.0):
        service = Service(Config(), mission)
        nav = service.nav
        nav.on_heartbeat(0.0)
        here = destination(*wp0, wrap360(heading + 180.0), 40.0)  # 40 m short of it
        nav.on_fix(Fix(*here, heading, 8.0, None, True), 0.0)
        assert nav.law.reached == [] and nav.law.index == 0, heading
        assert nav.law.leg_start == here
