"""The wind fitted against a plane's measured airspeed (gpsnav.guidance.wind, module doc).

A plane's airspeed does not hold in a steep turn: ArduPlane SITL rolling into a 64° bank at
22 m/s surges to 24.3 m/s, rolling out dips to 19.5 (FBWB, calm), and the fake plane does
the same (fake_vehicle.model eq. M3). A circle of one radius fitted to such turns takes the
swing for wind; fitted against the airspeed the vehicle measures (VFR_HUD, while SYS_STATUS
says an airspeed sensor is present and healthy) it reads calm in calm air, and still finds a
real wind. End to end: ``gpsnav sim`` over real UDP to the fake plane on the roll stick in
FBWB, the cut square at a 60° bank (as tests/test_sitl_plane_track.py's CUT_ARGS).
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
from pathlib import Path
from typing import Any

import pytest
from helpers import HOME, SIM_WALL_TIMEOUT_S, gpsnav_cmd, offsets, write_wpl

from fake_vehicle.model import PROFILES, VehicleModel
from gpsnav.guidance import wind
from gpsnav.guidance.wind import WindEstimate

CRUISE_MPS = 22.0
"""The airspeed the plane flies (m/s): ArduPlane SITL's AIRSPEED_CRUISE."""
WIND_LINE = re.compile(r"wind ([\d.]+) m/s from (\d+)° .*planned and steered with")
"""The navigator's log line for a wind it plans and steers with."""


# --- the fit itself, on ground velocities drawn from the model of its module doc ------------


def swing_mps(heading_deg: float) -> float:
    """A calm plane's airspeed swing (m/s) tied to its heading, as a square flown clockwise
    ties SITL's: up on the way into each turn, down on the way out of it."""
    return 1.5 * math.sin(math.radians(2.0 * heading_deg))


def feed(est: WindEstimate, wind: tuple[float, float], scale: float, measured: bool) -> None:
    """Two minutes of a plane circling at 6 °/s (fixes at 5 Hz) in ``wind`` (east, north m/s),
    its airspeed swinging; the sensor reads the true airspeed ÷ ``scale`` (an indicated one)."""
    for i in range(600):
        t = 0.2 * i
        heading = (6.0 * t) % 360.0
        true_mps = CRUISE_MPS + swing_mps(heading)
        h = math.radians(heading)
        ue = true_mps * math.sin(h) + wind[0]
        un = true_mps * math.cos(h) + wind[1]
        course = math.degrees(math.atan2(ue, un)) % 360.0
        est.update(t, course, math.hypot(ue, un), true_mps / scale if measured else None)


def test_a_calm_plane_whose_airspeed_swings_in_its_turns_fits_calm_with_the_airspeed() -> None:
    est = WindEstimate(settle_s=0.0)
    feed(est, (0.0, 0.0), 1.04, measured=True)
    assert est.raw is not None and est.raw.measured_air
    assert est.raw.speed_mps < 0.05
    assert est.raw.air_speed_mps == pytest.approx(CRUISE_MPS, abs=0.1)  # the true airspeed
    assert est.fit.speed_mps == 0.0  # calm: planned and steered as without the fit


def test_without_the_airspeed_the_same_swing_is_no_constant_speed_circle() -> None:
    # the defect the measured airspeed removes: the swing is not a circle, the fit is refused
    # or off (here: refused, its residual 1 m/s RMS over the 0.15 allowed)
    est = WindEstimate(settle_s=0.0)
    feed(est, (0.0, 0.0), 1.04, measured=False)
    assert est.raw is None or est.raw.speed_mps > 0.5


def test_a_known_wind_is_fitted_with_the_airspeed_and_its_indicated_scale() -> None:
    est = WindEstimate(settle_s=0.0)
    feed(est, (3.0, -2.0), 1.04, measured=True)
    assert est.fit.measured_air
    assert est.fit.east_mps == pytest.approx(3.0, abs=0.05)
    assert est.fit.north_mps == pytest.approx(-2.0, abs=0.05)
    assert est.fit.air_speed_mps == pytest.approx(CRUISE_MPS, abs=0.1)


def circle_with_airspeed_given(est: WindEstimate, lag_fixes: int) -> None:
    """Two minutes circling at 6 °/s in calm (fixes at 5 Hz), the airspeed swinging and given
    to ``air_speed`` stamped ``lag_fixes`` fixes before each fix."""
    for i in range(600):
        t = 0.2 * i
        heading = (6.0 * t) % 360.0
        true_mps = CRUISE_MPS + swing_mps(heading)
        est.air_speed(true_mps, t - 0.2 * lag_fixes)
        est.update(t, heading, true_mps)


@pytest.mark.parametrize(("lag_fixes", "paired"), [(1, True), (2, True), (3, False)])
def test_a_fix_is_paired_with_an_airspeed_no_older_than_its_bound(
    lag_fixes: int, paired: bool
) -> None:
    est = WindEstimate(settle_s=0.0, air_speed_age_s=0.5)  # 0.2 and 0.4 s old: paired
    circle_with_airspeed_given(est, lag_fixes)
    if paired:
        assert est.raw is not None and est.raw.measured_air and est.raw.speed_mps < 0.05
    else:  # the constant-speed fit, on which the swing is no circle of one radius
        assert est.raw is None or not est.raw.measured_air


def test_an_airspeed_bound_of_0_never_pairs() -> None:
    est = WindEstimate(settle_s=0.0, air_speed_age_s=0.0)
    circle_with_airspeed_given(est, 0)
    assert est.raw is None or not est.raw.measured_air


def corner(est: WindEstimate, wind: tuple[float, float]) -> None:
    """20 s straight north, a 100° right turn at 10 °/s whose airspeed surges 2 m/s and then
    dips, 20 s straight on (fixes at 5 Hz); the sensor reads the true airspeed ÷ 1.04."""
    for i in range(250):
        t = 0.2 * i
        into = t - 20.0  # s into the turn
        heading = min(100.0, max(0.0, 10.0 * into))
        surge = 2.0 * math.sin(math.pi * into / 10.0) if 0.0 <= into <= 20.0 else 0.0
        true_mps = CRUISE_MPS + surge
        h = math.radians(heading)
        ue, un = true_mps * math.sin(h) + wind[0], true_mps * math.cos(h) + wind[1]
        est.update(t, math.degrees(math.atan2(ue, un)) % 360.0, math.hypot(ue, un), true_mps / 1.04)


def test_one_corner_cannot_tell_a_small_wind_from_the_airspeed_scale_but_finds_a_big_one() -> None:
    # a 100° arc: the scale s (not learnt before half a circle) and a wind along the arc's
    # bisector trade, so a fitted wind below SCALE_DEAD_FRACTION · V_a is calm until then
    calm = WindEstimate(settle_s=0.0)
    corner(calm, (0.0, 0.0))
    assert calm.fit.speed_mps == 0.0
    windy = WindEstimate(settle_s=0.0)
    corner(windy, (-5.0, 0.0))  # from the east, 23 % of V_a: planned with from this corner on
    assert windy.fit.speed_mps == pytest.approx(5.0, abs=0.5)
    assert windy.fit.from_deg == pytest.approx(90.0, abs=5.0)


SITL_INPUTS = Path(__file__).parent / "data" / "sitl" / "plane_cut_square_wind_inputs.txt"
"""What the wind fit was given on ArduPlane SITL's calm cut square (the file's header)."""


def replay_sitl(airspeed: bool) -> tuple[WindEstimate, list[float]]:
    """SITL's fixes (and airspeeds) into the fit as the track law gives them (wind_settle_s
    20 s): the estimate, and each wind (m/s) it reported as a change."""
    est = WindEstimate(settle_s=20.0)
    changes = []
    for line in SITL_INPUTS.read_text(encoding="utf-8").splitlines():
        if line.startswith("#"):
            continue
        t, course, speed, air = (float(x) for x in line.split())
        if est.update(t, course, speed, air if airspeed and air > 0.0 else None):
            changes.append(est.fit.speed_mps)
    return est, changes


def test_calm_sitl_fitted_against_its_airspeed_is_calm_throughout() -> None:
    est, changes = replay_sitl(airspeed=True)
    assert changes == []  # never a wind planned with
    assert est.raw is not None and est.raw.measured_air
    assert est.raw.speed_mps < 0.1
    assert est.raw.air_speed_mps == pytest.approx(22.85, abs=0.1)  # VFR_HUD 22.0 × s 1.04


def test_calm_sitl_fitted_at_a_constant_airspeed_finds_winds_for_one_fit_never_confirmed(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # the constant-airspeed fit's defect: 2.37, then 0.84, 0.86, 0.88 m/s, each found by one
    # fit and calm again at the next; a wind out of calm must be found twice in a row
    _, changes = replay_sitl(airspeed=False)
    assert changes == []
    monkeypatch.setattr(wind, "CONFIRM_FITS", 1)
    _, unconfirmed = replay_sitl(airspeed=False)
    assert max(unconfirmed) > 2.0 and sum(w > 0.5 for w in unconfirmed) >= 3, unconfirmed
    assert unconfirmed[1::2] == [0.0] * (len(unconfirmed) // 2)  # calm at each next change


# --- the fake plane's airspeed in a steep turn, as SITL's --------------------------------


def test_the_fake_plane_surges_rolling_into_a_steep_bank_and_dips_rolling_out() -> None:
    m = VehicleModel(PROFILES["plane"], *HOME, heading_deg=0.0)
    m.bank_steering = True
    m.airspeed_demand_mps = CRUISE_MPS
    servo = m.steer_servo
    stick_us = round(servo.trim_us + (servo.max_us - servo.trim_us) * 60.0 / 65.0)  # 60° bank

    def fly(seconds: float, roll_us: int) -> list[float]:
        speeds = []
        for _ in range(round(seconds / 0.02)):
            m.advance(0.02, roll_us, 1500)
            speeds.append(m.state.speed_mps)
        return speeds

    fly(30.0, 1500)  # at cruise
    assert m.state.speed_mps == pytest.approx(CRUISE_MPS, abs=0.01)
    rolled_in = fly(10.0, stick_us)
    rolled_out = fly(10.0, 1500)
    # SITL rolling into 64°: +2.3 m/s, out: −2.5 (n − 1 = 1.32: 1.7–1.9 m/s per unit); here
    # 60°, n − 1 = 1 (less the lag back to cruise while it rolls)
    assert max(rolled_in) - CRUISE_MPS == pytest.approx(1.7, abs=0.2)
    assert min(rolled_out) - CRUISE_MPS == pytest.approx(-1.7, abs=0.2)
    assert rolled_out[-1] == pytest.approx(CRUISE_MPS, abs=0.05)  # back within ~4 s (τ 2 s)


# --- end to end: gpsnav sim over real UDP to the fake plane -------------------------------


def fly_cut_square(
    tmp_path: Path, name: str, *extra: str, wind: str | None = None
) -> tuple[dict[str, Any], list[tuple[float, float]]]:
    """``gpsnav sim`` (log at info) on the fake plane in FBWB at 22 m/s, the 1 km square cut
    at a 60° bank: (summary, every wind it planned and steered with as (m/s, from deg))."""
    square = offsets(HOME, (0.0, 1000.0), (90.0, 1000.0), (180.0, 1000.0), (270.0, 1000.0))
    mission = write_wpl(tmp_path / "square.waypoints", [*square, square[0]])
    out = tmp_path / f"{name}.json"
    args = [
        "--json", str(out), "--mission", str(mission), f"--home={HOME[0]},{HOME[1]},0,0",
        "--profile", "plane", "--mode", "FBWB", "--speed", f"{CRUISE_MPS:g}",
        "--law", "track", "--radius", "10", "--cut-within", "8", "--bank-limit-deg", "60",
        "--seed", "1", *(["--wind", wind] if wind else []), *extra,
    ]  # fmt: skip
    proc = subprocess.run(
        gpsnav_cmd("sim", *args),
        capture_output=True,
        text=True,
        timeout=SIM_WALL_TIMEOUT_S,
        env={**os.environ, "MAVLINK20": "1"},
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary: dict[str, Any] = json.loads(out.read_text(encoding="utf-8"))
    winds = [(float(a), float(b)) for a, b in WIND_LINE.findall(proc.stderr)]
    return summary, winds


def no_airspeed(tmp_path: Path) -> tuple[str, str]:
    """The flags that make the law fit a constant airspeed (the fit before this module)."""
    config = tmp_path / "no_airspeed.toml"
    config.write_text("[track]\nwind_air_speed_age_s = 0\n", encoding="utf-8")
    return "--config", str(config)


@pytest.mark.timeout(240)
def test_a_calm_steep_turning_plane_fits_no_wind_against_its_airspeed(tmp_path: Path) -> None:
    summary, winds = fly_cut_square(tmp_path, "calm")
    assert summary["all_reached"] and summary["loop_backs"] == 0, summary
    wind = summary["wind"]
    assert wind["measured_air"] is True  # the fake plane's VFR_HUD, its sensor healthy
    assert wind["fitted_mps"] < 0.3, wind
    assert wind["speed_mps"] == 0.0 and winds == [], (wind, winds)
    # the same flight fitted at a constant airspeed plans with winds that are not there
    # (seed 1: 6.8, 1.4, 1.2, 1.7 and 2.3 m/s)
    _, old_winds = fly_cut_square(tmp_path, "calm-constant", *no_airspeed(tmp_path))
    assert max(w for w, _ in old_winds) > 1.0, old_winds


@pytest.mark.timeout(240)
@pytest.mark.parametrize("airspeed", [True, False])
def test_a_plane_in_a_known_wind_finds_it(tmp_path: Path, airspeed: bool) -> None:
    # 4 m/s from the west (seed 1). Fitted against the airspeed, at NAVL1_PERIOD's 15 s:
    # planned with 3.4 m/s from 301° and then 281° (a corner's arc tells a small wind from
    # the airspeed scale only roughly: test_one_corner_...), found at the end within 10 %
    extra = () if airspeed else no_airspeed(tmp_path)
    summary, winds = fly_cut_square(tmp_path, f"wind-{airspeed}", *extra, wind="4@270")
    assert summary["all_reached"] and summary["loop_backs"] == 0, summary
    wind = summary["wind"]
    assert wind["measured_air"] is airspeed
    # at a constant airspeed the bank's airspeed swing biases the fit: 3.05 m/s from 253°,
    # V_a 20.94 m/s
    rel, off_deg, air_rel = (0.1, 5.0, 0.03) if airspeed else (0.3, 20.0, 0.06)
    assert wind["speed_mps"] == pytest.approx(4.0, rel=rel), wind
    assert abs(wind["from_deg"] - 270.0) < off_deg, wind
    assert wind["air_speed_mps"] == pytest.approx(CRUISE_MPS, rel=air_rel), wind
    assert winds, winds
    if airspeed:
        w, d = winds[-1]
        assert abs(w - 4.0) < 1.0 and abs(d - 270.0) < 15.0, winds
