"""The fake plane's throttle stick in FBWB / CRUISE is the airspeed demand, read as ArduPlane
reads it (fake_vehicle.airspeed), and ``gpsnav sim --speed`` flies that airspeed on it."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
from helpers import run_sim

from fake_vehicle.airspeed import AirspeedStick

PLANE_PARM = {
    "AIRSPEED_MIN": 10.0, "AIRSPEED_MAX": 30.0, "AIRSPEED_STALL": 0.0,
    "RC3_MIN": 1000.0, "RC3_MAX": 2000.0, "RC3_DZ": 30.0, "RC3_REVERSED": 0.0,
}  # fmt: skip
"""ArduPlane SITL's plane.parm, with Plane's RC3_DZ default."""


def test_the_stick_reads_as_arduplane_sitl_flew_it() -> None:
    stick = AirspeedStick()
    stick.apply_params(PLANE_PARM.__getitem__, 3)
    # measured on ArduPlane SITL in FBWB: 1600 µs flew 21.57 m/s, 1620 µs flew 21.98
    assert stick.demand_mps(1600) == pytest.approx(21.6)
    assert stick.demand_mps(1620) == pytest.approx(22.0)
    # nothing up to RC3_MIN + RC3_DZ, whole percent above it, the range at the ends
    assert stick.demand_mps(900) == stick.demand_mps(1030) == 10.0
    assert stick.demand_mps(1040) == pytest.approx(10.2)  # 10 µs of 970: 1 %
    assert stick.demand_mps(2100) == 30.0
    assert stick.stick_us_for(15.0) == 1273  # 25 %: ⌈25 · 970 / 100⌉ above 1030
    stall = AirspeedStick()
    stall.apply_params({**PLANE_PARM, "AIRSPEED_STALL": 12.0}.__getitem__, 3)
    assert stall.demand_mps(1100) == 12.0
    mirrored = AirspeedStick()
    mirrored.apply_params({**PLANE_PARM, "RC3_REVERSED": 1.0}.__getitem__, 3)
    assert mirrored.demand_mps(2000 - (1600 - 1000)) == pytest.approx(21.6)


@pytest.mark.timeout(120)
def test_sim_plane_in_fbwb_flies_the_speed_asked_as_airspeed(tmp_path: Path) -> None:
    rows_csv = tmp_path / "run.csv"
    s = run_sim(
        tmp_path, "--profile", "plane", "--mode", "FBWB", "--speed", "18",
        "--telemetry", str(rows_csv),
    )  # fmt: skip
    assert s["all_reached"]
    rows = list(csv.DictReader(rows_csv.open(encoding="utf-8")))
    # no wind: the ground speed is the airspeed; after the 15 → 18 m/s change (τ 2 s)
    speeds = [float(r["speed_mps"]) for r in rows if float(r["time_s"]) > 20.0]
    assert len(speeds) > 200
    assert sum(speeds) / len(speeds) == pytest.approx(18.0, abs=0.05)
