"""PX4 specifics, pure: its modes (HEARTBEAT custom_mode), its parameter names, and which
steering output a PX4 vehicle will take, with the reason.

PX4 packs its mode into ``custom_mode`` as ``main << 16 | sub << 24`` (px4_custom_mode.h).
It reads RC from its RC input (which RC_CHANNELS_OVERRIDE feeds) and/or from MAVLink
MANUAL_CONTROL, as COM_RC_IN_MODE says; RC is steered only when mapped (RC_MAP_*).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from gpsnav.pwm.override import OVERRIDE_CHANNELS
from gpsnav.pwm.servo import ServoChannel
from gpsnav.service import roll_setup

Params = Mapping[str, float | None]

MAIN_MODES = {
    1: "MANUAL",
    2: "ALTCTL",
    3: "POSCTL",
    4: "AUTO",
    5: "ACRO",
    6: "OFFBOARD",
    7: "STABILIZED",
    8: "RATTITUDE",
    9: "SIMPLE",
    10: "TERMINATION",
}
"""PX4_CUSTOM_MAIN_MODE_* → PX4's name."""
AUTO_SUB_MODES = {
    1: "READY",
    2: "TAKEOFF",
    3: "LOITER",
    4: "MISSION",
    5: "RTL",
    6: "LAND",
    8: "FOLLOW_TARGET",
    9: "PRECLAND",
    10: "VTOL_TAKEOFF",
}
"""PX4_CUSTOM_SUB_MODE_AUTO_* → name (shown as AUTO.NAME)."""
MAIN_AUTO = 4

RC_STEERED_MODES = {
    "rover": frozenset({"MANUAL", "STABILIZED", "ACRO"}),
    "plane": frozenset({"MANUAL", "STABILIZED", "ACRO", "ALTCTL"}),
}
"""PX4 modes in which the stick (RC or MANUAL_CONTROL) steers. A fixed wing's ALTCTL is one:
its roll stick commands the bank angle while PX4 holds the altitude. AUTO.*, POSCTL and
OFFBOARD follow PX4's own guidance."""

RC_IN_MODES = {
    0: "RC only",
    1: "MAVLink MANUAL_CONTROL only",
    2: "RC or MAVLink, RC first",
    3: "RC or MAVLink, the first to come",
    4: "stick input disabled",
}
"""COM_RC_IN_MODE values."""
RC_TAKES = frozenset({0, 2, 3})
"""COM_RC_IN_MODE values in which PX4 steers by its RC input (so by RC_CHANNELS_OVERRIDE)."""
MAVLINK_TAKES = frozenset({1, 2, 3})
"""COM_RC_IN_MODE values in which PX4 steers by MAVLink MANUAL_CONTROL."""

START_PARAMS = (
    "COM_RC_IN_MODE",
    "RC_CHAN_CNT",
    "RC_MAP_ROLL",
    "RC_MAP_PITCH",
    "RC_MAP_YAW",
    "RC_MAP_THROTTLE",
    "COM_RC_LOSS_T",
    "NAV_RCL_ACT",
    "COM_FAIL_ACT_T",
    "FW_MAN_R_MAX",
    "FW_R_LIM",
    *roll_setup.PX4.names,  # the roll stick's roll response and tracking period
)
"""What gpsnav reads of a PX4 at start (none of ArduPilot's names)."""
BANK_MODES = frozenset({"STABILIZED", "ALTCTL"})
"""PX4 modes in which a fixed wing's roll stick commands the bank angle: the roll setpoint
is the stick (−1…1) × FW_MAN_R_MAX (deg). In MANUAL and ACRO it moves the ailerons or asks
a roll rate: no bank limit there, the paper's deflection limit."""
STICK_SERVO = ServoChannel(1000, 1500, 2000)
"""A notional channel for MANUAL_CONTROL's telemetry µs (PX4's RCn defaults)."""
RC_CENTRE_US = 1500
"""The other sticks' µs in an RC override to PX4 (RCn_TRIM's default; throttle 1500 = 0)."""
RCL_ACTIONS = {0: "none", 1: "Hold", 2: "Return", 3: "Land", 5: "Terminate", 6: "Disarm"}
"""NAV_RCL_ACT: what PX4 does once manual control is lost."""


def mode_name(custom_mode: int) -> str:
    """PX4's name of ``custom_mode``: MANUAL, ALTCTL, AUTO.LOITER, … or ``MAIN.SUB``."""
    main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
    if main == MAIN_AUTO and sub in AUTO_SUB_MODES:
        return f"AUTO.{AUTO_SUB_MODES[sub]}"
    if main in MAIN_MODES and (main != MAIN_AUTO):
        return MAIN_MODES[main]
    return f"{main}.{sub}"


def mode_numbers(name: str) -> tuple[int, int]:
    """(main, sub) of PX4 mode ``name`` (AUTO.LOITER or LOITER for the auto ones);
    ValueError lists the names."""
    key = name.upper()
    for main, known in MAIN_MODES.items():
        if key == known and main != MAIN_AUTO:
            return main, 0
    for sub, known in AUTO_SUB_MODES.items():
        if key in (known, f"AUTO.{known}"):
            return MAIN_AUTO, sub
    names = [n for m, n in MAIN_MODES.items() if m != MAIN_AUTO]
    names += [f"AUTO.{n}" for n in AUTO_SUB_MODES.values()]
    raise ValueError(f"--mode {name}: not a PX4 mode ({', '.join(names)})")


def custom_mode(main: int, sub: int) -> int:
    """HEARTBEAT custom_mode of PX4 (main, sub)."""
    return main << 16 | sub << 24


def steer_block(family: str, custom_mode_value: int) -> str | None:
    """Why the stick does not steer a PX4 ``family`` vehicle in this mode (None: it does)."""
    name = mode_name(custom_mode_value)
    steered = RC_STEERED_MODES[family]
    if name in steered:
        return None
    return f"mode {name}: the stick does not steer (needs {', '.join(sorted(steered))}; or --mode)"


def bank_stick_deg(params: Params) -> tuple[float | None, float | None]:
    """A PX4 fixed wing's (bank at full roll stick, its bank limit) in deg: FW_MAN_R_MAX and
    FW_R_LIM, None each when not read (or not positive)."""
    out = []
    for name in ("FW_MAN_R_MAX", "FW_R_LIM"):
        value = params.get(name)
        out.append(value if value is not None and value > 0.0 else None)
    return out[0], out[1]


def _int(params: Params, name: str) -> int | None:
    value = params.get(name)
    return None if value is None else int(value)


def rc_limit_params(channel: int) -> tuple[str, ...]:
    """PX4's RCn_MIN / TRIM / MAX / REV names of ``channel``."""
    return tuple(f"RC{channel}_{k}" for k in ("MIN", "TRIM", "MAX", "REV"))


def channel_limits(channel: int, params: Params) -> ServoChannel | None:
    """RCn_MIN / TRIM / MAX / REV (REV −1 = reversed) as a ServoChannel; None if not read."""
    lo, trim, hi, rev = (params.get(n) for n in rc_limit_params(channel))
    if lo is None or trim is None or hi is None:
        return None
    try:
        return ServoChannel(int(lo), int(trim), int(hi), rev is not None and rev < 0)
    except ValueError:
        return None


@dataclass(frozen=True)
class Px4Output:
    """The output a PX4 takes: ``kind`` rc-override / manual-control, or None when neither
    will work (``notes`` then say which parameter to set)."""

    kind: str | None
    channel: int | None
    throttle_channel: int | None
    notes: tuple[str, ...]
    hold: tuple[tuple[int, int], ...] = ()
    """RC override: (channel, µs) of the other mapped sticks, held centred."""


def rc_mapped(params: Params) -> tuple[int | None, int | None]:
    """(RC_MAP_ROLL, RC_MAP_THROTTLE) when set (1..18), else None each."""
    out = []
    for name in ("RC_MAP_ROLL", "RC_MAP_THROTTLE"):
        value = _int(params, name)
        out.append(value if value is not None and 1 <= value <= OVERRIDE_CHANNELS else None)
    return out[0], out[1]


def choose_output(requested: str, params: Params, throttle: bool) -> Px4Output:
    """Which output a PX4 with ``params`` takes: ``requested`` auto / rc-override /
    manual-control; ``throttle`` when a throttle is to be driven too."""
    mode = _int(params, "COM_RC_IN_MODE")
    roll, thr = rc_mapped(params)
    chans = _int(params, "RC_CHAN_CNT")
    mode_says = (
        "COM_RC_IN_MODE not read"
        if mode is None
        else f"COM_RC_IN_MODE = {mode} ({RC_IN_MODES.get(mode, 'unknown')})"
    )
    rc_missing = []
    if mode is not None and mode not in RC_TAKES:
        rc_missing.append("COM_RC_IN_MODE = 0 (or 2, 3)")
    if roll is None:
        rc_missing.append("RC_MAP_ROLL (e.g. 1)")
    if throttle and thr is None:
        rc_missing.append("RC_MAP_THROTTLE (e.g. 3)")
    if not chans:
        rc_missing.append("RC_CHAN_CNT (e.g. 4: an RC calibration)")
    rc_ok = mode is not None and not rc_missing
    mc_ok = mode is None or mode in MAVLINK_TAKES
    rc_why = f"{mode_says}, RC_MAP_ROLL = {roll}, RC_MAP_THROTTLE = {thr}, RC_CHAN_CNT = {chans}"
    fix_rc = "set " + ", ".join(rc_missing)
    fix_mc = "set COM_RC_IN_MODE = 1 (or 2, 3)"
    if requested == "rc-override" or (requested == "auto" and rc_ok):
        if rc_ok:
            centred = [_int(params, n) for n in ("RC_MAP_PITCH", "RC_MAP_YAW")]
            if not throttle:
                centred.append(thr)
            hold = tuple(
                (ch, RC_CENTRE_US)
                for ch in dict.fromkeys(centred)
                if ch is not None and 1 <= ch <= OVERRIDE_CHANNELS and ch != roll
            )
            note = f"output RC_CHANNELS_OVERRIDE: PX4 steers by its RC input ({rc_why})"
            if hold:
                held = ", ".join(str(ch) for ch, _ in hold)
                note += f"; channels {held} held at {RC_CENTRE_US} µs (PX4 needs every stick)"
            return Px4Output("rc-override", roll, thr if throttle else None, (note,), hold)
        return Px4Output(
            None, None, None, (f"PX4 ignores RC_CHANNELS_OVERRIDE here ({rc_why}): {fix_rc}",)
        )
    if requested in ("manual-control", "auto"):
        if mc_ok:
            why = mode_says + ("" if mode is not None else ": PX4's default 1 assumed")
            return Px4Output(
                "manual-control",
                None,
                None,
                (f"output MANUAL_CONTROL: PX4 takes MAVLink stick input ({why})",),
            )
        what = "MANUAL_CONTROL" if requested == "manual-control" else "both outputs"
        hint = fix_mc if requested == "manual-control" else f"{fix_mc}; or for RC, {fix_rc}"
        return Px4Output(None, None, None, (f"PX4 ignores {what} ({mode_says}): {hint}",))
    return Px4Output(None, None, None, (f"output {requested}: not one PX4 takes",))


def release_note(params: Params) -> str:
    """What PX4 does when MANUAL_CONTROL stops (gpsnav's release), from its parameters."""
    loss = params.get("COM_RC_LOSS_T")
    act = _int(params, "NAV_RCL_ACT")
    delay = params.get("COM_FAIL_ACT_T")
    loss_s = f"{loss:g} s" if loss is not None else "COM_RC_LOSS_T"
    delay_s = f"{delay:g} s" if delay is not None else "COM_FAIL_ACT_T"
    action = RCL_ACTIONS.get(act, f"NAV_RCL_ACT {act}") if act is not None else "NAV_RCL_ACT"
    return (
        f"release = MANUAL_CONTROL stops: PX4 declares manual control lost after {loss_s} "
        f"(COM_RC_LOSS_T), holds for {delay_s} (COM_FAIL_ACT_T), then {action} (NAV_RCL_ACT)"
    )
