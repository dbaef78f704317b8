"""Faults on real ArduPilot Rover SITL: a GPS that jumps across the antimeridian, a GPS that
is lost and comes back, a link that drops (SITL restarted on the same port) and returns."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from sitl import README_ROVER, WATCH, Observer, Sitl, driving, needs_sitl, released

from gpsnav.guidance.geodesy import distance_m

ANTIMERIDIAN_HOME = "15.5,179.997,10,90"
"""Home 320 m west of ±180°, the rover facing east."""
ACROSS = ((15.5, 179.999), (15.5, -179.999), (15.5, -179.997))
"""Waypoints 214 m apart, the second and third beyond ±180°."""


def mission_file(tmp_path: Path, points: tuple[tuple[float, float], ...]) -> str:
    """A CSV mission of ``points``."""
    path = tmp_path / "mission.csv"
    path.write_text("lat,lon\n" + "".join(f"{a:.7f},{b:.7f}\n" for a, b in points))
    return str(path)


def flags(mission: str) -> list[str]:
    """The README's Rover flags with another mission."""
    args = list(README_ROVER)
    args[args.index("--mission") + 1] = mission
    return args


@pytest.mark.timeout(200)
@needs_sitl("ardurover")
def test_the_fix_that_jumps_at_the_antimeridian_is_never_steered_on(tmp_path: Path) -> None:
    with Sitl("ardurover", "rover", tmp_path, home=ANTIMERIDIAN_HOME) as sitl:
        run = sitl.gpsnav(*flags(mission_file(tmp_path, ACROSS)))
        obs = sitl.observer()
        obs.streams({**WATCH, "GPS_RAW_INT": 5.0})
        summary = run.wait(150)
        raw = [m for _, m in obs.history("GPS_RAW_INT") if m.fix_type >= 3]
        jumps = [m for m in raw if abs(m.lon * 1e-7) < 90]  # SITL's lon ≈ 0 at the crossing
        log = run.log.text()
        assert summary["all_reached"], summary["reached"]
        assert summary["implausible_fixes"] >= 1
        assert "implausible fix" in log and "m from the last good fix" in log
        # where SITL reported the jump, the observer saw it too (it is SITL's, not ours)
        print(json.dumps({"observer_jumps": len(jumps), "rejected": summary["implausible_fixes"]}))
        for r in summary["reached"]:
            wp = ACROSS[r["index"]]
            assert distance_m(r["lat_deg"], r["lon_deg"], *wp) < 10.0, r


def gps_off_param(obs: Observer) -> tuple[str, float, float]:
    """The parameter that switches the simulated GPS off in this SITL: (name, off, on)."""
    try:
        obs.param("SIM_GPS1_ENABLE", 3)
        return "SIM_GPS1_ENABLE", 0.0, 1.0
    except AssertionError:
        obs.param("SIM_GPS_DISABLE", 3)
        return "SIM_GPS_DISABLE", 1.0, 0.0


@pytest.mark.timeout(200)
@needs_sitl("ardurover")
def test_gps_lost_neutral_then_release_and_back_resume(tmp_path: Path) -> None:
    with Sitl("ardurover", "rover", tmp_path) as sitl:
        run = sitl.gpsnav(*README_ROVER)
        obs = sitl.observer()
        obs.streams(WATCH)
        name, off, on = gps_off_param(obs)
        obs.wait("RC_CHANNELS", lambda m: driving(m) and m.chan1_raw != 1500, 60, what="steering")
        since = obs.mark()
        obs.set_param(name, off)
        # neutral first: steering at trim while the throttle is still held
        obs.wait("RC_CHANNELS", lambda m: m.chan1_raw == 1500 and driving(m), 30, since, "neutral")
        obs.wait("RC_CHANNELS", released, 30, since, what="released")
        run.log.wait_for("fix lost", 10)
        obs.set_param(name, on)
        obs.wait("RC_CHANNELS", driving, 60, what="resumed")
        summary = run.stop()
        assert summary is not None
        states = [e["to"] for e in summary["events"]]
        i = states.index("holding", states.index("steering"))
        assert "released" in states[i:] and "steering" in states[states.index("released", i) :]


@pytest.mark.timeout(200)
@needs_sitl("ardurover")
def test_link_dropped_and_restored_when_sitl_restarts_on_the_same_port(tmp_path: Path) -> None:
    with Sitl("ardurover", "rover", tmp_path) as sitl:
        run = sitl.gpsnav(*README_ROVER)
        obs = sitl.observer()
        obs.streams(WATCH)
        obs.wait("RC_CHANNELS", driving, 60, what="driving")
        obs.close()
        sitl.stop()  # the TCP connection drops
        run.log.wait_for("link down", 30)
        run.log.wait_for("no heartbeat for 3 s", 30)  # link-lost: nothing is sent
        sitl.start(wipe=False)  # the same ports come back, parameters kept
        obs = sitl.observer()  # SITL boots once gpsnav's link has reconnected on SERIAL0
        obs.streams(WATCH)
        run.log.wait_for("link up", 30)
        obs.arm()  # a restarted autopilot comes up disarmed: gpsnav waits in standby
        obs.wait("RC_CHANNELS", driving, 60, what="driving again")
        summary: Any = run.stop()
        states = [e["to"] for e in summary["events"]]
        lost = states.index("link-lost", 1)
        assert "standby" in states[lost:]  # the new boot: disarmed
        assert {"holding", "steering"} & set(states[lost:])
