"""The pilot against gpsnav on real ArduPilot Rover SITL, through SITL's RC input socket.

The pilot's transmitter is SITL's UDP RC input (tests/sitl.py ``Sitl.pilot``); what the
vehicle does is seen by an independent observer on SERIAL1 (RC_CHANNELS: the RC input after
the override, with the vehicle's own time stamp).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from sitl import README_ROVER, Observer, Sitl, driving, needs_sitl, released

SLOT_US = (1165, 1295, 1425, 1555, 1685, 1815)
"""An RC pulse in each of ArduPilot's six mode-switch slots (MODE1 … MODE6)."""
HOLD = 4
"""Rover's HOLD mode number."""
RATE_HZ = 10.0
"""gpsnav's --rate (default): its override refresh and its RC_CHANNELS request (Hz)."""
OBSERVER_RC_HZ = 20.0
PILOT_SPEEDUP = 5.0
"""This test's SITL speedup: a few ms of wall-clock latency stay a few tens of vehicle ms."""


def hold_slot(obs: Observer) -> int:
    """A mode-switch slot (1..6) that selects HOLD, set on MODE5 if none does."""
    for slot in range(1, 7):
        if int(obs.param(f"MODE{slot}")) == HOLD:
            return slot
    obs.set_param("MODE5", HOLD)
    return 5


@pytest.mark.timeout(120)
@needs_sitl("ardurover")
def test_a_takeover_switch_on_the_mode_channel_is_refused(tmp_path: Path) -> None:
    with Sitl("ardurover", "rover", tmp_path) as sitl:
        run = sitl.gpsnav(*README_ROVER, "--switch-channel", "8")
        assert run.proc.wait(60) == 2
        text = run.log.text()
        assert "mode switch (MODE_CH = 8)" in text, text[-2000:]
        assert "give a free channel" in text


@pytest.mark.timeout(200)
@needs_sitl("ardurover")
def test_the_pilots_switch_and_mode_switch_take_over_and_hand_back(tmp_path: Path) -> None:
    with Sitl("ardurover", "rover", tmp_path, speed=PILOT_SPEEDUP) as sitl:
        # ch5 reads 1800 µs from SITL's start: a switch high before it was ever seen low
        run = sitl.gpsnav(*README_ROVER, "--switch-channel", "5")
        obs = sitl.observer()
        obs.streams({"RC_CHANNELS": OBSERVER_RC_HZ})
        slot = hold_slot(obs)
        run.log.wait_for("reads high (1800 µs) and was never seen low", 60)
        obs.heartbeat(lambda m: m.base_mode & 128, 30, "armed")
        seen = obs.mark()
        t0 = obs.wait("RC_CHANNELS", None, 10).time_boot_ms
        obs.wait("RC_CHANNELS", lambda m: m.time_boot_ms > t0 + 2000, 10)  # 2 s of its time
        assert not any(driving(m) for _, m in obs.history("RC_CHANNELS", seen))

        sitl.pilot(5, 1000)  # the pilot hands over
        obs.wait("RC_CHANNELS", driving, 30, what="gpsnav driving")

        since = obs.mark()
        sitl.pilot(5, 1800)  # takeover
        up = obs.wait("RC_CHANNELS", lambda m: m.chan5_raw == 1800, 10, since)
        back = obs.wait("RC_CHANNELS", released, 10, since, what="released")
        # gpsnav sees the switch in its own RC_CHANNELS (at --rate, vehicle time) and releases
        # at once, not at its next refresh: within one period of its RC_CHANNELS and one
        # refresh period, sampled at the observer's rate (vehicle ms; RC_OVERRIDE_TIME is 3000)
        lag_ms = back.time_boot_ms - up.time_boot_ms
        print(json.dumps({"switch_to_release_vehicle_ms": lag_ms}))
        assert lag_ms <= 1000 * (2 / RATE_HZ + 1 / OBSERVER_RC_HZ)
        sitl.pilot(5, 1000)
        obs.wait("RC_CHANNELS", driving, 30, what="gpsnav resumed after the switch")

        sitl.pilot(8, SLOT_US[slot - 1])  # the pilot's mode switch to HOLD
        obs.heartbeat(lambda m: m.custom_mode == HOLD, 10, "in HOLD")
        obs.wait("RC_CHANNELS", released, 10, what="released in HOLD")
        sitl.pilot(8, SLOT_US[5])  # back to slot 6, MANUAL
        obs.heartbeat(lambda m: m.custom_mode == 0, 10, "in MANUAL")
        obs.wait("RC_CHANNELS", driving, 30, what="gpsnav resumed in MANUAL")

        summary = run.stop()
        assert summary is not None
        reasons = [e["reason"] for e in summary["events"]]
        assert any("never seen low" in r for r in reasons)
        assert any("pilot took over" in r for r in reasons)
        assert any("mode HOLD" in r for r in reasons)
        drives = [e for e in summary["events"] if e["to"] in ("holding", "steering")]
        assert len({e["from"] for e in drives} & {"released", "standby"}) == 2, drives
        assert_released_after_stop(obs)


def assert_released_after_stop(obs: Observer) -> None:
    """After gpsnav's SIGTERM exit, the vehicle has the pilot's values."""
    assert released(obs.wait("RC_CHANNELS", None, 10))
