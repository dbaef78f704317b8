"""The operator's GCS failsafe on real ArduPilot Rover SITL, with gpsnav steering (issue 20).

The rover's GCS failsafe is on (FS_GCS_ENABLE 1, FS_GCS_TIMEOUT 3 s, FS_ACTION 2 = Hold, a
defaults file at boot); the operator's ground station (system 255, component 190, as Mission
Planner and QGroundControl) heartbeats on SERIAL1 at 1 Hz; ``gpsnav run`` steers on SERIAL0
as component 191 (its default); an observer watches on SERIAL2. Then the ground station
falls silent.

ArduPilot alone would hold within its timeout, but gpsnav's own heartbeats (system 255) keep
its GCS alive: with ``--on-gcs-loss ignore`` the rover drives on in MANUAL. With the default,
gpsnav hears the operator's heartbeat (ArduPilot forwards it from SERIAL1), sees it stop,
sets HOLD, confirms it and releases: within the timeout plus a second.

Run at speedup 1: the failsafe counts the vehicle's seconds and the ground station beats on
the wall clock, as a real one does.
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path
from typing import Any

import pytest
from px4_sitl import AUTO as PX4_AUTO
from px4_sitl import AUTO_LOITER as PX4_AUTO_LOITER
from px4_sitl import ROVER as PX4_ROVER
from px4_sitl import Observer as Px4Observer
from px4_sitl import Px4, needs_px4, px4_mode
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav2
from sitl import MISSION, MODELS_DEFAULTS, Sitl, needs_sitl

FS_TIMEOUT_S = 3.0
"""FS_GCS_TIMEOUT in this test (issue 20's measurement)."""
FS_PARAMS = {"FS_GCS_ENABLE": 1, "FS_GCS_TIMEOUT": FS_TIMEOUT_S, "FS_ACTION": 2}
GCS_IDS = (255, mav2.MAV_COMP_ID_MISSIONPLANNER)
"""The operator's ground station: the GCS id ArduPilot takes, Mission Planner's component."""
GPSNAV_FLAGS = (
    "--mission", str(MISSION), "--mode", "MANUAL", "--arm", "--throttle-pwm", "1650",
)  # fmt: skip
"""The README's rover flags; gpsnav is the companion computer's component 191 (not the
GCS's 190) by default."""
IGNORED_WATCH_S = 10.0
"""Wall seconds the rover is watched after the GCS fell silent, with the loss ignored."""


class GroundStation:
    """A ground station on a SITL port: a HEARTBEAT (MAV_TYPE_GCS) every second until
    ``silence()``; reads (and drops) what the vehicle sends so its socket never fills."""

    def __init__(self, port: int) -> None:
        self.conn = mavutil.mavlink_connection(
            f"tcp:127.0.0.1:{port}", source_system=GCS_IDS[0], source_component=GCS_IDS[1],
            retries=0,
        )  # fmt: skip
        self.conn.mav.robust_parsing = True
        self.last_sent_s = 0.0
        self._beating = threading.Event()
        self._beating.set()
        self._closed = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._closed.is_set():
            now = time.monotonic()
            if self._beating.is_set() and now - self.last_sent_s >= 1.0:
                self.conn.mav.heartbeat_send(
                    mav2.MAV_TYPE_GCS, mav2.MAV_AUTOPILOT_INVALID, 0, 0, mav2.MAV_STATE_ACTIVE
                )
                self.last_sent_s = now
            self.conn.recv_match(blocking=True, timeout=0.05)

    def silence(self) -> float:
        """Stop heartbeating; the wall time (monotonic s) of the last heartbeat sent."""
        self._beating.clear()
        return self.last_sent_s

    def close(self) -> None:
        self._closed.set()
        self._thread.join(2)
        self.conn.close()


def mode_of(m: Any) -> str:
    return str(mavutil.mode_mapping_bynumber(m.type).get(m.custom_mode))


@pytest.mark.timeout(240)
@needs_sitl("ardurover")
@pytest.mark.parametrize("on_gcs_loss", ["auto", "ignore"])
def test_the_operator_gcs_falls_silent_while_gpsnav_steers(
    tmp_path: Path, on_gcs_loss: str
) -> None:
    parm = tmp_path / "gcs_failsafe.parm"
    parm.write_text("".join(f"{k} {v}\n" for k, v in FS_PARAMS.items()), encoding="ascii")
    defaults = (*MODELS_DEFAULTS["rover"], str(parm))
    with Sitl("ardurover", "rover", tmp_path, defaults=defaults, speed=1.0) as sitl:
        run = sitl.gpsnav(*GPSNAV_FLAGS, "--on-gcs-loss", on_gcs_loss)
        sitl.wait_serials()
        gcs = GroundStation(sitl.ports["serial1"])
        try:
            obs = sitl.observer(serial=2)
            obs.streams({"RC_CHANNELS": 10.0})
            for name, value in FS_PARAMS.items():
                assert obs.param(name) == value, name
            obs.wait("RC_CHANNELS", lambda m: m.chan3_raw == 1650, 60, what="gpsnav driving")
            if on_gcs_loss == "auto":
                run.log.wait_for("operator's GCS heard: system 255 component 190", 30)
            last_beat_s = gcs.silence()
            if on_gcs_loss == "ignore":
                # gpsnav's heartbeats keep ArduPilot's GCS alive: no failsafe, MANUAL on
                deadline = last_beat_s + IGNORED_WATCH_S
                while time.monotonic() < deadline:
                    hb = obs.heartbeat(lambda m: True, 5, "any")
                    assert mode_of(hb) == "MANUAL", mode_of(hb)
                print(json.dumps({"gcs_loss_ignored": {"watched_s": IGNORED_WATCH_S}}))
                return
            hb = obs.heartbeat(lambda m: mode_of(m) == "HOLD", FS_TIMEOUT_S + 10, "in HOLD")
            seen_s = time.monotonic() - last_beat_s
            summary = run.wait(30)
        finally:
            gcs.close()
        end = summary["on_gcs_loss"]
        heard_s, lost_s = summary["gcs_watched"]["lost_s"]  # gpsnav's clock is monotonic too
        numbers = {
            "gpsnav_declared_lost_after_s": round(lost_s - last_beat_s, 2),
            "gpsnav_hold_confirmed_after_s": round(lost_s + end["time_s"] - last_beat_s, 2),
            "last_heartbeat_latency_s": round(heard_s - last_beat_s, 3),
            "observer_saw_hold_after_s": round(seen_s, 2),
            "on_gcs_loss": end,
            "gcs_watched": summary["gcs_watched"],
            "stopped_because": summary["stopped_because"],
        }
        log = run.log.text()
        print(json.dumps({"gcs_loss": numbers}))
        assert hb.base_mode & mav2.MAV_MODE_FLAG_SAFETY_ARMED
        assert end["mode"] == "HOLD" and end["confirmed"], end
        assert "operator's GCS lost" in summary["stopped_because"]
        assert "watching the operator's GCS heartbeat: lost after 3 s silent" in log
        # the heartbeat showing HOLD comes at 1 Hz: seen within the timeout, a second and
        # the heartbeat's period
        assert lost_s + end["time_s"] - last_beat_s <= FS_TIMEOUT_S + 1.0, numbers
        assert seen_s <= FS_TIMEOUT_S + 1.0 + 1.0, numbers
        obs.wait("RC_CHANNELS", lambda m: m.chan3_raw == 1500 and m.chan1_raw == 1500, 10)


class SilentableObserver(Px4Observer):
    """PX4's observer (its ground station on the GCS link) that can fall silent."""

    beating = True

    def _tick(self) -> None:
        if self.beating:
            super()._tick()


@pytest.mark.timeout(300)
@pytest.mark.sitl
@needs_px4
@pytest.mark.parametrize("on_gcs_loss", ["auto", "hold"])
def test_px4_data_link_loss_while_gpsnav_steers(tmp_path: Path, on_gcs_loss: str) -> None:
    """PX4 SIH rover, NAV_DLL_ACT 1 (Hold) after COM_DL_LOSS_T 3 s: its ground station (the
    observer) falls silent while gpsnav steers by MANUAL_CONTROL. gpsnav heartbeats as an
    onboard controller, which PX4 does not count as its GCS: auto leaves the failsafe to PX4,
    which holds by itself (measured 6.0 s); ``--on-gcs-loss hold`` has gpsnav hold after the
    3 s itself (measured 3.1 s), then release and exit."""
    from gpsnav.guidance.geodesy import destination

    far = destination(15.5, 32.53, 0.0, 500.0)
    csv = tmp_path / "far.csv"
    csv.write_text(f"lat,lon\n{far[0]:.7f},{far[1]:.7f}\n")
    params = {"NAV_DLL_ACT": 1, "COM_DL_LOSS_T": 3}
    with Px4(PX4_ROVER, tmp_path, (15.5, 32.53), params) as px4:
        obs = px4._watch(SilentableObserver(px4.ports["gcs"], px4.sysid))
        run = px4.gpsnav(
            "--mission", str(csv), "--mode", "MANUAL", "--arm", "--throttle-pwm", "2000",
            "--on-gcs-loss", on_gcs_loss,
        )  # fmt: skip
        run.log.wait_for("→ steering", 60)
        if on_gcs_loss == "hold":
            run.log.wait_for("operator's GCS heard", 10)
        silent_s = time.monotonic()
        obs.beating = False
        hold = obs.heartbeat(
            lambda m: px4_mode(m.custom_mode) == (PX4_AUTO, PX4_AUTO_LOITER), 15, "in Hold"
        )
        held_after_s = time.monotonic() - silent_s
        summary = run.wait(15) if on_gcs_loss == "hold" else run.stop()  # hold: it ends itself
        obs.beating = True
        assert summary is not None
        numbers = {
            "on_gcs_loss": on_gcs_loss,
            "hold_seen_after_s": round(held_after_s, 2),
            "gpsnav_end": summary.get("on_gcs_loss"),
            "stopped_because": summary["stopped_because"],
            "texts": obs.statustext()[-4:],
        }
        print(json.dumps({"px4_gcs_loss": numbers}))
        assert hold.base_mode & mav2.MAV_MODE_FLAG_SAFETY_ARMED
        if on_gcs_loss == "auto":
            assert summary.get("on_gcs_loss") is None and "not watched" in run.log.text()
            assert held_after_s <= 3.0 + 5.0, numbers  # PX4: COM_DL_LOSS_T, then its delay
            return
        end = summary["on_gcs_loss"]
        assert (end["mode"], end["confirmed"]) == ("AUTO.LOITER", True), end
        assert held_after_s <= 3.0 + 1.0, numbers
