"""The track law on missions it was not tuned on: seeded random missions, closed loop through
the fake vehicle's models (rover, plane, boat), calm (issue 21).

Every mission is one of six kinds, in units of the profile's turn radius r at the deflection
limit: tight zigzags (120–170° turns, legs 0.8–2.5 r), hairpins (160–178°, 1–8 r), a waypoint
inside the turn circle after each long leg (0.5–1.5 r), collinear points (mostly straight on,
0.6–6 r), a closed loop (3–8 r) and a mix (±170°, 0.6–10 r); every fifth mission's first
waypoint is inside the turn circle, ahead (20 m on the rover and boat, 0.75 r on the plane),
and every third starts on a random heading. Scored as benchmarks/quality.py scores: the
true track against the through-every-point Dubins optimum
(gpsnav.guidance.dubins.dubins_mission_optimum_m, 10° arrival grid) at two radii: the
model's own (``ratio``, what the bounds below assert, as before) and the radius the law
flies its arcs, the median planning radius of the plans it followed (``ratio_flown``: the
issue's "at the radius flown"; the law plans 2–5 % wider than the model's radius to keep
authority to correct, and on a knife-edge mission the optimum at the true radius is one no
vehicle flying wider can match). Both are printed by the sweep below.

The law in process (no link): the model steps 0.1 s, two steps a fix (5 Hz), as the quality
benchmark's fake vehicle (``--physics-dt 0.1``): 210 flights in ~70 s on a loaded machine.
"""

from __future__ import annotations

import math
import random
import statistics
from dataclasses import dataclass
from itertools import pairwise

import pytest
from test_track import true_radius_m  # the model's own radius (eq. M3)

from fake_vehicle.model import PROFILES, VehicleModel
from gpsnav.guidance.dubins import dubins_mission_optimum_m
from gpsnav.guidance.geodesy import destination, distance_m
from gpsnav.guidance.law import GuidanceParams
from gpsnav.guidance.mission import Waypoint
from gpsnav.guidance.track import TrackLaw, TrackParams
from gpsnav.pwm.servo import ServoChannel

HOME = (15.5, 32.53)
SERVO = ServoChannel()
KINDS = ("zigzag", "hairpin", "inside", "collinear", "loop", "mixed")
SEEDS = range(1, 71)
"""70 missions a profile, 210 flown in all. 200 a profile, 600, take ~2–4 min on a loaded
2-core machine (``python tests/test_track_missions.py 200`` prints their numbers): at the
true radius worst 1.082 rover, 1.081 plane, 1.084 boat, all seed 102 (a zigzag, a knife
edge: WORST_RATIO's docstring), 15, 17, 21 of 200 over 1.02; at the radius flown worst
1.013 (seed 169), 1.013 (78), 1.014 (78), median 1.002, none over 1.02; 0 loop-backs,
every waypoint reached inside its area."""
WORST_RATIO = 1.05
"""Worst path / optimum (at the model's true radius) a profile may fly. Measured, seeds
1–70: rover 1.029 (seed 60), plane 1.030 (66), boat 1.036 (60). The law plans its arcs 2 %
(legs that hold no line) to 5 % (held lines) wider than the true radius, to keep authority
to correct on them, and that margin alone costs its share on missions that are mostly arc;
at the true radius the optimum can be a knife edge (seed 102: the optimum at 1.02 × the
radius is 1.063 × the one at the radius, as the next waypoint falls inside the turn
circle), which no vehicle flying wider than its radius can match (seed 102 at the radius
flown: not among the 5 worst)."""
WORST_FLOWN_RATIO = 1.02
"""Worst path / optimum at the radius flown a profile may fly: the issue's goal. Measured,
seeds 1–70: rover 1.012 (seed 17), plane 1.011 (61), boat 1.014 (30); boat seed 63, the
one over it before its start's plan was placed again, 1.011 (its test below)."""
MEDIAN_RATIO = 1.015
"""Median path / optimum a profile may fly (measured, seeds 1–70: 1.0060–1.0066)."""


@dataclass(frozen=True)
class Mission:
    kind: str
    heading_deg: float
    waypoints: tuple[Waypoint, ...]


def mission(seed: int, r: float) -> Mission:
    """Seeded random mission ``seed`` for turn radius r (m) (module doc)."""
    rng = random.Random(seed)
    kind = KINDS[seed % len(KINDS)]
    course = rng.uniform(0.0, 360.0)
    point, wps = HOME, []
    for i in range(rng.randint(4, 7)):
        if kind == "zigzag":
            turn, d = rng.uniform(120.0, 170.0) * (1 if i % 2 else -1), rng.uniform(0.8, 2.5) * r
        elif kind == "hairpin":
            turn, d = rng.choice((-1, 1)) * rng.uniform(160.0, 178.0), rng.uniform(1.0, 8.0) * r
        elif kind == "inside":
            turn = rng.uniform(-170.0, 170.0)
            d = rng.uniform(0.5, 1.5) * r if i % 2 else rng.uniform(3.0, 10.0) * r
        elif kind == "collinear":
            turn, d = rng.choice((0.0, 0.0, rng.uniform(-60.0, 60.0))), rng.uniform(0.6, 6.0) * r
        elif kind == "loop":
            turn, d = 360.0 / 5 + rng.uniform(-10.0, 10.0), rng.uniform(3.0, 8.0) * r
        else:
            turn, d = rng.uniform(-170.0, 170.0), rng.uniform(0.6, 10.0) * r
        course = (course + (turn if i else 0.0)) % 360.0
        if i == 0 and seed % 5 == 0:
            d = 20.0 if r < 40.0 else 0.75 * r  # the first waypoint inside the turn circle
        point = destination(*point, course, d)
        wps.append(Waypoint(*point))
    first = math.degrees(math.atan2(*_en(wps[0])))
    heading = rng.uniform(0.0, 360.0) if seed % 3 == 0 and seed % 5 else first % 360.0
    return Mission(kind, heading, tuple(wps))


def _en(wp: Waypoint) -> tuple[float, float]:
    dn = math.radians(wp.lat_deg - HOME[0]) * 6371008.8
    de = math.radians(wp.lon_deg - HOME[1]) * 6371008.8 * math.cos(math.radians(HOME[0]))
    return de, dn


@dataclass(frozen=True)
class Flown:
    ratio: float
    hows: tuple[str, ...]
    loop_backs: int
    ratio_flown: float = math.nan
    """Path / the optimum at the radius the law planned its arcs (module doc)."""


def fly(m: Mission, profile: str, seed: int) -> Flown:
    """The mission flown closed loop (module doc); path / optimum at the model's radius
    and at the law's planning radius."""
    prof = PROFILES[profile]
    model = VehicleModel(prof, *HOME, heading_deg=m.heading_deg, seed=seed)
    law = TrackLaw(m.waypoints, GuidanceParams(), TrackParams(), start=Waypoint(*HOME))
    law.set_vehicle_type(prof.mav_type)
    throttle_us = model.throttle_us_for_speed(prof.cruise_speed_mps)
    steer_us, t, path_m = SERVO.trim_us, 0.0, 0.0
    last = HOME
    legs_m = sum(
        distance_m(*a, *b)
        for a, b in pairwise([HOME, *((w.lat_deg, w.lon_deg) for w in m.waypoints)])
    )
    limit_s = 60.0 + 4.0 * (legs_m + 20.0 * true_radius_m(profile)) / prof.cruise_speed_mps
    while t < limit_s and not law.done:
        model.advance(0.1, steer_us, throttle_us)
        model.advance(0.1, steer_us, throttle_us)
        t += 0.2
        fix = model.gps_fix()
        step = law.update(fix.lat_deg, fix.lon_deg, fix.course_deg, fix.speed_mps, t)
        steer_us = SERVO.byte_to_us(step.duty if step.status in ("steer", "dead-band") else 127)
        here = (model.state.lat_deg, model.state.lon_deg)
        path_m += distance_m(*last, *here)
        last = here
    wps = [(w.lat_deg, w.lon_deg) for w in m.waypoints]
    opt = dubins_mission_optimum_m((*HOME, m.heading_deg), wps, true_radius_m(profile))
    hows = tuple(r.how for r in law.reached) if law.done else ("unfinished",)
    flown_m = statistics.median(law.planned_radii_m or [true_radius_m(profile)])
    opt_flown = dubins_mission_optimum_m((*HOME, m.heading_deg), wps, flown_m)
    return Flown(path_m / opt, hows, law.loop_backs, path_m / opt_flown)


@pytest.mark.timeout(600)
@pytest.mark.parametrize("profile", ["rover", "plane", "boat"])
def test_random_missions_every_waypoint_reached_near_the_optimum(profile: str) -> None:
    r = true_radius_m(profile)
    flown = {s: fly(mission(s, r), profile, s) for s in SEEDS}
    for s, f in flown.items():
        assert f.hows == ("area",) * len(mission(s, r).waypoints), (s, f)
        assert f.loop_backs == 0, (s, f)
    ratios = sorted(f.ratio for f in flown.values())
    worst = max(flown, key=lambda s: flown[s].ratio)
    at_flown = max(f.ratio_flown for f in flown.values())
    print(f"{profile}: worst {ratios[-1]:.4f} at the true radius, {at_flown:.4f} at the flown")
    assert statistics.median(ratios) <= MEDIAN_RATIO, ratios
    assert ratios[-1] <= WORST_RATIO, (worst, mission(worst, r).kind, ratios[-10:])
    worst_flown = max(flown, key=lambda s: flown[s].ratio_flown)
    assert at_flown <= WORST_FLOWN_RATIO, (worst_flown, mission(worst_flown, r).kind, at_flown)


def assert_pinned_seed_flown_well(seed: int, profile: str, bound: float = 1.01) -> None:
    """Random mission ``seed`` on ``profile``: every waypoint reached in its area, no
    loop-back, within ``bound`` (1 % unless told) of the optimum at the radius flown."""
    m = mission(seed, true_radius_m(profile))
    f = fly(m, profile, seed)
    assert f.hows == ("area",) * len(m.waypoints) and f.loop_backs == 0, f
    assert f.ratio_flown <= bound, f


@pytest.mark.timeout(120)
@pytest.mark.parametrize("profile", ["rover", "plane", "boat"])
def test_held_leg_costed_as_its_direct_path_where_that_is_flown(profile: str) -> None:
    """Seed 140: the held leg WP2 → WP3 has WP4 inside the turn circle behind WP3, so its
    line is a detour the follower drops; costed as the line, the arrival at WP2 was chosen
    for it (191° where the optimum's is 160°): 1.058–1.063 × the optimum at the radius
    flown. Costed as the direct path it is flown as: 0.999–1.002."""
    assert_pinned_seed_flown_well(140, profile)


@pytest.mark.timeout(120)
@pytest.mark.parametrize("profile", ["rover", "plane", "boat"])
def test_arrival_at_a_held_leg_chosen_with_its_direct_path(profile: str) -> None:
    """Seed 175 (a hairpin): the held leg WP0 → WP1 is flown best as its direct path (a
    loop round to 260°, then on to WP2, as the optimum flies it). The arrival at WP1 was
    chosen on the held line's cost alone, where that loop is an S onto the line and off
    again, so it took 64° and a wider loop at WP2: 1.042 / 1.031 / 1.035 × the optimum at
    the radius flown. With the direct path costed where the follower flies it: 1.005 /
    1.000 / 1.003."""
    assert_pinned_seed_flown_well(175, profile)


@pytest.mark.timeout(120)
@pytest.mark.parametrize("profile", ["rover", "plane", "boat"])
def test_hairpin_legs_flown_direct_where_their_line_is_a_detour(profile: str) -> None:
    """Seed 187 (a hairpin): three held legs whose lines, at the arrivals chosen, are 2–10 m
    (0.07–0.35 r) longer than their direct paths, each an S onto the line and off again
    after a hairpin's loop: with the line held unless the direct path is shorter by a
    whole radius, 1.030 / 1.023 / 1.022 × the optimum at the radius flown; with a quarter
    radius (DETOUR_R), 1.006 / 1.004 / 1.001."""
    assert_pinned_seed_flown_well(187, profile)


@pytest.mark.timeout(120)
def test_no_current_fitted_to_a_boat_still_reaching_its_speed() -> None:
    """Boat seed 108 (a zigzag of 1–2 r legs): its ground velocities were fitted from 15 s
    after moving off (5 τ of its speed lag, 0.6 % short of cruise) and the first fit, over
    86° of heading while the speed still rose, read a 0.17 m/s current in calm water (9 %):
    the loop into WP1 was planned again 16 % wider, 1.047 × the optimum at the radius flown.
    From 20 s (wind_settle_s): no current, 0.994."""
    assert_pinned_seed_flown_well(108, "boat")


@pytest.mark.timeout(120)
@pytest.mark.parametrize(("seed", "profile"), [(78, "rover"), (131, "boat")])
def test_first_plan_made_on_the_mean_course_moving_off(seed: int, profile: str) -> None:
    """Moving off from rest, the first plan is made on the course filter's estimate. That
    kept the first course it was given, the slowest and noisiest (k / V at 0.5 m/s), with a
    gain of Δt V² / τ of 0.006–0.025 a fix: rover seed 78 planned from a course 4.0° off
    (the raw course of that fix: 2.5°), boat seed 131 from 6.0° off (2.8°), and the follower
    made up for it on the first loop: 1.0192 / 1.0231 × the optimum at the radius flown. As
    the V²-weighted mean of the courses so far (gpsnav.guidance.track_filter): 1.6° / 2.8°
    off, 1.0096 / 1.0072."""
    assert_pinned_seed_flown_well(seed, profile)


@pytest.mark.timeout(120)
def test_a_boat_moving_off_is_steered_once_its_course_is_sure() -> None:
    """Boat seed 138 (a zigzag): its first waypoint is 0.87 m outside the turn circle of the
    start at the planning radius (21.42 m). Held straight until 1 m/s (min_speed_mps: 2.2 s,
    1.28 m out) it was 0.37 m inside it, and the first plan was a loop (129 m for a 27 m leg):
    1.094 × the optimum at the radius flown. Steered from when the filtered course is as sure
    as one fix's at 1 m/s (Σ V² ≥ 1 m²/s²: 1.4 s, 0.56 m out): 1.000."""
    assert_pinned_seed_flown_well(138, "boat")


@pytest.mark.timeout(120)
def test_the_first_plan_placed_again_as_the_start_is_averaged() -> None:
    """Boat seed 63 (collinear, a first loop of 216° to the right): moving off from rest, the
    first plan was made 1.4 s in, from the 3 fixes with a course (the position filter starts
    again on a fix with none), 1.8 m from where the boat was (1.33 m E, 1.22 m N). The plan
    was 1.2 m longer than one from the boat's true pose, and the boat, outside that arc at
    full lock as the filter found where it was, came back onto it over the whole loop
    (+2.2 m): 1.0208 × the optimum at the radius flown, the only one of 600 missions over
    the issue's 1.02. The first plan is now made again from every fix until the filter has
    averaged START_PLACE_FIXES, where it arrives on the same course and is no longer
    (Path.placed_again): 1.0110."""
    assert_pinned_seed_flown_well(63, "boat", bound=1.02)


UTURN_RATIO = {"rover": 1.008, "plane": 1.015, "boat": 1.012}
"""The U-turn's path / optimum at the radius flown a profile may fly (measured, noise seed
1: 1.0054, 1.0115, 1.0082; the rover over noise seeds 1–5: 0.9996–1.0054; with the knife
edge of the test below, 1.0128, 1.0251, 1.0181)."""


@pytest.mark.timeout(120)
@pytest.mark.parametrize("profile", ["rover", "plane", "boat"])
def test_uturn_flies_the_path_its_arrival_was_costed_for(profile: str) -> None:
    """The quality benchmark's U-turn (a waypoint 8 r behind the start, then 8 r on): its
    first leg's held line is an S back onto the line after the turn, and the direct path
    is shorter by about DETOUR_R · r_p. The arrival chosen has to be flown on the path it
    was costed for: costed as the direct path (the line's join taken where a leave at
    a_max allows, too early) and then judged again as the line from the path built, the
    planner chose 140° and held the line (UTURN_RATIO). The line is now costed joined as
    late as it can be, and the path built is the one costed."""
    r = true_radius_m(profile)
    wp0 = destination(*HOME, 180.0, 8.0 * r)
    m = Mission("uturn", 0.0, (Waypoint(*wp0), Waypoint(*destination(*wp0, 180.0, 8.0 * r))))
    f = fly(m, profile, 1)
    assert f.hows == ("area", "area") and f.loop_backs == 0, f
    assert f.ratio_flown <= UTURN_RATIO[profile], f


if __name__ == "__main__":  # the numbers of a larger sweep: python tests/test_track_missions.py N
    import sys

    count = int(sys.argv[1]) if len(sys.argv) > 1 else len(SEEDS)
    for name in ("rover", "plane", "boat"):
        radius = true_radius_m(name)
        runs = [(fly(mission(s, radius), name, s), s) for s in range(1, count + 1)]
        ratios = sorted(f.ratio for f, _ in runs)
        worst_f, worst_s = max(runs, key=lambda fs: fs[0].ratio)
        flown = sorted(f.ratio_flown for f, _ in runs)
        worst_flown_f, worst_flown_s = max(runs, key=lambda fs: fs[0].ratio_flown)
        print(
            f"{name}: {count} missions, median {statistics.median(ratios):.4f}, "
            f"90 % {ratios[int(0.9 * len(ratios))]:.4f}, worst {worst_f.ratio:.4f} "
            f"(seed {worst_s}, {mission(worst_s, radius).kind}), over 1.02: "
            f"{sum(r > 1.02 for r in ratios)}, loop-backs {sum(f.loop_backs for f, _ in runs)}, "
            f"not all area {sum(set(f.hows) != {'area'} for f, _ in runs)}; at the radius "
            f"flown: median {statistics.median(flown):.4f}, worst {worst_flown_f.ratio_flown:.4f}"
            f" (seed {worst_flown_s}), over 1.02: {sum(r > 1.02 for r in flown)}"
        )
