"""The fake vehicle's steering dead zone (RCn_DZ), against ArduPilot Rover SITL's measured
RC-in → SERVO1-out (benchmarks: a sweep of ch1 overrides in MANUAL, RC1/SERVO1 1000/1500/2000,
RC1_DZ 30 as SITL sets it)."""

from __future__ import annotations

import pytest

from fake_vehicle.model import PROFILES
from fake_vehicle.rc import NUM_PARAM_CHANNELS, RcMixer

SITL_RC1_TO_SERVO1 = {
    1505: 1500, 1515: 1500, 1525: 1500, 1530: 1500, 1532: 1502, 1535: 1505, 1540: 1510,
    1550: 1521, 1560: 1531, 1570: 1542, 1579: 1552, 1600: 1574, 1700: 1680, 1421: 1448,
    1460: 1490,
}  # fmt: skip
"""Measured on ArduPilot Rover SITL 4.7.0-dev: ch1 override (µs) → SERVO_OUTPUT_RAW servo1."""


def mixer(dead_zone_us: int) -> RcMixer:
    """A rover's mixer armed in MANUAL with SITL's RC1 / SERVO1 range and RC1_DZ."""
    params = {"SYSID_MYGCS": 255.0, "RC_OVERRIDE_TIME": 3.0, "RCMAP_ROLL": 1.0}
    params |= {"RCMAP_YAW": 4.0, "RCMAP_THROTTLE": 3.0}
    for kind in ("RC", "SERVO"):
        for n in range(1, NUM_PARAM_CHANNELS + 1):
            params |= {f"{kind}{n}_MIN": 1000.0, f"{kind}{n}_TRIM": 1500.0}
            params |= {f"{kind}{n}_MAX": 2000.0, f"{kind}{n}_REVERSED": 0.0}
    for n in range(1, NUM_PARAM_CHANNELS + 1):
        params[f"RC{n}_DZ"] = float(dead_zone_us if n == 1 else 30)
    m = RcMixer(PROFILES["rover"], False, lambda: True, lambda: "MANUAL")
    m.apply_params(params.__getitem__)
    return m


@pytest.mark.parametrize(("rc_us", "servo_us"), sorted(SITL_RC1_TO_SERVO1.items()))
def test_steering_within_rc1_dz_of_trim_does_not_move_the_servo_as_in_sitl(
    rc_us: int, servo_us: int
) -> None:
    m = mixer(30)
    m.pilot_us[0] = rc_us
    m.invalidate()
    assert abs(m.output_us(1) - servo_us) <= 1  # SITL truncates where the fake rounds


def test_no_dead_zone_is_the_straight_mapping() -> None:
    m = mixer(0)
    m.pilot_us[0] = 1532
    m.invalidate()
    assert m.output_us(1) == 1532
