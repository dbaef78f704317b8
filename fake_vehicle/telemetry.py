"""What the fake vehicle sends on its own: the periodic streams, the GPS fix (GPS_RAW_INT and
NMEA) and the one-shot messages a client can request (AUTOPILOT_VERSION, HOME_POSITION).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from datetime import timedelta
from typing import TYPE_CHECKING, Any

from pymavlink.dialects.v20 import ardupilotmega as mav2

from fake_vehicle.links import has_reader
from fake_vehicle.model import GpsFix
from fake_vehicle.nmea_out import gga_sentence, rmc_sentence
from fake_vehicle.rc import NUM_RC, NUM_SERVO, UINT16_MAX
from gpsnav.guidance.geodesy import destination

if TYPE_CHECKING:
    from datetime import datetime

    from fake_vehicle.config import VehicleConfig
    from fake_vehicle.faults import Faults
    from fake_vehicle.links import Endpoint
    from fake_vehicle.model import VehicleModel
    from fake_vehicle.rc import RcMixer
    from fake_vehicle.scheduling import SimClock, Streams
    from fake_vehicle.status import VehicleStatus
    from fake_vehicle.wire import MavlinkWire

FLIGHT_SW_VERSION = (4 << 24) | (5 << 16) | (0 << 8) | 255
"""AUTOPILOT_VERSION flight_sw_version: 4.5.0, FIRMWARE_VERSION_TYPE_OFFICIAL."""

CAPABILITIES = (
    mav2.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mav2.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | mav2.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mav2.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mav2.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
)
"""What AUTOPILOT_VERSION advertises (param values as C casts, like ArduPilot)."""

_SENSORS = (
    mav2.MAV_SYS_STATUS_SENSOR_GPS
    | mav2.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
    | mav2.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
)


class Telemetry:
    """The senders; each reads the vehicle's state now (``status``, ``rc``, ``clock``) and
    sends through its wire."""

    def __init__(
        self,
        *,
        config: VehicleConfig,
        wire: MavlinkWire,
        clock: SimClock,
        streams: Streams,
        status: VehicleStatus,
        model: VehicleModel,
        rc: RcMixer,
        faults: Faults,
        nmea_outputs: list[Endpoint],
        utc0: datetime,
        counters: dict[str, int],
    ) -> None:
        self._config = config
        self._send = wire.send
        self._flush = wire.flush
        self._clock = clock
        self._streams = streams
        self._status = status
        self._model = model
        self._mav_type = model.profile.mav_type
        self._level = model.profile.throttle_driven
        """Ground vehicles stay level; the plane banks in a turn (ATTITUDE roll)."""
        self._rc = rc
        self._faults = faults
        self._nmea_outputs = nmea_outputs
        """The NMEA outputs, a list the vehicle fills and empties in place."""
        self._utc0 = utc0
        """UTC at simulation time 0."""
        self._counters = counters
        self.senders: dict[str, Callable[[], None]] = {
            "HEARTBEAT": self.send_heartbeat,
            "GLOBAL_POSITION_INT": self._send_global_position_int,
            "ATTITUDE": self._send_attitude,
            "VFR_HUD": self._send_vfr_hud,
            "SYS_STATUS": self._send_sys_status,
            "SYSTEM_TIME": self._send_system_time,
            "RC_CHANNELS": self._send_rc_channels,
            "SERVO_OUTPUT_RAW": self._send_servo_output_raw,
        }
        """The periodic streams by message name (their rates: config.DEFAULT_RATES_HZ)."""

    def send_heartbeat(self) -> None:
        """HEARTBEAT: type, ArduPilot, arming and the custom mode."""
        armed, custom_mode = self._status.armed, self._status.custom_mode
        base = mav2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav2.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        if armed:
            base |= mav2.MAV_MODE_FLAG_SAFETY_ARMED
        status = mav2.MAV_STATE_ACTIVE if armed else mav2.MAV_STATE_STANDBY
        self._send(
            mav2.MAVLink_heartbeat_message(
                self._mav_type, mav2.MAV_AUTOPILOT_ARDUPILOTMEGA, base, custom_mode, status, 3
            )
        )

    def send_gps_fix(self) -> bool:
        """Draw the receiver's fix and send it (GPS_RAW_INT, NMEA); True = due to be answered."""
        faults = self._faults
        fix = self._status.last_fix = self._model.gps_fix()  # drawn even in a dropout: same noise
        if "gps-dropout" in faults:
            return False
        no_fix = "fix-loss" in faults
        lat, lon = fix.lat_deg, fix.lon_deg
        glitch = faults.active.get("glitch")
        if glitch is not None:
            lat, lon = destination(lat, lon, 0.0, glitch[1])
        sent = False
        if self._streams.gps_raw_enabled:
            sent = self._send(self.gps_raw_int_msg(fix, lat, lon, no_fix))
        nmea_outputs = self._nmea_outputs
        if nmea_outputs:
            utc = self._utc0 + timedelta(seconds=fix.position_time_s)
            if no_fix:
                text = rmc_sentence(utc, None, None) + gga_sentence(utc, None, None)
            else:
                text = rmc_sentence(utc, lat, lon, fix.speed_mps, fix.course_deg) + gga_sentence(
                    utc, lat, lon, fix.alt_m, fix.satellites, fix.hdop
                )
            data = text.encode("ascii")
            # the tick's MAVLink datagram first: a client reading both channels then has the
            # vehicle's time of this tick when the sentences arrive, in every run
            self._flush()
            for ep in nmea_outputs:
                ep.broadcast(data)
            # on a pty nobody holds open the sentences are lost: no client can answer them
            sent = sent or any(has_reader(ep) for ep in nmea_outputs)
        if sent:
            self._counters["fixes_sent"] += 1
        return sent and not no_fix

    def gps_raw_int_msg(self, fix: GpsFix, lat: float, lon: float, no_fix: bool) -> Any:
        """GPS_RAW_INT of ``fix`` at ``lat``/``lon`` (deg); ``no_fix``: the fix-loss form."""
        time_usec = self._clock.boot_us()
        if no_fix:
            return mav2.MAVLink_gps_raw_int_message(
                time_usec, mav2.GPS_FIX_TYPE_NO_FIX, 0, 0, 0, UINT16_MAX, UINT16_MAX,
                UINT16_MAX, UINT16_MAX, min(fix.satellites, 3),
            )  # fmt: skip
        g = self._config.gps
        course_sigma_deg = g.course_noise_deg_at_1mps / max(fix.speed_mps, 1e-3)
        return mav2.MAVLink_gps_raw_int_message(
            time_usec,
            fix.fix_type,
            round(lat * 1e7),
            round(lon * 1e7),
            round(fix.alt_m * 1000.0),
            min(round(fix.hdop * 100.0), UINT16_MAX - 1),  # eph: HDOP × 100 (MAVLink)
            UINT16_MAX,  # epv: VDOP unknown
            min(round(fix.speed_mps * 100.0), UINT16_MAX - 1),  # cm/s
            UINT16_MAX if fix.course_deg is None else round(fix.course_deg * 100.0) % 36000,
            fix.satellites,
            0,
            round(fix.eph_m * 1000.0),  # h_acc mm
            round(g.alt_noise_m * 1000.0),  # v_acc mm
            round(math.radians(g.course_noise_deg_at_1mps) * 1000.0),  # vel_acc mm/s
            0 if fix.course_deg is None else min(round(course_sigma_deg * 1e5), 2**32 - 1),
        )

    def _send_global_position_int(self) -> None:
        s = self._status.state
        c = math.radians(s.course_deg)
        self._send(
            mav2.MAVLink_global_position_int_message(
                self._clock.boot_ms(),
                round(s.lat_deg * 1e7),
                round(s.lon_deg * 1e7),
                round(s.alt_m * 1000.0),
                round((s.alt_m - self._config.home_alt_m) * 1000.0),
                round(s.ground_speed_mps * math.cos(c) * 100.0),
                round(s.ground_speed_mps * math.sin(c) * 100.0),
                0,
                round(s.heading_deg * 100.0) % 36000,
            )
        )

    def _send_attitude(self) -> None:
        s = self._status.state
        yaw_rate = math.radians(s.yaw_rate_dps)
        # coordinated turn bank φ = atan(v ω / g) for the plane; ground vehicles stay level
        roll = 0.0 if self._level else math.atan(s.speed_mps * yaw_rate / 9.80665)
        if s.bank_deg is not None:  # on the roll stick: the bank the roll response reached
            roll = math.radians(s.bank_deg)
        yaw = math.radians(s.heading_deg if s.heading_deg <= 180.0 else s.heading_deg - 360.0)
        self._send(
            mav2.MAVLink_attitude_message(self._clock.boot_ms(), roll, 0.0, yaw, 0.0, 0.0, yaw_rate)
        )

    def _send_vfr_hud(self) -> None:
        s, rc = self._status.state, self._rc
        throttle = self._model.throttle_fraction(rc.output_us(rc.throttle_ch))
        self._send(
            mav2.MAVLink_vfr_hud_message(
                abs(s.speed_mps),
                s.ground_speed_mps,
                round(s.heading_deg) % 360,
                max(0, min(100, round(throttle * 100.0))),
                s.alt_m,
                0.0,
            )
        )

    def _send_sys_status(self) -> None:
        sensors = _SENSORS
        if self._mav_type == mav2.MAV_TYPE_FIXED_WING:  # an airspeed sensor, as SITL's plane
            sensors |= mav2.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE
        health = sensors
        faults = self._faults
        if "gps-dropout" in faults or "fix-loss" in faults:
            health &= ~mav2.MAV_SYS_STATUS_SENSOR_GPS
        self._send(
            mav2.MAVLink_sys_status_message(
                sensors, sensors, health, 100, 12600, 100, 100, 0, 0, 0, 0, 0, 0
            )
        )

    def _send_system_time(self) -> None:
        clock = self._clock
        unix_us = round((self._utc0.timestamp() + clock.t) * 1e6)
        self._send(mav2.MAVLink_system_time_message(unix_us, clock.boot_ms()))

    def _send_rc_channels(self) -> None:
        pilot = self._rc.pilot_us[:NUM_SERVO] + [UINT16_MAX] * (NUM_RC - NUM_SERVO)
        self._send(mav2.MAVLink_rc_channels_message(self._clock.boot_ms(), NUM_SERVO, *pilot, 255))

    def _send_servo_output_raw(self) -> None:
        output_us = self._rc.output_us
        outputs = [output_us(ch) for ch in range(1, NUM_SERVO + 1)]
        time_usec = self._clock.boot_us() & 0xFFFFFFFF
        self._send(mav2.MAVLink_servo_output_raw_message(time_usec, 0, *outputs))

    def send_autopilot_version(self) -> None:
        """AUTOPILOT_VERSION: 4.5.0 official, CAPABILITIES, a uid from the system id."""
        self._send(
            mav2.MAVLink_autopilot_version_message(
                CAPABILITIES, FLIGHT_SW_VERSION, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0,
                0x4641_4B45_0000_0000 | self._config.sysid,
            )
        )  # fmt: skip

    def send_home_position(self) -> None:
        """HOME_POSITION: the configured start."""
        cfg = self._config
        self._send(
            mav2.MAVLink_home_position_message(
                round(cfg.home_lat_deg * 1e7), round(cfg.home_lon_deg * 1e7),
                round(cfg.home_alt_m * 1000.0), 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0],
                0.0, 0.0, 0.0, self._clock.boot_us(),
            )
        )  # fmt: skip
