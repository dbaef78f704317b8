"""Corners cut inside the reach area (``--cut-within``, gpsnav.guidance.track_inset): the arc
of the planning radius through the point d from the waypoint on the turn's bisector, at any
radius; the plane square flown so in the fake vehicle's closed loop; and the like-for-like
span of a square (tests/sitl.py ``square_span``) the SITL benchmark scores AUTO and gpsnav by.

Corner sketch (a right turn at W, north then east; the inside is south-east):

        leg in ↑      ╭──→ leg out           W'  the moved vertex (outward when the tangent
               │    ╭╯                            arc of r at W would pass further than d)
     W'·  W ·  │   ╯ P = W + d · b            P  where the arc crosses the bisector
               │  ╯
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from sitl import square_span
from test_track import fix_step

from fake_vehicle.model import PROFILES, VehicleModel
from gpsnav.config import Config, ConfigError
from gpsnav.guidance.geodesy import destination, distance_m
from gpsnav.guidance.law import GuidanceParams
from gpsnav.guidance.mission import Waypoint
from gpsnav.guidance.track import TrackLaw
from gpsnav.guidance.track_follow import point_on
from gpsnav.guidance.track_inset import corner_at, plan_corner
from gpsnav.guidance.track_params import TrackParams
from gpsnav.guidance.track_roll import RollResponse
from gpsnav.pwm.servo import ServoChannel
from gpsnav.service.vehicle_setup import bank_limit

PREV = (0.0, -1000.0)
"""W_{k−1} (m): the leg in runs north into W_k at the origin."""
NEXT = (1000.0, 0.0)
"""W_{k+1} (m): the leg out runs east (a 90° right turn)."""


def track(within_m: float | None = 8.0) -> TrackParams:
    return TrackParams(cut_within_m=within_m)


def nearest_m(segments: list, point: tuple[float, float] = (0.0, 0.0)) -> float:
    """The least distance (m) of the path's points (every 0.05 m) from ``point``."""
    best = math.inf
    for seg in segments:
        n = max(1, math.ceil(seg.length_m / 0.05))
        for i in range(n + 1):
            e, nn = point_on(seg, seg.length_m * i / n)
            best = min(best, math.hypot(e - point[0], nn - point[1]))
    return best


@pytest.mark.parametrize("r_p", [10.0, 19.0, 35.0, 60.0, 140.0])
def test_the_arc_passes_the_waypoint_at_d_on_the_bisector_at_any_radius(r_p: float) -> None:
    corner = corner_at(PREV, NEXT, r_p, track(), r_p)
    assert corner is not None
    assert corner.turn_deg == pytest.approx(90.0)
    assert corner.course_deg == pytest.approx(45.0)
    assert corner.point == pytest.approx((8.0 / math.sqrt(2.0), -8.0 / math.sqrt(2.0)))
    # the vertex moves out (north-west) where the tangent arc at W would pass further than 8 m
    m = r_p * (math.sqrt(2.0) - 1.0)
    assert math.hypot(*corner.vertex) == pytest.approx(abs(8.0 - m))
    assert (corner.vertex[0] < 0.0) == (m > 8.0)
    plan = plan_corner((0.0, -900.0), 0.0, None, PREV, NEXT, r_p, track(), r_p, 0.0)
    assert plan is not None and plan.holds_line and plan.cut_miss_m is None
    end = plan.segments[-1]
    assert end.end == pytest.approx(corner.point, abs=1e-6)
    assert end.end_course_deg % 360.0 == pytest.approx(45.0)
    assert nearest_m(plan.segments) == pytest.approx(8.0, abs=0.01)
    # the rest of the arc, from P onto the leg out, passes no nearer
    after = plan_corner(
        (end.end[0] - 1000.0, end.end[1]), 45.0, (-1000.0, -1000.0), (-1000.0, 0.0),
        (0.0, -1000.0), r_p, track(), r_p, 0.0,
    )  # fmt: skip
    assert after is not None
    assert after.segments[0].turn == 1  # (on the arc, as far as the join grid allows)
    assert nearest_m(after.segments, (-1000.0, 0.0)) == pytest.approx(8.0, abs=0.05)


def test_a_cut_at_the_reach_radius_or_beyond_it_is_refused() -> None:
    inside = Config(
        track=TrackParams(cut_within_m=8.0), guidance=GuidanceParams(reach_radius_m=10.0)
    )
    assert inside.track.cut_within_m == 8.0
    with pytest.raises(ConfigError, match="below the reach radius"):
        Config(track=TrackParams(cut_within_m=8.0))  # the default 3 m
    with pytest.raises(ConfigError, match="below the reach radius"):  # on the area's edge
        Config(track=TrackParams(cut_within_m=10.0), guidance=GuidanceParams(reach_radius_m=10.0))


@pytest.mark.parametrize(
    ("prev", "nxt", "why"),
    [
        ((0.0, -100.0), NEXT, "a leg in too short to hold its line"),
        (PREV, (100.0, 0.0), "a leg out too short to hold its line"),
        (PREV, (0.0, 1000.0), "no turn"),
        (PREV, (1.0, -1000.0), "a hairpin"),
    ],
)
def test_a_corner_that_does_not_qualify_is_planned_as_usual(
    prev: tuple[float, float], nxt: tuple[float, float], why: str
) -> None:
    assert corner_at(prev, nxt, 35.0, track(), 35.0) is None, why
    assert corner_at(PREV, NEXT, 35.0, track(None), 35.0) is None  # off


HOME = (15.5, 32.53)
SQUARE = [
    destination(*HOME, 0.0, 1000.0),
    destination(*destination(*HOME, 0.0, 1000.0), 90.0, 1000.0),
    destination(*HOME, 90.0, 1000.0),
    HOME,
    destination(*HOME, 0.0, 1000.0),
]
"""tests/data/sitl/plane_square.waypoints' 1 km square (clockwise, its first corner again)."""
SERVO = ServoChannel()
PLANE = replace(
    PROFILES["plane"], cruise_speed_mps=22.9, max_speed_mps=30.0, bank_limit_deg=65.0,
    bank_turn_ratio=0.75,
)  # fmt: skip
"""ArduPlane SITL's plane as the fake vehicle models it: 22.9 m/s over ground at its cruise,
ROLL_LIMIT_DEG 65, rolling as SITL does (the profile's roll: tests/test_sitl_plane_roll.py),
turning at 0.75 of a coordinated turn's rate (SITL at 30° and 60°: 0.74–0.76)."""
ROLL = RollResponse(0.25, 90.0)
"""What gpsnav reads of SITL's roll: RLL2SRV_TCONST, RLL2SRV_RMAX (plane.parm)."""


def fly_square(within_m: float | None, seed: int = 1) -> tuple[TrackLaw, list[float], float]:
    """The law on the square (reach radius 10 m, a 60° bank limit, L1 period 15 s, the fix
    led by the roll's delay: 0.2 + 0.50 s) from 500 m south-west of its first corner: the
    law, each corner's closest approach (m) and the square's path (m, ``square_span``)."""
    start = destination(*destination(*HOME, 0.0, 480.0), 270.0, 310.0)
    model = VehicleModel(PLANE, *start, heading_deg=40.0, speed_mps=22.9, seed=seed)
    model.bank_steering = True
    params = TrackParams(cut_within_m=within_m, period_s=15.0)
    law = TrackLaw([Waypoint(*w) for w in SQUARE], GuidanceParams(reach_radius_m=10.0), params)
    law.set_vehicle_type(1, "roll")
    law.set_bank_limit(*bank_limit(60.0, 65.0), ROLL)
    steer_us, t = SERVO.trim_us, 0.0
    flown: list[tuple[float, float, float]] = []
    while t < 300.0 and not law.done:
        t += 0.2
        law.set_air_speed(model.state.speed_mps, t - 0.2)  # its VFR_HUD, as the service pairs it
        _, duty = fix_step(model, law, steer_us, SERVO.trim_us, t)
        steer_us = SERVO.byte_to_us(duty)
        flown.append((t, model.state.lat_deg, model.state.lon_deg))
    closest = [min(distance_m(*w, p[1], p[2]) for p in flown) for w in SQUARE[1:4]]
    return law, closest, square_span(flown, SQUARE)[1]


SWEEP_SEEDS = range(1, 21)
"""Noise seeds of the fake plane's cut square: no loop-back on any. (With the roll a 0.3 s
first-order lag of the stick and the fix led 0.6 s, the plane looped back on 8 of seeds
1–30, 6 of them at the square's cut corners; rolling as SITL does, led 0.2 + 0.50 s: none.)"""


def test_the_plane_square_cut_within_8_m_passes_every_corner_in_its_area() -> None:
    for seed in SWEEP_SEEDS:
        law, closest, _ = fly_square(8.0, seed)
        assert law.done and [r.how for r in law.reached] == ["area"] * 5, (seed, law.reached)
        assert law.loop_backs == 0, seed
        assert all(1.5 < m < 10.0 for m in closest), (seed, closest)  # (airspeed swing: 1.99)


def test_the_plane_square_cut_within_8_m_is_shorter_than_through_the_corners() -> None:
    law, _, path_m = fly_square(8.0)
    _, through, through_m = fly_square(None)
    assert law.done and law.loop_backs == 0
    assert max(through) < 6.0  # (through the corners themselves)
    assert path_m < through_m - 10.0, (path_m, through_m)


def test_a_square_span_is_the_same_for_any_end_beyond_the_gate() -> None:
    """From the first corner's closest point to the 60 m circle about the last waypoint,
    each interpolated: a track straight through both, sampled coarsely or finely, or going
    on past the gate, spans the same time and path."""
    north = SQUARE[0]

    def straight(step_s: float, until_m: float) -> list[tuple[float, float, float]]:
        out = []
        t = 0.0
        while 20.0 * t <= 4000.0 - until_m + 60.0:
            s_m = 20.0 * t - 30.0  # 20 m/s, from 30 m before the first corner
            if s_m < 1000.0:
                p = destination(*north, 180.0, -s_m) if s_m < 0 else destination(*north, 90.0, s_m)
            elif s_m < 2000.0:
                p = destination(*SQUARE[1], 180.0, s_m - 1000.0)
            elif s_m < 3000.0:
                p = destination(*SQUARE[2], 270.0, s_m - 2000.0)
            else:
                p = destination(*HOME, 0.0, s_m - 3000.0)
            out.append((t, *p))
            t += step_s
        return out

    for step_s, until_m in ((0.1, 0.0), (0.37, 0.0), (0.1, 55.0)):
        span_s, span_m = square_span(straight(step_s, until_m), SQUARE)
        assert span_s == pytest.approx((4000.0 - 60.0) / 20.0, abs=0.05)
        assert 3930.0 < span_m < 3940.5  # (less the chords across the three corners)
