"""The fake vehicle's parameter table (ArduPilot's names, types and range checks) and its
PARAM_REQUEST_LIST / PARAM_REQUEST_READ / PARAM_SET handling.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav2

from fake_vehicle.config import VehicleConfig
from fake_vehicle.links import Peer
from fake_vehicle.model import PWM_RANGE_US, THROTTLE_DEAD_ZONE_US, Profile
from fake_vehicle.rc import NUM_PARAM_CHANNELS
from fake_vehicle.wire import MavlinkWire

_PARAM_INT_RANGES = {
    mav2.MAV_PARAM_TYPE_INT8: (-128, 127),
    mav2.MAV_PARAM_TYPE_INT16: (-32768, 32767),
    mav2.MAV_PARAM_TYPE_INT32: (-(2**31), 2**31 - 1),
}
_GCS_NAMES = ("SYSID_MYGCS", "MAV_GCS_SYSID")
"""One value under both names (ArduPilot renamed SYSID_MYGCS)."""


MODE_SWITCH_CHANNEL = 8
"""MODE_CH (Rover) / FLTMODE_CH (Plane): ArduPilot's default mode-switch channel."""
ROVER_MODE_SLOTS = (0, 0, 11, 10, 2, 0)
"""Rover SITL's MODE1…MODE6: MANUAL, MANUAL, RTL, AUTO, 2, MANUAL."""
PLANE_MODE_SLOTS = (10, 11, 12, 5, 2, 0)
"""Plane SITL's FLTMODE1…6: AUTO, RTL, LOITER, FBWA, STABILIZE, MANUAL."""
PILOT_START_US = {5: 1800, 6: 1000, 7: 1000, 8: 1800}
"""ArduPilot SITL's RC input at start, beyond the centred sticks (µs by channel)."""


def mode_slot(pwm_us: int) -> int:
    """ArduPilot's mode-switch slot (1..6) of a pulse (µs)."""
    for slot, upper_us in enumerate((1230, 1360, 1490, 1620, 1749), 1):
        if pwm_us <= upper_us:
            return slot
    return 6


def initial_params(cfg: VehicleConfig, p: Profile) -> dict[str, tuple[float, int]]:
    """Name → (value, MAV_PARAM_TYPE), in index order; ArduPilot's names and types."""
    g = cfg.gps
    i8, i16, f32 = (
        mav2.MAV_PARAM_TYPE_INT8,
        mav2.MAV_PARAM_TYPE_INT16,
        mav2.MAV_PARAM_TYPE_REAL32,
    )
    params: dict[str, tuple[float, int]] = {
        "SYSID_THISMAV": (cfg.sysid, i16),
        "SYSID_MYGCS": (cfg.gcs_sysid, i16),
        "MAV_GCS_SYSID": (cfg.gcs_sysid, i16),
        "RC_OVERRIDE_TIME": (cfg.rc_override_time_s, f32),
        "RCMAP_ROLL": (1, i8),
        "RCMAP_PITCH": (2, i8),
        "RCMAP_THROTTLE": (3, i8),
        "RCMAP_YAW": (4, i8),
    }
    # the pilot's mode switch, with ArduPilot SITL's defaults (measured on 4.7.0-dev)
    prefix = "FLTMODE" if cfg.profile == "plane" else "MODE"
    params[f"{prefix}_CH"] = (MODE_SWITCH_CHANNEL, i8)
    slots = PLANE_MODE_SLOTS if cfg.profile == "plane" else ROVER_MODE_SLOTS
    for slot, number in enumerate(slots, 1):
        params[f"{prefix}{slot}"] = (number, i8)
    for kind in ("RC", "SERVO"):
        for n in range(1, NUM_PARAM_CHANNELS + 1):
            params[f"{kind}{n}_MIN"] = (1100, i16)
            params[f"{kind}{n}_TRIM"] = (1500, i16)
            params[f"{kind}{n}_MAX"] = (1900, i16)
            params[f"{kind}{n}_REVERSED"] = (0, i8)
    for n in range(1, NUM_PARAM_CHANNELS + 1):
        # the dead zone either side of trim: the model has one on the throttle only (eq. M2)
        params[f"RC{n}_DZ"] = (THROTTLE_DEAD_ZONE_US if n == 3 else 0, i16)
    # what ends a mission and the GCS failsafe (SITL 4.7.0-dev's defaults, measured)
    if cfg.profile == "plane":
        params.update({
            "WP_LOITER_RAD": (80, i16), "FS_GCS_ENABL": (0, i8),
            "FS_LONG_TIMEOUT": (5.0, f32), "FS_LONG_ACTN": (0, i8),
        })  # fmt: skip
    else:
        params.update({
            "MIS_DONE_BEHAVE": (0, i8), "FS_GCS_ENABLE": (0, i8),
            "FS_GCS_TIMEOUT": (5.0, f32), "FS_ACTION": (2, i8),
        })  # fmt: skip
    if p.throttle_driven:
        # ArduPilot Rover's speed feed-forward pair: CRUISE_THROTTLE % gives CRUISE_SPEED
        # (eq. M2: the speed is the throttle fraction of the top speed)
        params["CRUISE_SPEED"] = (p.cruise_speed_mps, f32)
        params["CRUISE_THROTTLE"] = (round(100.0 * p.cruise_speed_mps / p.max_speed_mps), i8)
    if cfg.profile != "plane" and p.wheelbase_m is not None and p.max_steer_deg is not None:
        # ArduPilot Rover's turn radius at 100 % steering (SITL's: 0.9 m, as its model turns)
        params["TURN_RADIUS"] = (p.wheelbase_m / math.tan(math.radians(p.max_steer_deg)), f32)
    if cfg.profile == "plane":
        # the throttle stick's airspeed range in FBWB / CRUISE (plane.parm's; STALL unset)
        params.update({"AIRSPEED_MIN": (10, i16), "AIRSPEED_MAX": (30, i16),
                       "AIRSPEED_STALL": (0.0, f32)})  # fmt: skip
    if cfg.profile == "plane" and p.bank_limit_deg is not None:
        params["ROLL_LIMIT_DEG"] = (p.bank_limit_deg, f32)  # the roll stick's full bank
    if cfg.profile == "plane":  # plane.parm's roll controller (the model rolls as SITL does)
        params["RLL2SRV_TCONST"] = (0.25, f32)
        params["RLL2SRV_RMAX"] = (90.0, f32)
        params["NAVL1_PERIOD"] = (15.0, f32)  # plane.parm's L1 period
    profile_numbers = {
        "FAKE_CRUISE_SPD": p.cruise_speed_mps,
        "FAKE_MAX_SPD": p.max_speed_mps,
        "FAKE_SPD_TAU": p.speed_tau_s,
        "FAKE_SERVO_TAU": p.servo_tau_s,
        "FAKE_WHEELBASE": p.wheelbase_m,
        "FAKE_MAX_STEER": p.max_steer_deg,
        "FAKE_MAX_YAWRATE": p.max_yaw_rate_dps,
        "FAKE_GPS_RATE": g.rate_hz,
        "FAKE_GPS_NOISE": g.noise_m,
        "FAKE_GPS_LAG": g.latency_s,
    }
    params.update({n: (float(v), f32) for n, v in profile_numbers.items() if v is not None})
    return {n: (float(v), t) for n, (v, t) in params.items()}


class ParamTable:
    """The parameters; ``apply()`` recomputes what depends on them and raises ValueError to
    refuse a combination (e.g. SERVO1_MIN above its TRIM); FAKE_* are read-only.
    """

    def __init__(
        self,
        params: dict[str, tuple[float, int]],
        wire: MavlinkWire,
        apply: Callable[[], None],
    ) -> None:
        self._params = params
        self._names = list(params)
        self._types = {n: t for n, (_, t) in params.items()}
        self._readonly = {n for n in params if n.startswith("FAKE_")}
        self._wire = wire
        self._apply = apply

    def __getitem__(self, name: str) -> float:
        return self._params[name][0]

    def values(self) -> dict[str, float]:
        """Name → value, in index order."""
        return {n: v for n, (v, _) in self._params.items()}

    def set(self, name: str, value: float) -> bool:
        """Set as PARAM_SET would (and send PARAM_VALUE); False when unknown, read-only or out
        of range.
        """
        if name not in self._params or name in self._readonly or not math.isfinite(value):
            return False
        ptype = self._types[name]
        if ptype in _PARAM_INT_RANGES:
            lo, hi = _PARAM_INT_RANGES[ptype]
            value = float(round(value))
            if not lo <= value <= hi:
                return False
        if name in ("SYSID_THISMAV", *_GCS_NAMES) and not 1 <= value <= 255:
            return False
        if name.startswith("RCMAP_") and not 1 <= value <= NUM_PARAM_CHANNELS:
            return False
        if name.endswith("_REVERSED") and value not in (0.0, 1.0):
            return False
        if name.endswith(("_MIN", "_TRIM", "_MAX")) and not (
            PWM_RANGE_US[0] <= value <= PWM_RANGE_US[1]
        ):
            return False  # not a pulse a servo can be given
        names = _GCS_NAMES if name in _GCS_NAMES else (name,)
        old = {n: self._params[n] for n in names}
        for n in names:
            self._params[n] = (value, ptype)
        try:
            self._apply()
        except ValueError:  # e.g. SERVO1_MIN above its TRIM: refused, as ArduPilot's range checks
            self._params.update(old)
            self._apply()
            return False
        for n in names:
            self._wire.send(self.value_msg(n))
        return True

    def value_msg(self, name: str) -> Any:
        """PARAM_VALUE of ``name``."""
        value, ptype = self._params[name]
        return mav2.MAVLink_param_value_message(
            name.encode("ascii"),
            value,
            ptype,
            len(self._names),
            self._names.index(name),
        )

    def on_request_list(self, msg: Any, peer: Peer) -> None:
        """PARAM_REQUEST_LIST: every parameter, in index order."""
        if self._wire.for_me(msg):
            for name in self._names:
                self._wire.send(self.value_msg(name))

    def on_request_read(self, msg: Any, peer: Peer) -> None:
        """PARAM_REQUEST_READ by index or name."""
        if not self._wire.for_me(msg):
            return
        if 0 <= msg.param_index < len(self._names):
            name = self._names[msg.param_index]
        else:
            name = msg.param_id
        if name in self._params:  # ArduPilot does not answer an unknown name
            self._wire.send(self.value_msg(name))

    def on_set(self, msg: Any, peer: Peer) -> None:
        """PARAM_SET: the new value, or the unchanged value when refused."""
        name = msg.param_id
        if self._wire.for_me(msg) and name in self._params and not self.set(name, msg.param_value):
            self._wire.send(self.value_msg(name))  # refused: the unchanged value
