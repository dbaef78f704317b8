"""The vehicle's own mission: the mission protocol against the fake vehicle's store (real UDP,
a lossy link), the rules a file gets, and ``gpsnav run`` without ``--mission``: it flies the
vehicle's mission, sets its current item, follows the ground station's current item and a
new upload, and refuses an empty mission with exit 2 and nothing sent.

The uploading ground station is the test's own pymavlink (tests/gcs_mission.py), not gpsnav.
"""

from __future__ import annotations

import asyncio
import json
import os
import subprocess
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gcs_mission
import pytest
from helpers import HOME, VehicleLink, gpsnav_cmd, offsets, wait_until, write_wpl
from pymavlink.dialects.v20 import ardupilotmega as mav2

from fake_vehicle.faults import parse_fault
from gpsnav.config import Config
from gpsnav.guidance.geodesy import distance_m
from gpsnav.link.mavlink import MavlinkLink
from gpsnav.link.mission_protocol import (
    MissionItem,
    MissionTransferError,
    download_mission,
    upload_mission,
)
from gpsnav.link.missions import MissionError, mission_from_items, mission_items

POINTS = offsets(HOME, (0, 80), (90, 80), (180, 80))
"""An 80 m square's three corners from HOME (the fake rover turns in 27 m)."""


def _gpsnav_url(link: VehicleLink) -> str:
    """udpout to the vehicle's second output (a udpin that answers whoever it heard)."""
    port = link.vehicle.mavlink_addresses[1].rsplit(":", 1)[1]
    return f"udpout:127.0.0.1:{port}"


def _vehicle(make: Callable[..., VehicleLink], **changes: Any) -> VehicleLink:
    return make(outs=["udpin:127.0.0.1:0"], home_lat_deg=HOME[0], home_lon_deg=HOME[1], **changes)


async def _with_link(url: str, work: Callable[[MavlinkLink], Any]) -> Any:
    link = MavlinkLink(url)
    await link.start()
    try:
        await link.wait_heartbeat(10.0)
        return await work(link)
    finally:
        link.close()


# --- the protocol ---------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_upload_and_download_complete_on_a_lossy_link(
    vehicle_factory: Callable[..., VehicleLink],
) -> None:
    # a quarter of the vehicle's packets lost (seeded): every lost answer is asked again
    link = _vehicle(vehicle_factory, faults=(parse_fault("packet-loss=25"),), seed=3)
    from gpsnav.guidance.mission import Mission, Waypoint

    sent = mission_items(
        Mission(tuple(Waypoint(*p) for p in POINTS), Waypoint(*HOME)), home_first=True
    )

    async def both(ml: MavlinkLink) -> list[MissionItem]:
        await upload_mission(ml, (1, 1), sent)
        return await download_mission(ml, (1, 1))

    got = asyncio.run(_with_link(_gpsnav_url(link), both))
    assert [(i.seq, i.command, i.x, i.y) for i in got] == [
        (i.seq, i.command, i.x, i.y) for i in sent
    ]
    assert link.vehicle.missions.uploads == 1
    assert link.vehicle.counters["packets_dropped"] > 0


@pytest.mark.timeout(60)
def test_a_download_gives_what_an_independent_ground_station_uploaded(
    vehicle_factory: Callable[..., VehicleLink],
) -> None:
    link = _vehicle(vehicle_factory)
    gcs_mission.upload(link.client, (1, 1), POINTS, home=HOME)
    items = asyncio.run(_with_link(_gpsnav_url(link), lambda ml: download_mission(ml, (1, 1))))
    mission = mission_from_items("vehicle 1", items, home_first=True)
    assert [w.seq for w in mission.waypoints] == [1, 2, 3]
    for w, (lat, lon) in zip(mission.waypoints, POINTS, strict=True):
        assert (w.lat_deg, w.lon_deg) == pytest.approx((lat, lon), abs=1e-7)
    assert mission.home is not None and mission.home.lat_deg == pytest.approx(HOME[0])


@pytest.mark.timeout(30)
def test_a_vehicle_that_never_answers_fails_the_download_clearly(
    vehicle_factory: Callable[..., VehicleLink],
) -> None:
    link = _vehicle(vehicle_factory)

    async def silent(ml: MavlinkLink) -> Any:
        return await download_mission(ml, (42, 1), timeout_s=0.2, attempts=2)  # nobody is 42

    with pytest.raises(MissionTransferError, match="no MISSION_COUNT from vehicle 42"):
        asyncio.run(_with_link(_gpsnav_url(link), silent))


# --- the rules a file gets --------------------------------------------------------------------


def _item(seq: int, command: int, lat: float, lon: float, frame: int = 3, p1: float = 0.0) -> Any:
    return MissionItem(seq, frame, command, param1=p1, x=round(lat * 1e7), y=round(lon * 1e7))


def test_vehicle_items_are_judged_as_a_files() -> None:
    a, b = POINTS[0], POINTS[1]
    items = [
        _item(0, mav2.MAV_CMD_NAV_WAYPOINT, *HOME, frame=0),  # home
        _item(1, mav2.MAV_CMD_NAV_WAYPOINT, *a),
        _item(2, mav2.MAV_CMD_DO_JUMP, 0, 0, p1=1),
        _item(3, mav2.MAV_CMD_NAV_WAYPOINT, 0.0, 0.0),  # "where the vehicle is"
        _item(4, mav2.MAV_CMD_NAV_WAYPOINT, *b),
        _item(5, mav2.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, 0),
    ]
    m = mission_from_items("vehicle 1", items, home_first=True)
    assert [w.seq for w in m.waypoints] == [1, 4, 5]  # the vehicle's seq; RTL flies home
    assert m.waypoints[2].lat_deg == pytest.approx(HOME[0])
    assert [(s.seq, s.command) for s in m.skipped] == [(2, "DO_JUMP"), (3, "NAV_WAYPOINT")]
    assert m.label(1) == "#4" and m.name == "vehicle 1"
    # PX4: no home item, seq 0 is the first waypoint
    px4 = mission_from_items("vehicle 2", items[1:], home_first=False)
    assert px4.home is None and px4.waypoints[0].seq == 1
    # a frame whose x, y are not latitude, longitude is skipped; DO_CHANGE_SPEED sets the
    # speed of the waypoints after it, as in a file
    local = _item(2, mav2.MAV_CMD_NAV_WAYPOINT, *b, frame=mav2.MAV_FRAME_LOCAL_NED)
    speed = MissionItem(3, 0, mav2.MAV_CMD_DO_CHANGE_SPEED, 1.0, 2.5)
    m = mission_from_items("vehicle 1", [*items[:2], local, speed, items[4]], home_first=True)
    assert [(w.seq, w.speed_mps) for w in m.waypoints] == [(1, None), (4, 2.5)]
    assert m.skipped[0].seq == 2 and "x, y are not latitude, longitude" in m.skipped[0].reason
    for empty in ([], items[:1]):
        with pytest.raises(MissionError, match="the vehicle holds no mission"):
            mission_from_items("vehicle 1", empty, home_first=True)
    with pytest.raises(MissionError, match="the mission holds no position"):
        mission_from_items("vehicle 1", [items[0], items[2]], home_first=True)


# --- gpsnav run without --mission ----------------------------------------------------------------


class Run:
    """``gpsnav run`` without ``--mission`` against a fake vehicle; its log and summary."""

    def __init__(self, tmp_path: Path, link: VehicleLink, *args: str) -> None:
        self.json = tmp_path / "run.json"
        self.log = tmp_path / "run.log"  # a file, not a pipe: a full pipe would block gpsnav
        with self.log.open("w") as log:
            self.proc = subprocess.Popen(
                gpsnav_cmd("run", "--connect", _gpsnav_url(link), "--json", str(self.json), *args),
                stdout=subprocess.DEVNULL, stderr=log, env={**os.environ, "MAVLINK20": "1"},
            )  # fmt: skip
        self.link = link

    @property
    def seqs(self) -> list[int]:
        """The vehicle's current items in turn (its mission store's own record)."""
        return list(self.link.vehicle.missions.history)

    def until(self, done: Callable[[], bool], timeout_s: float, what: str) -> None:
        """Until ``done()``, or gpsnav exits (AssertionError)."""
        wait_until(lambda: done() or self.proc.poll() is not None, timeout_s, what)
        assert done(), f"gpsnav exited before {what}: {self.log.read_text()[-2000:]}"

    def finish(self, timeout_s: float = 60.0) -> tuple[int, dict[str, Any], str]:
        """Wait for the exit: (status, summary or {}, stderr)."""
        self.proc.wait(timeout=timeout_s)
        summary = json.loads(self.json.read_text()) if self.json.exists() else {}
        return self.proc.returncode, summary, self.log.read_text()

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


@pytest.fixture
def runs() -> Any:
    started: list[Run] = []
    yield started
    for r in started:
        r.kill()


@pytest.mark.timeout(90)
def test_run_flies_the_vehicles_mission_and_sets_its_current_item(
    tmp_path: Path, vehicle_factory: Callable[..., VehicleLink], runs: list[Run]
) -> None:
    link = _vehicle(vehicle_factory, mission=str(write_wpl(tmp_path / "m.waypoints", POINTS)))
    run = Run(tmp_path, link)
    runs.append(run)
    status, summary, err = run.finish()
    assert status == 0, err[-3000:]
    assert summary["all_reached"] and summary["mission_source"] == "vehicle"
    assert [r["seq"] for r in summary["reached"]] == [1, 2, 3]
    assert "mission vehicle 1" in err and "waypoints (3):" in err  # logged as gpsnav mission
    # the autopilot's current item followed the active waypoint to the last one (one the law
    # passed in the same fix as the one before it is never the active one)
    assert run.seqs[0] == 1 and run.seqs[-1] == 3, run.seqs  # a stored mission starts at #1
    assert run.seqs == sorted(run.seqs), run.seqs
    assert link.vehicle.missions.current == 3


@pytest.mark.timeout(60)
def test_an_empty_vehicle_mission_exits_2_and_nothing_is_sent(
    tmp_path: Path, vehicle_factory: Callable[..., VehicleLink], runs: list[Run]
) -> None:
    link = _vehicle(vehicle_factory)
    run = Run(tmp_path, link)
    runs.append(run)
    status, _, err = run.finish()
    assert status == 2, err[-2000:]
    assert "vehicle 1: the vehicle holds no mission" in err
    assert link.vehicle.counters["overrides_accepted"] == 0
    assert link.vehicle.snapshot().overrides == {}


@pytest.mark.timeout(90)
def test_start_at_and_the_ground_stations_current_item_are_followed(
    tmp_path: Path, vehicle_factory: Callable[..., VehicleLink], runs: list[Run]
) -> None:
    points = offsets(HOME, (0, 40), (90, 40), (180, 40), (270, 40), (0, 40))
    link = _vehicle(vehicle_factory, mission=str(write_wpl(tmp_path / "m.waypoints", points)))
    run = Run(tmp_path, link, "--start-at", "2")
    runs.append(run)
    run.until(lambda: run.seqs[-1:] == [3], 40, "waypoint #3 active")
    link.client.mav.mission_set_current_send(1, 1, 5)  # the pilot skips #3 and #4
    status, summary, err = run.finish()
    assert status == 0, err[-3000:]
    assert "--start-at 2" in err
    assert "the ground station set the current item #5" in err
    assert [r["seq"] for r in summary["reached"]] == [2, 5]


@pytest.mark.timeout(90)
def test_a_new_upload_mid_run_is_flown(
    tmp_path: Path, vehicle_factory: Callable[..., VehicleLink], runs: list[Run]
) -> None:
    first = offsets(HOME, (0, 60), (90, 60), (180, 60), (270, 60), (0, 60))
    link = _vehicle(vehicle_factory, mission=str(write_wpl(tmp_path / "m.waypoints", first)))
    run = Run(tmp_path, link)
    runs.append(run)
    run.until(lambda: run.seqs[-1:] == [2], 40, "waypoint #2 active")
    new = offsets(first[0], (270, 80), (180, 80), (90, 80))  # three items: total 3, not 5
    while link.client.recv_match(blocking=False) is not None:
        pass  # the ground station catches up with what the vehicle sent it so far
    gcs_mission.upload(link.client, (1, 1), new, home=HOME)
    # the vehicle keeps its current item if the new mission has it (else 0): flown from there
    status, summary, err = run.finish()
    assert status == 0, err[-3000:]
    assert "the vehicle's mission changed" in err and "new mission vehicle 1" in err
    assert summary["missions_downloaded"] == 2
    seqs = [r["seq"] for r in summary["reached"]]
    assert seqs == list(range(seqs[0], 4)), summary["reached"]  # from the current item on
    for r in summary["reached"]:  # each of the new mission's, in its area or passed
        miss_m = distance_m(r["lat_deg"], r["lon_deg"], *new[r["seq"] - 1])
        assert miss_m <= (Config().guidance.reach_radius_m if r["how"] == "area" else 30.0), r
    assert run.seqs[-1] == 3, run.seqs


@pytest.mark.timeout(60)
def test_gpsnav_mission_vehicle_prints_what_it_would_fly(
    tmp_path: Path, vehicle_factory: Callable[..., VehicleLink]
) -> None:
    link = _vehicle(vehicle_factory, mission=str(write_wpl(tmp_path / "m.waypoints", POINTS)))
    proc = subprocess.run(
        gpsnav_cmd("mission", "vehicle", "--connect", _gpsnav_url(link), "--json"),
        capture_output=True, text=True, timeout=30, env={**os.environ, "MAVLINK20": "1"},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert [w["seq"] for w in report["waypoints"]] == [1, 2, 3]
    assert report["home"]["lat_deg"] == pytest.approx(HOME[0])
    text = subprocess.run(
        gpsnav_cmd("mission", "vehicle", "--connect", _gpsnav_url(link)),
        capture_output=True, text=True, timeout=30, env={**os.environ, "MAVLINK20": "1"},
    )  # fmt: skip
    assert text.stdout.startswith("mission vehicle 1\n"), text.stdout
