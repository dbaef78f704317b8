"""The fake vehicle's MAVLink endpoint: a small ArduPilot in MANUAL mode around ``model.py``.

Any MAVLink client (gpsnav, MAVSDK, MAVProxy, QGroundControl) sees system ``sysid`` (1),
component 1, autopilot ARDUPILOTMEGA, type from the profile, MANUAL mode. MAVLink 2 over
every output (``links.py``); one encoder, so each message is packed once and written to
every output. The steering servo (and the throttle) can be overridden with
RC_CHANNELS_OVERRIDE as on ArduPilot (SPEC §3).

Time. The physics steps at a fixed ``physics_dt_s`` (0.02 s) of simulation time; every
stream is scheduled on simulation time; boot time (``time_boot_ms``, ``time_usec``) is
simulation time since the last (re)boot. Real time by default; ``speedup`` X runs X times
faster than the wall clock (paced; a vehicle that cannot keep up runs as fast as it can).

Lock-step rule (``lockstep=True``, CLI ``--lockstep``):

1. A GPS fix is *due to be answered* when, at a GPS tick, a fix with a position (not
   during GPS dropout or fix loss) left the vehicle intact on at least one channel:
   GPS_RAW_INT packed and written (not suppressed by link silence, not dropped by the
   packet-loss fault, not hit by the corruption fault) and/or NMEA sentences written.
2. After sending such a fix the vehicle stops simulation time and waits until it receives
   an *accepted* RC_CHANNELS_OVERRIDE (from the GCS system id, for its own target ids,
   signed when signing is on; an all-release message counts too) that it read after the
   fix was sent, or until ``lockstep_timeout_s`` (1.0 s) of wall-clock time has passed.
3. Then it simulates as fast as it can up to the next GPS tick: physics at the fixed dt,
   the other streams on their simulation-time schedule (their packets leave together with
   the fix). Input that arrives meanwhile is read on the step before the GPS tick and
   applied from there; it does not answer the coming fix. At the tick it sends the next
   fix and waits again (rule 2). While waiting, every message is handled as it arrives.
4. When a GPS tick produces no fix due to be answered (dropout, fix loss, link silence,
   a lost or corrupted fix) simulation time runs paced at ``speedup`` × wall clock
   (default 50 in lock-step) until a tick produces one, so a client's clock sees time pass.

With ``lockstep_start_wait_s`` (CLI ``--lockstep-start-wait S``) simulation time starts only
once a client has sent a first message (or that many wall seconds passed); until then the
vehicle sends a heartbeat every wall second so the client can find it.

Same seed, same client answering every fix with the same commands → the same track, fix
by fix. (A client that also sends overrides on its own wall-clock timer feeds them in at
wall-clock-dependent simulation times; such extra refreshes must repeat the last command.)
Bind the client's socket before starting the vehicle so that it hears the first fix.

Faults (``FaultSpec``; CLI ``--fault KIND[@START_S[:DURATION_S]][=MAGNITUDE]``; Python
``inject_fault``; MAVLink COMMAND_LONG MAV_CMD_USER_1 (31010) with param1 = code,
param2 = duration s (< 0 = until cleared, 0 = clear that fault), param3 = magnitude).
Times are simulation seconds since start; no ``@`` = from the start; no duration = for
ever (reboot: duration = time it stays down, default 0):

====  ============  =========================================================================
code  kind          effect
====  ============  =========================================================================
1     gps-dropout   no GPS at all: no GPS_RAW_INT, no NMEA
2     fix-loss      GPS_RAW_INT fix_type 1 (no fix, zero position, cog 65535), NMEA RMC ``V``
3     glitch        GPS position (MAVLink and NMEA) moved MAGNITUDE m to the north
4     silence       MAVLink link silent: nothing sent, everything received dropped
5     packet-loss   MAGNITUDE % of outgoing MAVLink packets dropped (seeded)
6     corrupt       MAGNITUDE % of outgoing MAVLink bytes get one bit flipped (seeded): bad CRC
7     reboot        down (silent, servos at trim, vehicle stopping) for DURATION s, then boots:
                    boot time from 0, params kept, overrides cleared, arm/mode/stream rates and
                    sequence numbers as at start, SYSID_THISMAV applied
====  ============  =========================================================================

NMEA (the receiver's own wire) is affected by gps-dropout, fix-loss and glitch only.
"""

from __future__ import annotations

import contextlib
import math
import os
import random
import select
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime, timedelta, timezone
from typing import Any

os.environ["MAVLINK20"] = "1"

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mav2  # noqa: E402

from fake_vehicle.links import Endpoint, Peer, open_endpoint  # noqa: E402
from fake_vehicle.model import (  # noqa: E402
    PROFILES,
    PWM_RANGE_US,
    GpsConfig,
    GpsFix,
    State,
    VehicleModel,
    Wind,
)
from fake_vehicle.nmea_out import gga_sentence, rmc_sentence  # noqa: E402
from gpsnav.guidance.geodesy import destination  # noqa: E402
from gpsnav.pwm.servo import ServoChannel  # noqa: E402

DEFAULT_HOME = (15.5530, 32.5330, 380.0, 0.0)
"""Default start (lat_deg, lon_deg, alt_m, heading_deg): Khartoum, the paper's road test."""

LOCKSTEP_DEFAULT_SPEEDUP = 50.0
"""Pace (× wall clock) of simulation time in lock-step while no fix is due to be answered."""

DEFAULT_RATES_HZ: dict[str, float] = {
    "HEARTBEAT": 1.0,
    "GLOBAL_POSITION_INT": 10.0,
    "ATTITUDE": 2.0,
    "VFR_HUD": 1.0,
    "SYS_STATUS": 1.0,
    "SYSTEM_TIME": 1.0,
    "RC_CHANNELS": 5.0,
    "SERVO_OUTPUT_RAW": 10.0,
}
"""Stream rates (Hz of simulation time); GPS_RAW_INT goes out with every fix (GPS rate)."""

DATA_STREAM_GROUPS: dict[int, tuple[str, ...]] = {
    mav2.MAV_DATA_STREAM_EXTENDED_STATUS: ("SYS_STATUS",),
    mav2.MAV_DATA_STREAM_RC_CHANNELS: ("RC_CHANNELS", "SERVO_OUTPUT_RAW"),
    mav2.MAV_DATA_STREAM_POSITION: ("GLOBAL_POSITION_INT",),
    mav2.MAV_DATA_STREAM_EXTRA1: ("ATTITUDE",),
    mav2.MAV_DATA_STREAM_EXTRA2: ("VFR_HUD",),
    mav2.MAV_DATA_STREAM_EXTRA3: ("SYSTEM_TIME",),
}
"""Legacy REQUEST_DATA_STREAM groups, as ArduPilot files its messages (0 = all of them)."""

FAULT_CODES: dict[str, int] = {
    "gps-dropout": 1,
    "fix-loss": 2,
    "glitch": 3,
    "silence": 4,
    "packet-loss": 5,
    "corrupt": 6,
    "reboot": 7,
}
"""Fault kinds and their MAV_CMD_USER_1 param1 codes."""

_NEEDS_MAGNITUDE = ("glitch", "packet-loss", "corrupt")
_PERCENT = ("packet-loss", "corrupt")

RC_STEERED_MODES: dict[str, frozenset[str]] = {
    "rover": frozenset({"MANUAL", "ACRO", "STEERING"}),
    "plane": frozenset(
        {"MANUAL", "STABILIZE", "TRAINING", "ACRO", "FBWA", "FBWB", "CRUISE", "AUTOTUNE"}
    ),
}
"""Modes in which the pilot's (or the override's) RC steers; in others steering is neutral."""

NUM_RC = 18
"""RC input channels (RC_CHANNELS_OVERRIDE has 18)."""
NUM_SERVO = 16
"""Servo outputs (SERVO_OUTPUT_RAW has 16); RCn/SERVOn params exist for n = 1..8."""
NUM_PARAM_CHANNELS = 8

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
_MAX_LAG_S = 0.25
"""Paced mode: a vehicle this far (wall s) behind its schedule re-anchors instead of bursting."""
_SIGNING_EPOCH_UNIX_S = 1_420_070_400  # 2015-01-01, MAVLink 2 signing timestamps' epoch
_DATAGRAM_BYTES = 1200
"""Messages of one step go out together, in writes (UDP datagrams) of at most this size."""
_UINT16_MAX = 65535
_RELEASE_HIGH = 65534  # channels 9–18: release


@dataclass(frozen=True)
class FaultSpec:
    """A fault at ``start_s`` (simulation s; None = when injected) for ``duration_s`` s."""

    kind: str
    start_s: float | None = 0.0
    duration_s: float = math.inf
    magnitude: float = 0.0
    """glitch: metres; packet-loss and corrupt: percent."""

    def __post_init__(self) -> None:
        if self.kind not in FAULT_CODES:
            raise ValueError(f"unknown fault {self.kind!r}: one of {', '.join(FAULT_CODES)}")
        if self.kind in _NEEDS_MAGNITUDE and self.duration_s > 0.0 and not self.magnitude > 0.0:
            raise ValueError(f"fault {self.kind} needs a magnitude > 0 (=VALUE)")
        if self.kind in _PERCENT and self.magnitude > 100.0:
            raise ValueError(f"fault {self.kind}: {self.magnitude} % is more than 100 %")
        if not self.duration_s >= 0.0 or (self.start_s is not None and not self.start_s >= 0.0):
            raise ValueError("fault start and duration must be >= 0")


def parse_fault(text: str) -> FaultSpec:
    """``KIND[@START_S[:DURATION_S]][=MAGNITUDE]`` → FaultSpec, e.g. ``glitch@30:5=50``."""
    spec, _, magnitude = text.partition("=")
    kind, _, when = spec.partition("@")
    start, _, duration = when.partition(":")
    try:
        return FaultSpec(
            kind=kind.strip(),
            start_s=float(start) if start else 0.0,
            duration_s=float(duration) if duration else (0.0 if kind == "reboot" else math.inf),
            magnitude=float(magnitude) if magnitude else 0.0,
        )
    except ValueError as exc:
        raise ValueError(f"bad fault {text!r}: {exc}") from None


@dataclass(frozen=True)
class VehicleConfig:
    """Every tunable of the fake vehicle, with its unit and default."""

    outs: tuple[str, ...] = ("udpout:127.0.0.1:14550",)
    """MAVLink outputs: ``udpout:H:P``, ``udpin:H:P``, ``tcpin:H:P``, ``pty`` (port 0 = free)."""
    nmea_outs: tuple[str, ...] = ()
    """NMEA outputs ($GPRMC + $GPGGA at the GPS rate), same syntax."""
    home_lat_deg: float = DEFAULT_HOME[0]
    home_lon_deg: float = DEFAULT_HOME[1]
    home_alt_m: float = DEFAULT_HOME[2]
    """Start altitude (m above mean sea level)."""
    home_heading_deg: float = DEFAULT_HOME[3]
    profile: str = "rover"
    """A key of ``model.PROFILES``: rover, plane, boat."""
    seed: int = 0
    """One seed for the model's GPS noise and gusts and for the link faults."""
    speedup: float | None = None
    """Simulation seconds per wall second; None = 1 (real time), 50 in lock-step."""
    lockstep: bool = False
    lockstep_timeout_s: float = 1.0
    """Lock-step: longest wall-clock wait (s) for the answer to a fix."""
    lockstep_start_wait_s: float = 0.0
    """Lock-step: before simulation time starts, wait up to this long (wall s) for the first
    message from a client, sending a heartbeat every second so it can find the vehicle; a
    client that opens its GPS input only once it has heard the vehicle then misses no fix."""
    physics_dt_s: float = 0.02
    """Fixed physics step (s of simulation time); streams are scheduled on this grid."""
    wind: Wind = Wind()
    gps: GpsConfig = GpsConfig()
    rates_hz: tuple[tuple[str, float], ...] = ()
    """Changes to DEFAULT_RATES_HZ, (message name, Hz); 0 disables a stream."""
    pilot_throttle_us: int | None = None
    """The pilot's throttle stick (µs); None = the throttle that gives the cruise speed."""
    armed: bool = True
    mode: str = "MANUAL"
    sysid: int = 1
    compid: int = 1
    gcs_sysid: int = 255
    """SYSID_MYGCS / MAV_GCS_SYSID: the only system whose overrides are accepted."""
    rc_override_time_s: float = 3.0
    """RC_OVERRIDE_TIME (s of vehicle time): < 0 never lapses, 0 disables overrides."""
    switch_channel: int = 8
    """The pilot's takeover switch channel (reported in RC_CHANNELS)."""
    switch_us: int = 1000
    """Its start position (µs): ≤ 1500 auto, > 1500 = the pilot has taken over."""
    signing_key: bytes | None = None
    """32-byte MAVLink 2 signing key: sign everything, accept only signed commands."""
    faults: tuple[FaultSpec, ...] = ()
    utc_start: datetime | None = None
    """UTC at simulation time 0 (SYSTEM_TIME, NMEA); None = the wall clock at start."""
    duration_s: float | None = None
    """Stop after this much simulation time (s); None = run until stopped."""

    def __post_init__(self) -> None:
        if self.profile not in PROFILES:
            raise ValueError(f"unknown profile {self.profile!r}: one of {', '.join(PROFILES)}")
        if self.speedup is not None and not self.speedup > 0.0:
            raise ValueError("speedup must be > 0")
        if not self.physics_dt_s > 0.0 or not self.lockstep_timeout_s > 0.0:
            raise ValueError("physics_dt_s and lockstep_timeout_s must be > 0")
        if self.signing_key is not None and len(self.signing_key) != 32:
            raise ValueError("a MAVLink 2 signing key is 32 bytes (64 hex digits)")
        if not 1 <= self.switch_channel <= NUM_RC:
            raise ValueError(f"switch channel {self.switch_channel} outside 1..{NUM_RC}")
        for name, rate in self.rates_hz:
            if name not in DEFAULT_RATES_HZ or not rate >= 0.0:
                raise ValueError(f"bad stream rate {name}={rate}: streams {list(DEFAULT_RATES_HZ)}")
        if not self.outs:
            raise ValueError("at least one MAVLink output is needed")


@dataclass(frozen=True)
class Snapshot:
    """What tests read: times, true state, servo outputs, overrides, counters."""

    time_s: float
    """Simulation time (s) since start."""
    boot_time_s: float
    """Vehicle time (s) since the last boot, as in time_boot_ms."""
    state: State
    servo_us: dict[int, int]
    """Servo output (µs) per channel 1..16, after override, mode and arming."""
    rc_in_us: dict[int, int]
    """The pilot's sticks (µs) per channel 1..16."""
    overrides: dict[int, tuple[int, int]]
    """Live overrides: channel → (pwm_us, sysid that set it)."""
    armed: bool
    mode: str
    faults: dict[str, tuple[float, float]]
    """Active faults: kind → (end time s, magnitude)."""
    params: dict[str, float]
    counters: dict[str, int]
    last_fix: GpsFix | None


_PARAM_INT_RANGES = {
    mav2.MAV_PARAM_TYPE_INT8: (-128, 127),
    mav2.MAV_PARAM_TYPE_INT16: (-32768, 32767),
    mav2.MAV_PARAM_TYPE_INT32: (-(2**31), 2**31 - 1),
}


class _Stream:
    __slots__ = ("name", "interval_s", "next_s", "send")

    def __init__(self, name: str, rate_hz: float, send: Callable[[], None]) -> None:
        self.name = name
        self.interval_s = 1.0 / rate_hz if rate_hz > 0.0 else math.inf
        self.next_s = 0.0
        self.send = send


class FakeVehicle:
    """The vehicle: ``start()`` in a thread or ``run()`` blocking; controls are thread-safe."""

    def __init__(self, config: VehicleConfig | None = None) -> None:
        cfg = self.config = config or VehicleConfig()
        self.profile = PROFILES[cfg.profile]
        self._modes: dict[int, str] = dict(
            mavutil.mode_mapping_bynumber(self.profile.mav_type) or {}
        )
        self._mode_numbers = {name: num for num, name in self._modes.items()}
        self._rc_steered = RC_STEERED_MODES["plane" if cfg.profile == "plane" else "rover"]
        if cfg.mode.upper() not in self._mode_numbers:
            raise ValueError(f"unknown mode {cfg.mode!r} for {cfg.profile}")
        self._speedup = cfg.speedup or (LOCKSTEP_DEFAULT_SPEEDUP if cfg.lockstep else 1.0)
        self._dt = cfg.physics_dt_s
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        self._fault_rng = random.Random(cfg.seed ^ 0x5EED)
        self._model = VehicleModel(
            self.profile,
            cfg.home_lat_deg,
            cfg.home_lon_deg,
            cfg.home_alt_m,
            cfg.home_heading_deg,
            seed=cfg.seed,
            wind=cfg.wind,
            gps=cfg.gps,
        )
        self._state_now: State | None = self._model.state
        self._last_fix: GpsFix | None = None
        self._utc0 = cfg.utc_start or datetime.now(timezone.utc)
        self._params = self._initial_params()
        self._param_names = list(self._params)
        self._param_types = {n: t for n, (_, t) in self._params.items()}
        self._param_readonly = {n for n in self._params if n.startswith("FAKE_")}
        self._apply_params()
        # RC inputs (µs): the pilot's sticks, overrides with (value, sysid, time set)
        self._pilot_us = [1500] * NUM_RC
        self._pilot_us[self._throttle_ch - 1] = (
            cfg.pilot_throttle_us
            if cfg.pilot_throttle_us is not None
            else self._model.throttle_us_for_speed(self.profile.cruise_speed_mps)
        )
        self._pilot_us[cfg.switch_channel - 1] = cfg.switch_us
        self._overrides: dict[int, tuple[int, int, float]] = {}
        self.counters: dict[str, int] = dict.fromkeys(
            (
                "messages_sent",
                "bytes_sent",
                "packets_dropped",
                "packets_corrupted",
                "messages_received",
                "bad_packets_received",
                "received_while_silent",
                "overrides_accepted",
                "overrides_ignored",
                "fixes_sent",
                "fixes_answered",
                "lockstep_timeouts",
                "boots",
            ),
            0,
        )
        self._faults: dict[str, tuple[float, float]] = {}
        self._scheduled = sorted(
            (f for f in cfg.faults if f.start_s is not None), key=lambda f: f.start_s or 0.0
        )
        # time: integer ticks of dt; the wall-clock anchor of paced running
        self._tick = 0
        self._t = 0.0
        self._boot_t = 0.0
        self._anchor_wall = 0.0
        self._anchor_tick = 0
        self._free_run = False
        self._awaiting_since: float | None = None
        self._model_armed = True
        # set by _boot()
        self._armed = cfg.armed
        self._mode = 0
        self._streams: list[_Stream] = []
        self._next_stream_s = 0.0
        self._outputs_cache: list[int | None] | None = None
        self._gps_raw_enabled = True
        self._fix_interval_s = 1.0 / cfg.gps.rate_hz
        self._next_fix_s = 0.0
        # MAVLink: one encoder for everything sent, packets of a step gathered in _out
        self._mav = mav2.MAVLink(None, cfg.sysid, cfg.compid)
        self._out = bytearray()
        if cfg.signing_key is not None:
            self._mav.signing.secret_key = cfg.signing_key
            self._mav.signing.link_id = 0
            self._mav.signing.timestamp = int((time.time() - _SIGNING_EPOCH_UNIX_S) * 100_000)
            self._mav.signing.sign_outgoing = True
        self._handlers: dict[int, Callable[[Any, Peer], None]] = {
            mav2.MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE: self._on_override,
            mav2.MAVLINK_MSG_ID_PARAM_REQUEST_LIST: self._on_param_request_list,
            mav2.MAVLINK_MSG_ID_PARAM_REQUEST_READ: self._on_param_request_read,
            mav2.MAVLINK_MSG_ID_PARAM_SET: self._on_param_set,
            mav2.MAVLINK_MSG_ID_COMMAND_LONG: self._on_command,
            mav2.MAVLINK_MSG_ID_COMMAND_INT: self._on_command,
            mav2.MAVLINK_MSG_ID_SET_MODE: self._on_set_mode,
            mav2.MAVLINK_MSG_ID_REQUEST_DATA_STREAM: self._on_request_data_stream,
            mav2.MAVLINK_MSG_ID_MISSION_REQUEST_LIST: self._on_mission_request_list,
            mav2.MAVLINK_MSG_ID_MISSION_COUNT: self._on_mission_count,
            mav2.MAVLINK_MSG_ID_MISSION_CLEAR_ALL: self._on_mission_clear_all,
        }
        self._senders: dict[str, Callable[[], None]] = {
            "HEARTBEAT": self._send_heartbeat,
            "GLOBAL_POSITION_INT": self._send_global_position_int,
            "ATTITUDE": self._send_attitude,
            "VFR_HUD": self._send_vfr_hud,
            "SYS_STATUS": self._send_sys_status,
            "SYSTEM_TIME": self._send_system_time,
            "RC_CHANNELS": self._send_rc_channels,
            "SERVO_OUTPUT_RAW": self._send_servo_output_raw,
        }
        self._boot(first=True)
        self._mav_eps: list[Endpoint] = []
        self._nmea_eps: list[Endpoint] = []
        try:
            self._mav_eps = [open_endpoint(s) for s in cfg.outs]
            self._nmea_eps = [open_endpoint(s) for s in cfg.nmea_outs]
        except (OSError, ValueError):
            self.close()
            raise

    # -- public: addresses, life cycle ---------------------------------------------------------

    @property
    def mavlink_addresses(self) -> list[str]:
        """Resolved MAVLink outputs, e.g. ``udpin:127.0.0.1:40123``, ``pty:/dev/pts/4``."""
        return [ep.description for ep in self._mav_eps]

    @property
    def nmea_addresses(self) -> list[str]:
        """Resolved NMEA outputs."""
        return [ep.description for ep in self._nmea_eps]

    def start(self) -> FakeVehicle:
        """Run the simulation in a background thread; returns self."""
        if self._thread is not None:
            raise RuntimeError("vehicle already started")
        self._thread = threading.Thread(target=self._loop, name="fake-vehicle", daemon=True)
        self._thread.start()
        return self

    def run(self) -> None:
        """Run in this thread until ``stop()``, SIGTERM/SIGINT (main thread) or ``duration_s``."""
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGTERM, signal.SIGINT):
                signal.signal(sig, lambda *_: self._request_stop())
        self._loop()

    def stop(self, timeout_s: float = 5.0) -> None:
        """Stop the simulation (joins the thread) and close every output."""
        self._request_stop()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout_s)
        self.close()

    def close(self) -> None:
        """Close sockets, pseudo-terminals and the wake-up pipe (idempotent)."""
        for ep in getattr(self, "_mav_eps", []) + getattr(self, "_nmea_eps", []):
            ep.close()
        self._mav_eps, self._nmea_eps = [], []
        for fd in (self._wake_r, self._wake_w):
            with contextlib.suppress(OSError):
                os.close(fd)
        self._wake_r = self._wake_w = -1

    def __enter__(self) -> FakeVehicle:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _request_stop(self) -> None:
        self._stop.set()
        with contextlib.suppress(OSError):
            os.write(self._wake_w, b"x")

    # -- public: run-time controls (thread-safe) -------------------------------------------

    def set_rc(self, channel: int, pwm_us: int) -> None:
        """Move the pilot's stick on ``channel`` (1..18) to ``pwm_us``."""
        if not 1 <= channel <= NUM_RC:
            raise ValueError(f"RC channel {channel} outside 1..{NUM_RC}")
        with self._lock:
            self._pilot_us[channel - 1] = int(pwm_us)
            self._outputs_cache = None

    def set_switch(self, pwm_us: int) -> None:
        """Flip the takeover switch channel: > 1500 µs = the pilot takes over."""
        self.set_rc(self.config.switch_channel, pwm_us)

    def arm(self, armed: bool = True) -> None:
        """Arm (True) or disarm (False); disarmed outputs sit at trim and the vehicle stops."""
        with self._lock:
            self._armed = bool(armed)
            self._outputs_cache = None

    def set_mode(self, mode: str | int) -> None:
        """Set the ArduPilot mode by name (``"MANUAL"``) or custom_mode number."""
        with self._lock:
            number = mode if isinstance(mode, int) else self._mode_numbers.get(mode.upper())
            if number not in self._modes:
                raise ValueError(f"unknown mode {mode!r} for {self.config.profile}")
            self._mode = number
            self._outputs_cache = None

    def inject_fault(self, kind: str, duration_s: float = math.inf, magnitude: float = 0.0) -> None:
        """Start a fault now (see the module docstring); reboot: ``duration_s`` down, default 0."""
        if kind == "reboot" and duration_s == math.inf:
            duration_s = 0.0
        spec = FaultSpec(kind, None, duration_s, magnitude)
        with self._lock:
            self._start_fault(spec)

    def clear_faults(self) -> None:
        """End every active fault now (a reboot in progress completes)."""
        with self._lock:
            for kind in list(self._faults):
                self._end_fault(kind)

    def set_param(self, name: str, value: float) -> bool:
        """Set a parameter as PARAM_SET would; False when unknown, read-only or out of range."""
        with self._lock:
            ok = self._set_param(name, value)
            self._flush()
            return ok

    def snapshot(self) -> Snapshot:
        """A consistent copy of the vehicle's state for tests and tools."""
        with self._lock:
            channels = range(1, NUM_SERVO + 1)
            return Snapshot(
                time_s=self._t,
                boot_time_s=self._t - self._boot_t,
                state=self._state,
                servo_us={ch: self._output_us(ch) for ch in channels},
                rc_in_us={ch: self._pilot_us[ch - 1] for ch in channels},
                overrides={ch: (v, sysid) for ch, (v, sysid, _) in self._live_overrides().items()},
                armed=self._armed,
                mode=self._modes[self._mode],
                faults=dict(self._faults),
                params={n: v for n, (v, _) in self._params.items()},
                counters=dict(self.counters),
                last_fix=self._last_fix,
            )

    # -- parameters ----------------------------------------------------------------------------

    def _initial_params(self) -> dict[str, tuple[float, int]]:
        """Name → (value, MAV_PARAM_TYPE), in index order; ArduPilot's names and types."""
        cfg, p, g = self.config, self.profile, self.config.gps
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
        for kind in ("RC", "SERVO"):
            for n in range(1, NUM_PARAM_CHANNELS + 1):
                params[f"{kind}{n}_MIN"] = (1100, i16)
                params[f"{kind}{n}_TRIM"] = (1500, i16)
                params[f"{kind}{n}_MAX"] = (1900, i16)
                params[f"{kind}{n}_REVERSED"] = (0, i8)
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

    def _param(self, name: str) -> float:
        return self._params[name][0]

    def _apply_params(self) -> None:
        """Recompute what the hot path uses from the parameters."""
        self._gcs_sysid = int(self._param("SYSID_MYGCS"))
        self._override_timeout_s = self._param("RC_OVERRIDE_TIME")
        plane = self.config.profile == "plane"
        self._steer_ch = int(self._param("RCMAP_YAW" if plane else "RCMAP_ROLL"))
        self._throttle_ch = int(self._param("RCMAP_THROTTLE"))
        default = ServoChannel()

        def channel(kind: str, n: int) -> ServoChannel:
            if n > NUM_PARAM_CHANNELS:
                return default
            return ServoChannel(
                int(self._param(f"{kind}{n}_MIN")),
                int(self._param(f"{kind}{n}_TRIM")),
                int(self._param(f"{kind}{n}_MAX")),
                bool(self._param(f"{kind}{n}_REVERSED")),
            )

        self._rc_cal = [channel("RC", n) for n in range(1, NUM_RC + 1)]
        self._servo_cal = [channel("SERVO", n) for n in range(1, NUM_SERVO + 1)]
        self._outputs_cache = None

    def _set_param(self, name: str, value: float) -> bool:
        if name not in self._params or name in self._param_readonly or not math.isfinite(value):
            return False
        ptype = self._param_types[name]
        if ptype in _PARAM_INT_RANGES:
            lo, hi = _PARAM_INT_RANGES[ptype]
            value = float(round(value))
            if not lo <= value <= hi:
                return False
        if name in ("SYSID_THISMAV", "SYSID_MYGCS", "MAV_GCS_SYSID") and not 1 <= value <= 255:
            return False
        if name.startswith("RCMAP_") and not 1 <= value <= NUM_PARAM_CHANNELS:
            return False
        if name.endswith("_REVERSED") and value not in (0.0, 1.0):
            return False
        if name.endswith(("_MIN", "_TRIM", "_MAX")) and not (
            PWM_RANGE_US[0] <= value <= PWM_RANGE_US[1]
        ):
            return False  # not a pulse a servo can be given
        gcs_names = ("SYSID_MYGCS", "MAV_GCS_SYSID")  # one value under both names
        names = gcs_names if name in gcs_names else (name,)
        old = {n: self._params[n] for n in names}
        for n in names:
            self._params[n] = (value, ptype)
        try:
            self._apply_params()
        except ValueError:  # e.g. SERVO1_MIN above its TRIM: refused, as ArduPilot's range checks
            self._params.update(old)
            self._apply_params()
            return False
        for n in names:
            self._send(self._param_value_msg(n))
        return True

    def _param_value_msg(self, name: str) -> Any:
        value, ptype = self._params[name]
        return mav2.MAVLink_param_value_message(
            name.encode("ascii"),
            value,
            ptype,
            len(self._param_names),
            self._param_names.index(name),
        )

    # -- RC in, servos out -----------------------------------------------------------------

    def _live_overrides(self) -> dict[int, tuple[int, int, float]]:
        """Overrides still in force, after RC_OVERRIDE_TIME of vehicle time (lapsed ones go)."""
        timeout = self._override_timeout_s
        if timeout == 0.0 and self._overrides:
            self._overrides.clear()
            self._outputs_cache = None
        elif timeout > 0.0 and self._overrides:
            now = self._t
            for ch in [ch for ch, (_, _, t) in self._overrides.items() if now - t >= timeout]:
                del self._overrides[ch]
                self._outputs_cache = None
        return self._overrides

    def _input_us(self, ch: int) -> int:
        ov = self._overrides.get(ch)
        return ov[0] if ov is not None else self._pilot_us[ch - 1]

    def _output_us(self, ch: int) -> int:
        """Servo output (µs) of channel ``ch`` (1..16), cached until an input changes."""
        cache = self._outputs_cache
        if cache is None:
            cache = self._outputs_cache = [None] * NUM_SERVO
        us = cache[ch - 1]
        if us is None:  # each channel only when asked: most steps need two of sixteen
            us = cache[ch - 1] = self._compute_output_us(ch)
        return us

    def _compute_output_us(self, ch: int) -> int:
        """Servo output (µs) of channel ``ch``: RC in (override or pilot) through RCn → SERVOn."""
        servo = self._servo_cal[ch - 1]
        if not self._outputs_live():
            if ch == self._throttle_ch and not self.profile.throttle_driven:
                return servo.min_us
            return servo.trim_us
        if (
            ch == self._steer_ch or ch == self._throttle_ch
        ) and self._mode_name not in self._rc_steered:
            return servo.trim_us  # a mode that does not take RC steering holds neutral and stops
        rc = self._rc_cal[ch - 1]
        x = rc.us_to_deflection(self._input_us(ch))
        if rc.reversed != servo.reversed:
            x = -x
        return servo.deflection_to_us(x)

    @property
    def _state(self) -> State:
        """The model's true state now, built at most once per step."""
        if self._state_now is None:
            self._state_now = self._model.state
        return self._state_now

    def _outputs_live(self) -> bool:
        return self._armed and "reboot" not in self._faults

    # -- the loop ----------------------------------------------------------------------------

    def _loop(self) -> None:
        dt = self._dt
        duration_ticks = (
            round(self.config.duration_s / dt) if self.config.duration_s is not None else None
        )
        if self.config.lockstep and self.config.lockstep_start_wait_s > 0.0:
            self._wait_for_client(self.config.lockstep_start_wait_s)
        self._anchor_wall, self._anchor_tick = time.monotonic(), self._tick
        while not self._stop.is_set():
            if duration_ticks is not None and self._tick >= duration_ticks:
                break
            now = time.monotonic()
            if self._awaiting_since is not None:
                deadline = self._awaiting_since + self.config.lockstep_timeout_s
                if now < deadline:
                    self._poll(deadline - now)
                    continue
                with self._lock:
                    self._awaiting_since = None
                    self._free_run = True
                    self.counters["lockstep_timeouts"] += 1
            if self._free_run:
                # read what came in while running free just before the fix tick, so that only
                # what arrives after the fix is sent answers it (and at a fixed simulation time)
                if (self._tick + 1) * dt + 1e-9 >= self._next_fix_s:
                    self._poll(0.0)
            else:
                due = self._anchor_wall + (self._tick + 1 - self._anchor_tick) * dt / self._speedup
                if now < due:
                    self._poll(due - now)
                    continue
                if now - due > _MAX_LAG_S:
                    self._anchor_wall, self._anchor_tick = now, self._tick
            with self._lock:
                self._step()

    def _wait_for_client(self, wait_s: float) -> None:
        """Hold simulation time at 0 until a client speaks (or ``wait_s`` wall s passed)."""
        deadline = time.monotonic() + wait_s
        next_heartbeat = 0.0
        while not self._stop.is_set() and self.counters["messages_received"] == 0:
            now = time.monotonic()
            if now >= deadline:
                return
            if now >= next_heartbeat:
                with self._lock:
                    self._send_heartbeat()
                    self._flush()
                next_heartbeat = now + 1.0
            self._poll(min(deadline, next_heartbeat) - now)

    def _poll(self, timeout_s: float) -> None:
        """Wait up to timeout_s for input and handle it (the lock is not held while waiting)."""
        owners = {fd: ep for ep in self._mav_eps + self._nmea_eps for fd in ep.fds()}
        try:
            ready, _, _ = select.select([self._wake_r, *owners], [], [], max(0.0, timeout_s))
        except (OSError, ValueError):  # closed under us by stop()
            self._stop.set()
            return
        for fd in ready:
            if fd == self._wake_r:
                with contextlib.suppress(OSError):
                    os.read(self._wake_r, 64)
                continue
            ep = owners[fd]
            received = ep.on_readable(fd)
            if ep in self._nmea_eps or not received:
                continue
            with self._lock:
                for data, peer in received:
                    self._receive(data, peer)
                self._flush()

    def _step(self) -> None:
        """One physics step of dt, then the faults, streams and GPS fix due at the new time."""
        self._tick += 1
        self._t = t = self._tick * self._dt
        while self._scheduled and (self._scheduled[0].start_s or 0.0) <= t + 1e-9:
            self._start_fault(self._scheduled.pop(0))
        if self._faults:
            for kind, (end_s, _) in list(self._faults.items()):
                if end_s <= t + 1e-9:
                    self._end_fault(kind)
        if self._overrides:
            self._live_overrides()
        live = self._outputs_live()
        if live != self._model_armed:
            self._model.armed = self._model_armed = live
        self._model.advance(
            self._dt, self._output_us(self._steer_ch), self._output_us(self._throttle_ch)
        )
        self._state_now = None  # built again only if a stream or a snapshot asks
        if t + 1e-9 >= self._next_stream_s:
            for stream in self._streams:
                if t + 1e-9 >= stream.next_s:
                    stream.next_s = self._next_on_grid(stream.interval_s)
                    stream.send()
            self._next_stream_s = min(s.next_s for s in self._streams)
        if t + 1e-9 >= self._next_fix_s:
            self._next_fix_s = self._next_on_grid(self._fix_interval_s)
            answerable = self._gps_fix()
            self._flush()
            if self.config.lockstep:
                if answerable:
                    self._awaiting_since = time.monotonic()
                elif self._free_run:
                    self._free_run = False
                    self._anchor_wall, self._anchor_tick = time.monotonic(), self._tick
        if not self._free_run:  # running free, the steps up to the fix go out with it
            self._flush()

    def _next_on_grid(self, interval_s: float) -> float:
        """The next time (s) after now on the boot-time grid k · interval_s (inf stays inf)."""
        k = math.floor((self._t - self._boot_t) / interval_s + 1e-9) + 1
        return self._boot_t + k * interval_s

    # -- faults --------------------------------------------------------------------------------

    def _start_fault(self, spec: FaultSpec) -> None:
        if spec.duration_s == 0.0 and spec.kind != "reboot":
            self._faults.pop(spec.kind, None)
            return
        self._outputs_cache = None
        start_s = self._t if spec.start_s is None else spec.start_s
        self._faults[spec.kind] = (start_s + spec.duration_s, spec.magnitude)
        if spec.kind == "reboot" and spec.duration_s == 0.0:
            self._end_fault("reboot")

    def _end_fault(self, kind: str) -> None:
        self._outputs_cache = None
        if self._faults.pop(kind, None) is not None and kind == "reboot":
            self._boot()

    def _boot(self, first: bool = False) -> None:
        """(Re)boot: boot time from 0, overrides cleared, start arm/mode/rates, seq 0."""
        cfg = self.config
        self._boot_t = self._t
        self._overrides = {}
        self._armed = cfg.armed
        self._mode = self._mode_numbers[cfg.mode.upper()]
        rates = {**DEFAULT_RATES_HZ, **dict(cfg.rates_hz)}
        self._streams = [_Stream(name, rates[name], self._senders[name]) for name in rates]
        for s in self._streams:
            s.next_s = self._t + self._dt  # everything at the first step, then on the grid
        self._next_stream_s = self._t + self._dt
        self._outputs_cache = None
        self._gps_raw_enabled = True
        self._fix_interval_s = 1.0 / cfg.gps.rate_hz
        self._next_fix_s = self._t + self._fix_interval_s
        self._awaiting_since = None
        if not first:
            self._mav.seq = 0
            self._mav.srcSystem = int(self._param("SYSID_THISMAV"))
        self.counters["boots"] += 1

    @property
    def _mode_name(self) -> str:
        return self._modes[self._mode]

    # -- sending -----------------------------------------------------------------------------

    def _send(self, msg: Any) -> bool:
        """Pack once, write to every MAVLink output; True when it left intact (faults)."""
        if "silence" in self._faults or "reboot" in self._faults:
            return False
        mav = self._mav
        buf = msg.pack(mav)
        mav.seq = (mav.seq + 1) & 0xFF
        intact = True
        loss = self._faults.get("packet-loss")
        if loss is not None and self._fault_rng.random() * 100.0 < loss[1]:
            self.counters["packets_dropped"] += 1
            return False
        corrupt = self._faults.get("corrupt")
        if corrupt is not None:
            buf, intact = self._corrupt(buf, corrupt[1] / 100.0)
        if len(self._out) + len(buf) > _DATAGRAM_BYTES:
            self._flush()
        self._out += buf
        self.counters["messages_sent"] += 1
        self.counters["bytes_sent"] += len(buf)
        return intact

    def _flush(self) -> None:
        """Write what this step packed to every MAVLink output: one datagram / write each."""
        if self._out:
            data = bytes(self._out)
            self._out.clear()
            for ep in self._mav_eps:
                ep.broadcast(data)

    def _corrupt(self, buf: bytes, p_byte: float) -> tuple[bytes, bool]:
        """Flip one random bit in each byte with probability p_byte (seeded)."""
        rng = self._fault_rng
        out = bytearray(buf)
        hit = False
        for i in range(len(out)):
            if rng.random() < p_byte:
                out[i] ^= 1 << rng.randrange(8)
                hit = True
        if hit:
            self.counters["packets_corrupted"] += 1
        return bytes(out), not hit

    def _boot_ms(self) -> int:
        return round((self._t - self._boot_t) * 1000.0) & 0xFFFFFFFF

    def _send_heartbeat(self) -> None:
        base = mav2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav2.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        if self._armed:
            base |= mav2.MAV_MODE_FLAG_SAFETY_ARMED
        status = mav2.MAV_STATE_ACTIVE if self._armed else mav2.MAV_STATE_STANDBY
        self._send(
            mav2.MAVLink_heartbeat_message(
                self.profile.mav_type, mav2.MAV_AUTOPILOT_ARDUPILOTMEGA, base, self._mode, status, 3
            )
        )

    def _gps_fix(self) -> bool:
        """Draw the receiver's fix and send it (GPS_RAW_INT, NMEA); True = due to be answered."""
        fix = self._last_fix = self._model.gps_fix()  # drawn even in a dropout: same noise after
        if "gps-dropout" in self._faults:
            return False
        no_fix = "fix-loss" in self._faults
        lat, lon = fix.lat_deg, fix.lon_deg
        glitch = self._faults.get("glitch")
        if glitch is not None:
            lat, lon = destination(lat, lon, 0.0, glitch[1])
        sent = False
        if self._gps_raw_enabled:
            sent = self._send(self._gps_raw_int_msg(fix, lat, lon, no_fix))
        if self._nmea_eps:
            utc = self._utc0 + timedelta(seconds=fix.position_time_s)
            if no_fix:
                text = rmc_sentence(utc, None, None) + gga_sentence(utc, None, None)
            else:
                text = rmc_sentence(utc, lat, lon, fix.speed_mps, fix.course_deg) + gga_sentence(
                    utc, lat, lon, fix.alt_m, fix.satellites, fix.hdop
                )
            data = text.encode("ascii")
            for ep in self._nmea_eps:
                ep.broadcast(data)
            sent = True
        if sent:
            self.counters["fixes_sent"] += 1
        return sent and not no_fix

    def _gps_raw_int_msg(self, fix: GpsFix, lat: float, lon: float, no_fix: bool) -> Any:
        time_usec = round((self._t - self._boot_t) * 1e6)
        if no_fix:
            return mav2.MAVLink_gps_raw_int_message(
                time_usec, mav2.GPS_FIX_TYPE_NO_FIX, 0, 0, 0, _UINT16_MAX, _UINT16_MAX,
                _UINT16_MAX, _UINT16_MAX, min(fix.satellites, 3),
            )  # fmt: skip
        g = self.config.gps
        course_sigma_deg = g.course_noise_deg_at_1mps / max(fix.speed_mps, 1e-3)
        return mav2.MAVLink_gps_raw_int_message(
            time_usec,
            fix.fix_type,
            round(lat * 1e7),
            round(lon * 1e7),
            round(fix.alt_m * 1000.0),
            min(round(fix.hdop * 100.0), _UINT16_MAX - 1),  # eph: HDOP × 100 (MAVLink)
            _UINT16_MAX,  # epv: VDOP unknown
            min(round(fix.speed_mps * 100.0), _UINT16_MAX - 1),  # cm/s
            _UINT16_MAX if fix.course_deg is None else round(fix.course_deg * 100.0) % 36000,
            fix.satellites,
            0,
            round(fix.eph_m * 1000.0),  # h_acc mm
            round(g.alt_noise_m * 1000.0),  # v_acc mm
            round(math.radians(g.course_noise_deg_at_1mps) * 1000.0),  # vel_acc mm/s
            0 if fix.course_deg is None else min(round(course_sigma_deg * 1e5), 2**32 - 1),
        )

    def _send_global_position_int(self) -> None:
        s = self._state
        c = math.radians(s.course_deg)
        self._send(
            mav2.MAVLink_global_position_int_message(
                self._boot_ms(),
                round(s.lat_deg * 1e7),
                round(s.lon_deg * 1e7),
                round(s.alt_m * 1000.0),
                round((s.alt_m - self.config.home_alt_m) * 1000.0),
                round(s.ground_speed_mps * math.cos(c) * 100.0),
                round(s.ground_speed_mps * math.sin(c) * 100.0),
                0,
                round(s.heading_deg * 100.0) % 36000,
            )
        )

    def _send_attitude(self) -> None:
        s = self._state
        yaw_rate = math.radians(s.yaw_rate_dps)
        # coordinated turn bank φ = atan(v ω / g) for the plane; ground vehicles stay level
        roll = 0.0 if self.profile.throttle_driven else math.atan(s.speed_mps * yaw_rate / 9.80665)
        yaw = math.radians(s.heading_deg if s.heading_deg <= 180.0 else s.heading_deg - 360.0)
        self._send(
            mav2.MAVLink_attitude_message(self._boot_ms(), roll, 0.0, yaw, 0.0, 0.0, yaw_rate)
        )

    def _send_vfr_hud(self) -> None:
        s = self._state
        throttle = self._model.throttle_fraction(self._output_us(self._throttle_ch))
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
        health = _SENSORS
        if "gps-dropout" in self._faults or "fix-loss" in self._faults:
            health &= ~mav2.MAV_SYS_STATUS_SENSOR_GPS
        self._send(
            mav2.MAVLink_sys_status_message(
                _SENSORS, _SENSORS, health, 100, 12600, 100, 100, 0, 0, 0, 0, 0, 0
            )
        )

    def _send_system_time(self) -> None:
        unix_us = round((self._utc0.timestamp() + self._t) * 1e6)
        self._send(mav2.MAVLink_system_time_message(unix_us, self._boot_ms()))

    def _send_rc_channels(self) -> None:
        pilot = self._pilot_us[:NUM_SERVO] + [_UINT16_MAX] * (NUM_RC - NUM_SERVO)
        self._send(mav2.MAVLink_rc_channels_message(self._boot_ms(), NUM_SERVO, *pilot, 255))

    def _send_servo_output_raw(self) -> None:
        outputs = [self._output_us(ch) for ch in range(1, NUM_SERVO + 1)]
        time_usec = round((self._t - self._boot_t) * 1e6) & 0xFFFFFFFF
        self._send(mav2.MAVLink_servo_output_raw_message(time_usec, 0, *outputs))

    def _send_autopilot_version(self) -> None:
        self._send(
            mav2.MAVLink_autopilot_version_message(
                CAPABILITIES, FLIGHT_SW_VERSION, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0,
                0x4641_4B45_0000_0000 | self.config.sysid,
            )
        )  # fmt: skip

    def _send_home_position(self) -> None:
        cfg = self.config
        self._send(
            mav2.MAVLink_home_position_message(
                round(cfg.home_lat_deg * 1e7), round(cfg.home_lon_deg * 1e7),
                round(cfg.home_alt_m * 1000.0), 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0],
                0.0, 0.0, 0.0, round((self._t - self._boot_t) * 1e6),
            )
        )  # fmt: skip

    def _ack(self, command: int, result: int, msg: Any) -> None:
        self._send(
            mav2.MAVLink_command_ack_message(
                command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
            )
        )

    # -- receiving -----------------------------------------------------------------------------

    def _receive(self, data: bytes, peer: Peer) -> None:
        if "silence" in self._faults or "reboot" in self._faults:
            self.counters["received_while_silent"] += 1
            return
        parser = peer.state
        if parser is None:
            parser = peer.state = mav2.MAVLink(None, self.config.sysid, self.config.compid)
            parser.robust_parsing = True
            if self.config.signing_key is not None:
                parser.signing.secret_key = self.config.signing_key
                parser.signing.allow_unsigned_callback = lambda _mav, _msg_id: True
        for msg in parser.parse_buffer(data) or ():
            if msg.get_type() == "BAD_DATA":
                self.counters["bad_packets_received"] += 1
                continue
            self.counters["messages_received"] += 1
            handler = self._handlers.get(msg.get_msgId())
            if handler is None:
                continue
            if self.config.signing_key is not None and not msg.get_signed():
                if handler == self._on_override:
                    self.counters["overrides_ignored"] += 1
                if handler in (self._on_override, self._on_param_set, self._on_command,
                               self._on_set_mode):  # fmt: skip
                    continue  # with a key, only signed messages may change the vehicle
            handler(msg, peer)
            self._outputs_cache = None  # overrides, params, arming or mode may have changed

    def _for_me(self, msg: Any) -> bool:
        return msg.target_system in (self._mav.srcSystem, 0) and msg.target_component in (
            self.config.compid,
            0,
        )

    def _on_override(self, msg: Any, peer: Peer) -> None:
        src = msg.get_srcSystem()
        if (
            src != self._gcs_sysid
            or msg.target_system != self._mav.srcSystem
            or msg.target_component not in (self.config.compid, 0)
            or self._override_timeout_s == 0.0
        ):
            self.counters["overrides_ignored"] += 1
            return
        self.counters["overrides_accepted"] += 1
        now = self._t
        for ch in range(1, NUM_RC + 1):
            value = getattr(msg, f"chan{ch}_raw")
            if ch <= 8:
                if value == _UINT16_MAX:
                    continue
                release = value == 0
            else:
                if value in (0, _UINT16_MAX):
                    continue
                release = value == _RELEASE_HIGH
            if release:
                self._overrides.pop(ch, None)
            else:
                self._overrides[ch] = (value, src, now)
        if self._awaiting_since is not None:
            self._awaiting_since = None
            self._free_run = True
            self.counters["fixes_answered"] += 1

    def _on_param_request_list(self, msg: Any, peer: Peer) -> None:
        if self._for_me(msg):
            for name in self._param_names:
                self._send(self._param_value_msg(name))

    def _on_param_request_read(self, msg: Any, peer: Peer) -> None:
        if not self._for_me(msg):
            return
        if 0 <= msg.param_index < len(self._param_names):
            name = self._param_names[msg.param_index]
        else:
            name = msg.param_id
        if name in self._params:  # ArduPilot does not answer an unknown name
            self._send(self._param_value_msg(name))

    def _on_param_set(self, msg: Any, peer: Peer) -> None:
        name = msg.param_id
        if (
            self._for_me(msg)
            and name in self._params
            and not self._set_param(name, msg.param_value)
        ):
            self._send(self._param_value_msg(name))  # refused: the unchanged value

    def _on_set_mode(self, msg: Any, peer: Peer) -> None:
        if msg.target_system != self._mav.srcSystem:
            return
        ok = bool(msg.base_mode & mav2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED) and (
            msg.custom_mode in self._modes
        )
        if ok:
            self._mode = msg.custom_mode
        self._ack(
            mav2.MAVLINK_MSG_ID_SET_MODE,
            mav2.MAV_RESULT_ACCEPTED if ok else mav2.MAV_RESULT_DENIED,
            msg,
        )

    def _on_request_data_stream(self, msg: Any, peer: Peer) -> None:
        if msg.target_system != self._mav.srcSystem:
            return
        if msg.req_stream_id == mav2.MAV_DATA_STREAM_ALL:
            names = [n for group in DATA_STREAM_GROUPS.values() for n in group]
        else:
            names = list(DATA_STREAM_GROUPS.get(msg.req_stream_id, ()))
        rate = msg.req_message_rate if msg.start_stop else 0
        for stream in self._streams:
            if stream.name in names:
                self._set_interval(stream, 1.0 / rate if rate > 0 else math.inf)

    def _set_interval(self, stream: _Stream, interval_s: float) -> None:
        stream.interval_s = interval_s
        stream.next_s = self._next_on_grid(interval_s)
        self._next_stream_s = min(s.next_s for s in self._streams)

    def _on_mission_request_list(self, msg: Any, peer: Peer) -> None:
        if msg.target_system == self._mav.srcSystem:
            self._send(
                mav2.MAVLink_mission_count_message(
                    msg.get_srcSystem(), msg.get_srcComponent(), 0, msg.mission_type
                )
            )

    def _mission_ack(self, msg: Any, result: int) -> None:
        self._send(
            mav2.MAVLink_mission_ack_message(
                msg.get_srcSystem(), msg.get_srcComponent(), result, msg.mission_type
            )
        )

    def _on_mission_count(self, msg: Any, peer: Peer) -> None:
        if msg.target_system == self._mav.srcSystem:
            # it flies no mission of its own: an empty one is accepted, others refused
            ok = msg.count == 0
            self._mission_ack(
                msg, mav2.MAV_MISSION_ACCEPTED if ok else mav2.MAV_MISSION_UNSUPPORTED
            )

    def _on_mission_clear_all(self, msg: Any, peer: Peer) -> None:
        if msg.target_system == self._mav.srcSystem:
            self._mission_ack(msg, mav2.MAV_MISSION_ACCEPTED)

    def _on_command(self, msg: Any, peer: Peer) -> None:
        if not self._for_me(msg):
            return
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
        elif cmd == mav2.MAV_CMD_COMPONENT_ARM_DISARM:
            self._armed = p1 >= 0.5
        elif cmd == mav2.MAV_CMD_DO_SET_MODE:
            if int(p1) & mav2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and int(p2) in self._modes:
                self._mode = int(p2)
            else:
                result = mav2.MAV_RESULT_DENIED
        elif cmd == mav2.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN and round(p1) == 1:
            then = lambda: self._start_fault(FaultSpec("reboot", None, 0.0))  # noqa: E731
        elif cmd == mav2.MAV_CMD_USER_1:
            then, result = self._command_fault(p1, p2, p3)
        else:
            result = mav2.MAV_RESULT_UNSUPPORTED
        self._ack(cmd, result, msg)
        if then is not None:
            then()

    def _command_interval(self, msg_id: int, interval_us: float) -> int:
        name = mav2.mavlink_map[msg_id].msgname if msg_id in mav2.mavlink_map else ""
        if name == "GPS_RAW_INT":  # its rate is the receiver's: only on / off
            self._gps_raw_enabled = interval_us != -1
            return mav2.MAV_RESULT_ACCEPTED
        for stream in self._streams:
            if stream.name == name:
                if interval_us == 0:
                    rate = {**DEFAULT_RATES_HZ, **dict(self.config.rates_hz)}[name]
                    interval_s = 1.0 / rate if rate > 0.0 else math.inf
                else:
                    interval_s = math.inf if interval_us < 0 else interval_us * 1e-6
                self._set_interval(stream, max(interval_s, self._dt))
                return mav2.MAV_RESULT_ACCEPTED
        return mav2.MAV_RESULT_DENIED

    def _one_shot(self, msg_id: int) -> Callable[[], None] | None:
        """The sender for REQUEST_MESSAGE of msg_id, or None when the vehicle has no such data."""
        if msg_id == mav2.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return self._send_autopilot_version
        if msg_id == mav2.MAVLINK_MSG_ID_HOME_POSITION:
            return self._send_home_position
        if msg_id == mav2.MAVLINK_MSG_ID_GPS_RAW_INT:
            fix = self._last_fix
            if fix is None:
                return None

            def send_fix() -> None:
                no_fix = "fix-loss" in self._faults
                self._send(self._gps_raw_int_msg(fix, fix.lat_deg, fix.lon_deg, no_fix))

            return send_fix
        name = mav2.mavlink_map[msg_id].msgname if msg_id in mav2.mavlink_map else ""
        return self._senders.get(name)

    def _command_fault(
        self, code: float, duration_s: float, magnitude: float
    ) -> tuple[Callable[[], None] | None, int]:
        kinds = {c: k for k, c in FAULT_CODES.items()}
        kind = kinds.get(round(code))
        if kind is None:
            return None, mav2.MAV_RESULT_DENIED
        if duration_s < 0:
            duration_s = math.inf
        try:
            spec = FaultSpec(kind, None, duration_s, magnitude)
        except ValueError:
            return None, mav2.MAV_RESULT_DENIED
        return (lambda: self._start_fault(spec)), mav2.MAV_RESULT_ACCEPTED
