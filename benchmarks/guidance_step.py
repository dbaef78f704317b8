"""µs per fix through ``GuidanceLaw.update`` vs the bare ``bearing_deg`` + ``duty_byte`` maths.

The fixes are a real flight: the fake vehicle's rover model flies the bundled Khartoum loop
under the law at 10 Hz with its seeded GPS noise, and the fixes it reports are recorded
once. The subject replays them through a fresh ``GuidanceLaw`` (reach tests, bearing, shortest
turn, dead band, duty byte, the ``Step`` record); the reference calls only ``bearing_deg``
to the same active target and ``duty_byte`` on ``target − course``, per fix.
Target: ≤ 10 µs per fix and ≤ 3× the bare maths.
"""

from __future__ import annotations

import statistics
import sys
import time

from benchmarks._stats import REPEATS, emit, paired, result, scaled
from fake_vehicle.model import PROFILES, VehicleModel
from gpsnav.guidance.geodesy import bearing_deg
from gpsnav.guidance.law import GuidanceLaw
from gpsnav.guidance.mission import Mission, Waypoint
from gpsnav.link.missions import load_mission
from gpsnav.pwm.duty import duty_byte
from gpsnav.pwm.servo import ServoChannel
from gpsnav.sim import bundled_mission_path

FIX_RATE_HZ = 10.0
PASSES = scaled(20, 2)
"""Replays of the whole flight per repeat (the flight is ~3000 fixes)."""
MAX_FLIGHT_S = 1800.0
TARGET_US = 10.0
TARGET_RATIO = 3.0

Fix = tuple[float, float, float | None, float, float]
"""(lat_deg, lon_deg, course_deg or None, speed_mps, time_s) as the law takes them."""


def fly(mission: Mission, seed: int = 1) -> tuple[list[Fix], list[tuple[float, float]]]:
    """Fly the mission with the rover model under the law; its fixes and active targets."""
    home = mission.home or mission.waypoints[0]
    model = VehicleModel(PROFILES["rover"], home.lat_deg, home.lon_deg, seed=seed)
    law = GuidanceLaw(mission.waypoints, start=Waypoint(home.lat_deg, home.lon_deg))
    servo = ServoChannel()
    throttle_us = model.throttle_us_for_speed(PROFILES["rover"].cruise_speed_mps)
    dt_s = 1.0 / FIX_RATE_HZ
    fixes: list[Fix] = []
    targets: list[tuple[float, float]] = []
    steer_us = servo.trim_us
    while not law.done and len(fixes) * dt_s < MAX_FLIGHT_S:
        model.step(dt_s, steer_us, throttle_us)
        g = model.gps_fix()
        wp = law.waypoints[law.index]
        fix = (g.lat_deg, g.lon_deg, g.course_deg, g.speed_mps, g.time_s)
        step = law.update(*fix)
        fixes.append(fix)
        targets.append((wp.lat_deg, wp.lon_deg))
        steer_us = servo.byte_to_us(step.duty)
    if not law.done:
        raise RuntimeError(f"the rover did not finish the mission in {MAX_FLIGHT_S} s")
    return fixes, targets


def time_law(mission: Mission, fixes: list[Fix]) -> float:
    """µs per fix through GuidanceLaw.update, over PASSES replays of the flight."""
    home = mission.home or mission.waypoints[0]
    start = Waypoint(home.lat_deg, home.lon_deg)
    total_s = 0.0
    for _ in range(PASSES):
        law = GuidanceLaw(mission.waypoints, start=start)
        update = law.update
        t0 = time.perf_counter()
        for lat, lon, course, speed, t in fixes:
            update(lat, lon, course, speed, t)
        total_s += time.perf_counter() - t0
    return float(1e6 * total_s / (PASSES * len(fixes)))


def time_bare(fixes: list[Fix], targets: list[tuple[float, float]]) -> float:
    """µs per fix of bearing_deg to the same target plus duty_byte, over PASSES replays."""
    rows = [
        (lat, lon, tlat, tlon, course or 0.0)
        for (lat, lon, course, _, _), (tlat, tlon) in zip(fixes, targets, strict=True)
    ]
    t0 = time.perf_counter()
    for _ in range(PASSES):
        for lat, lon, tlat, tlon, course in rows:
            duty_byte(bearing_deg(lat, lon, tlat, tlon) - course)
    return float(1e6 * (time.perf_counter() - t0) / (PASSES * len(rows)))


def run(repeats: int = REPEATS) -> dict[str, object]:
    """Measure and return the JSON object."""
    mission = load_mission(bundled_mission_path())
    fixes, targets = fly(mission)
    print(f"guidance_step: {len(fixes)} fixes of a rover flight", file=sys.stderr)
    law_us, bare_us, ratios = paired(
        lambda: time_law(mission, fixes), lambda: time_bare(fixes, targets), repeats
    )
    return result(
        "guidance_step",
        what="µs per fix through GuidanceLaw.update (rover flying the bundled mission, 10 Hz)",
        unit="µs/fix",
        value=law_us,
        reference={"what": "bare bearing_deg + duty_byte on the same fixes", "value": bare_us},
        ratio=ratios,
        target=f"≤ {TARGET_US:g} µs and ≤ {TARGET_RATIO:g}× the bare maths",
        met=statistics.median(law_us) <= TARGET_US and statistics.median(ratios) <= TARGET_RATIO,
        fixes=len(fixes),
        passes_per_repeat=PASSES,
        python=sys.version.split()[0],
    )


if __name__ == "__main__":
    emit(run())
