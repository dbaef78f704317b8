"""How the fake vehicle answers commands: COMMAND_LONG / COMMAND_INT (with COMMAND_ACK),
SET_MODE and REQUEST_DATA_STREAM (the mission protocol: ``missions.py``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from pymavlink.dialects.v20 import ardupilotmega as mav2

from fake_vehicle.faults import FaultSpec, fault_from_command
from fake_vehicle.links import Peer

if TYPE_CHECKING:
    from collections.abc import Mapping

    from fake_vehicle.faults import Faults
    from fake_vehicle.missions import MissionStore
    from fake_vehicle.scheduling import SimClock, Streams
    from fake_vehicle.status import VehicleStatus
    from fake_vehicle.telemetry import Telemetry
    from fake_vehicle.wire import MavlinkWire

DATA_STREAM_GROUPS: dict[int, tuple[str, ...]] = {
    mav2.MAV_DATA_STREAM_EXTENDED_STATUS: ("SYS_STATUS",),
    mav2.MAV_DATA_STREAM_RC_CHANNELS: ("RC_CHANNELS", "SERVO_OUTPUT_RAW"),
    mav2.MAV_DATA_STREAM_POSITION: ("GLOBAL_POSITION_INT",),
    mav2.MAV_DATA_STREAM_EXTRA1: ("ATTITUDE",),
    mav2.MAV_DATA_STREAM_EXTRA2: ("VFR_HUD",),
    mav2.MAV_DATA_STREAM_EXTRA3: ("SYSTEM_TIME",),
}
"""Legacy REQUEST_DATA_STREAM groups, as ArduPilot files its messages (0 = all of them)."""


def _msg_name(msg_id: int) -> str:
    return mav2.mavlink_map[msg_id].msgname if msg_id in mav2.mavlink_map else ""


class Commands:
    """The handlers; each checks the target ids, changes the vehicle (arming and the mode in
    ``status``, the streams, the faults, the mission's current item) and answers."""

    def __init__(
        self,
        *,
        wire: MavlinkWire,
        clock: SimClock,
        streams: Streams,
        status: VehicleStatus,
        faults: Faults,
        missions: MissionStore,
        telemetry: Telemetry,
        start_rates_hz: Mapping[str, float],
    ) -> None:
        self._wire = wire
        self._clock = clock
        self._streams = streams
        self._status = status
        self._faults = faults
        self._missions = missions
        self._telemetry = telemetry
        self._start_rates_hz = start_rates_hz
        """Each stream's rate at boot (Hz): SET_MESSAGE_INTERVAL 0 goes back to it."""

    def ack(self, command: int, result: int, msg: Any) -> None:
        """COMMAND_ACK of ``command`` to the sender of ``msg``."""
        self._wire.send(
            mav2.MAVLink_command_ack_message(
                command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
            )
        )

    def on_command(self, msg: Any, peer: Peer) -> None:
        """COMMAND_LONG / COMMAND_INT: acknowledged, then carried out."""
        if not self._wire.for_me(msg):
            return
        status, faults, clock = self._status, self._faults, self._clock
        cmd, p1, p2, p3 = msg.command, msg.param1, msg.param2, msg.param3
        result = mav2.MAV_RESULT_ACCEPTED
        then: Callable[[], None] | None = None
        if cmd == mav2.MAV_CMD_SET_MESSAGE_INTERVAL:
            result = self._command_interval(int(p1), p2)
        elif cmd in (mav2.MAV_CMD_REQUEST_MESSAGE, mav2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES):
            msg_id = int(p1) if cmd == mav2.MAV_CMD_REQUEST_MESSAGE else 148
            then = self._one_shot(msg_id)
            if then is None:
                result = mav2.MAV_RESULT_DENIED
        elif cmd == mav2.MAV_CMD_DO_SET_MISSION_CURRENT:  # ArduPilot: in any mode
            if not self._missions.set_current(round(p1)):
                result = mav2.MAV_RESULT_DENIED
        elif cmd == mav2.MAV_CMD_COMPONENT_ARM_DISARM:
            status.armed = p1 >= 0.5
        elif cmd == mav2.MAV_CMD_DO_SET_MODE:
            if int(p1) & mav2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and int(p2) in status.modes:
                status.custom_mode = int(p2)
            else:
                result = mav2.MAV_RESULT_DENIED
        elif cmd == mav2.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN and round(p1) == 1:
            then = lambda: faults.start(FaultSpec("reboot", None, 0.0), clock.t)  # noqa: E731
        elif cmd == mav2.MAV_CMD_USER_1:
            spec = fault_from_command(p1, p2, p3)
            if spec is None:
                result = mav2.MAV_RESULT_DENIED
            else:
                then = lambda s=spec: faults.start(s, clock.t)  # noqa: E731
        else:
            result = mav2.MAV_RESULT_UNSUPPORTED
        self.ack(cmd, result, msg)
        if then is not None:
            then()

    def _command_interval(self, msg_id: int, interval_us: float) -> int:
        streams = self._streams
        name = _msg_name(msg_id)
        if name == "GPS_RAW_INT":  # its rate is the receiver's: only on / off
            streams.gps_raw_enabled = interval_us != -1
            return int(mav2.MAV_RESULT_ACCEPTED)
        stream = streams.named(name)
        if stream is None:
            return int(mav2.MAV_RESULT_DENIED)
        if interval_us == 0:
            rate = self._start_rates_hz[name]
            interval_s = 1.0 / rate if rate > 0.0 else math.inf
        else:
            interval_s = math.inf if interval_us < 0 else interval_us * 1e-6
        streams.set_interval(stream, max(interval_s, self._clock.dt_s))
        return int(mav2.MAV_RESULT_ACCEPTED)

    def _one_shot(self, msg_id: int) -> Callable[[], None] | None:
        """The sender for REQUEST_MESSAGE of msg_id, or None when the vehicle has no such data."""
        status, telemetry = self._status, self._telemetry
        if msg_id == mav2.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return telemetry.send_autopilot_version
        if msg_id == mav2.MAVLINK_MSG_ID_HOME_POSITION:
            return telemetry.send_home_position
        if msg_id == mav2.MAVLINK_MSG_ID_GPS_RAW_INT:
            fix = status.last_fix
            if fix is None:
                return None

            def send_fix() -> None:
                no_fix = "fix-loss" in self._faults
                self._wire.send(telemetry.gps_raw_int_msg(fix, fix.lat_deg, fix.lon_deg, no_fix))

            return send_fix
        return telemetry.senders.get(_msg_name(msg_id))

    def on_set_mode(self, msg: Any, peer: Peer) -> None:
        """SET_MODE (custom mode), acknowledged as ArduPilot does."""
        status = self._status
        if msg.target_system != self._wire.sysid:
            return
        ok = bool(msg.base_mode & mav2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED) and (
            msg.custom_mode in status.modes
        )
        if ok:
            status.custom_mode = msg.custom_mode
        self.ack(
            mav2.MAVLINK_MSG_ID_SET_MODE,
            mav2.MAV_RESULT_ACCEPTED if ok else mav2.MAV_RESULT_DENIED,
            msg,
        )

    def on_request_data_stream(self, msg: Any, peer: Peer) -> None:
        """REQUEST_DATA_STREAM: a legacy group's streams at the requested rate (0 / stop = off)."""
        if msg.target_system != self._wire.sysid:
            return
        if msg.req_stream_id == mav2.MAV_DATA_STREAM_ALL:
            names = [n for group in DATA_STREAM_GROUPS.values() for n in group]
        else:
            names = list(DATA_STREAM_GROUPS.get(msg.req_stream_id, ()))
        rate = msg.req_message_rate if msg.start_stop else 0
        streams = self._streams
        for stream in streams.all:
            if stream.name in names:
                streams.set_interval(stream, 1.0 / rate if rate > 0 else math.inf)
