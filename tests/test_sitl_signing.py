"""MAVLink 2 signing seen from real ArduPilot Rover SITL.

The test's ground station on channel 0 (TCP 5760, the link ArduPilot treats as the secure
USB one) sets a key with SETUP_SIGNING; from then on ArduPilot ignores unsigned packets on
every other link. gpsnav runs off channel 0, on SERIAL1/SERIAL2.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from sitl import README_ROVER, WATCH, Observer, Sitl, driving, needs_sitl

from gpsnav.link.signing import SIGNING_EPOCH_S

KEY_HEX = "5a" * 32
WRONG_HEX = "a5" * 32


def set_key(obs: Observer, key_hex: str) -> None:
    """SETUP_SIGNING on the observer's link, and wait until the vehicle's packets are signed."""
    stamp = int((time.time() - SIGNING_EPOCH_S) * 100_000)
    obs.conn.mav.setup_signing_send(*obs.target, list(bytes.fromhex(key_hex)), stamp)
    obs.wait("HEARTBEAT", lambda m: m.get_msgbuf()[2] & 1, 10, what="signed")


@pytest.mark.timeout(200)
@needs_sitl("ardurover")
def test_with_the_key_gpsnav_drives_every_waypoint_off_channel_0(tmp_path: Path) -> None:
    with Sitl("ardurover", "rover", tmp_path) as sitl:
        obs = sitl.observer(serial=0)
        obs.streams(WATCH)
        set_key(obs, KEY_HEX)
        run = sitl.gpsnav(*README_ROVER, "--signing-key", KEY_HEX, serial=2)
        summary = run.wait(150)
        assert summary["all_reached"], summary["reached"]
        assert "the vehicle signs" not in run.log.text()


@pytest.mark.timeout(200)
@needs_sitl("ardurover")
def test_without_the_key_or_with_a_wrong_one_gpsnav_says_so(tmp_path: Path) -> None:
    with Sitl("ardurover", "rover", tmp_path) as sitl:
        obs = sitl.observer(serial=0)
        obs.streams(WATCH)
        set_key(obs, KEY_HEX)
        since = obs.mark()
        bare = sitl.gpsnav(*README_ROVER, serial=2, name="unsigned")
        bare.log.wait_for("the vehicle signs its packets", 60)
        bare.log.wait_for("pass --signing-key", 1)
        rows = [m for _, m in obs.history("RC_CHANNELS", since)]
        assert rows and not any(driving(m) for m in rows)  # nothing it sent was taken
        bare.stop()
        wrong = sitl.gpsnav(*README_ROVER, "--signing-key", WRONG_HEX, serial=1, name="wrong")
        wrong.log.wait_for("signed with another key", 60)
        wrong.log.wait_for("--signing-key is not the vehicle's key", 1)
        assert "sig mismatch" not in wrong.log.text()  # pymavlink's per-packet noise is off


def test_the_advice_names_what_to_pass() -> None:
    from gpsnav.link.signing import signing_advice

    assert "pass --signing-key" in (signing_advice({"signed_no_key": 3}, False) or "")
    assert "not the vehicle's key" in (signing_advice({"bad_signature": 3}, True) or "")
    assert signing_advice({"bad_signature": 3, "signed_ok": 9}, True) is None  # ours too
    assert signing_advice({"received": 50}, False) is None  # an unsigned vehicle
