"""What the navigator learns from (and asks of) the autopilot before it steers.

Pure decisions: which RC channels to drive and their µs limits (from ArduPilot's
``RCMAP_*`` and ``RCn_*`` parameters, else from the HEARTBEAT's MAV_TYPE), whether the
vehicle's mode and arming let RC steer it (HEARTBEAT ``base_mode`` / ``custom_mode``), what
the ground-station id parameters say, and how fast the vehicle's clock runs against the
wall (SITL ``--speedup``). A PX4 (autopilot 12) is asked its own parameters instead and may
be steered by MANUAL_CONTROL (gpsnav.service.px4). Two small coroutines send the opt-in
``--mode`` / ``--arm`` commands over a MavlinkLink.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass

from gpsnav.config import DEFAULT_CHANNEL, Config, ConfigError
from gpsnav.guidance.track_roll import RollResponse
from gpsnav.link.heartbeat import Heartbeat
from gpsnav.link.mavlink import MavlinkLink, mavlink2, mavutil
from gpsnav.pwm.duty import NEUTRAL_BYTE
from gpsnav.pwm.override import OVERRIDE_CHANNELS
from gpsnav.pwm.servo import ServoChannel
from gpsnav.service import px4, roll_setup

log = logging.getLogger("gpsnav.service")

Params = Mapping[str, float | None]
"""Parameter name → value read from the vehicle, None when it did not answer."""

GROUND_TYPES = frozenset({mavlink2.MAV_TYPE_GROUND_ROVER, mavlink2.MAV_TYPE_SURFACE_BOAT})
"""MAV_TYPEs that run ArduPilot Rover: they steer on the roll channel and need throttle."""
FIXED_WING_TYPES = frozenset({mavlink2.MAV_TYPE_FIXED_WING})
"""MAV_TYPEs whose rudder is the yaw channel (ArduPilot Plane)."""

RCMAP_DEFAULTS = {"RCMAP_ROLL": 1, "RCMAP_PITCH": 2, "RCMAP_THROTTLE": 3, "RCMAP_YAW": 4}
"""ArduPilot's default RC input map, used when the vehicle does not answer."""
RCMAP_PARAMS = ("RCMAP_ROLL", "RCMAP_YAW", "RCMAP_THROTTLE")
GCS_ID_PARAMS = ("SYSID_MYGCS", "MAV_GCS_SYSID")
"""The ground-station id under both names: ArduPilot ≤ 4.6, and 4.7 and later."""
MODE_CHANNEL_PARAMS = {"rover": "MODE_CH", "plane": "FLTMODE_CH"}
"""The parameter naming the pilot's mode-switch channel, per vehicle family."""
THROTTLE_DEAD_ZONE_US = 30
"""ArduPilot's default throttle dead zone either side of trim (RC3_DZ, µs)."""

RC_STEERED_MODES = {
    "rover": frozenset({"MANUAL", "ACRO", "STEERING"}),
    "plane": frozenset(
        {"MANUAL", "STABILIZE", "TRAINING", "ACRO", "FBWA", "FBWB", "CRUISE", "AUTOTUNE"}
    ),
}
"""ArduPilot modes in which the RC input (so the override) steers the vehicle."""

RATIO_WINDOW_S = 2.0
"""Wall seconds of (vehicle time, wall time) samples the clock ratio is measured over."""
RATIO_MIN_SPAN_S = 0.3
"""Wall seconds of samples needed before a ratio is reported."""
RATIO_REPORT_CHANGE = 0.1
"""A new ratio is reported when it differs from the last one by more than this fraction."""
SPEEDUP_MIN_RATIO = 1.1
"""Below this vehicle/wall ratio the vehicle counts as real time (no refresh scaling)."""
SPEEDUP_REFRESH_MARGIN = 1.25
"""A fast vehicle's refresh is this much above rate_hz × ratio, so tick jitter stays ≥ rate."""
PARAM_READ_TIMEOUT_S = 1.0
"""Wait (s) for each parameter at start, over all its attempts. Every parameter gpsnav may
need is asked for at once, so a vehicle that never answers costs this once, not per batch."""
PLANE_RUDDER_MODES = frozenset({"MANUAL"})
"""Plane modes in which the sticks move the surfaces directly: the rudder turns the plane
(the paper's plane has no ailerons). In every other RC-steered mode (FBWA, FBWB, CRUISE,
STABILIZE …) the roll stick commands a bank angle or rate, and banking turns it."""
COMMAND_TIMEOUT_S = 2.0
"""Wait (s) for the COMMAND_ACK of --mode / --arm, per attempt."""
PX4_MODE_WAIT_S = 1.5
"""Wait (s) for a PX4 heartbeat in the mode just set (PX4 sends them at 1 Hz)."""
PX4_MODE_ATTEMPTS = 3
"""Times the PX4 mode is asked again while its heartbeat does not show it."""


# --- channels ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Outputs:
    """The channels to drive, their limits, and one line per choice saying why."""

    channel: int
    servo: ServoChannel
    throttle_channel: int | None
    notes: tuple[str, ...]
    warnings: tuple[str, ...] = ()
    plane_stick: str | None = None
    """For a plane whose channel gpsnav chose: "roll" or "rudder", the stick it steers with
    (a mode that turns on the other one is no mode gpsnav steers in); None otherwise."""
    kind: str = "rc-override"
    """The steering output: rc-override or manual-control (gpsnav.link.output)."""
    hold: tuple[tuple[int, int], ...] = ()
    """RC override to PX4: (channel, µs) of the other sticks, held centred."""
    bank: tuple[int, float] | None = None
    """On a stick that commands a bank: (the deflection limit in byte steps, the bank in
    deg it commands); None: the paper's limit."""
    roll: RollResponse | None = None
    """On a stick that commands a bank: the autopilot's roll response (roll_setup)."""
    l1_period_s: float | None = None
    """On a stick that commands a bank: the autopilot's own tracking period (s, roll_setup)."""


ROLL_LIMIT_PARAMS = ("ROLL_LIMIT_DEG", "LIM_ROLL_CD")
"""ArduPlane's bank limit: ROLL_LIMIT_DEG (deg, 4.5 on), LIM_ROLL_CD (centidegrees, before)."""


def roll_limit_deg(params: Params) -> tuple[float | None, str]:
    """ArduPlane's own bank limit (deg) from its parameters, and which one said so."""
    deg, cd = (params.get(n) for n in ROLL_LIMIT_PARAMS)
    if deg is not None and deg > 0.0:
        return deg, "ROLL_LIMIT_DEG"
    if cd is not None and cd > 0.0:
        return cd / 100.0, "LIM_ROLL_CD"
    return None, ""


def bank_limit(bank_deg: float, autopilot_deg: float) -> tuple[int, float]:
    """The byte limit (steps) of a bank limit on a stick whose full deflection banks
    ``autopilot_deg`` (ArduPlane: bank = stick fraction × ROLL_LIMIT_DEG), and the bank
    (deg) that limit commands: φ = min(bank_deg, autopilot_deg), steps = ⌊127 · φ / limit⌋."""
    phi = min(bank_deg, autopilot_deg)
    steps = max(1, min(NEUTRAL_BYTE, math.floor(NEUTRAL_BYTE * phi / autopilot_deg + 1e-9)))
    return steps, steps * autopilot_deg / NEUTRAL_BYTE


def plane_stick(mode: str | None) -> str:
    """The stick that turns ArduPlane in ``mode``: "rudder" in MANUAL, else "roll"."""
    return "rudder" if mode in PLANE_RUDDER_MODES else "roll"


def vehicle_family(mav_type: int) -> str | None:
    """ "rover" (ground rover, surface boat), "plane" (fixed wing) or None (anything else)."""
    if mav_type in GROUND_TYPES:
        return "rover"
    if mav_type in FIXED_WING_TYPES:
        return "plane"
    return None


def _rc_channel(params: Params, name: str) -> tuple[int, str]:
    """The channel of RCMAP ``name`` and where it came from."""
    value = params.get(name)
    if value is not None and 1 <= int(value) <= OVERRIDE_CHANNELS:
        return int(value), f"{name} = {int(value)}"
    return RCMAP_DEFAULTS[name], f"{name} not read, ArduPilot's default {RCMAP_DEFAULTS[name]}"


def rc_limit_params(channel: int) -> tuple[str, ...]:
    """The RCn_MIN / TRIM / MAX / REVERSED parameter names of ``channel``."""
    return tuple(f"RC{channel}_{k}" for k in ("MIN", "TRIM", "MAX", "REVERSED"))


def steering_channel(
    config: Config, mav_type: int, params: Params, mode: str | None = None
) -> tuple[int, str]:
    """The steering channel: the flag, else RCMAP by vehicle type (a plane: by the ``mode``
    it will be steered in, see PLANE_RUDDER_MODES); and why."""
    if config.channel is not None:
        return config.channel, f"channel {config.channel}: given (--channel / config)"
    family = vehicle_family(mav_type)
    if family == "rover":
        ch, src = _rc_channel(params, "RCMAP_ROLL")
        return ch, f"steering channel {ch}: MAV_TYPE {mav_type} steers on the roll input ({src})"
    if family == "plane" and plane_stick(mode) == "rudder":
        ch, src = _rc_channel(params, "RCMAP_YAW")
        return ch, (
            f"rudder channel {ch}: MAV_TYPE {mav_type} in {mode}: the sticks move the "
            f"surfaces directly, the rudder turns it ({src})"
        )
    if family == "plane":
        ch, src = _rc_channel(params, "RCMAP_ROLL")
        return ch, (
            f"roll channel {ch}: MAV_TYPE {mav_type} in {mode or 'a stabilised mode'}: the "
            f"roll stick commands the bank, banking turns it ({src}; the rudder only in "
            "MANUAL or with --channel)"
        )
    return DEFAULT_CHANNEL, (
        f"channel {DEFAULT_CHANNEL}: MAV_TYPE {mav_type} is not a rover, boat or plane, "
        "so the default (give --channel)"
    )


def channel_limits(channel: int, params: Params) -> tuple[ServoChannel | None, str]:
    """RCn_MIN / TRIM / MAX / REVERSED as a ServoChannel (None if not all read); and why."""
    lo, trim, hi, rev = (params.get(n) for n in rc_limit_params(channel))
    if lo is None or trim is None or hi is None:
        return None, f"RC{channel}_MIN/TRIM/MAX not read"
    try:
        servo = ServoChannel(int(lo), int(trim), int(hi), bool(rev))
    except ValueError as exc:
        return None, f"RC{channel}_MIN/TRIM/MAX unusable ({exc})"
    return servo, (
        f"RC{channel} {servo.min_us}/{servo.trim_us}/{servo.max_us} µs"
        f"{', reversed' if servo.reversed else ''}"
    )


def choose_outputs(
    config: Config, mav_type: int, params: Params, mode: str | None = None
) -> Outputs:
    """Channels and limits to drive: flags win, then the vehicle's parameters, then MAV_TYPE
    (and for a plane the ``mode`` it is to be steered in)."""
    notes: list[str] = []
    warnings: list[str] = []
    if config.output == "manual-control":
        raise ConfigError("output manual-control: PX4 only (this is not a PX4 autopilot)")
    channel, why = steering_channel(config, mav_type, params, mode)
    notes.append(why)
    if config.servo is not None:
        servo = config.servo
        notes.append("steering limits given ([servo] in the config)")
    else:
        read, why = channel_limits(channel, params)
        servo = read or ServoChannel()
        d = ServoChannel()
        default = f", default {d.min_us}/{d.trim_us}/{d.max_us} µs"
        notes.append(f"steering limits: {why}" + ("" if read else default))
    throttle: int | None = config.throttle_channel
    at = (
        f"holding {config.speed_mps:g} m/s"
        if config.speed_mps is not None
        else f"at {config.throttle_pwm_us} µs"
    )
    if throttle is not None:
        notes.append(f"throttle channel {throttle} {at}: given")
    elif config.drives_throttle:
        throttle, src = _rc_channel(params, "RCMAP_THROTTLE")
        notes.append(f"throttle channel {throttle} {at} ({src})")
    elif vehicle_family(mav_type) == "rover":
        ch, _ = _rc_channel(params, "RCMAP_THROTTLE")
        notes.append(
            "no throttle configured: in MANUAL a rover or boat takes its throttle from RC "
            f"too; if it does not move, add --throttle-pwm 1650 (channel {ch}, RCMAP_THROTTLE)"
        )
    if throttle is not None:
        if throttle == channel:
            raise ConfigError(f"the throttle channel {throttle} is also the steering channel")
        trim = params.get(f"RC{throttle}_TRIM")
        trim_us = int(trim) if trim is not None else ServoChannel.trim_us
        pwm = config.throttle_pwm_us
        for what, us in (("throttle", pwm), ("turn throttle", config.turn_throttle_pwm_us)):
            if us is not None and abs(us - trim_us) <= THROTTLE_DEAD_ZONE_US:
                warnings.append(
                    f"{what} {us} µs is within ±{THROTTLE_DEAD_ZONE_US} µs of RC{throttle} "
                    f"trim {trim_us}: ArduPilot's dead zone, the vehicle will not move"
                )
    chosen = vehicle_family(mav_type) == "plane" and config.channel is None
    stick = plane_stick(mode) if chosen else None
    bank, roll, period = None, None, None
    limit_deg, limit_src = roll_limit_deg(params)
    if stick == "roll" and config.law == "track" and limit_deg is not None:
        bank = lim, phi = bank_limit(config.bank_limit_deg, limit_deg)
        notes.append(
            f"bank limit {phi:.1f}° on the roll stick (--bank-limit-deg "
            f"{config.bank_limit_deg:g}, {limit_src} {limit_deg:g}): duty 127 ± {lim} = "
            f"{servo.byte_to_us(127 + lim)}…{servo.byte_to_us(127 - lim)} µs"
        )
        roll, period, roll_notes = roll_setup.bank_response(
            config.track, params, roll_setup.ARDUPLANE, phi
        )
        notes += roll_notes
    elif chosen:
        lim = config.guidance.limit
        notes.append(
            f"the paper's deflection limit on that stick: duty 127 ± {lim} = "
            f"{servo.byte_to_us(127 + lim)}…{servo.byte_to_us(127 - lim)} µs"
        )
    return Outputs(
        channel,
        servo,
        throttle,
        tuple(notes),
        tuple(warnings),
        stick,
        bank=bank,
        roll=roll,
        l1_period_s=period,
    )


def switch_refusal(config: Config, mav_type: int, params: Params) -> str | None:
    """Why the takeover switch cannot be used (None: it can): it is the mode channel."""
    family = vehicle_family(mav_type)
    name = MODE_CHANNEL_PARAMS.get(family or "")
    if config.switch_channel is None or name is None:
        return None
    value = params.get(name)
    if value is not None and int(value) == config.switch_channel:
        return (
            f"--switch-channel {config.switch_channel} is the vehicle's mode switch "
            f"({name} = {int(value)}): its positions select modes, so it cannot be the "
            "takeover switch; give a free channel, or none (leaving MANUAL on the mode "
            "switch already hands the vehicle back)"
        )
    return None


async def read_params(link: MavlinkLink, names: list[str]) -> dict[str, float | None]:
    """Read ``names`` together (PARAM_REQUEST_READ); None for each one not answered."""
    return await link.read_params(names, PARAM_READ_TIMEOUT_S)


async def read_outputs(
    link: MavlinkLink,
    config: Config,
    mav_type: int,
    mode: str | None = None,
    autopilot: int = mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA,
) -> Outputs:
    """Read the GCS id, RC map, mode channel and channel limits from the vehicle, all at once
    (the limits of ArduPilot's default channels with them); choose and log the outputs. A
    second read only follows when the RC map names other channels than the defaults."""
    if autopilot == mavlink2.MAV_AUTOPILOT_PX4:
        return await read_px4_outputs(link, config, mav_type, mode)
    family = vehicle_family(mav_type)
    mode_ch = MODE_CHANNEL_PARAMS.get(family or "")
    extra = [mode_ch] if mode_ch is not None and config.switch_channel is not None else []

    def limits_wanted(p: Params) -> list[str]:
        channel, _ = steering_channel(config, mav_type, p, mode)
        names = list(rc_limit_params(channel)) if config.servo is None else []
        if config.drives_throttle:
            throttle = config.throttle_channel or _rc_channel(p, "RCMAP_THROTTLE")[0]
            names.append(f"RC{throttle}_TRIM")
        return names

    if family == "plane" and config.law == "track":
        extra += [*ROLL_LIMIT_PARAMS, *roll_setup.ARDUPLANE.names]  # the bank, its roll
    first = [*GCS_ID_PARAMS, *RCMAP_PARAMS, *extra, *limits_wanted({})]
    params = await read_params(link, list(dict.fromkeys(first)))
    for warning in gcs_id_warnings(params, config.source_system):
        log.warning(warning)
    refusal = switch_refusal(config, mav_type, params)
    if refusal is not None:
        raise ConfigError(refusal)
    if any(v is not None for v in params.values()):  # it answers: the channels it names
        missing = [n for n in limits_wanted(params) if n not in params]
        if missing:
            params.update(await read_params(link, missing))
    outputs = choose_outputs(config, mav_type, params, mode)
    for note in outputs.notes:
        log.info(note)
    for warning in outputs.warnings:
        log.warning(warning)
    return outputs


async def read_px4_outputs(
    link: MavlinkLink, config: Config, mav_type: int, mode: str | None = None
) -> Outputs:
    """Read PX4's stick-input parameters; choose RC override or MANUAL_CONTROL and log why.
    Raises ConfigError naming the parameter to set when PX4 would ignore both."""
    params = await read_params(link, list(px4.START_PARAMS))
    out = choose_px4_outputs(config, mav_type, params, mode)
    if out.kind == "rc-override" and config.servo is None:
        params.update(await read_params(link, list(px4.rc_limit_params(out.channel))))
        out = choose_px4_outputs(config, mav_type, params, mode)
    for note in out.notes:
        log.info(note)
    for warning in out.warnings:
        log.warning(warning)
    return out


def choose_px4_outputs(
    config: Config, mav_type: int, params: Params, mode: str | None = None
) -> Outputs:
    """Outputs for a PX4 with ``params`` (pure): the output PX4 takes, its channels, why;
    for a fixed wing steered by the track law in ``mode`` (px4.BANK_MODES), its bank limit."""
    throttle = config.drives_throttle
    choice = px4.choose_output(config.output, params, throttle)
    if choice.kind is None:
        raise ConfigError(choice.notes[0])
    notes = list(choice.notes)
    warnings: list[str] = []
    if choice.kind == "manual-control":
        notes.append(
            "MANUAL_CONTROL: the duty byte's deflection on y (roll), throttle µs on z "
            "(1500 µs = z 500); the PWM column is the stick as µs of a 1000/1500/2000 channel"
        )
        notes.append(px4.release_note(params))
        channel, servo, thr = DEFAULT_CHANNEL, px4.STICK_SERVO, None
    else:
        assert choice.channel is not None
        channel = config.channel or choice.channel
        why = "given" if config.channel else "PX4 turns rover and plane by the roll stick"
        notes.append(f"steering channel {channel}: {why} (RC_MAP_ROLL)")
        servo = config.servo or px4.channel_limits(channel, params) or ServoChannel()
        notes.append(f"steering limits {servo.min_us}/{servo.trim_us}/{servo.max_us} µs")
        thr = config.throttle_channel or choice.throttle_channel
    if not throttle and vehicle_family(mav_type) == "rover":
        notes.append(
            "no throttle configured: a PX4 rover's stick throttle is then centred (stopped); "
            "add --throttle-pwm 1900 (1500 = stop, 2000 = full ahead)"
        )
    if vehicle_family(mav_type) is None:
        warnings.append(f"MAV_TYPE {mav_type} is not a rover, boat or plane")
    bank, roll, period = None, None, None
    if vehicle_family(mav_type) == "plane" and config.law == "track":
        bank, note = px4_bank_limit(config.bank_limit_deg, params, mode)
        notes.append(note)
    if bank is not None:
        roll, period, roll_notes = roll_setup.bank_response(
            config.track, params, roll_setup.PX4, bank[1]
        )
        notes += roll_notes
    return Outputs(
        channel, servo, thr, tuple(notes), tuple(warnings), kind=choice.kind, hold=choice.hold,
        bank=bank, roll=roll, l1_period_s=period,
    )  # fmt: skip


def px4_bank_limit(
    bank_deg: float, params: Params, mode: str | None
) -> tuple[tuple[int, float] | None, str]:
    """A PX4 fixed wing in ``mode``: (the byte limit, the bank it commands) of ``bank_deg``
    on its roll stick, never above FW_R_LIM (deg), the stick's full scale FW_MAN_R_MAX (deg);
    None (the paper's limit) outside px4.BANK_MODES or with FW_MAN_R_MAX unread. And why."""
    stick_deg, limit_deg = px4.bank_stick_deg(params)
    if mode not in px4.BANK_MODES:
        return None, (
            f"the paper's deflection limit on the roll stick: in {mode or 'this mode'} it does"
            f" not command a bank (it does in {', '.join(sorted(px4.BANK_MODES))})"
        )
    if stick_deg is None:
        return None, "the paper's deflection limit on the roll stick: FW_MAN_R_MAX not read"
    lim, phi = bank_limit(min(bank_deg, limit_deg or math.inf), stick_deg)
    cap = f", FW_R_LIM {limit_deg:g}" if limit_deg is not None else ", FW_R_LIM not read"
    return (lim, phi), (
        f"bank limit {phi:.1f}° on the roll stick (--bank-limit-deg {bank_deg:g}, "
        f"FW_MAN_R_MAX {stick_deg:g}{cap}): duty 127 ± {lim}"
    )


def gcs_id_warnings(values: Params, source_system: int) -> list[str]:
    """Warnings when the vehicle's ground-station id (either name) is not ours."""
    out = []
    for name in GCS_ID_PARAMS:
        value = values.get(name)
        if value is not None and int(value) != source_system:
            out.append(
                f"the vehicle's {name} is {int(value)} but gpsnav sends as system "
                f"{source_system}: ArduPilot will ignore the overrides (set {name}="
                f"{source_system} or --sysid {int(value)})"
            )
    if all(values.get(n) is None for n in GCS_ID_PARAMS):
        out.append(
            f"could not read SYSID_MYGCS or MAV_GCS_SYSID: the autopilot must accept "
            f"overrides from system {source_system}"
        )
    return out


# --- mode and arming -----------------------------------------------------------------------


def vehicle_mode_name(vehicle: Heartbeat) -> str:
    """The vehicle's mode in its autopilot's own words: PX4's (ALTCTL, AUTO.LOITER …) or
    ArduPilot's for its MAV_TYPE."""
    if vehicle.autopilot == mavlink2.MAV_AUTOPILOT_PX4:
        return px4.mode_name(vehicle.custom_mode)
    return mode_name(vehicle.mav_type, vehicle.custom_mode)


def mode_name(mav_type: int, custom_mode: int) -> str:
    """ArduPilot mode name of ``custom_mode`` for this MAV_TYPE, or ``mode N``."""
    names = mavutil.mode_mapping_bynumber(mav_type) or {}
    return str(names.get(custom_mode, f"mode {custom_mode}"))


def mode_number(mav_type: int, name: str) -> int:
    """custom_mode of ArduPilot mode ``name`` for this MAV_TYPE; ValueError lists the modes."""
    names = mavutil.mode_mapping_bynumber(mav_type) or {}
    for number, known in names.items():
        if known == name.upper():
            return int(number)
    raise ValueError(
        f"--mode {name}: not a mode of MAV_TYPE {mav_type}"
        + (f" ({', '.join(names.values())})" if names else "")
    )


def steer_block(
    mav_type: int, autopilot: int, base_mode: int, custom_mode: int, stick: str | None = None
) -> str | None:
    """Why the vehicle cannot be steered by RC now (None = it can): disarmed, a mode in
    which ArduPilot ignores RC steering, or (a plane set up for ``stick``) a mode that turns
    on the other stick. Other autopilots and types: arming only."""
    if not base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED:
        return "vehicle disarmed (arm it, or give --arm)"
    family = vehicle_family(mav_type)
    if autopilot == mavlink2.MAV_AUTOPILOT_PX4 and family is not None:
        return px4.steer_block(family, custom_mode)
    if autopilot != mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA or family is None:
        return None
    name = mode_name(mav_type, custom_mode)
    steered = RC_STEERED_MODES[family]
    if name not in steered:
        return f"mode {name}: RC does not steer (needs {', '.join(sorted(steered))}; or --mode)"
    if stick is not None and plane_stick(name) != stick:
        return (
            f"mode {name} turns the plane on the {plane_stick(name)} stick, gpsnav was set up "
            f"for the {stick} stick at start (give --channel to fix one)"
        )
    return None


async def mode_and_arm(
    link: MavlinkLink,
    config: Config,
    target: tuple[int, int],
    vehicle: tuple[int, int],
    modes: tuple[int, int],
) -> tuple[int, int]:
    """Apply the opt-in ``set_mode`` and ``arm``; returns (base_mode, custom_mode) after them.

    ``vehicle`` is (MAV_TYPE, MAV_AUTOPILOT), ``modes`` the last heartbeat's (base_mode,
    custom_mode). A refusal is logged, not raised: the navigator then waits in standby."""
    mav_type, autopilot = vehicle
    base_mode, custom_mode = modes
    if config.set_mode is not None:
        mode_params: tuple[float, ...]
        if autopilot == mavlink2.MAV_AUTOPILOT_PX4:
            main, sub = px4.mode_numbers(config.set_mode)
            number, mode_params = px4.custom_mode(main, sub), (float(main), float(sub))
        elif autopilot == mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA:
            number = mode_number(mav_type, config.set_mode)
            mode_params = (float(number),)
        else:
            raise ValueError(
                f"--mode {config.set_mode}: ArduPilot and PX4 modes only (autopilot {autopilot})"
            )
        if number == custom_mode:
            log.info("the vehicle is already in %s", config.set_mode.upper())
        elif await set_mode(link, target, mode_params):
            if autopilot == mavlink2.MAV_AUTOPILOT_PX4:
                await px4_mode_taken(link, target, mode_params, number)
            log.info("mode set to %s (--mode)", config.set_mode.upper())
            custom_mode = number
        else:
            log.warning("the vehicle refused mode %s", config.set_mode.upper())
    if config.arm:
        if base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED:
            log.info("the vehicle is already armed")
        else:
            result = await arm(link, target)
            if result == mavlink2.MAV_RESULT_ACCEPTED:
                log.info("vehicle armed (--arm)")
                base_mode |= mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
            else:
                log.warning(
                    "arming refused (%s): see the autopilot's pre-arm messages",
                    "no answer" if result is None else f"MAV_RESULT {result}",
                )
    return base_mode, custom_mode


async def px4_mode_taken(
    link: MavlinkLink, target: tuple[int, int], mode_params: tuple[float, ...], number: int
) -> None:
    """Until a heartbeat shows mode ``number``, ask again: PX4 acknowledges a mode while a
    failsafe (e.g. manual control lost, before our stick arrived) still holds it elsewhere."""

    def in_mode(msg: object) -> bool:
        return getattr(msg, "custom_mode", None) == number and (
            getattr(msg, "get_srcSystem", lambda: None)() == target[0]
        )

    for _ in range(PX4_MODE_ATTEMPTS):
        if await link.wait_message("HEARTBEAT", in_mode, PX4_MODE_WAIT_S) is not None:
            return
        await set_mode(link, target, mode_params)
    log.warning("PX4 acknowledged the mode but its heartbeat does not show it yet")


async def set_mode(link: MavlinkLink, target: tuple[int, int], custom: tuple[float, ...]) -> bool:
    """MAV_CMD_DO_SET_MODE with a custom mode (ArduPilot: its number; PX4: main, sub mode);
    True when the vehicle accepted it."""
    flag = float(mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
    result = await link.commands.command_long(
        target, mavlink2.MAV_CMD_DO_SET_MODE, (flag, *custom), ack_timeout_s=COMMAND_TIMEOUT_S
    )
    return bool(result == mavlink2.MAV_RESULT_ACCEPTED)


async def arm(link: MavlinkLink, target: tuple[int, int]) -> int | None:
    """MAV_CMD_COMPONENT_ARM_DISARM (arm); the MAV_RESULT, None without an answer."""
    return await link.commands.command_long(
        target, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, (1.0,), ack_timeout_s=COMMAND_TIMEOUT_S
    )


# --- the vehicle's clock against the wall ---------------------------------------------------


class ClockRatio:
    """Vehicle seconds per wall second, from (time_boot_ms, arrival) pairs over a window."""

    def __init__(self) -> None:
        self._samples: deque[tuple[float, float]] = deque()  # (wall_s, vehicle_s)
        self.ratio: float | None = None
        """The last reported ratio (None until enough samples)."""

    def observe(self, vehicle_s: float, wall_s: float) -> float | None:
        """Add a sample; returns the new ratio when it is first known or has changed."""
        s = self._samples
        if s and (vehicle_s < s[-1][1] or wall_s < s[-1][0]):
            s.clear()  # the vehicle rebooted: its boot time started again
        s.append((wall_s, vehicle_s))
        while wall_s - s[0][0] > RATIO_WINDOW_S:
            s.popleft()
        span_s = wall_s - s[0][0]
        if span_s < RATIO_MIN_SPAN_S:
            return None
        # ratio = Δ vehicle time / Δ wall time over the window (s/s)
        ratio = (vehicle_s - s[0][1]) / span_s
        if self.ratio is None or abs(ratio - self.ratio) > RATIO_REPORT_CHANGE * self.ratio:
            self.ratio = ratio
            return ratio
        return None


def refresh_period_for(rate_hz: float, ratio: float) -> float:
    """Wall seconds between refreshes so the vehicle sees ≥ ``rate_hz`` in its own time."""
    if ratio < SPEEDUP_MIN_RATIO:
        return 1.0 / rate_hz
    # vehicle rate = wall rate / ratio ≥ rate_hz → wall period = 1 / (rate_hz · ratio · margin)
    return 1.0 / (rate_hz * ratio * SPEEDUP_REFRESH_MARGIN)
