"""End to end on the fake vehicle over real UDP: the end mode (--on-complete) and the
operator's GCS failsafe (--on-gcs-loss), as measured on SITL (tests/test_sitl_safe_end.py,
tests/test_sitl_gcs_failsafe.py).

The mission's end and the refusals run in lock-step (tests/helpers.fly) or against the
vehicle directly; the GCS loss runs in real time: a second client on the vehicle is the
operator's ground station, heartbeating until it falls silent.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from helpers import (
    HOME,
    PILOT_STEER_US,
    STEER_CH,
    TRIM_US,
    VehicleLink,
    fly,
    recv,
    run_sim,
    short_mission,
    udp_client,
    wait_until,
)
from pymavlink.dialects.v20 import ardupilotmega as mav2

from fake_vehicle.vehicle import FakeVehicle, VehicleConfig
from gpsnav.config import Config
from gpsnav.guidance.geodesy import destination, distance_m
from gpsnav.guidance.mission import Waypoint
from gpsnav.link.mavlink import MavlinkLink
from gpsnav.link.missions import load_mission
from gpsnav.link.output import Command
from gpsnav.pwm.duty import NEUTRAL_BYTE
from gpsnav.service.ending import Ending, EndPlan
from gpsnav.service.runner import Service

FS_ON = {"FS_GCS_ENABLE": 1.0, "FS_GCS_TIMEOUT": 2.0, "FS_ACTION": 2.0}
"""The vehicle's GCS failsafe on: 2 s, Hold."""


# --- the mission's end ------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_a_complete_mission_leaves_the_rover_in_hold_then_released(tmp_path: Path) -> None:
    f = fly(tmp_path, config={"throttle_pwm_us": 1650})
    s = f.summary
    assert s["all_reached"] and s["stopped_because"] == "mission complete"
    end = s["on_complete"]
    assert (end["mode"], end["accepted"], end["confirmed"]) == ("HOLD", True, True), end
    assert f.vehicle is not None
    snap = f.vehicle.snapshot()
    assert snap.mode == "HOLD"
    assert STEER_CH not in snap.overrides and 3 not in snap.overrides, snap.overrides
    assert snap.servo_us[STEER_CH] == TRIM_US  # HOLD: neutral, whatever the pilot's stick
    # the navigator did not release at "done": its last command before is a drive
    assert f.samples[-1].override_us is not None


@pytest.mark.timeout(60)
def test_on_complete_release_leaves_the_mode_and_hands_back(tmp_path: Path) -> None:
    f = fly(tmp_path, config={"on_complete": "release"})
    assert f.summary["on_complete"]["mode"] is None
    assert f.vehicle is not None
    snap = f.vehicle.snapshot()
    assert snap.mode == "MANUAL" and STEER_CH not in snap.overrides
    assert snap.servo_us[STEER_CH] == PILOT_STEER_US


@pytest.mark.timeout(60)
def test_the_rover_as_its_mis_done_behave_says(tmp_path: Path) -> None:
    f = fly(tmp_path, params={"MIS_DONE_BEHAVE": 1.0})  # Loiter
    assert f.summary["on_complete"]["mode"] == "LOITER"
    assert f.vehicle is not None and f.vehicle.snapshot().mode == "LOITER"


async def _end_against(vehicle_cfg: VehicleConfig, plan: EndPlan, fault: str | None) -> Any:
    """Run one Ending against a fake vehicle over UDP: (outcome, commands sent, stops)."""
    link = MavlinkLink("udpin:127.0.0.1:0", source_component=191)
    await link.start()
    assert link.local_address is not None
    fake = FakeVehicle(replace(vehicle_cfg, outs=(f"udpout:127.0.0.1:{link.local_address[1]}",)))
    fake.start()
    tasks: list[asyncio.Task[None]] = []
    sent: list[Command] = []
    stops: list[str] = []
    try:
        await link.wait_heartbeat(5.0)
        if fault is not None:
            fake.inject_fault(fault)
        ending = Ending(link, (1, 1), True, sent.append, stops.append, lambda c: tasks.append(
            asyncio.get_running_loop().create_task(c)
        ))  # fmt: skip
        link.on_message = lambda msg, _arrival_s: ending.on_message(msg)
        ending.begin("on_complete", plan, "mission complete", 1650)
        await asyncio.wait_for(tasks[0], 15.0)
        return ending.outcomes["on_complete"], sent, stops, fake.snapshot().mode
    finally:
        link.close()
        fake.stop()


@pytest.mark.timeout(60)
@pytest.mark.parametrize(
    ("fault", "note"),
    [(None, "refused: MAV_RESULT 2"), ("silence", "no COMMAND_ACK")],
)
def test_a_mode_the_vehicle_will_not_take_is_released_anyway(fault: str | None, note: str) -> None:
    cfg = VehicleConfig(home_lat_deg=HOME[0], home_lon_deg=HOME[1], lockstep=False)
    bad = EndPlan("NO SUCH MODE", (99.0,), 99, "a mode the vehicle does not have")
    start = time.monotonic()
    out, sent, stops, mode = asyncio.run(_end_against(cfg, bad, fault))
    assert (out.accepted, out.confirmed) == (False, False) and note in out.note, out
    assert stops == ["mission complete"]  # then the service releases and closes
    assert mode == "MANUAL"
    assert sent and set(sent) == {Command(NEUTRAL_BYTE, 1500)}  # neutral, stopped
    assert time.monotonic() - start < 10.0


# --- the operator's GCS -----------------------------------------------------------------------


class Gcs:
    """The operator's ground station on the vehicle's second output (255/190): a HEARTBEAT
    every 0.2 s until ``silence()``."""

    def __init__(self) -> None:
        self.conn, self.port = udp_client(255, mav2.MAV_COMP_ID_MISSIONPLANNER)
        self.beating = threading.Event()
        self.beating.set()
        self.closed = threading.Event()
        self.last_s = 0.0
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self.closed.is_set():
            msg = self.conn.recv_match(blocking=True, timeout=0.05)  # hears the vehicle first
            if (
                self.beating.is_set()
                and time.monotonic() - self.last_s >= 0.2
                and (msg is not None or self.last_s)
            ):
                self.conn.mav.heartbeat_send(mav2.MAV_TYPE_GCS, mav2.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                self.last_s = time.monotonic()

    def silence(self) -> None:
        self.beating.clear()

    def close(self) -> None:
        self.closed.set()
        self.thread.join(2)
        self.conn.close()


@pytest.mark.timeout(60)
def test_the_operator_gcs_falls_silent_and_the_rover_holds(tmp_path: Path) -> None:
    """Real time: gpsnav (component 191) steers, the GCS (255/190) beats on the vehicle's
    other output, the vehicle forwards it; after 1 s of steering it falls silent. The fake's
    own failsafe never fires (gpsnav's heartbeats are the GCS id's); gpsnav's does."""
    gcs = Gcs()
    mission = load_mission(short_mission(tmp_path))
    cfg = replace(Config(), connect="udpin:127.0.0.1:0", source_component=191, throttle_pwm_us=1650)
    silenced: list[float] = []
    box: dict[str, Any] = {}

    def progress(service: Service, now_s: float) -> None:
        started = service.started_at
        if not silenced and started is not None and now_s - started[0] > 1.0:
            heard = service.safe_end is not None and service.safe_end.watch is not None
            assert heard and service.safe_end.watch.heard_s, "the GCS was not heard"
            gcs.silence()
            silenced.append(gcs.last_s)

    service = Service(cfg, mission, start=Waypoint(*HOME), progress=progress)

    async def start_vehicle() -> None:
        assert service.link is not None and service.link.local_address is not None
        outs = (f"udpout:127.0.0.1:{service.link.local_address[1]}", f"udpout:127.0.0.1:{gcs.port}")
        fake = box["fake"] = FakeVehicle(
            VehicleConfig(outs=outs, home_lat_deg=HOME[0], home_lon_deg=HOME[1], seed=2)
        )
        for name, value in FS_ON.items():
            assert fake.set_param(name, value)
        fake.start()

    try:
        summary = asyncio.run(asyncio.wait_for(service.run(start_vehicle), 40.0))
    finally:
        gcs.close()
        if "fake" in box:
            box["fake"].stop()
    end = summary["on_gcs_loss"]
    assert (end["mode"], end["confirmed"]) == ("HOLD", True), end
    assert summary["stopped_because"].startswith("operator's GCS lost: no heartbeat from 255/190")
    heard_s, lost_s = summary["gcs_watched"]["lost_s"]
    assert silenced and lost_s - silenced[0] == pytest.approx(2.0, abs=0.3)
    snap = box["fake"].snapshot()
    assert snap.mode == "HOLD" and STEER_CH not in snap.overrides
    assert snap.counters["overrides_accepted"] > 0


@pytest.mark.timeout(60)
def test_with_no_gcs_ever_heard_nothing_changes(tmp_path: Path) -> None:
    f = fly(tmp_path, params=FS_ON)
    s = f.summary
    assert s["all_reached"] and s["stopped_because"] == "mission complete"
    assert "on_gcs_loss" not in s
    assert s["gcs_watched"] == {"timeout_s": 2.0, "action": "hold", "heard": [], "lost_s": None}


# --- the fake vehicle as SITL measured it ------------------------------------------------------


@pytest.mark.timeout(30)
def test_the_fake_vehicle_fails_safe_when_its_gcs_falls_silent(
    vehicle_factory: Callable[..., VehicleLink],
) -> None:
    """As Rover SITL without gpsnav: HOLD within FS_GCS_TIMEOUT of the GCS's last heartbeat,
    "GCS Failsafe"; the GCS back: "GCS Failsafe Cleared", still in HOLD."""
    link = vehicle_factory(speedup=1.0)
    fake, gcs = link.vehicle, link.client  # the client is system 255: the GCS id
    for name, value in FS_ON.items():
        assert fake.set_param(name, value)
    for _ in range(3):
        gcs.mav.heartbeat_send(mav2.MAV_TYPE_GCS, mav2.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        recv(gcs, "HEARTBEAT")  # the vehicle's, 1 s apart
    silent_s = fake.snapshot().time_s
    text = recv(gcs, "STATUSTEXT", timeout_s=5.0)
    snap = fake.snapshot()
    assert text.text == "GCS Failsafe" and snap.mode == "HOLD", (text, snap.mode)
    assert FS_ON["FS_GCS_TIMEOUT"] - 1.0 <= snap.time_s - silent_s <= FS_ON["FS_GCS_TIMEOUT"] + 0.5
    gcs.mav.heartbeat_send(mav2.MAV_TYPE_GCS, mav2.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    assert recv(gcs, "STATUSTEXT").text == "GCS Failsafe Cleared"
    assert fake.snapshot().mode == "HOLD"


@pytest.mark.timeout(30)
@pytest.mark.parametrize(("compid", "heard"), [(191, True), (190, False)])
def test_the_fake_vehicle_forwards_a_heartbeat_but_not_to_the_same_ids(
    vehicle_factory: Callable[..., VehicleLink], compid: int, heard: bool
) -> None:
    """ArduPilot's routing, measured on Rover SITL: a GCS's heartbeat (255/190) reaches
    another client as 255/191, not one as 255/190 itself."""
    gcs, gcs_port = udp_client(255, mav2.MAV_COMP_ID_MISSIONPLANNER)
    other, other_port = udp_client(255, compid)
    vehicle_factory(outs=(f"udpout:127.0.0.1:{gcs_port}", f"udpout:127.0.0.1:{other_port}"))
    try:
        for conn in (gcs, other):
            recv(conn, "HEARTBEAT")  # a udpin client answers whoever it heard last
        other.mav.heartbeat_send(
            mav2.MAV_TYPE_ONBOARD_CONTROLLER, mav2.MAV_AUTOPILOT_INVALID, 0, 0, 0
        )
        # a reply to a later request: the vehicle has read that heartbeat, a route of other's
        other.mav.param_request_read_send(1, 1, b"FS_ACTION", -1)
        recv(other, "PARAM_VALUE")
        gcs.mav.heartbeat_send(mav2.MAV_TYPE_GCS, mav2.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        got = None
        with contextlib.suppress(AssertionError):
            got = recv(other, "HEARTBEAT", timeout_s=2.0, type=mav2.MAV_TYPE_GCS)
        assert (got is not None) == heard, got
    finally:
        gcs.close()
        other.close()


@pytest.mark.timeout(30)
def test_the_fake_plane_circles_where_loiter_was_set(
    vehicle_factory: Callable[..., VehicleLink],
) -> None:
    """As ArduPlane: LOITER circles the spot where it was set, WP_LOITER_RAD (80 m) round,
    where centred sticks in FBWB would fly on."""
    fake = vehicle_factory(profile="plane").vehicle
    fake.set_mode("LOITER")
    start = fake.snapshot().state
    states = []

    def a_full_circle() -> bool:
        states.append(fake.snapshot().state)
        turned = sum(
            (b.heading_deg - a.heading_deg + 180.0) % 360.0 - 180.0
            for a, b in zip(states, states[1:], strict=False)
        )
        return turned >= 360.0

    wait_until(a_full_circle, 20.0, "a full circle in LOITER")
    dists = [distance_m(start.lat_deg, start.lon_deg, s.lat_deg, s.lon_deg) for s in states]
    assert 120.0 <= max(dists) <= 2 * 80.0 + 10.0, max(dists)  # the circle's diameter
    assert distance_m(start.lat_deg, start.lon_deg, states[-1].lat_deg, states[-1].lon_deg) < 30


@pytest.mark.timeout(120)
def test_the_last_target_given_up_ends_in_the_end_mode_too(tmp_path: Path) -> None:
    """gpsnav sim, a plane with passing off: the last target 12 m to the side of the first,
    inside its turn circle, is given up by the orbit guard; the plane is then left in LOITER
    as after a complete mission."""
    (tmp_path / "nopass.toml").write_text("[guidance]\nreach_by_passing = false\n")
    a = destination(*HOME, 0.0, 300.0)
    b = destination(*a, 90.0, 12.0)
    csv = tmp_path / "tight.csv"
    csv.write_text(f"lat,lon\n{a[0]:.7f},{a[1]:.7f}\n{b[0]:.7f},{b[1]:.7f}\n", encoding="utf-8")
    s = run_sim(
        tmp_path, "--profile", "plane", "--config", str(tmp_path / "nopass.toml"),
        "--mission", str(csv), f"--home={HOME[0]},{HOME[1]}", "--time-limit", "600",
        expect_rc=1,
    )  # fmt: skip
    assert [g["seq"] for g in s["given_up"]] == [2] and [r["seq"] for r in s["reached"]] == [1]
    assert s["stopped_because"] == "mission complete"
    end = s["on_complete"]
    assert (end["mode"], end["confirmed"]) == ("LOITER", True), end
