"""Every tunable of gpsnav, with its unit and default, in one place.

A TOML file (``--config``) overrides these defaults; command-line flags override the file.
The file has top-level keys for the service and two tables, ``[guidance]`` (the law's
knobs, gpsnav.guidance.GuidanceParams) and ``[servo]`` (the steering channel's µs limits)::

    connect = "udpin:0.0.0.0:14550"
    channel = 1
    rate_hz = 10.0

    [guidance]
    gain = 0.5
    reach_radius_m = 3.0
    bearing = "great-circle"

    [servo]
    min_us = 1100
    trim_us = 1500
    max_us = 1900
    reversed = false

Leave ``channel`` and ``[servo]`` out to take them from the vehicle (RCMAP_* and RCn_*
parameters, else its MAV_TYPE): gpsnav.service.vehicle_setup.
"""

from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from gpsnav.guidance.law import GuidanceParams
from gpsnav.pwm.override import MANUAL_THRESHOLD_US, OVERRIDE_CHANNELS
from gpsnav.pwm.servo import ServoChannel

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib


DEFAULT_CHANNEL = 1
"""Steering channel when neither the flags nor the vehicle say (ArduPilot's RCMAP_ROLL)."""


class ConfigError(ValueError):
    """A config file or value that cannot be used; the message names the file and key."""


@dataclass(frozen=True)
class Config:
    """The navigator's settings (units in the names)."""

    # --- link -----------------------------------------------------------------------
    connect: str = "udpin:0.0.0.0:14550"
    """pymavlink connection string of the autopilot (udpin:, udpout:, tcp:, tcpin:, serial)."""
    baud: int = 57600
    """Serial baud rate when ``connect`` is a serial device."""
    nmea: str | None = None
    """Raw NMEA GPS source instead of GPS_RAW_INT: serial device, udpin:, tcp: or a file."""
    nmea_baud: int = 9600
    """Serial baud rate of the NMEA receiver."""
    source_system: int = 255
    """Our MAVLink system id: ArduPilot accepts overrides only from SYSID_MYGCS (255)."""
    source_component: int = 190
    """Our MAVLink component id (MAV_COMP_ID_MISSIONPLANNER, as a GCS)."""
    signing_key: str | None = None
    """MAVLink 2 signing key: 64 hex digits, @FILE, or a passphrase (SHA-256 as MAVProxy)."""
    require_signed: bool = False
    """Ignore unsigned input (needs ``signing_key``)."""
    heartbeat_timeout_s: float = 30.0
    """How long to wait for the autopilot's first heartbeat at start (s)."""

    # --- what to drive --------------------------------------------------------------
    channel: int | None = None
    """RC channel of the rudder / steering servo (1..18); None = from the vehicle."""
    servo: ServoChannel | None = None
    """The steering channel's min / trim / max (µs) and reversal; None = the vehicle's RCn_*."""
    throttle_channel: int | None = None
    """RC channel of the throttle; None = RCMAP_THROTTLE when ``throttle_pwm_us`` is set."""
    throttle_pwm_us: int | None = None
    """Cruise throttle (µs) held while navigating; None = leave throttle to the pilot."""
    turn_throttle_pwm_us: int | None = None
    """Throttle (µs) instead of the cruise one while the heading error is large; None = off."""
    turn_error_deg: float = 45.0
    """|Heading error| (deg) at or above which ``turn_throttle_pwm_us`` is sent."""
    set_mode: str | None = None
    """ArduPilot mode (e.g. MANUAL) to set at start; None = leave the vehicle's mode alone."""
    arm: bool = False
    """Arm the vehicle at start (opt-in: bench tests and dry runs)."""

    # --- the law ----------------------------------------------------------------------
    guidance: GuidanceParams = field(default_factory=GuidanceParams)

    # --- service timing and failsafes (seconds of the service's clock) ----------------
    rate_hz: float = 10.0
    """Override refresh rate (Hz); ArduPilot drops an override after RC_OVERRIDE_TIME (3 s)."""
    gps_timeout_s: float = 1.0
    """No fix for this long (s) = fix lost: rudder to neutral."""
    release_after_s: float = 1.0
    """After a fix loss, hold neutral this long (s) more, then release the channel."""
    link_timeout_s: float = 3.0
    """No heartbeat for this long (s) = link lost: stop sending until it returns."""
    switch_channel: int = 8
    """Pilot's takeover switch channel in RC_CHANNELS (1..18)."""
    switch_threshold_us: int = MANUAL_THRESHOLD_US
    """Switch pulse above this (µs) = the pilot has taken over (the paper's 1.5 ms)."""
    resume: bool = True
    """Resume navigating when the switch returns; False = stop for good at a takeover."""
    release_repeats: int = 5
    """The release value is sent this many times, so a lost packet cannot keep the servo."""
    release_spacing_s: float = 0.02
    """Wall-clock gap (s) between the repeated release messages at exit."""
    orbit_turn_deg: float = 540.0
    """Net course change (deg, ≥ 360) without getting closer after which the active target is
    given up, logged and listed in the summary (gpsnav.guidance.orbit): 1.5 turns."""
    orbit_progress_m: float = 1.0
    """Getting this much (m) closer to the target restarts the orbit guard's count."""
    far_start_m: float = 50_000.0
    """Refuse to start when waypoint 0 is farther than this (m) from the vehicle's first fix
    (a lat/lon swap, the wrong file)."""
    allow_far_start: bool = False
    """Start even when waypoint 0 is farther than ``far_start_m``."""

    # --- records ----------------------------------------------------------------------
    telemetry_csv: str | None = None
    """Write one CSV row per fix here (time, position, course, target, error, byte, PWM…)."""
    tlog: str | None = None
    """Write the MAVLink traffic, both directions, as a .tlog here."""

    def __post_init__(self) -> None:
        for name in ("channel", "switch_channel"):
            value = getattr(self, name)
            if value is not None and not 1 <= value <= OVERRIDE_CHANNELS:
                raise ConfigError(f"{name} = {value}: RC channels are 1..{OVERRIDE_CHANNELS}")
        if self.throttle_channel is not None:
            if not 1 <= self.throttle_channel <= OVERRIDE_CHANNELS:
                raise ConfigError(f"throttle_channel = {self.throttle_channel}: not 1..18")
            if self.throttle_channel == self.channel:
                raise ConfigError("throttle_channel must differ from the steering channel")
            if self.throttle_pwm_us is None:
                raise ConfigError("throttle_channel needs throttle_pwm_us")
        for name in ("throttle_pwm_us", "turn_throttle_pwm_us"):
            value = getattr(self, name)
            if value is not None and not 800 <= value <= 2200:
                raise ConfigError(f"{name} = {value}: not 800..2200 µs")
        if self.turn_throttle_pwm_us is not None and self.throttle_pwm_us is None:
            raise ConfigError("turn_throttle_pwm_us needs throttle_pwm_us")
        if not 0 < self.turn_error_deg <= 180:
            raise ConfigError(f"turn_error_deg = {self.turn_error_deg}: not in (0, 180]")
        for name in ("rate_hz", "gps_timeout_s", "link_timeout_s", "heartbeat_timeout_s"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.release_after_s < 0 or self.release_repeats < 1:
            raise ConfigError("release_after_s must be >= 0 and release_repeats >= 1")
        if self.orbit_turn_deg < 360 or self.orbit_progress_m <= 0 or self.far_start_m <= 0:
            raise ConfigError("orbit_turn_deg must be >= 360, orbit_progress_m and far_start_m > 0")
        if self.require_signed and not self.signing_key:
            raise ConfigError("require_signed needs a signing_key")
        if not (0 < self.source_system < 256 and 0 <= self.source_component < 256):
            raise ConfigError("source_system must be 1..255 and source_component 0..255")

    @property
    def refresh_period_s(self) -> float:
        """Seconds between override refreshes."""
        return 1.0 / self.rate_hz

    def with_output_defaults(self) -> Config:
        """This config with an unset steering channel and servo filled by the defaults."""
        if self.channel is not None and self.servo is not None:
            return self
        return replace(
            self, channel=self.channel or DEFAULT_CHANNEL, servo=self.servo or ServoChannel()
        )


_NESTED: dict[str, type] = {"guidance": GuidanceParams, "servo": ServoChannel}


def _build(cls: type, table: dict[str, Any], where: str) -> Any:
    """Instantiate a config dataclass from a TOML table, refusing unknown keys."""
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(table) - known)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {', '.join(unknown)}")
    try:
        return cls(**table)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: {exc}") from None


def load_config(path: str | Path, base: Config | None = None) -> Config:
    """Read a TOML file over ``base`` (default: the defaults); errors name file and key."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc.strerror}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    base = base or Config()
    changes: dict[str, Any] = {}
    for key, value in data.items():
        if key in _NESTED:
            if not isinstance(value, dict):
                raise ConfigError(f"{path}: [{key}] must be a table")
            nested = getattr(base, key)
            current = dataclasses.asdict(nested) if nested is not None else {}
            current.update(value)
            changes[key] = _build(_NESTED[key], current, f"{path} [{key}]")
        else:
            changes[key] = value
    known = {f.name for f in fields(Config)}
    unknown = sorted(set(changes) - known)
    if unknown:
        raise ConfigError(f"{path}: unknown key(s) {', '.join(unknown)}")
    try:
        return replace(base, **changes)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{path}: {exc}") from None
