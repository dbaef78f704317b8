"""End to end without an autopilot's steering: ``gpsnav sim --output duty-serial`` sends its
duty frames over a pseudo-terminal into the servo controller firmware running on a simulated
ATmega328P inside the fake vehicle, and the pulses measured at the chip's servo pin steer the
vehicle. Same seed: the same track as the RC-override path, to within 1 m."""

from __future__ import annotations

from pathlib import Path

import gpxpy
import pytest
from helpers import run_sim

from fake_vehicle.mcu import missing_tools
from gpsnav.guidance.geodesy import distance_m

why = missing_tools()
pytestmark = pytest.mark.skipif(why is not None, reason=f"simulated MCU unavailable: {why}")


def track(path: Path) -> list[tuple[float, float]]:
    gpx = gpxpy.parse(path.read_text(encoding="utf-8"))
    return [(p.latitude, p.longitude) for t in gpx.tracks for s in t.segments for p in s.points]


@pytest.mark.timeout(180)
def test_duty_serial_through_the_firmware_flies_the_rc_override_track(tmp_path: Path) -> None:
    rc = run_sim(tmp_path, "--seed", "5", "--gpx", str(tmp_path / "rc.gpx"), name="rc")
    mcu = run_sim(
        tmp_path, "--seed", "5", "--output", "duty-serial", "--gpx", str(tmp_path / "mcu.gpx"),
        name="mcu",
    )  # fmt: skip
    assert rc["all_reached"] and mcu["all_reached"]
    assert mcu["output"] == "duty-serial" and rc["output"] == "rc-override"
    assert [r["index"] for r in mcu["reached"]] == [r["index"] for r in rc["reached"]]
    a, b = track(tmp_path / "rc.gpx"), track(tmp_path / "mcu.gpx")
    assert abs(len(a) - len(b)) <= 3 and len(a) > 1000, (len(a), len(b))
    # the same simulated instants (GLOBAL_POSITION_INT on the simulation-time grid)
    worst_m = max(distance_m(*p, *q) for p, q in zip(a, b, strict=False))
    print(f"worst distance between the two tracks: {worst_m:.3f} m over {len(b)} points")
    assert worst_m <= 1.0, worst_m
    for r_rc, r_mcu in zip(rc["reached"], mcu["reached"], strict=True):
        assert abs(r_rc["time_s"] - r_mcu["time_s"]) <= 0.5
