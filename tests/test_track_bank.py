"""The track law on a plane steered by bank (the roll stick commands a bank angle): its turn
radius grows as V², so it is measured and planned at the speed of now (gpsnav.guidance
.track_radius), not at the speed its first fix or its first turn saw.

The closed loop is PX4 SIH's airplane in ALTCTL as tests/test_px4_sitl_plane_track.py flies
it, in fake_vehicle.model: the stick banks FW_MAN_R_MAX 45° at full deflection, gpsnav's
30° limit is 127 ± 84 (29.8°); SIH turns 1.15 × as tight as a coordinated turn at that bank
and follows the stick with a ~0.5 s roll response (measured on SIH: 25–28 m at the limit at
12.9–13.5 m/s); the first fix comes just after the take-off at 8.2 m/s, then the plane speeds
up to 12.2 m/s within seconds and on to 14 m/s over a minute, as SIH's did.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import pytest
from test_track import fix_step

from fake_vehicle.model import GRAVITY_MPS2, PROFILES, VehicleModel
from gpsnav.guidance.geodesy import destination, distance_m
from gpsnav.guidance.law import GuidanceParams
from gpsnav.guidance.mission import Waypoint
from gpsnav.guidance.track import TrackLaw
from gpsnav.guidance.track_hold import Rudder
from gpsnav.guidance.track_params import TrackParams
from gpsnav.guidance.track_radius import REF_SPEED_MPS, TurnRadius
from gpsnav.guidance.turn_radius import TurnRadiusEstimate
from gpsnav.guidance.wind import CALM
from gpsnav.pwm.duty import NEUTRAL_BYTE
from gpsnav.pwm.servo import ServoChannel
from gpsnav.service.vehicle_setup import bank_limit

HOME = (15.5, 32.53)
SERVO = ServoChannel()
STICK_BANK_DEG = 45.0
"""PX4's FW_MAN_R_MAX: the bank (deg) at full roll stick in ALTCTL (SIH's default)."""
LIMIT_STEPS, LIMIT_BANK_DEG = bank_limit(30.0, STICK_BANK_DEG)  # 84 steps, 29.8°
SIH_TURN_RATIO = 1.15
"""SIH's turn rate over a coordinated turn's g · tan φ / V at the commanded bank (measured
in tests/test_px4_sitl_plane_track.py's runs at full stick: 1.05–1.25)."""
SIH = replace(
    PROFILES["plane"],
    cruise_speed_mps=14.0,
    max_speed_mps=20.0,
    speed_tau_s=0.5,
    servo_tau_s=0.5,
    bank_limit_deg=STICK_BANK_DEG,
    bank_turn_ratio=SIH_TURN_RATIO,
    roll_tau_s=None,  # (the servo lag stands for SIH's roll response)
    roll_rate_max_dps=None,
)
FIRST_FIX_MPS = 8.2
"""The speed (m/s) at gpsnav's first fix, just after PX4's take-off (SIH: 8.2–9.3)."""
SPEED_MPS = (12.2, 14.0)
"""SIH's speed (m/s) a few seconds after its take-off, and a minute later (ALTCTL, stick
centred)."""
RAMP_S = 60.0
"""Time (s) over which the speed goes from the first to the second of SPEED_MPS."""


def sih_radius_m(speed_mps: float) -> float:
    """The model's turn radius (m) at gpsnav's limit at ``speed_mps``: V² / (c g tan φ)."""
    return speed_mps**2 / (SIH_TURN_RATIO * GRAVITY_MPS2 * math.tan(math.radians(LIMIT_BANK_DEG)))


@dataclass
class BankFlight:
    law: TrackLaw
    closest_m: list[float]
    """Closest approach (m) to each waypoint."""
    speed_mps: float
    """The speed (m/s) at the end."""
    path_m: float
    """The true track's length (m)."""


def fly_sih(
    seed: int, legs: list[tuple[float, float]], first_m: float, roll_tau_s: float = 0.5
) -> BankFlight:
    """The law (reach radius 10 m, as the SITL test's ``--radius 10``) flying ``legs``
    ((course deg, m) from the first waypoint, ``first_m`` north of the start) on the
    SIH-like plane (its roll response ``roll_tau_s``), 5 Hz fixes."""
    points = [destination(*HOME, 0.0, first_m)]
    for course_deg, dist_m in legs:
        points.append(destination(*points[-1], course_deg, dist_m))
    wps = [Waypoint(*p) for p in points]
    profile = replace(SIH, servo_tau_s=roll_tau_s)
    model = VehicleModel(profile, *HOME, heading_deg=0.0, speed_mps=FIRST_FIX_MPS, seed=seed)
    model.bank_steering = True
    law = TrackLaw(wps, GuidanceParams(reach_radius_m=10.0), TrackParams())
    law.set_vehicle_type(1, "roll")
    law.set_bank_limit(LIMIT_STEPS, LIMIT_BANK_DEG)
    steer_us, t = SERVO.trim_us, 0.0
    closest = [math.inf] * len(wps)
    path_m, last = 0.0, HOME
    while t < 300.0 and not law.done:
        model.airspeed_demand_mps = SPEED_MPS[0] + (SPEED_MPS[1] - SPEED_MPS[0]) * min(
            1.0, t / RAMP_S
        )
        t += 0.2
        _, duty = fix_step(model, law, steer_us, SERVO.trim_us, t)
        steer_us = SERVO.byte_to_us(duty)
        state = model.state
        path_m += distance_m(*last, state.lat_deg, state.lon_deg)
        last = (state.lat_deg, state.lon_deg)
        for i, wp in enumerate(wps):
            near_m = distance_m(wp.lat_deg, wp.lon_deg, state.lat_deg, state.lon_deg)
            closest[i] = min(closest[i], near_m)
    return BankFlight(law, closest, model.state.speed_mps, path_m)


@pytest.mark.parametrize("roll_tau_s", [0.5, 0.8])
@pytest.mark.parametrize("seed", range(1, 9))
def test_a_plane_speeding_up_after_its_first_fix_flies_the_px4_mission_without_a_loop(
    seed: int, roll_tau_s: float
) -> None:
    """The SITL test's mission (400 m N, 400 m E, 400 m SW; the first fix 250 m before the
    first waypoint).
    With the radius the first fix's speed gave (12 m; 26 m at the first corner, 30 m at the
    second) held until turns were measured, and the measured one not scaled to the speed,
    the plan into the second waypoint was an S at a radius the plane no longer flew: a
    loop back in 12 of 20 seeds, the 10 m area missed by 0–1 m. With the radius at the
    speed of now, a radius that grew by half (the first turn measured, wide by a slow roll
    response) re-planned the path into the first waypoint as a loop where the plane was
    already inside its area: a planned loop in 57 of 90 runs at a 0.8 s roll response."""
    flight = fly_sih(seed, [(90.0, 400.0), (225.0, 400.0)], first_m=250.0, roll_tau_s=roll_tau_s)
    law = flight.law
    assert [r.how for r in law.reached] == ["area"] * 3, law.reached
    assert law.loop_backs == 0
    assert max(flight.closest_m) < 10.0
    # no loop of any kind: 250 + 400 + 400 m and what turning through each corner costs
    # (1100–1110 m; a loop: 190 m more)
    assert flight.path_m < 1150.0, flight.path_m
    # the radius it ends with: the plane's at the speed it ends with (seeds: 0.91–1.10 at a
    # 0.5 s roll response), wider by what a slower one takes of each turn's start (0.8 s:
    # 1.22–1.29)
    wide = law.turn_radius_m / sih_radius_m(flight.speed_mps)
    assert 0.9 <= wide <= 1.0 + 0.45 * roll_tau_s, wide


def test_a_bank_sticks_radius_before_any_turn_is_the_banked_turns_at_the_speed_of_now() -> None:
    rudder = Rudder(TrackParams(), LIMIT_STEPS)
    rudder.bank_deg = LIMIT_BANK_DEG
    radius = TurnRadius(None, rudder)
    radius.set_type(1, "roll")
    radius.set_bank(LIMIT_BANK_DEG)
    g_tan = GRAVITY_MPS2 * math.tan(math.radians(LIMIT_BANK_DEG))
    assert radius.radius_m == pytest.approx(REF_SPEED_MPS**2 / g_tan)  # no speed yet
    radius.speed(0.0, 0.0, 8.2, CALM)
    assert radius.radius_m == pytest.approx(8.2**2 / g_tan)
    for i in range(1, 26):  # 5 s at 12.2 m/s: the smoothed speed (τ 1 s) is there
        radius.speed(0.2 * i, 0.0, 12.2, CALM)
    assert radius.radius_m == pytest.approx(12.2**2 / g_tan, rel=0.01)


def test_a_configured_radius_is_not_scaled_with_the_speed() -> None:
    rudder = Rudder(TrackParams(), LIMIT_STEPS)
    radius = TurnRadius(40.0, rudder)
    radius.set_bank(LIMIT_BANK_DEG)
    radius.speed(0.0, 0.0, 20.0, CALM)
    assert radius.radius_m == 40.0


@pytest.mark.parametrize("speeds_mps", [(10.0, 14.0), (14.0, 10.0)])
def test_the_estimate_of_a_banked_turn_is_one_radius_at_its_reference_speed(
    speeds_mps: tuple[float, float],
) -> None:
    """Two steady turns at the limit at two speeds (radius ∝ V²: 20 m at 10 m/s, 39.2 m at
    14 m/s) read one radius at the reference speed, the right one at each speed; without
    the reference the estimate is the turns' mean, right at neither."""
    limit, ref_m = 84, 20.0
    scaled = TurnRadiusEstimate(30.0, limit, ref_speed_mps=10.0)
    plain = TurnRadiusEstimate(30.0, limit)
    t = 0.0
    for speed in speeds_mps:
        r_m = ref_m * (speed / 10.0) ** 2
        course = 0.0
        for _ in range(60):  # 12 s at full stick, then straight (a run ends)
            for est in (scaled, plain):
                est.update(t, course, speed, NEUTRAL_BYTE - limit)
            t += 0.2
            course = (course + math.degrees(speed * 0.2 / r_m)) % 360.0
        for _ in range(5):
            for est in (scaled, plain):
                est.update(t, course, speed, NEUTRAL_BYTE)
            t += 0.2
    assert scaled.radius_m == pytest.approx(ref_m, rel=0.02)  # (the prior's 10° aside)
    assert scaled.radius_at_m(14.0) == pytest.approx(ref_m * 1.96, rel=0.02)
    assert plain.radius_at_m(14.0) == plain.radius_m
    assert plain.radius_m != pytest.approx(ref_m * 1.96, rel=0.1)
