"""End to end: each safety rule, triggered through the fake vehicle, does what it says.

The service runs in this process on the vehicle's clock against a FakeVehicle thread in
lock-step over real UDP, so a fault lands at a fixed simulated time; every fix the service
answers also samples what the vehicle really has (its live overrides and servo output).
SIGTERM is tested on a ``gpsnav run`` subprocess against a real-time vehicle.
"""

from __future__ import annotations

import os
import signal
import subprocess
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
    Flight,
    VehicleLink,
    fly,
    gpsnav_cmd,
    recv_until,
    short_mission,
    wait_until,
)
from pymavlink import mavutil

from fake_vehicle.vehicle import FakeVehicle, FaultSpec
from gpsnav.config import Config
from gpsnav.service.runner import Service


def transitions(summary: dict[str, Any]) -> list[tuple[float, str, str]]:
    return [(e["time_s"], e["to"], e["reason"]) for e in summary["events"]]


def first_to(summary: dict[str, Any], state: str, after_s: float = 0.0) -> dict[str, Any]:
    for e in summary["events"]:
        if e["to"] == state and e["time_s"] >= after_s:
            return e
    raise AssertionError(f"no transition to {state} after {after_s} s: {transitions(summary)}")


def assert_released_at_end(flight: Flight) -> None:
    """After the run the vehicle has no override left: the pilot's stick drives the servo,
    or, a mission complete, the end mode gpsnav set (HOLD: the autopilot holds it at trim)."""
    assert flight.vehicle is not None
    snap = flight.vehicle.snapshot()
    assert STEER_CH not in snap.overrides, snap.overrides
    end = flight.summary.get("on_complete") or {}
    if end.get("mode"):
        assert end["confirmed"] and snap.mode == end["mode"], (end, snap.mode)
        assert snap.servo_us[STEER_CH] == TRIM_US
    else:
        assert snap.servo_us[STEER_CH] == PILOT_STEER_US


# --- fix lost -----------------------------------------------------------------------------


@pytest.mark.timeout(60)
@pytest.mark.parametrize(
    ("fault", "why"),
    [("fix-loss", "receiver reports no fix"), ("gps-dropout", "no fix for 1 s")],
)
def test_fix_lost_neutral_then_released_then_resumes(tmp_path: Path, fault: str, why: str) -> None:
    start_s, duration_s = 20.0, 5.0
    f = fly(tmp_path, vehicle={"faults": (FaultSpec(fault, start_s, duration_s),)})
    s = f.summary
    assert s["all_reached"] is True, transitions(s)
    hold = first_to(s, "holding", start_s)
    assert why in hold["reason"]
    # neutral at once (fix-loss: the first no-fix report; dropout: after the 1 s timeout)
    assert start_s <= hold["time_s"] <= start_s + 1.3
    release = first_to(s, "released", start_s)
    assert release["reason"] == hold["reason"]
    assert release["time_s"] == pytest.approx(hold["time_s"] + 1.0, abs=0.15)
    back = first_to(s, "steering", start_s)
    assert start_s + duration_s <= back["time_s"] <= start_s + duration_s + 0.5
    # what the vehicle had: neutral override while holding, the pilot's stick once released
    held = [x for x in f.between(hold["time_s"] + 0.3, release["time_s"])]
    assert all(x.override_us == TRIM_US and x.servo_us == TRIM_US for x in held), held
    if fault == "fix-loss":  # (a dropout sends no fixes, so nothing is sampled while released)
        rel = f.between(release["time_s"] + 0.3, back["time_s"])
        assert rel and all(x.override_us is None and x.servo_us == PILOT_STEER_US for x in rel)
    after = f.between(back["time_s"] + 0.3, back["time_s"] + 5.0)
    assert after and all(x.override_us is not None for x in after)
    assert_released_at_end(f)


# --- too slow -----------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_too_slow_holds_neutral_with_its_reason(tmp_path: Path) -> None:
    # the pilot's throttle gives the rover 2 m/s; the navigator wants 3 m/s for a course
    f = fly(
        tmp_path,
        vehicle={"pilot_throttle_us": 1592},
        config={"guidance": replace(Config().guidance, min_speed_mps=3.0)},
        time_limit_s=20.0,
    )
    s = f.summary
    assert s["all_reached"] is False and s["reached"] == []
    states = {to for _, to, _ in transitions(s)}
    assert "steering" not in states
    reasons = [r for _, to, r in transitions(s) if to == "holding"]
    assert any("too slow for a course (< 3 m/s)" in r for r in reasons), reasons
    late = f.between(10.0, 20.0)
    assert late and all(x.state == "holding" for x in late)
    assert all(x.override_us == TRIM_US and x.servo_us == TRIM_US for x in late)
    assert_released_at_end(f)


@pytest.mark.timeout(60)
def test_a_parked_rover_is_held_neutral(tmp_path: Path) -> None:
    f = fly(tmp_path, vehicle={"pilot_throttle_us": 1500}, time_limit_s=10.0)
    s = f.summary
    assert "steering" not in {to for _, to, _ in transitions(s)}
    late = f.between(3.0, 10.0)
    assert late and all(x.state == "holding" and x.override_us == TRIM_US for x in late)
    assert_released_at_end(f)


# --- manual takeover ----------------------------------------------------------------------


def switch_schedule(
    up_s: float, down_s: float | None
) -> Callable[[Service, FakeVehicle, float], None]:
    """Flip the pilot's takeover switch high at ``up_s`` and low again at ``down_s``."""
    done: set[str] = set()

    def at_fix(service: Service, vehicle: FakeVehicle, now_s: float) -> None:
        if now_s >= up_s and "up" not in done:
            done.add("up")
            vehicle.set_switch(2000)
        if down_s is not None and now_s >= down_s and "down" not in done:
            done.add("down")
            vehicle.set_switch(1000)

    return at_fix


@pytest.mark.timeout(60)
def test_manual_takeover_releases_and_resumes(tmp_path: Path) -> None:
    up_s, down_s = 15.0, 20.0
    f = fly(tmp_path, config={"switch_channel": 7}, at_fix=switch_schedule(up_s, down_s))
    s = f.summary
    assert s["all_reached"] is True, transitions(s)
    rel = first_to(s, "released", up_s)
    assert "pilot took over" in rel["reason"]
    # RC_CHANNELS comes at 5 Hz: the switch is seen within 0.2 s, released in the same period
    period_s = Config().refresh_period_s
    assert rel["time_s"] - up_s <= 0.2 + period_s + 0.2  # + one GPS period to be sampled
    pilot = f.between(rel["time_s"] + 0.3, down_s)
    assert pilot and all(x.override_us is None and x.servo_us == PILOT_STEER_US for x in pilot)
    back = first_to(s, "steering", down_s)
    assert back["time_s"] - down_s <= 0.6
    after = f.between(back["time_s"] + 0.3, back["time_s"] + 5.0)
    assert after and all(x.override_us is not None for x in after)
    assert_released_at_end(f)


@pytest.mark.timeout(60)
@pytest.mark.parametrize(("switch", "interval_s"), [(None, 0.2), (7, 0.1)])
def test_rc_channels_are_asked_for_only_with_a_takeover_switch(
    tmp_path: Path, switch: int | None, interval_s: float
) -> None:
    # the vehicle's own 5 Hz without one (each would be decoded for nothing); --rate with one
    streams: list[float] = []

    def at_fix(service: Service, vehicle: FakeVehicle, now_s: float) -> None:
        stream = vehicle.streams.named("RC_CHANNELS")
        assert stream is not None
        streams.append(stream.interval_s)

    f = fly(tmp_path, config={"switch_channel": switch}, at_fix=at_fix)
    assert f.summary["all_reached"] is True
    assert streams[-1] == pytest.approx(interval_s)
    assert_released_at_end(f)


@pytest.mark.timeout(60)
def test_manual_takeover_with_no_resume_stops_for_good(tmp_path: Path) -> None:
    up_s = 15.0
    f = fly(
        tmp_path,
        config={"resume": False, "switch_channel": 7},
        at_fix=switch_schedule(up_s, 20.0),
    )
    s = f.summary
    assert s["all_reached"] is False
    done = first_to(s, "done", up_s)
    assert "resume is off" in done["reason"]
    assert done["time_s"] - up_s <= 0.6
    assert "steering" not in {to for t, to, _ in transitions(s) if t > up_s}
    assert "resume is off" in s["stopped_because"]
    assert_released_at_end(f)


# --- link lost ----------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_link_lost_stops_sending_and_resumes(tmp_path: Path) -> None:
    start_s, duration_s = 20.0, 6.0
    f = fly(tmp_path, vehicle={"faults": (FaultSpec("silence", start_s, duration_s),),
                               "lockstep_timeout_s": 0.3})  # fmt: skip
    s = f.summary
    assert s["all_reached"] is True, transitions(s)
    lost = first_to(s, "link-lost", start_s)
    assert "no heartbeat for 3 s" in lost["reason"]
    # the last heartbeat before the silence was at most 1 s before it
    assert start_s + 2.0 <= lost["time_s"] <= start_s + 3.2, transitions(s)
    # on the way there the fix was lost too: neutral, then released, as in real time
    hold = first_to(s, "holding", start_s)
    assert hold["time_s"] < lost["time_s"]
    back = first_to(s, "steering", lost["time_s"])
    assert start_s + duration_s <= back["time_s"] <= start_s + duration_s + 1.5
    after = f.between(back["time_s"] + 0.3, back["time_s"] + 5.0)
    assert after and all(x.override_us is not None for x in after)
    assert_released_at_end(f)


def answers_per_fix(tlog: Path) -> list[tuple[float, int]]:
    """(vehicle time s, overrides gpsnav sent after it and before the next fix) per fix."""
    log = mavutil.mavlink_connection(str(tlog))
    out: list[tuple[float, int]] = []
    while (msg := log.recv_msg()) is not None:
        kind = msg.get_type()
        if kind == "GPS_RAW_INT" and msg.get_srcSystem() == 1:
            out.append((msg.time_usec * 1e-6, 0))
        elif kind == "RC_CHANNELS_OVERRIDE" and out:
            out[-1] = (out[-1][0], out[-1][1] + 1)
    log.close()
    return out


@pytest.mark.timeout(60)
def test_after_a_silence_each_fix_gets_one_answer(tmp_path: Path) -> None:
    # The vehicle's clock jumps over the silence; the timers it jumped over (SimPacing.
    # skipped_ticks) decide neutral refreshes and releases for times long gone, all at the
    # vehicle's first message after it, just before its first fix. A lock-step vehicle takes
    # the first override after its fix as the answer and applies the others later: on a
    # loaded machine it drove released for a fix or two (the flaky test above). They are
    # superseded before they can leave: one override per fix, the fix's answer.
    start_s, duration_s = 20.0, 6.0
    tlog = tmp_path / "run.tlog"
    f = fly(tmp_path, vehicle={"faults": (FaultSpec("silence", start_s, duration_s),),
                               "lockstep_timeout_s": 10.0},
            config={"tlog": str(tlog)})  # fmt: skip
    assert f.summary["all_reached"] is True, transitions(f.summary)
    around = [(t, n) for t, n in answers_per_fix(tlog) if start_s - 2.0 <= t <= start_s + 8.0]
    assert min(t for t, _ in around) < start_s < start_s + duration_s <= max(t for t, _ in around)
    assert [(round(t, 1), n) for t, n in around if n != 1] == []


@pytest.mark.timeout(60)
def test_in_lock_step_only_a_fix_s_answer_is_addressed_to_the_vehicle(tmp_path: Path) -> None:
    # During a dropout the navigator holds neutral and refreshes it, decided on the vehicle's
    # other messages: one decided just before the first fix after the dropout arrives after
    # it, and the lock-step vehicle took it for that fix's answer (the fix's own answer then
    # steered a step late). Now the answer goes to the vehicle's component, the rest to all
    # (0), which a lock-step vehicle applies but never takes for an answer.
    start_s, duration_s = 20.0, 1.5  # back while the navigator still holds neutral
    tlog = tmp_path / "run.tlog"
    f = fly(tmp_path, vehicle={"faults": (FaultSpec("gps-dropout", start_s, duration_s),)},
            config={"tlog": str(tlog)})  # fmt: skip
    assert f.summary["all_reached"] is True, transitions(f.summary)
    done_s = first_to(f.summary, "done")["time_s"]  # (a fix read after it goes unanswered)
    log = mavutil.mavlink_connection(str(tlog))
    answers, others, fix_read, fix_s = [], [], False, 0.0
    while (msg := log.recv_msg()) is not None and fix_s <= done_s:
        if msg.get_type() == "GPS_RAW_INT" and msg.get_srcSystem() == 1:
            fix_read, fix_s = True, msg.time_usec * 1e-6
        elif msg.get_type() == "RC_CHANNELS_OVERRIDE":
            (answers if fix_read else others).append(msg.target_component)
            fix_read = False
    log.close()
    assert len(answers) > 200 and set(answers) == {1}
    assert len(others) >= 3 and set(others) == {0}  # the neutral hold and its refreshes


# --- SIGTERM ------------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_sigterm_releases_the_override(
    tmp_path: Path, vehicle_factory: Callable[..., VehicleLink]
) -> None:
    mission = short_mission(tmp_path)
    # a real-time vehicle (×2) whose overrides never lapse: only a release frees the servo; it
    # listens on a port the OS chose and gpsnav sends to it (its heartbeat makes it a peer)
    link = vehicle_factory(
        outs=["udpin:127.0.0.1:0"],
        speedup=2.0,
        rc_override_time_s=-1.0,
        home_lat_deg=HOME[0],
        home_lon_deg=HOME[1],
    )
    link.vehicle.set_rc(STEER_CH, PILOT_STEER_US)
    vehicle = link.vehicle
    port = vehicle.mavlink_addresses[1].rsplit(":", 1)[1]
    proc = subprocess.Popen(
        gpsnav_cmd("run", "--connect", f"udpout:127.0.0.1:{port}", "--mission", str(mission),
                   "--json", str(tmp_path / "run.json")),
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "MAVLINK20": "1"},
    )  # fmt: skip
    try:

        def steered() -> bool:
            ov = vehicle.snapshot().overrides.get(STEER_CH)
            return ov is not None and ov[1] == 255

        wait_until(steered, 20.0, "gpsnav run to override the steering channel")
        proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=10.0)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, stderr[-2000:]
    assert "signal SIGTERM" in stderr and "override released" in stderr
    snap = vehicle.snapshot()
    assert STEER_CH not in snap.overrides
    assert snap.servo_us[STEER_CH] == PILOT_STEER_US
    # and what a ground station sees on the wire
    out = recv_until(link.client, "SERVO_OUTPUT_RAW", lambda m: m.servo1_raw == PILOT_STEER_US, 3.0)
    assert out.servo1_raw == PILOT_STEER_US
    deadline = time.monotonic() + 0.5  # and it stays there: nothing re-overrides it
    while time.monotonic() < deadline:
        m = link.client.recv_match(type="SERVO_OUTPUT_RAW", blocking=True, timeout=0.2)
        assert m is None or m.servo1_raw == PILOT_STEER_US
    assert (tmp_path / "run.json").exists()


# --- stop ---------------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_nothing_is_steered_after_a_stop(tmp_path: Path) -> None:
    # a stop mid-mission (as the time limit or a signal): the release is the last word
    f = fly(tmp_path, time_limit_s=10.0)
    s = f.summary
    assert s["stopped_because"] == "test time limit"
    assert s["reached"] == [] and s["all_reached"] is False
    assert max(x.time_s for x in f.samples) <= 10.0 + 0.2 + 1e-6  # one GPS period at most
    assert_released_at_end(f)
