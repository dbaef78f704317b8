"""End to end on the fake vehicle: gpsnav's STATUSTEXT reach a ground station on another link.

The service runs in this process in lock-step with a FakeVehicle thread over real UDP; the
vehicle has a second output (udpin) where an independent pymavlink observer stands for QGC.
The fake vehicle routes a client's broadcasts to its other clients as ArduPilot does, so the
observer sees gpsnav's heartbeat and texts, chunked and at most a few a second.
"""

from __future__ import annotations

import asyncio
import os
from dataclasses import replace
from pathlib import Path
from typing import Any

os.environ["MAVLINK20"] = "1"

import px4_sitl  # noqa: E402
import pytest  # noqa: E402
from helpers import HOME, PILOT_STEER_US, STEER_CH, short_mission  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mav2  # noqa: E402

from fake_vehicle.vehicle import FakeVehicle, FaultSpec, VehicleConfig  # noqa: E402
from gpsnav.config import Config, ConfigError  # noqa: E402
from gpsnav.guidance.mission import Waypoint  # noqa: E402
from gpsnav.link.missions import load_mission  # noqa: E402
from gpsnav.link.statustext import (
    BURST,
    MAX_CHUNKS,
    PREFIX,
    QUEUE_TEXTS,
    RATE_HZ,
    TEXT_BYTES,
)  # noqa: E402
from gpsnav.service.clock import VehicleClock  # noqa: E402
from gpsnav.service.runner import Service  # noqa: E402
from gpsnav.sim import SimPacing  # noqa: E402

GPSNAV_IDS = (255, mav2.MAV_COMP_ID_ONBOARD_COMPUTER)
"""gpsnav's own ids: its heartbeat and overrides (the GCS id the autopilot takes them from)."""
FLOOD = 40
"""DEBUG texts said at once in the flood test: more than the queue holds."""


class Gcs(px4_sitl.Observer):
    """A ground station on UDP (it speaks first: heartbeats), keeping everything it hears."""

    def _wanted(self, msg: Any) -> bool:
        return True


def from_gpsnav(m: Any) -> bool:
    """A message from gpsnav's own ids (its heartbeat)."""
    return bool((m.get_srcSystem(), m.get_srcComponent()) == GPSNAV_IDS)


def gpsnav_says(m: Any, vehicle: int = 1) -> bool:
    """A STATUSTEXT from gpsnav: its component id on the vehicle's system ``vehicle``."""
    return bool(
        m.get_type() == "STATUSTEXT"
        and (m.get_srcSystem(), m.get_srcComponent()) == (vehicle, GPSNAV_IDS[1])
    )


def fly_watched(
    tmp_path: Path,
    flood_at_s: float | None = None,
    faults: tuple[FaultSpec, ...] = (),
    **config: Any,
) -> tuple[dict[str, Any], Gcs]:
    """The short mission, the vehicle disarmed at first (armed once gpsnav stands by), a GCS
    on the vehicle's second link; ``flood_at_s``: FLOOD DEBUG texts said at that time."""
    mission = load_mission(short_mission(tmp_path))
    cfg = replace(Config(), connect="udpin:127.0.0.1:0", **config)
    service = Service(cfg, mission, pacing=SimPacing(VehicleClock(idle_speedup=50.0)),
                      start=Waypoint(*HOME), progress=None)  # fmt: skip
    holder: dict[str, Any] = {}

    def progress(s: Service, now_s: float) -> None:
        fake: FakeVehicle = holder["vehicle"]
        if s.nav.state == "standby" and not fake.armed:
            fake.arm()
        if flood_at_s is not None and now_s >= flood_at_s and "flooded" not in holder:
            holder["flooded"] = True
            assert s.texts is not None
            for i in range(FLOOD):
                s.texts.say(mav2.MAV_SEVERITY_DEBUG, f"flood {i}")
        if now_s > 200.0:
            s.stop("test time limit")

    service.progress = progress

    async def start_vehicle() -> None:
        assert service.link is not None and service.link.local_address is not None
        fake = FakeVehicle(
            VehicleConfig(
                outs=(f"udpout:127.0.0.1:{service.link.local_address[1]}", "udpin:127.0.0.1:0"),
                home_lat_deg=HOME[0], home_lon_deg=HOME[1], seed=2, lockstep=True,
                armed=False, faults=faults, lockstep_timeout_s=0.3,
            )
        )  # fmt: skip
        holder["vehicle"] = fake
        fake.set_rc(STEER_CH, PILOT_STEER_US)
        port = int(fake.mavlink_addresses[1].rsplit(":", 1)[1])
        # its first heartbeat waits in the vehicle's socket: a peer from the vehicle's first read
        holder["gcs"] = Gcs(port, target_system=1)
        fake.start()

    try:
        try:
            summary = asyncio.run(asyncio.wait_for(service.run(start_vehicle), 60))
            last = "mission complete"
        except ConfigError as e:
            summary, last = {"refused": str(e)}, "refused"
        gcs = holder["gcs"]
        gcs.wait("STATUSTEXT", lambda m: gpsnav_says(m) and last in m.text, 10,
                 since=0, what="gpsnav's last word")  # fmt: skip
    finally:
        if "vehicle" in holder:
            holder["vehicle"].stop()
        if "gcs" in holder:
            holder["gcs"].close()
    return summary, gcs


def gpsnav_texts(gcs: Gcs) -> list[tuple[float, Any]]:
    return [(t, m) for t, m in gcs.history("STATUSTEXT") if gpsnav_says(m)]


def joined(seen: list[tuple[float, Any]]) -> list[str]:
    """The texts as a ground station shows them: chunks with one id joined in order."""
    out: list[str] = []
    parts: dict[int, list[Any]] = {}
    for _, m in seen:
        if m.id == 0:
            out.append(m.text)
            continue
        chunk = parts.setdefault(m.id, [])
        assert m.chunk_seq == len(chunk), "chunks in order"
        chunk.append(m)
        if len(m.text) < TEXT_BYTES:
            out.append("".join(c.text for c in chunk))
    return out


@pytest.mark.timeout(90)
def test_the_ground_station_sees_every_change_and_waypoint(tmp_path: Path) -> None:
    summary, gcs = fly_watched(tmp_path)
    assert summary["all_reached"], summary
    hb = gcs.wait("HEARTBEAT", from_gpsnav, 1, since=0, what="gpsnav's, forwarded")
    assert hb.type == mav2.MAV_TYPE_ONBOARD_CONTROLLER
    seen = gpsnav_texts(gcs)
    texts = joined(seen)
    assert texts[0] == f"{PREFIX}waiting for the first valid fix"
    standby = f"{PREFIX}standby: vehicle disarmed (arm it, or give --arm)"
    assert standby in texts  # 57 bytes: two chunks, joined again
    assert any(m.id != 0 for _, m in seen)
    reached = [
        f"{PREFIX}waypoint #{i + 1} reached ({r['how']})" for i, r in enumerate(summary["reached"])
    ]
    assert [t for t in texts if "reached" in t] == reached
    assert f"{PREFIX}steering to #1" in texts
    # the end mode (--on-complete auto: the rover's HOLD) is set before the release
    assert texts[-2:] == [f"{PREFIX}mission complete", f"{PREFIX}HOLD set, servo released"]
    assert summary["statustext_counts"]["dropped"] == 0


@pytest.mark.timeout(90)
def test_a_flood_is_rate_limited_and_keeps_the_important_texts(tmp_path: Path) -> None:
    summary, gcs = fly_watched(tmp_path, flood_at_s=10.0)
    seen = gpsnav_texts(gcs)
    texts = joined(seen)
    counts = summary["statustext_counts"]
    floods = [t for t in texts if "flood" in t]
    assert counts["dropped"] >= FLOOD - QUEUE_TEXTS, counts
    assert len(floods) == FLOOD - counts["dropped"], (counts, floods)
    # every waypoint and the end still told: DEBUG went first when the queue was full
    assert len([t for t in texts if "reached" in t]) == len(summary["reached"])
    # the end mode (--on-complete auto: the rover's HOLD) is set before the release
    assert texts[-2:] == [f"{PREFIX}mission complete", f"{PREFIX}HOLD set, servo released"]
    # the rate: in any second, at most the burst plus RATE_HZ (the last word aside: the
    # close sends what is left at once)
    times = [t for t, _ in seen[:-QUEUE_TEXTS]]
    for i, t0 in enumerate(times):
        in_window = sum(1 for t in times[i:] if t - t0 < 1.0)
        assert in_window <= BURST + RATE_HZ + 1, (i, in_window)
    print({"counts": counts, "floods_seen": len(floods), "wall_s": round(times[-1] - times[0], 2)})


@pytest.mark.timeout(90)
def test_link_loss_is_told_when_the_link_is_back(tmp_path: Path) -> None:
    """The vehicle falls silent for 6 s (a radio outage: what gpsnav sends meanwhile is lost
    too); the ground station learns of the loss, and how long, once the link is back."""
    summary, gcs = fly_watched(tmp_path, faults=(FaultSpec("silence", 20.0, 6.0),))
    assert summary["all_reached"], summary
    texts = joined(gpsnav_texts(gcs))
    lost = [i for i, t in enumerate(texts) if t.startswith(f"{PREFIX}link lost:")]
    assert len(lost) == 1, texts
    assert "no heartbeat for 3 s, back " in texts[lost[0]]
    # then the navigator's own state, then steering again, all after the loss
    assert any("steering to" in t for t in texts[lost[0] + 1 :]), texts
    print({"after the loss": texts[lost[0] :]})


@pytest.mark.timeout(90)
def test_a_refusal_is_told_before_gpsnav_exits(tmp_path: Path) -> None:
    """The takeover switch on the vehicle's mode channel: gpsnav refuses to start (exit 2)
    and the ground station reads why, cut to MAX_CHUNKS chunks."""
    summary, gcs = fly_watched(tmp_path, switch_channel=8)
    assert "is the vehicle's mode switch" in summary["refused"]
    seen = gpsnav_texts(gcs)
    (text,) = [t for t in joined(seen) if "refused" in t]
    assert text.startswith(f"{PREFIX}refused: --switch-channel 8 is the vehicle's mode switch")
    assert text.endswith("...") and len(text) == MAX_CHUNKS * TEXT_BYTES - 1
    assert all(m.severity == mav2.MAV_SEVERITY_ERROR for _, m in seen if m.id != 0)
