"""The fake vehicle's configuration (every tunable with its unit and default) and the snapshot
tests read.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime

from fake_vehicle.faults import FaultSpec
from fake_vehicle.model import PROFILES, GpsConfig, GpsFix, State, Wind
from fake_vehicle.rc import NUM_RC

DEFAULT_RATES_HZ: dict[str, float] = {
    "HEARTBEAT": 1.0,
    "GLOBAL_POSITION_INT": 10.0,
    "ATTITUDE": 2.0,
    "VFR_HUD": 1.0,
    "SYS_STATUS": 1.0,
    "SYSTEM_TIME": 1.0,
    "RC_CHANNELS": 5.0,
    "SERVO_OUTPUT_RAW": 10.0,
    "MISSION_CURRENT": 1.0,
}
"""Stream rates (Hz of simulation time); GPS_RAW_INT goes out with every fix (GPS rate)."""

DEFAULT_HOME = (15.5530, 32.5330, 380.0, 0.0)
"""Default start (lat_deg, lon_deg, alt_m, heading_deg): Khartoum, the paper's road test."""


@dataclass(frozen=True)
class VehicleConfig:
    """Every tunable of the fake vehicle, with its unit and default."""

    outs: tuple[str, ...] = ("udpout:127.0.0.1:14550",)
    """MAVLink outputs: ``udpout:H:P``, ``udpin:H:P``, ``tcpin:H:P``, ``pty`` (port 0 = free)."""
    nmea_outs: tuple[str, ...] = ()
    """NMEA outputs ($GPRMC + $GPGGA at the GPS rate), same syntax."""
    servo_mcu: bool = False
    """The steering servo is driven by the servo controller firmware (firmware/) on a
    simulated ATmega328P, its UART on a pty (fake_vehicle.mcu), not by the RC mixing."""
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
    switch_channel: int = 7
    """The pilot's takeover switch channel (reported in RC_CHANNELS). Channel 8 is the mode
    switch (MODE_CH / FLTMODE_CH 8, at 1800 µs = slot 6, MANUAL), as in ArduPilot SITL."""
    switch_us: int = 1000
    """Its start position (µs): ≤ 1500 auto, > 1500 = the pilot has taken over."""
    rc_in_port: int | None = None
    """UDP port on 127.0.0.1 for the pilot's RC input, as SITL's (5501 + 10·instance): a
    datagram of 8 or 16 little-endian uint16 µs, channel 1 first, held until the next; 0 =
    any free port (``FakeVehicle.rc_in_port``); None = none."""
    signing_key: bytes | None = None
    """32-byte MAVLink 2 signing key: sign everything, accept only signed commands."""
    faults: tuple[FaultSpec, ...] = ()
    utc_start: datetime | None = None
    """UTC at simulation time 0 (SYSTEM_TIME, NMEA); None = the wall clock at start."""
    duration_s: float | None = None
    """Stop after this much simulation time (s); None = run until stopped."""
    mission: str | None = None
    """A QGC WPL 110 file stored as the vehicle's mission at start (home first); None = none."""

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
