"""The vehicle's own mission on real autopilots: a ground station (pymavlink, tests/gcs_mission.py)
uploads a mission, ``gpsnav run`` without ``--mission`` downloads and flies it, the observer sees
MISSION_CURRENT follow it to the last item, and a second upload mid-run is flown from the
vehicle's current item. ArduPilot Rover SITL (home is item 0) and PX4 SIH (no home item).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gcs_mission
import pytest
from helpers import offsets
from px4_sitl import ROVER, Px4, needs_px4
from pymavlink.dialects.v20 import ardupilotmega as mav2
from sitl import (
    REACH_RADIUS_M,
    WATCH,
    Observer,
    Sitl,
    closest_approach_m,
    needs_sitl,
    track,
)

pytestmark = pytest.mark.sitl

HOME = (15.5, 32.53)
FIRST = offsets(HOME, (0, 60), (90, 60), (180, 60))
"""The first upload: three corners of a 60 m square from home."""
SECOND = offsets(FIRST[0], (90, 50), (135, 50), (225, 50), (315, 50))
"""The second upload, mid-run: four waypoints (a new item count)."""
ROVER_ARGS = ("--mode", "MANUAL", "--arm", "--throttle-pwm", "1650", "--turn-throttle-pwm", "1600")
PX4_ARGS = ("--mode", "MANUAL", "--arm", "--throttle-pwm", "2000", "--turn-throttle-pwm", "1800")


def observer_recv(obs: Observer) -> Any:
    """``recv(types, timeout_s)`` for gcs_mission on an observer (its thread reads the link)."""
    since = [obs.mark()]

    def recv(types: list[str], timeout_s: float) -> Any:
        try:
            msg = obs.wait(tuple(types), None, timeout_s, since=since[0])
        except AssertionError:
            return None
        since[0] = obs.mark()  # the vehicle asks one item at a time: nothing is skipped
        return msg

    return recv


def upload_after_boot(gcs: Observer, points: list[tuple[float, float]]) -> None:
    """Upload as soon as ArduPilot's mission store is up: while it boots (SITL goes on booting
    once SERIAL0 has a client) it refuses with MAV_MISSION_NO_SPACE: asked again at each
    heartbeat."""
    for _ in range(30):
        try:
            gcs_mission.upload(gcs.conn, (1, 1), points, home=HOME, recv=observer_recv(gcs))
            return
        except gcs_mission.Refused as e:
            assert e.result == mav2.MAV_MISSION_NO_SPACE, e
        gcs.wait("HEARTBEAT", lambda m: m.type != mav2.MAV_TYPE_GCS, 10)  # the next one
    raise AssertionError("ArduPilot refused the upload for 30 heartbeats")


def current_seqs(obs: Observer, since: int = 0) -> list[int]:
    """MISSION_CURRENT.seq as the observer saw it change."""
    out: list[int] = []
    for _, m in obs.history("MISSION_CURRENT", since):
        if not out or out[-1] != m.seq:
            out.append(int(m.seq))
    return out


def fly_two_uploads(
    gcs: Observer, obs: Observer, run: Any, target: tuple[int, int], home: bool
) -> tuple[dict[str, Any], list[int], str]:
    """The second upload once gpsnav has made the first mission's second item current;
    gpsnav's summary, the MISSION_CURRENT seqs seen, gpsnav's log."""
    base = 1 if home else 0  # the first waypoint's seq
    obs.wait("MISSION_CURRENT", lambda m: m.seq == base + 1, 200, since=0,
             what="gpsnav setting the second waypoint current")  # fmt: skip
    gcs_mission.upload(gcs.conn, target, SECOND, home=HOME if home else None,
                       recv=observer_recv(gcs))  # fmt: skip
    summary = run.wait(300)
    return summary, current_seqs(obs), run.log.text()


def assert_flown(
    summary: dict[str, Any], log: str, obs: Observer, seqs: list[int], last: int
) -> None:
    """Both missions flown: the first's first waypoint reached, the second's from the vehicle's
    current item to its last, each passed within 2 R on the observer's track, and
    MISSION_CURRENT advanced to the last item."""
    assert "the vehicle's mission changed" in log and summary["missions_downloaded"] == 2, log
    reached = summary["reached"]
    assert reached and reached[-1]["seq"] == last, reached
    flown = track(obs)
    by_seq = {last - k: p for k, p in enumerate(reversed(SECOND))}
    misses = {r["seq"]: closest_approach_m(flown, *by_seq[r["seq"]]) for r in reached}
    print(json.dumps({"reached": [r["seq"] for r in reached], "misses_m": misses, "seqs": seqs}))
    assert all(m <= 2 * REACH_RADIUS_M for m in misses.values()), misses
    assert closest_approach_m(flown, *FIRST[0]) <= 2 * REACH_RADIUS_M
    assert seqs[-1] == last, seqs
    assert "waypoint #" in log and "reached" in log


@pytest.mark.timeout(600)
@needs_sitl("ardurover")
def test_rover_flies_the_ground_stations_mission_and_a_second_upload(tmp_path: Path) -> None:
    with Sitl("ardurover", "rover", tmp_path) as sitl:
        gcs = sitl.observer(0)  # the ground station on SERIAL0: it uploads first
        upload_after_boot(gcs, FIRST)
        obs = sitl.observer(1)
        obs.streams({**WATCH, "MISSION_CURRENT": 5.0})
        run = sitl.gpsnav(*ROVER_ARGS, serial=2)  # no --mission: the vehicle's
        summary, seqs, log = fly_two_uploads(gcs, obs, run, (1, 1), home=True)
        assert "mission vehicle 1" in log and "waypoints (3):" in log
        assert "waypoints (4):" in log  # the second, logged as gpsnav mission prints it
        assert_flown(summary, log, obs, seqs, last=4)


@pytest.mark.timeout(600)
@needs_px4
def test_px4_rover_flies_the_ground_stations_mission_and_a_second_upload(tmp_path: Path) -> None:
    with Px4(ROVER, tmp_path, HOME) as px4:
        obs = px4.observer()  # the ground station on PX4's GCS link: it uploads, and watches
        obs.heartbeat(lambda m: True, 30, "any")
        target = (px4.sysid, 1)
        gcs_mission.upload(obs.conn, target, FIRST, recv=observer_recv(obs))
        run = px4.gpsnav(*PX4_ARGS)
        summary, seqs, log = fly_two_uploads(obs, obs, run, target, home=False)
        assert f"mission vehicle {px4.sysid}" in log and "home: none" in log
        assert_flown(summary, log, obs, seqs, last=3)


@pytest.mark.timeout(600)
@needs_sitl("ardurover")
def test_rover_goes_to_the_current_item_the_ground_station_sets(tmp_path: Path) -> None:
    points = offsets(HOME, (0, 60), (90, 60), (180, 60), (270, 60), (0, 60))
    with Sitl("ardurover", "rover", tmp_path) as sitl:
        gcs = sitl.observer(0)
        upload_after_boot(gcs, points)
        obs = sitl.observer(1)
        obs.streams({**WATCH, "MISSION_CURRENT": 5.0})
        run = sitl.gpsnav(*ROVER_ARGS, serial=2)
        obs.wait("MISSION_CURRENT", lambda m: m.seq == 2, 200, since=0, what="#2 active")
        gcs.conn.mav.mission_set_current_send(1, 1, 4)  # the pilot skips #2 and #3
        summary = run.wait(300)
        log = run.log.text()
        assert "the ground station set the current item #4" in log, log[-3000:]
        assert [r["seq"] for r in summary["reached"]] == [1, 4, 5]
        flown = track(obs)
        for k in (0, 3, 4):
            assert closest_approach_m(flown, *points[k]) <= 2 * REACH_RADIUS_M
        assert current_seqs(obs)[-1] == 5
