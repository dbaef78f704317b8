"""ArduPlane SITL's roll response, against the fake plane's and gpsnav's model of it.

In FBWB at cruise the test's pilot (SITL's RC input, no gpsnav) steps the roll stick from
trim to a 60° bank demand (stick 0.924 × ROLL_LIMIT_DEG 65) and back. ATTITUDE gives the
bank, GLOBAL_POSITION_INT the course. ArduPlane's roll controller rolls at RLL2SRV_RMAX
(90 °/s in plane.parm) toward the demand, then with RLL2SRV_TCONST (0.25 s), its bank
answering ~0.16 s late and settling faster than 0.25 s (the rate loop's feed-forward): the
fake plane (fake_vehicle.model eq. M3) must reach 50 % and 90 % of the step when SITL does
and publish SITL's two parameters, and the course must lag a steady turn by what gpsnav leads
its fix by from those parameters (gpsnav.guidance.track_roll ``course_delay_s``).
"""

from __future__ import annotations

import math
from typing import Any

import pytest
from sitl import (
    PLANE_SQUARE_SPEEDUP,
    PLANE_SQUARE_THROTTLE_US,
    Sitl,
    needs_sitl,
    settle_cruise,
    take_off_plane,
)
from test_model import QUIET, bank_step_times

from fake_vehicle.config import VehicleConfig
from fake_vehicle.model import PROFILES, VehicleModel
from fake_vehicle.parameters import initial_params
from gpsnav.guidance.track_roll import RollResponse, course_delay_s

STEP_US = 1962
"""The roll stick (µs) of a 60° bank demand: 1500 + 0.924 · 500 (RC1 1000/1500/2000)."""
DEMAND_DEG = (STEP_US - 1500) / 500 * 65.0
HOLD_S = 8.0
"""How long (vehicle s) each stick is held: the bank settles in 1 s, the course in 3."""
TIMES_TOLERANCE_S = 0.15
"""The fake's 50 % and 90 % times within this (s) of SITL's (measured: 0.02–0.03 s apart)."""
DELAY_TOLERANCE_S = 0.15
"""The course's measured delay within this (s) of the model's (SITL's course overshoots a
steady turn by up to 22° 2 s into a steep bank, then stalls)."""


def hold(obs: Any, sitl: Sitl, us: int) -> float:
    """Set the pilot's roll stick to ``us`` and hold it HOLD_S; the vehicle s of the step."""
    t0 = obs.last("ATTITUDE").time_boot_ms * 1e-3
    sitl.pilot(1, us)
    obs.wait("ATTITUDE", lambda m: m.time_boot_ms * 1e-3 >= t0 + HOLD_S, 60)
    seen = [m.time_boot_ms * 1e-3 for _, m in obs.history("RC_CHANNELS") if m.chan1_raw == us]
    return min(t for t in seen if t >= t0)


def course_delay_measured_s(obs: Any, t0: float) -> float:
    """The course's delay (s) behind a steady turn from ``t0`` on: the steady rate's line
    (3–7.9 s after the step) extrapolated back to where it crosses the course at t0."""
    points = []
    for _, m in obs.history("GLOBAL_POSITION_INT"):
        t = m.time_boot_ms * 1e-3 - t0
        if -0.5 <= t <= HOLD_S - 0.1:
            points.append((t, math.degrees(math.atan2(m.vy, m.vx))))
    unwrapped, total = [], 0.0
    for (_, a), (t, b) in zip(points, points[1:], strict=False):
        total += (b - a + 180.0) % 360.0 - 180.0
        unwrapped.append((t, total))
    start = min(unwrapped, key=lambda p: abs(p[0]))[1]
    late = [p for p in unwrapped if p[0] >= 3.0]
    rate = (late[-1][1] - late[0][1]) / (late[-1][0] - late[0][0])
    return late[0][0] - (late[0][1] - start) / rate


@pytest.mark.timeout(400)
@needs_sitl("arduplane")
def test_the_fake_plane_rolls_and_the_course_lags_as_arduplane_sitl(tmp_path: Any) -> None:
    with Sitl("arduplane", "plane", tmp_path, speed=PLANE_SQUARE_SPEEDUP) as sitl:
        obs = sitl.observer(serial=0)
        obs.streams({"RC_CHANNELS": 25.0, "GLOBAL_POSITION_INT": 25.0, "ATTITUDE": 25.0})
        obs.streams({"VFR_HUD": 2.0})
        take_off_plane(obs, sitl, "FBWB", PLANE_SQUARE_THROTTLE_US)
        settle_cruise(obs)
        tau, rate = obs.param("RLL2SRV_TCONST"), obs.param("RLL2SRV_RMAX")
        hold(obs, sitl, 1500)
        t0 = hold(obs, sitl, STEP_US)
        samples = [
            (m.time_boot_ms * 1e-3 - t0, math.degrees(m.roll))
            for _, m in obs.history("ATTITUDE")
            if t0 <= m.time_boot_ms * 1e-3 <= t0 + 3.0
        ]
        delay_s = course_delay_measured_s(obs, t0)
        hold(obs, sitl, 1500)
    sitl_times = bank_step_times(samples, DEMAND_DEG)
    plane = VehicleModel(PROFILES["plane"], 15.5, 32.53, gps=QUIET)
    plane.bank_steering = True
    published = initial_params(VehicleConfig(profile="plane"), PROFILES["plane"])
    assert published["RLL2SRV_TCONST"][0] == pytest.approx(tau)  # what gpsnav reads of it
    assert published["RLL2SRV_RMAX"][0] == pytest.approx(rate)
    assert PROFILES["plane"].roll_rate_max_dps == pytest.approx(rate)
    fake_us = 1500 + round(DEMAND_DEG / 65.0 * 400)  # the fake's RC 1100/1500/1900
    fake = [(i * 0.02, plane.step(0.02, fake_us, 1500).bank_deg or 0.0) for i in range(1, 151)]
    fake_times = bank_step_times(fake, DEMAND_DEG)
    print({"sitl_t50_t90": sitl_times, "fake_t50_t90": fake_times, "course_delay_s": delay_s})
    for s, f in zip(sitl_times, fake_times, strict=True):
        assert abs(s - f) <= TIMES_TOLERANCE_S, (sitl_times, fake_times)
    rates = [
        (b2 - b1) / (t2 - t1) for (t1, b1), (t2, b2) in zip(samples, samples[1:], strict=False)
    ]
    assert max(rates) <= 1.1 * rate, max(rates)  # RLL2SRV_RMAX
    model = course_delay_s(RollResponse(tau, rate), DEMAND_DEG)
    assert abs(delay_s - model) <= DELAY_TOLERANCE_S, (delay_s, model)
