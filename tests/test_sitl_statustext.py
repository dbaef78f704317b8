"""What the ground station sees of gpsnav on the real autopilots: its STATUSTEXT and heartbeat.

gpsnav steers on one autopilot link; an independent observer stands for QGroundControl on
another (ArduPilot Rover: SERIAL0 and SERIAL1, as a companion on TELEM and a telemetry radio;
PX4 SIH: the offboard link and the ground-station link). The autopilot routes gpsnav's
messages to the other link, or does not: measured here. gpsnav's heartbeat goes as the GCS id
255 with component 191 (MAV_COMP_ID_ONBOARD_COMPUTER); its STATUSTEXT as component 191 of the
vehicle's own system, where QGroundControl looks for a vehicle's texts.
"""

from __future__ import annotations

import json
import os
import struct
from pathlib import Path
from typing import Any

os.environ["MAVLINK20"] = "1"

import px4_sitl  # noqa: E402
import pytest  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mav2  # noqa: E402
from sitl import README_ROVER, WATCH, Observer, Sitl, needs_sitl  # noqa: E402

from gpsnav.link.missions import load_mission  # noqa: E402
from gpsnav.link.statustext import PREFIX, TEXT_BYTES  # noqa: E402

GPSNAV_IDS = (255, mav2.MAV_COMP_ID_ONBOARD_COMPUTER)
"""gpsnav's own ids: its heartbeat and overrides (the GCS id the autopilot takes them from)."""


def from_gpsnav(m: Any) -> bool:
    """A message from gpsnav's own ids (its heartbeat)."""
    return bool((m.get_srcSystem(), m.get_srcComponent()) == GPSNAV_IDS)


def gpsnav_says(m: Any, vehicle: int = 1) -> bool:
    """A STATUSTEXT from gpsnav: its component id on the vehicle's system ``vehicle``."""
    return bool(
        m.get_type() == "STATUSTEXT"
        and (m.get_srcSystem(), m.get_srcComponent()) == (vehicle, GPSNAV_IDS[1])
    )


def gpsnav_texts(obs: Observer, vehicle: int = 1) -> list[tuple[float, Any]]:
    """(arrival wall s, STATUSTEXT) of every text the observer saw from gpsnav."""
    return [(t, m) for t, m in obs.history("STATUSTEXT") if gpsnav_says(m, vehicle)]


def expected_texts(summary: dict[str, Any]) -> list[str]:
    """The texts a run's summary says gpsnav must have told: each waypoint reached, how."""
    mission = load_mission(str(README_ROVER[1]))
    return [
        f"{PREFIX}waypoint {mission.label(r['index'])} reached ({r['how']})"
        for r in summary["reached"]
    ]


@pytest.mark.timeout(300)
@needs_sitl("ardurover")
def test_rover_routes_gpsnav_texts_to_the_ground_station_port(tmp_path: Path) -> None:
    """ArduPilot takes the override from the new identity (the mission is flown) and forwards
    gpsnav's heartbeat and every STATUSTEXT from SERIAL0 to SERIAL1."""
    with Sitl("ardurover", "rover", tmp_path) as sitl:
        run = sitl.gpsnav(*README_ROVER)
        obs = sitl.observer()
        obs.streams(WATCH)
        hb = obs.wait("HEARTBEAT", from_gpsnav, 30, since=0, what="from gpsnav (255/191)")
        assert (hb.type, hb.autopilot) == (
            mav2.MAV_TYPE_ONBOARD_CONTROLLER,
            mav2.MAV_AUTOPILOT_INVALID,
        )
        summary = run.wait(240)
        assert summary["all_reached"], summary["reached"]
        obs.wait("STATUSTEXT", lambda m: gpsnav_says(m) and "servo released" in m.text, 10,
                 since=0, what="gpsnav's last word")  # fmt: skip
        seen = gpsnav_texts(obs)
        texts = [m.text for _, m in seen]
        for want in expected_texts(summary):
            assert want in texts, (want, texts)
        assert f"{PREFIX}steering to #1" in texts, texts
        # the end mode (--on-complete auto) is set before the release
        end = [f"{PREFIX}mission complete", f"{PREFIX}{summary['on_complete']['mode']} set, "
               "servo released"]  # fmt: skip
        assert texts[-2:] == end, texts
        # a longer text (standby's reason) arrives in chunks that join up again
        chunked: dict[int, list[Any]] = {}
        for _, m in seen:
            if m.id != 0:
                chunked.setdefault(m.id, []).append(m)
        for parts in chunked.values():
            assert [m.chunk_seq for m in parts] == list(range(len(parts))), parts
            assert len(parts[-1].text) < TEXT_BYTES and parts[0].text.startswith(PREFIX)
        joined = ["".join(m.text for m in parts) for parts in chunked.values()]
        counts = summary["statustext_counts"]
        assert counts["dropped"] == 0 and counts["failed"] == 0, counts
        assert counts["sent"] == len(seen), (counts, texts)
        print(json.dumps({"rover_texts": texts, "joined": joined, "counts": counts}))
        panel = [
            f"{m.get_srcSystem()}/{m.get_srcComponent()} sev {m.severity}: {m.text}"
            for _, m in obs.history("STATUSTEXT")
        ]
        print("what SERIAL1 heard:\n" + "\n".join(panel))


class _SeesAll(px4_sitl.Observer):
    """PX4's observer keeping gpsnav's messages too, not only the vehicle's."""

    def _wanted(self, msg: Any) -> bool:
        return bool(msg.get_srcSystem() in (self.target[0], GPSNAV_IDS[0]))


@pytest.mark.timeout(300)
@pytest.mark.sitl
@px4_sitl.needs_px4
def test_px4_forwards_gpsnav_texts_to_the_ground_station_link(tmp_path: Path) -> None:
    """PX4 SITL starts its offboard link and its GCS link with forwarding on (``mavlink start
    … -f``, px4-rc.mavlink; ``MAV_x_FORWARD`` on a flight controller's TELEM ports): gpsnav's
    STATUSTEXT reach the ground station, and so does its heartbeat (MAV_HB_FORW_EN 1, the
    default), as MAV_TYPE_ONBOARD_CONTROLLER."""
    csv = tmp_path / "mission.csv"
    from gpsnav.guidance.geodesy import destination

    home = (15.5, 32.53)
    a = destination(*home, 0.0, 30.0)
    b = destination(*a, 90.0, 30.0)
    csv.write_text(f"lat,lon\n{a[0]:.7f},{a[1]:.7f}\n{b[0]:.7f},{b[1]:.7f}\n")
    with px4_sitl.Px4(px4_sitl.ROVER, tmp_path, home) as px4:
        obs = px4._watch(_SeesAll(px4.ports["gcs"], px4.sysid))
        run = px4.gpsnav(
            "--mission", str(csv), "--mode", "MANUAL", "--arm",
            "--throttle-pwm", "2000", "--turn-throttle-pwm", "1800",
        )  # fmt: skip
        summary = run.wait(180)
        assert summary["all_reached"], run.log.text()[-2000:]
        obs.wait("STATUSTEXT", lambda m: gpsnav_says(m, px4.sysid) and "mission complete" in m.text,
                 10, since=0, what="gpsnav's last word on PX4's GCS link")  # fmt: skip
        texts = [m.text for _, m in gpsnav_texts(obs, px4.sysid)]
        assert f"{PREFIX}waypoint #1 reached (area)" in texts or any(
            t.startswith(f"{PREFIX}waypoint #1 reached") for t in texts
        ), texts
        hbs = [m for _, m in obs.history("HEARTBEAT") if from_gpsnav(m)]
        assert hbs and all(m.type == mav2.MAV_TYPE_ONBOARD_CONTROLLER for m in hbs)
        # PX4 sends an INT32 parameter's bytes in PARAM_VALUE's float
        forward_hb = struct.unpack("<i", struct.pack("<f", obs.param("MAV_HB_FORW_EN")))[0]
        assert forward_hb == 1
        print(json.dumps({"px4_texts": texts, "gpsnav_heartbeats_on_gcs_link": len(hbs),
                          "MAV_HB_FORW_EN": forward_hb}))  # fmt: skip
