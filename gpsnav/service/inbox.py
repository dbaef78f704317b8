"""The vehicle's messages in: a router (message id → handler), as fake_vehicle's.

Each message is first judged (the vehicle's, adopted at its first heartbeat; not our own
texts routed back), then its time taken (the service's clock follows the vehicle's; on the
wall clock the vehicle's clock rate is measured, and the refresh follows it: a SITL at
--speedup), then it goes to its handler, whose command the service sends. Heartbeats carry
the vehicle's modes; GPS_RAW_INT the fixes; RC_CHANNELS the takeover switch;
GLOBAL_POSITION_INT the track record, the speed hold's speed and the law's position between
fixes; VFR_HUD the airspeed the wind is fitted with, while SYS_STATUS says an airspeed
sensor is present and healthy (without one ArduPlane reports its own estimate there, Rover
the GPS ground speed: neither is a measurement); every other message runs the navigator's timers.
Nothing is handled once the run is stopping: the release is the last word.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

from gpsnav.link.gps import (
    fix_from_gps_raw_int,
    ground_speed_from_global_position_int,
    pose_from_global_position_int,
)
from gpsnav.link.heartbeat import is_vehicle_heartbeat
from gpsnav.link.mavlink import mavlink2
from gpsnav.service.clock import MonotonicClock
from gpsnav.service.host import Host
from gpsnav.service.navigator import Values
from gpsnav.service.summary import active_leg
from gpsnav.service.vehicle_setup import ClockRatio, refresh_period_for

log = logging.getLogger("gpsnav.service")

Handler = Callable[[Any, float, float], Values | None]
"""A message's handler: (message, service now s, arrival perf_counter s) → command."""


class Inbox:
    """The vehicle's messages to ``service``, routed by id (module doc). State: the timer
    tick period (s, wall) and the refresh period (s, on the vehicle's clock rate once known)."""

    def __init__(self, service: Host, tick_period_s: float | None) -> None:
        self.service = service
        config = service.config
        self._tick_period_given_s = tick_period_s
        self.tick_period_s = tick_period_s or min(0.05, config.refresh_period_s / 2)
        """Seconds between the navigator's timer ticks."""
        self.refresh_period_s: float | None = None
        """The override refresh (s) on the vehicle's clock rate, once it is measured."""
        # on the wall clock, the refresh follows the vehicle's clock rate (SITL --speedup)
        wall = isinstance(service.clock, MonotonicClock)
        self.clock_ratio = ClockRatio() if wall else None
        M = mavlink2
        self._routes: dict[int, Handler] = {
            M.MAVLINK_MSG_ID_HEARTBEAT: self._on_heartbeat,
            M.MAVLINK_MSG_ID_STATUSTEXT: self._on_statustext,
            M.MAVLINK_MSG_ID_MISSION_CURRENT: self._on_mission_current,
            M.MAVLINK_MSG_ID_GPS_RAW_INT: self._on_gps_raw_int,
            M.MAVLINK_MSG_ID_RC_CHANNELS: self._on_rc_channels,
            M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self._on_position,
            M.MAVLINK_MSG_ID_SYS_STATUS: self._on_sys_status,
            M.MAVLINK_MSG_ID_VFR_HUD: self._on_vfr_hud,
        }
        self.air_sensor = False
        """SYS_STATUS last said an airspeed sensor (differential pressure) is present and
        healthy: VFR_HUD.airspeed is a measurement."""

    def on_message(self, msg: Any, arrival_s: float) -> None:
        """One message from the link, read at ``arrival_s`` (perf_counter s)."""
        s = self.service
        if s.phase == "stopping":
            return  # stopping: nothing more is steered, the release is the last word
        msg_id = msg.get_msgId()
        if msg_id == mavlink2.MAVLINK_MSG_ID_HEARTBEAT:  # all the end mode and GCS watch read
            s.safe_end.on_message(msg, s.clock.now())
        if not self._from_vehicle(msg):
            return
        now = self._observe_clock(msg, arrival_s)
        if s.navigating:
            s.nav.heard(now)  # any message proves the link, as MAVProxy judges it
        s.send(self._routes.get(msg_id, self._on_other)(msg, now, arrival_s))

    def _from_vehicle(self, msg: Any) -> bool:
        """``msg`` is the vehicle's (adopted at its first heartbeat, so that its first fix
        is answered too), not our own texts routed back."""
        s = self.service
        if s.target is None:
            if not is_vehicle_heartbeat(msg):
                return False
            s.target = (msg.get_srcSystem(), msg.get_srcComponent())
        if msg.get_srcSystem() != s.target[0]:
            return False
        # our own texts (sent as the vehicle's component), routed back, are not news
        return not msg.get_srcComponent() == s.config.source_component != s.target[1]

    def _on_heartbeat(self, msg: Any, now: float, arrival_s: float) -> Values | None:
        s = self.service
        assert s.target is not None
        if msg.get_srcComponent() != s.target[1]:
            return None
        s.vehicle_modes = (msg.base_mode, msg.custom_mode)
        if not s.navigating:
            return None
        s.send(s.nav.on_heartbeat(now))
        return s.nav.standby(s.steer_block(), now)

    def _on_statustext(self, msg: Any, now: float, arrival_s: float) -> Values | None:
        log.info("vehicle says: %s", msg.text)
        return None

    def _on_mission_current(self, msg: Any, now: float, arrival_s: float) -> Values | None:
        vm = self.service.vehicle_mission
        if vm is not None:
            vm.observe(msg, now)
        return self._on_other(msg, now, arrival_s)

    def _on_gps_raw_int(self, msg: Any, now: float, arrival_s: float) -> Values | None:
        if self.service.external_gps:
            return self._on_other(msg, now, arrival_s)
        self.service.on_fix(fix_from_gps_raw_int(msg), now, arrival_s)
        return None

    def _on_rc_channels(self, msg: Any, now: float, arrival_s: float) -> Values | None:
        s = self.service
        channel = s.config.switch_channel
        if not s.navigating or channel is None:
            return self._on_other(msg, now, arrival_s)
        return s.nav.on_rc_channels(getattr(msg, f"chan{channel}_raw"), now)

    def _on_position(self, msg: Any, now: float, arrival_s: float) -> Values | None:
        s = self.service
        if s.navigating and not s.nav.done:  # the mission's path: not the end mode's drift after it
            s.record.position(now, msg.lat * 1e-7, msg.lon * 1e-7, active_leg(s.nav))
        if s.navigating and s.nav.speed_source.use_velocity:  # the speed hold runs on it
            speed_mps = ground_speed_from_global_position_int(msg)
            return s.nav.on_velocity(speed_mps, msg.time_boot_ms * 1e-3, now)
        if s.navigating:  # the law may act between fixes (a corner's roll-in: track_turn)
            return s.nav.on_position(pose_from_global_position_int(msg), now)
        return self._on_other(msg, now, arrival_s)

    def _on_sys_status(self, msg: Any, now: float, arrival_s: float) -> Values | None:
        bit = mavlink2.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE
        present = msg.onboard_control_sensors_present & msg.onboard_control_sensors_health
        self.air_sensor = bool(present & bit)
        return self._on_other(msg, now, arrival_s)

    def _on_vfr_hud(self, msg: Any, now: float, arrival_s: float) -> Values | None:
        s = self.service
        if s.navigating and self.air_sensor:
            return s.nav.on_air_speed(msg.airspeed, now)
        return self._on_other(msg, now, arrival_s)

    def _on_other(self, msg: Any, now: float, arrival_s: float) -> Values | None:
        """Any other message from the vehicle: the navigator's timers."""
        s = self.service
        return s.nav.tick(now) if s.navigating else None

    def _observe_clock(self, msg: Any, arrival_s: float) -> float:
        """Take the vehicle's time from ``msg`` and run the timer ticks its clock jumped
        over; the service's now (s). Measures the vehicle's clock rate on the wall clock."""
        s = self.service
        boot_ms = getattr(msg, "time_boot_ms", None)
        if self.clock_ratio is not None and boot_ms is not None:
            ratio = self.clock_ratio.observe(boot_ms * 1e-3, arrival_s)
            if ratio is not None:
                self._on_clock_ratio(ratio)
        before_s = s.clock.now()
        s.clock.observe(msg)
        now = s.clock.now()
        for t_s in s.pacing.skipped_ticks(before_s, now, self.tick_period_s):
            if s.mission_known:
                s.send(s.nav.tick(t_s))
        return now

    def _on_clock_ratio(self, ratio: float) -> None:
        """The vehicle's clock runs ``ratio`` × wall time: refresh often enough in its time."""
        s = self.service
        period_s = self.refresh_period_s = refresh_period_for(s.config.rate_hz, ratio)
        if s.mission_known:  # (else the navigator takes it when it is made)
            s.nav.refresh_period_s = period_s
        self.tick_period_s = self._tick_period_given_s or min(0.05, period_s / 2)
        log.info(
            "vehicle clock runs %.2f× wall time (time_boot_ms): override refresh %.0f Hz "
            "wall = %.1f Hz of vehicle time",
            ratio, 1.0 / period_s, 1.0 / (period_s * ratio),
        )  # fmt: skip
