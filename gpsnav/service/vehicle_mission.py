"""The vehicle's own mission in a run (``mission`` unset or ``"vehicle"``): downloaded after
the first heartbeat, its current item kept in step both ways, a new upload followed.

- Start: at ``start_at`` (an item seq) if given, else at the autopilot's current item
  (MISSION_CURRENT.seq: resume where the pilot left AUTO); an item that is no target (home,
  a DO_ command) starts at the next target after it.
- As the law's active target changes, the autopilot's current item is set to its seq with
  MISSION_SET_CURRENT (the one both ArduPilot and PX4 take outside AUTO:
  gpsnav.link.mission_protocol), sent again while MISSION_CURRENT does not show it.
- MISSION_CURRENT moving to a seq gpsnav did not set is the pilot's choice on the ground
  station: the navigator goes there (logged).
- A new upload (MISSION_CURRENT's ``mission_id`` or ``total`` changes) is downloaded,
  logged and flown from the vehicle's current item; a download that fails keeps the mission
  being flown (logged).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Coroutine
from typing import Any

from gpsnav.config import Config
from gpsnav.guidance.mission import Mission, describe, mission_text
from gpsnav.guidance.track import TURN_RADIUS_PRIOR_M
from gpsnav.link.mavlink import LinkError, MavlinkLink, mavlink2
from gpsnav.link.mission_protocol import (
    download_mission,
    mission_id_of,
    mission_total,
    set_current,
)
from gpsnav.link.missions import MissionError, mission_from_items

log = logging.getLogger("gpsnav.service")

SET_CURRENT_RESEND_S = 1.0
"""Service seconds between MISSION_SET_CURRENTs while MISSION_CURRENT does not show it."""
CURRENT_WAIT_S = 3.0
"""Wall seconds to wait at start for the vehicle's first MISSION_CURRENT (its current item)."""

OnMission = Callable[[Mission, int], None]
"""(new mission, target index to fly first)."""
OnGoTo = Callable[[int, str], None]
"""(target index, why)."""


def home_first(autopilot: int) -> bool:
    """Whether item 0 of the vehicle's mission is home: ArduPilot's is, PX4's is not."""
    return bool(autopilot != mavlink2.MAV_AUTOPILOT_PX4)


def target_at(mission: Mission, seq: int) -> int | None:
    """The index of the first target whose seq on the vehicle is ``seq`` or after it."""
    return next((k for k in range(len(mission.waypoints)) if mission.seq(k) >= seq), None)


_KIND = {mavlink2.MAV_TYPE_FIXED_WING: "plane", mavlink2.MAV_TYPE_SURFACE_BOAT: "boat"}


def log_mission(mission: Mission, mav_type: int) -> None:
    """Log what will be flown, as ``gpsnav mission`` prints it (the turn-circle warnings for
    a vehicle of HEARTBEAT type ``mav_type``, a rover's when not one gpsnav knows)."""
    rover = mavlink2.MAV_TYPE_GROUND_ROVER
    radius_m = TURN_RADIUS_PRIOR_M.get(mav_type, TURN_RADIUS_PRIOR_M[rover])
    report = describe(
        mission, mission.home, radius_m, Config().far_start_m, _KIND.get(mav_type, "rover")
    )
    for line in mission_text(mission.name, report).splitlines():
        log.info("%s", line)


async def download(link: MavlinkLink, target: tuple[int, int], autopilot: int) -> Mission:
    """The vehicle's mission as a Mission (the rules a file gets). MissionError when it is
    empty or holds no target; LinkError (MissionTransferError) when the download fails."""
    items = await download_mission(link, target)
    return mission_from_items(f"vehicle {target[0]}", items, home_first=home_first(autopilot))


async def fetch_vehicle_mission(config: Config) -> Mission:
    """``gpsnav mission vehicle``: connect, wait for the vehicle, download its mission."""
    link = MavlinkLink(
        config.connect, baud=config.baud, source_system=config.source_system,
        source_component=config.source_component,
    )  # fmt: skip
    await link.start()
    try:
        hb = await link.wait_heartbeat(config.heartbeat_timeout_s)
        return await download(link, (hb.system, hb.component), hb.autopilot)
    finally:
        link.close()


class VehicleMission:
    """The vehicle's mission during a run: the current item both ways, new uploads."""

    def __init__(
        self,
        link: MavlinkLink,
        target: tuple[int, int],
        autopilot: int,
        on_mission: OnMission,
        on_go_to: OnGoTo,
        spawn: Callable[[Coroutine[Any, Any, None]], None],
    ) -> None:
        """``on_mission`` flies a new upload, ``on_go_to`` the ground station's current item;
        ``spawn`` runs a download beside steering (cancelled when the run ends)."""
        self._link = link
        self._target = target
        self._autopilot = autopilot
        self._on_mission = on_mission
        self._on_go_to = on_go_to
        self._spawn = spawn
        self._mav_type = link.vehicle.mav_type if link.vehicle else mavlink2.MAV_TYPE_GROUND_ROVER
        self.mission: Mission | None = None
        self.missions = 0
        """Missions downloaded in this run (1 + the new uploads flown)."""
        self._seq: int | None = None  # MISSION_CURRENT.seq last seen
        self._total: int | None = None  # MISSION_CURRENT.total last seen
        self._mission_id: int | None = None  # MISSION_CURRENT.mission_id (PX4) last seen
        self._wanted: int | None = None  # the seq gpsnav set current
        self._ours: set[int] = set()  # seqs gpsnav set that MISSION_CURRENT may still show
        self._sent_s = float("-inf")
        self._reloading = False  # a new upload being downloaded

    async def download(self) -> Mission:
        """Download the vehicle's mission (start-up); logged."""
        mission = await download(self._link, self._target, self._autopilot)
        self.mission = mission
        self.missions += 1
        log_mission(mission, self._mav_type)
        return mission

    async def first_index(self, start_at: int | None) -> tuple[int, str]:
        """The target to fly first and why: ``start_at`` (seq), else the current item."""
        assert self.mission is not None
        if start_at is not None:
            k = target_at(self.mission, start_at)
            if k is None:
                raise MissionError(self.mission.name, f"--start-at {start_at}: no target there")
            return k, f"--start-at {start_at}"
        if self._seq is None:  # asked for (REQUEST_MESSAGE): it may be streamed slowly
            ask = mavlink2.MAVLink_command_long_message(
                *self._target, mavlink2.MAV_CMD_REQUEST_MESSAGE, 0,
                mavlink2.MAVLINK_MSG_ID_MISSION_CURRENT, 0, 0, 0, 0, 0, 0,
            )  # fmt: skip
            msg = await self._link.wait_message(
                "MISSION_CURRENT", lambda m: m.get_srcSystem() == self._target[0],
                CURRENT_WAIT_S, send=ask,
            )  # fmt: skip
            if msg is not None:
                self.observe(msg, 0.0)
        seq = self._seq
        k = target_at(self.mission, seq) if seq is not None else None
        if k is None:
            return 0, "the first target (the vehicle's current item is none)"
        return k, f"the autopilot's current item #{seq}"

    def observe(self, msg: Any, now_s: float) -> None:
        """A MISSION_CURRENT from the vehicle: a new upload, or the pilot's current item."""
        seq, total, mission_id = int(msg.seq), mission_total(msg), mission_id_of(msg)
        changed = self._total is not None and (
            total != self._total or (mission_id is not None and mission_id != self._mission_id)
        )
        self._total, self._mission_id = total, mission_id
        before, self._seq = self._seq, seq
        if self._reloading:
            return
        if changed and self.mission is not None:
            log.info("%.2f s: the vehicle's mission changed (MISSION_CURRENT): downloading", now_s)
            self._reloading = True
            self._spawn(self._download_new())
            return
        wanted = self._wanted
        if seq == wanted:
            self._ours = {seq}  # confirmed: the earlier ones will not be shown again
        if wanted is None or seq == wanted or self.mission is None:
            return
        if before is not None and seq != before and seq not in self._ours:
            self._wanted = seq  # moved, not to one of ours: the ground station chose it
            self._ours = {seq}
            k = target_at(self.mission, seq)
            if k is None:
                log.warning(
                    "%.2f s: the vehicle's current item #%d is no target: ignored", now_s, seq
                )
                return
            self._on_go_to(k, f"the ground station set the current item #{seq}")
        elif now_s - self._sent_s >= SET_CURRENT_RESEND_S:
            self._send(wanted, now_s)

    def on_active(self, index: int | None, now_s: float) -> None:
        """The law's active target after a fix (None: done): make it the vehicle's current."""
        if index is None or self.mission is None or self._reloading:
            return
        seq = self.mission.seq(index)
        if seq != self._wanted:
            self._wanted = seq
            log.info("%.2f s: the autopilot's current item set to #%d", now_s, seq)
            self._send(seq, now_s)

    def _send(self, seq: int, now_s: float) -> None:
        self._sent_s = now_s
        self._ours.add(seq)
        set_current(self._link, self._target, seq)

    async def _download_new(self) -> None:
        try:
            mission = await download(self._link, self._target, self._autopilot)
        except (MissionError, LinkError) as e:
            log.warning("the new mission is not flown (%s): flying the one before", e)
            return
        finally:
            self._reloading = False
        self.mission = mission
        self.missions += 1
        log_mission(mission, self._mav_type)
        seq = self._seq
        k = target_at(mission, seq) if seq is not None else None
        self._wanted = None
        self._ours = set()
        self._on_mission(mission, k or 0)

    def summary(self) -> dict[str, Any]:
        """The ``--json`` fields of the vehicle's mission."""
        return {"mission_source": "vehicle", "missions_downloaded": self.missions}
