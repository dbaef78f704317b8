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
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

from gpsnav.guidance.law_params import GuidanceParams
from gpsnav.guidance.track_params import TrackParams
from gpsnav.pwm.override import OVERRIDE_CHANNELS
from gpsnav.pwm.servo import ServoChannel
from gpsnav.pwm.speed import SpeedParams
from gpsnav.pwm.takeover import MANUAL_THRESHOLD_US, VALID_PULSE_US
from gpsnav.tunable import check_ranges, tunable

PULSE_MIN_US, PULSE_MAX_US = VALID_PULSE_US
DEFAULT_CHANNEL = 1
"""Steering channel when neither the flags nor the vehicle say (ArduPilot's RCMAP_ROLL)."""


AUTOPILOT_OUTPUTS = ("auto", "rc-override", "manual-control")
"""The ``output`` values that steer through the autopilot (gpsnav.link.output)."""


class ConfigError(ValueError):
    """A config file or value that cannot be used; the message names the file and key."""


@dataclass(frozen=True)
class Config:
    """The navigator's settings (units in the names). Each field carries its unit, range,
    help and flag (gpsnav.tunable); the ``run`` / ``sim`` flags are built from them."""

    # --- link -----------------------------------------------------------------------
    connect: str = tunable(
        "udpin:0.0.0.0:14550", help="autopilot: udpin:H:P, udpout:H:P, tcp:H:P, tcpin:H:P, "
        "/dev/ttyUSB0", flag="--connect", metavar="URL", group="link", commands=("run",),
    )  # fmt: skip
    """pymavlink connection string of the autopilot (udpin:, udpout:, tcp:, tcpin:, serial)."""
    baud: int = tunable(
        57600, help="serial baud rate of --connect", units="bit/s", min=1, flag="--baud",
        group="link", commands=("run",),
    )  # fmt: skip
    """Serial baud rate when ``connect`` is a serial device (MAVProxy's and ArduPilot's)."""
    nmea: str | None = tunable(
        None, help="GPS from NMEA: /dev/ttyACM0, udpin:, tcp:, FILE", flag="--nmea",
        metavar="SRC", group="link", commands=("run",), default_text="GPS_RAW_INT",
    )  # fmt: skip
    """Raw NMEA GPS source instead of GPS_RAW_INT: serial device, udpin:, tcp: or a file."""
    nmea_baud: int = tunable(
        9600, help="serial baud rate of --nmea", units="bit/s", min=1, flag="--nmea-baud",
        group="link", commands=("run",),
    )  # fmt: skip
    """Serial baud rate of the NMEA receiver (most current receivers start at 9600)."""
    gps: str = tunable(
        "mavlink", help="GPS from the autopilot's GPS_RAW_INT, or from gpsd: gpsd[:HOST[:PORT]]",
        flag="--gps", metavar="SRC", group="link", commands=("run",),
    )  # fmt: skip
    """``mavlink`` (GPS_RAW_INT) or ``gpsd``, ``gpsd:HOST``, ``gpsd:HOST:PORT`` (TCP 2947);
    ``nmea`` set wins over ``mavlink``."""
    output: str = tunable(
        "auto", help="auto (what the autopilot takes), rc-override, manual-control (PX4), or "
        "duty-serial:DEVICE[,BAUD]: the servo controller of firmware/, no autopilot",
        flag="--output", metavar="OUT", group="output", commands=("run",),
    )  # fmt: skip
    """Where the steering goes: ``auto`` (RC_CHANNELS_OVERRIDE to ArduPilot; to PX4 what its
    COM_RC_IN_MODE and RC map take), ``rc-override``, ``manual-control`` (MAVLink
    MANUAL_CONTROL, PX4 only), or the paper's serial line to the servo controller
    (``duty-serial:/dev/ttyUSB0[,57600]``; GPS from ``nmea`` or ``gps = "gpsd…"``, no MAVLink
    at all)."""
    source_system: int = tunable(
        255, help="our MAVLink system id", min=1, max=255, flag="--sysid", group="output",
    )  # fmt: skip
    """Our MAVLink system id: ArduPilot accepts overrides only from SYSID_MYGCS (255)."""
    source_component: int = tunable(
        191, help="our MAVLink component id", min=1, max=255, flag="--compid", group="output",
    )  # fmt: skip
    """Our MAVLink component id: MAV_COMP_ID_ONBOARD_COMPUTER (191), a companion computer; the
    heartbeat says MAV_TYPE_ONBOARD_CONTROLLER. ArduPilot and PX4 take the override by the
    system id alone, so the component is free to say what gpsnav is."""
    signing_key: str | None = tunable(
        None, help="MAVLink 2 signing key", flag="--signing-key",
        metavar="HEX|@FILE|PASSPHRASE", group="safety", default_text="unsigned",
    )  # fmt: skip
    """MAVLink 2 signing key: 64 hex digits, @FILE, or a passphrase (SHA-256 as MAVProxy)."""
    require_signed: bool = tunable(
        False, help="ignore unsigned input", flag="--require-signed", group="safety",
    )  # fmt: skip
    """Ignore unsigned input (needs ``signing_key``)."""
    heartbeat_timeout_s: float = tunable(
        30.0, help="wait this long for the first heartbeat at start", units="s", min=0,
        min_open=True, flag="--heartbeat-timeout", metavar="S", group="safety",
    )  # fmt: skip
    """How long to wait for the autopilot's first heartbeat at start (s)."""

    # --- the mission ----------------------------------------------------------------
    mission: str | None = tunable(
        None, help="what to fly: a .waypoints, .plan, .gpx or lat,lon .csv file, or "
        "'vehicle': the autopilot's own mission, downloaded at start", flag="--mission",
        metavar="FILE|vehicle", group="mission",
        default_text="vehicle (run); the bundled Khartoum loop (sim)",
    )  # fmt: skip
    """A mission file, or ``"vehicle"`` / None: the autopilot's mission (MAVLink mission
    protocol), downloaded after the first heartbeat and followed when a new one is uploaded
    (``gpsnav sim``: None is the bundled loop, uploaded to the fake vehicle first)."""
    start_at: int | None = tunable(
        None, help="the vehicle's mission: start at this item (its seq on the vehicle)",
        min=0, flag="--start-at", metavar="N", group="mission",
        default_text="the autopilot's current item",
    )  # fmt: skip
    """First item (seq on the vehicle) of the vehicle's mission to fly; None = the autopilot's
    current item (MISSION_CURRENT: resume where the pilot left AUTO). A file ignores it."""

    # --- what to drive --------------------------------------------------------------
    channel: int | None = tunable(
        None, help="steering/rudder RC channel", min=1, max=OVERRIDE_CHANNELS,
        flag="--channel", metavar="N", group="output", default_text="the vehicle's RCMAP",
    )  # fmt: skip
    """RC channel of the rudder / steering servo (1..18); None = from the vehicle."""
    servo: ServoChannel | None = tunable(
        None, help="the steering channel's min / trim / max (µs) and reversal",
        no_flag="a table: [servo] in --config; unset, the vehicle's RCn_MIN/TRIM/MAX/REVERSED",
    )  # fmt: skip
    """The steering channel's min / trim / max (µs) and reversal; None = the vehicle's RCn_*."""
    throttle_channel: int | None = tunable(
        None, help="throttle RC channel", min=1, max=OVERRIDE_CHANNELS,
        flag="--throttle-channel", metavar="N", group="output",
        default_text="RCMAP_THROTTLE",
    )  # fmt: skip
    """RC channel of the throttle; None = RCMAP_THROTTLE when the throttle is driven
    (``throttle_pwm_us`` or ``speed_mps``)."""
    throttle_pwm_us: int | None = tunable(
        None, help="cruise throttle", units="µs", min=PULSE_MIN_US, max=PULSE_MAX_US,
        flag="--throttle-pwm", metavar="US", group="output", default_text="the pilot's",
    )  # fmt: skip
    """Cruise throttle (µs) held while navigating, open loop; None = leave throttle to the
    pilot. Given with ``speed_mps``: the throttle taken to give that speed, the speed
    controller's first guess (its feed-forward), as ArduPilot's CRUISE_THROTTLE is to
    CRUISE_SPEED."""
    speed_mps: float | None = tunable(
        None, help="hold this speed: ground speed by a PI on the throttle (a plane in "
        "FBWB/CRUISE: its airspeed demand); the mission's DO_CHANGE_SPEED items change it",
        units="m/s", min=0, min_open=True, flag="--speed", metavar="MPS", group="output",
        default_text="none: --throttle-pwm, or the pilot's throttle",
    )  # fmt: skip
    """Speed (m/s) held while navigating, closed loop (gpsnav.pwm.speed): a rover's or
    boat's GPS ground speed through the throttle (PX4: MANUAL_CONTROL z or its throttle
    channel); ArduPlane in FBWB / CRUISE: the airspeed the throttle stick demands. A
    mission's DO_CHANGE_SPEED sets it from that item on. None = open loop (``throttle_pwm_us``)
    or the pilot's throttle."""
    speed: SpeedParams = tunable(
        default_factory=SpeedParams, help="the speed controller's knobs",
        no_flag="a table: [speed] in --config",
    )  # fmt: skip
    turn_throttle_pwm_us: int | None = tunable(
        None, help="throttle in sharp turns", units="µs", min=PULSE_MIN_US, max=PULSE_MAX_US,
        flag="--turn-throttle-pwm", metavar="US", group="output", default_text="the cruise one",
    )  # fmt: skip
    """Throttle (µs) instead of the cruise one while the heading error is large; None = off."""
    turn_error_deg: float = tunable(
        45.0, help="sharp turn: |heading error| at or above this", units="deg", min=0,
        max=180, min_open=True, flag="--turn-error", metavar="DEG", group="output",
    )  # fmt: skip
    """|Heading error| (deg) at or above which ``turn_throttle_pwm_us`` is sent."""
    set_mode: str | None = tunable(
        None, help="set this ArduPilot or PX4 mode at start (MANUAL)", flag="--mode",
        metavar="NAME", group="output", default_text="leave the mode alone",
    )  # fmt: skip
    """Mode (ArduPilot's or PX4's name, e.g. MANUAL) to set at start; None = leave it alone."""
    arm: bool = tunable(False, help="arm the vehicle at start", flag="--arm", group="output")
    """Arm the vehicle at start (opt-in: bench tests and dry runs)."""
    arm_timeout_s: float = tunable(
        60.0, help="with --arm: keep asking while the pre-arm checks refuse", units="s",
        min=0, min_open=True, flag="--arm-timeout", metavar="S", group="output",
    )  # fmt: skip
    """With ``arm``: keep asking while the pre-arm checks refuse, for this long (s)."""

    # --- the law ----------------------------------------------------------------------
    law: str = tunable(
        "paper", help="guidance law: the paper's (steer at the waypoint), or track (L1 on a "
        "path through every waypoint, gpsnav.guidance.track)", choices=("paper", "track"),
        flag="--law", group="track law (--law track)",
    )  # fmt: skip
    """Which law steers: "paper" (gpsnav.guidance.law) or "track" (gpsnav.guidance.track)."""
    bank_limit_deg: float = tunable(
        30.0, help="a plane steered by bank (ArduPlane FBWA, FBWB, CRUISE; PX4 STABILIZED, "
        "ALTCTL): the deflection limit is this bank angle (at most the autopilot's "
        "ROLL_LIMIT_DEG; PX4's FW_R_LIM)", units="deg",
        min=1, max=80, flag="--bank-limit-deg", metavar="DEG", group="track law (--law track)",
    )  # fmt: skip
    """Where the roll stick commands a bank (ArduPlane's stabilised modes; the track law),
    its deflection limit is this bank (deg), never above the autopilot's own limit (read at
    start): duty 127 ± 127 · φ / ROLL_LIMIT_DEG, prior turn radius V² / (g tan φ). A PX4
    fixed wing in STABILIZED or ALTCTL banks FW_MAN_R_MAX at full stick: duty 127 ± 127 · φ /
    FW_MAN_R_MAX, φ at most FW_R_LIM. Lower
    turns wider and gentler; higher turns tighter on a shorter path. The rudder and ground
    steering keep the paper's ±limit."""
    guidance: GuidanceParams = tunable(
        default_factory=GuidanceParams, help="the law's knobs",
        no_flag="a table: [guidance] in --config; each of its fields has its own flag",
    )  # fmt: skip
    track: TrackParams = tunable(
        default_factory=TrackParams, help="the track law's own knobs (reach, limit: guidance)",
        no_flag="a table: [track] in --config; its main fields have their own flags",
    )  # fmt: skip

    # --- service timing and failsafes (seconds of the service's clock) ----------------
    rate_hz: float = tunable(
        10.0, help="override refresh rate", units="Hz", min=0, min_open=True, flag="--rate",
        metavar="HZ", group="output",
    )  # fmt: skip
    """Override refresh rate (Hz); ArduPilot drops an override after RC_OVERRIDE_TIME (3 s)."""
    gps_timeout_s: float = tunable(
        1.0, help="fix lost (rudder neutral) after no fix for this long", units="s", min=0,
        min_open=True, flag="--gps-timeout", metavar="S", group="safety",
    )  # fmt: skip
    """No fix for this long (s) = fix lost: rudder to neutral."""
    release_after_s: float = tunable(
        1.0, help="after a fix loss, hold neutral this long more, then release", units="s",
        min=0, no_flag="a failsafe timing: set it in --config",
    )  # fmt: skip
    """After a fix loss, hold neutral this long (s) more, then release the channel."""
    link_timeout_s: float = tunable(
        3.0, help="link lost (stop sending) after no heartbeat for this long", units="s",
        min=0, min_open=True, flag="--link-timeout", metavar="S", group="safety",
    )  # fmt: skip
    """No heartbeat for this long (s) = link lost: stop sending until it returns."""
    fix_max_speed_mps: float = tunable(
        100.0, help="a fix implying (or reporting) a faster move than this is implausible: "
        "counted, logged, never steered on", units="m/s", min=0, min_open=True,
        flag="--fix-max-speed", metavar="MPS", group="safety",
    )  # fmt: skip
    """Fastest credible ground speed (m/s): a fix further from the last good one than this
    speed allows (plus receiver noise), or reporting more, is refused (gpsnav.guidance.
    plausibility)."""
    switch_channel: int | None = tunable(
        None, help="pilot's takeover switch channel", min=1, max=OVERRIDE_CHANNELS,
        flag="--switch-channel", metavar="N", group="safety",
        default_text="none: the pilot's mode switch hands back",
    )  # fmt: skip
    """Pilot's takeover switch channel in RC_CHANNELS (1..18); None = none (the pilot's own
    mode switch hands the vehicle back: leaving MANUAL is standby). Refused at start when it
    is the vehicle's mode channel (MODE_CH / FLTMODE_CH); counted only once it has been seen
    low (one high from the start is no takeover: the pilot hands over by moving it low)."""
    switch_threshold_us: int = tunable(
        MANUAL_THRESHOLD_US, help="switch pulse above this = the pilot has taken over",
        units="µs", no_flag="the paper's 1.5 ms; set it in --config",
    )  # fmt: skip
    """Switch pulse above this (µs) = the pilot has taken over (the paper's 1.5 ms)."""
    resume: bool = tunable(
        True, help="stop for good at a takeover", flag="--no-resume", group="safety",
        default_text="resume when the switch returns",
    )  # fmt: skip
    """Resume navigating when the switch returns; False = stop for good at a takeover."""
    release_repeats: int = tunable(
        5, help="send the release value this many times", min=1,
        no_flag="the exit protocol: set it in --config",
    )  # fmt: skip
    """The release value is sent this many times, so a lost packet cannot keep the servo."""
    release_spacing_s: float = tunable(
        0.02, help="wall-clock gap between the repeated releases at exit", units="s", min=0,
        no_flag="the exit protocol: set it in --config",
    )  # fmt: skip
    """Wall-clock gap (s) between the repeated release messages at exit."""
    orbit_turn_deg: float = tunable(
        540.0, help="give a target up after this net course change without getting closer",
        units="deg", min=360, no_flag="a failsafe: set it in --config",
    )  # fmt: skip
    """Net course change (deg, ≥ 360) without getting closer after which the active target is
    given up, logged and listed in the summary (gpsnav.guidance.orbit): 1.5 turns."""
    orbit_progress_m: float = tunable(
        1.0, help="getting this much closer restarts the orbit guard's count", units="m",
        min=0, min_open=True, no_flag="a failsafe: set it in --config",
    )  # fmt: skip
    """Getting this much (m) closer to the target restarts the orbit guard's count."""
    far_start_m: float = tunable(
        50_000.0, help="refuse to start when waypoint 0 is farther than this", units="m",
        min=0, min_open=True, no_flag="a failsafe: set it in --config",
    )  # fmt: skip
    """Refuse to start when waypoint 0 is farther than this (m) from the vehicle's first fix
    (a lat/lon swap, the wrong file)."""
    allow_far_start: bool = tunable(
        False, help="start even when waypoint 0 is farther than far_start_m from the vehicle",
        flag="--allow-far-start", group="safety",
    )  # fmt: skip
    """Start even when waypoint 0 is farther than ``far_start_m``."""
    on_complete: str = tunable(
        "auto", help="at the mission's end set this mode, confirmed, then release: auto = as "
        "the vehicle's AUTO ends (rover HOLD, boat and plane LOITER, PX4 AUTO.LOITER)",
        choices=("auto", "release", "hold", "loiter", "rtl"), flag="--on-complete",
        group="safety",
    )  # fmt: skip
    """Mode the vehicle is left in when the mission is complete (or every target left is given
    up), set and confirmed by heartbeat before the release (gpsnav.service.ending); "release"
    only releases. A mode not confirmed within a few seconds is logged, and released anyway."""
    on_gcs_loss: str = tunable(
        "auto", help="when the operator's GCS falls silent: auto = the vehicle's own GCS "
        "failsafe (FS_GCS_ENABLE/FS_ACTION, NAV_DLL_ACT), when it is on", choices=(
            "auto", "hold", "rtl", "release", "ignore"), flag="--on-gcs-loss", group="safety",
    )  # fmt: skip
    """What gpsnav does once the operator's ground station (a MAV_TYPE_GCS heartbeat not ours)
    has been silent for the timeout: the mode the vehicle's failsafe would set, then release
    and stop (gpsnav.service.gcs_failsafe). No GCS ever heard: nothing."""
    gcs_timeout_s: float | None = tunable(
        None, help="the operator's GCS counts as lost after this long silent", units="s",
        min=0, min_open=True, flag="--gcs-timeout", metavar="S", group="safety",
        default_text="the vehicle's FS_GCS_TIMEOUT / COM_DL_LOSS_T",
    )  # fmt: skip
    """Silence (s) after which the operator's GCS is lost; None = the vehicle's timeout."""

    # --- records ----------------------------------------------------------------------
    telemetry_csv: str | None = tunable(
        None, help="one CSV row per fix", flag="--telemetry", metavar="CSV", group="records",
        default_text="none",
    )  # fmt: skip
    """Write one CSV row per fix here (time, position, course, target, error, byte, PWM…)."""
    tlog: str | None = tunable(
        None, help="MAVLink traffic, both directions", flag="--tlog", metavar="FILE",
        group="records", default_text="none",
    )  # fmt: skip
    """Write the MAVLink traffic, both directions, as a .tlog here."""
    summary_json: str | None = tunable(
        None, help="write the summary as JSON", flag="--json", metavar="OUT", group="records",
        default_text="none",
    )  # fmt: skip
    """Write the run's summary (waypoints reached, events, counts) as JSON here at the end."""
    log_level: str = tunable(
        "info", help="log detail (-v -v: debug, -q: warning)",
        choices=("debug", "info", "warning"), flag="--log-level", group="records",
    )  # fmt: skip
    """What is logged (to stderr: the journal under systemd): "info" says every state change
    and the set-up's choices; "warning" only problems; "debug" every message."""

    # --- mission file -------------------------------------------------------------------
    gpx_route: str | None = tunable(
        None, help="the GPX route (or track) to fly, by name or number from 1",
        flag="--route", metavar="NAME|N", group="mission file", default_text="the first",
    )  # fmt: skip
    """Which route of a GPX file with several to fly (its ``<name>`` or its number, 1 the
    first); with ``gpx_points`` = track, which track. Not used by other formats."""
    gpx_points: str = tunable(
        "auto", help="what a GPX file flies: auto = the route, else the waypoints, else "
        "the track", choices=("auto", "route", "waypoints", "track"), flag="--gpx-points",
        group="mission file",
    )  # fmt: skip
    """Which points of a GPX file are the mission: ``auto`` (route points, else waypoints,
    else track points), or one kind (refused when the file has none)."""

    def __post_init__(self) -> None:
        check_ranges(self, ConfigError)
        if self.throttle_channel is not None:
            if self.throttle_channel == self.channel:
                raise ConfigError("throttle_channel must differ from the steering channel")
            if not self.drives_throttle:
                raise ConfigError("throttle_channel needs throttle_pwm_us or speed_mps")
        if self.turn_throttle_pwm_us is not None and self.throttle_pwm_us is None:
            raise ConfigError("turn_throttle_pwm_us needs throttle_pwm_us")
        if self.turn_throttle_pwm_us is not None and self.speed_mps is not None:
            raise ConfigError(
                "turn_throttle_pwm_us is the open-loop turn throttle; with speed_mps the "
                "speed is held in the turns too: give one"
            )
        if self.gps != "mavlink" and self.gps != "gpsd" and not self.gps.startswith("gpsd:"):
            raise ConfigError(f"gps = {self.gps!r}: mavlink or gpsd[:HOST[:PORT]]")
        if self.nmea and self.gps != "mavlink":
            raise ConfigError("nmea and gpsd are two GPS sources: choose one")
        if self.output not in AUTOPILOT_OUTPUTS:
            if not self.output.startswith("duty-serial:"):
                raise ConfigError(
                    f"output = {self.output!r}: {', '.join(AUTOPILOT_OUTPUTS)} or "
                    "duty-serial:DEVICE[,BAUD]"
                )
            if not self.external_gps:
                raise ConfigError("output duty-serial has no autopilot: GPS from nmea or gpsd")
            if self.drives_throttle:
                raise ConfigError(
                    "output duty-serial drives one servo, the steering: throttle_pwm_us / "
                    "speed_mps cannot go out on it"
                )
        if self.require_signed and not self.signing_key:
            raise ConfigError("require_signed needs a signing_key")
        within_m = self.track.cut_within_m
        if within_m is not None and within_m >= self.guidance.reach_radius_m:
            raise ConfigError(
                f"cut_within_m {within_m:g} must be below the reach radius "
                f"{self.guidance.reach_radius_m:g} m (the corner is passed inside its area)"
            )

    @property
    def drives_throttle(self) -> bool:
        """True when gpsnav drives the throttle: open loop or holding a speed."""
        return self.throttle_pwm_us is not None or self.speed_mps is not None

    @property
    def external_gps(self) -> bool:
        """GPS from NMEA or gpsd, not from the autopilot's GPS_RAW_INT."""
        return bool(self.nmea) or self.gps != "mavlink"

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


_NESTED: dict[str, type] = {
    "guidance": GuidanceParams,
    "track": TrackParams,
    "servo": ServoChannel,
    "speed": SpeedParams,
}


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
    if sys.version_info >= (3, 11):  # imported here: `gpsnav --help` reads no file
        import tomllib
    else:  # pragma: no cover - Python 3.10
        import tomli as tomllib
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
