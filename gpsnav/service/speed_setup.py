"""How ``--speed`` is held on this vehicle: which SpeedHold (gpsnav.pwm.speed), on which
throttle µs, with which feed-forward, from the autopilot's parameters read at start.

- ArduPilot Rover (rover, boat): a PI on the GPS ground speed through the throttle channel
  (RCn_MIN/TRIM/MAX/DZ of RCMAP_THROTTLE); feed-forward CRUISE_THROTTLE / CRUISE_SPEED, the
  pair ArduPilot's own speed controller uses.
- PX4 rover: the same PI on MANUAL_CONTROL's z (500 = stop, 1000 = full ahead) or on its
  throttle channel; feed-forward 1 / RO_MAX_THR_SPEED (the speed PX4 is told full throttle
  gives).
- ArduPlane: the throttle stick is the airspeed demand in FBWB and CRUISE (AIRSPEED_MIN …
  AIRSPEED_MAX; ARSPD_FBW_MIN/MAX before 4.5), read in whole percent from RCn_MIN + RCn_DZ
  to RCn_MAX (RCn_REVERSED mirrors it; AIRSPEED_STALL is a floor): the speed is mapped onto
  the stick exactly as ArduPlane reads it back, and the plane holds that airspeed itself.

``--throttle-pwm`` given with ``--speed`` is the first guess: that throttle is taken to give
that speed (the feed-forward), as CRUISE_THROTTLE is to CRUISE_SPEED. Pure decisions, one
coroutine that reads the parameters.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping

from gpsnav.config import Config, ConfigError
from gpsnav.link.mavlink import MavlinkLink, mavlink2
from gpsnav.link.output import THROTTLE_SCALE
from gpsnav.pwm.speed import (
    DEFAULT_FF_PER_MPS,
    AirspeedStick,
    SpeedController,
    SpeedHold,
    ThrottleChannel,
)
from gpsnav.service.vehicle_setup import (
    THROTTLE_DEAD_ZONE_US,
    Outputs,
    read_params,
    vehicle_family,
)

log = logging.getLogger("gpsnav.service")

Params = Mapping[str, float | None]

AIRSPEED_PARAMS = (("AIRSPEED_MIN", "AIRSPEED_MAX"), ("ARSPD_FBW_MIN", "ARSPD_FBW_MAX"))
"""ArduPlane's airspeed range under its two names: 4.5 and later, and before."""
AIRSPEED_STALL = "AIRSPEED_STALL"
"""ArduPlane's stall airspeed (m/s, 0 = unset): when set, the floor of its airspeed demand."""
AIRSPEED_MODES = frozenset({"FBWB", "CRUISE"})
"""ArduPlane modes whose throttle stick is the airspeed demand (with an airspeed sensor)."""
CRUISE_PARAMS = ("CRUISE_SPEED", "CRUISE_THROTTLE")
"""ArduPilot Rover's feed-forward pair: CRUISE_THROTTLE % gives CRUISE_SPEED m/s."""
PX4_MAX_THR_SPEED = "RO_MAX_THR_SPEED"
"""PX4 rover: the speed (m/s) full throttle gives, its own feed-forward."""
ARDUPILOT_THROTTLE = ThrottleChannel(1500, 1900, THROTTLE_DEAD_ZONE_US, 1100)
"""An ArduPilot throttle channel when its RCn_* are not read (ArduPilot's defaults)."""


def _ardupilot(autopilot: int) -> bool:
    return bool(autopilot != mavlink2.MAV_AUTOPILOT_PX4)


def wanted(config: Config, mav_type: int, autopilot: int, outputs: Outputs) -> list[str]:
    """The parameters that decide how the speed is held."""
    thr = outputs.throttle_channel
    family = vehicle_family(mav_type)
    if not _ardupilot(autopilot):
        names = [PX4_MAX_THR_SPEED]
        if outputs.kind == "rc-override" and thr is not None:
            names += [f"RC{thr}_{k}" for k in ("MIN", "TRIM", "MAX", "DZ")]
        return names
    names = [f"RC{thr}_{k}" for k in ("MIN", "TRIM", "MAX", "DZ")] if thr is not None else []
    if family == "plane":
        names += [f"RC{thr}_REVERSED"] if thr is not None else []
        return names + [n for pair in AIRSPEED_PARAMS for n in pair] + [AIRSPEED_STALL]
    return names + list(CRUISE_PARAMS)


def _channel(thr: int | None, params: Params, default: ThrottleChannel) -> ThrottleChannel:
    """The throttle channel's µs from RCn_MIN/TRIM/MAX/DZ, each missing one the default's."""
    if thr is None:
        return default

    def get(key: str, fallback: int) -> int:
        value = params.get(f"RC{thr}_{key}")
        return fallback if value is None else int(value)

    try:
        return ThrottleChannel(
            get("TRIM", default.trim_us),
            get("MAX", default.max_us),
            get("DZ", default.dead_zone_us),
            get("MIN", default.min_us),
        )
    except ValueError as exc:
        raise ConfigError(f"throttle channel {thr}: {exc}") from None


def _positive(params: Params, name: str) -> float | None:
    value = params.get(name)
    return value if value is not None and value > 0.0 else None


def choose(
    config: Config,
    mav_type: int,
    autopilot: int,
    outputs: Outputs,
    mode: str | None,
    params: Params,
) -> tuple[SpeedHold, list[str], list[str]]:
    """The SpeedHold for ``config.speed_mps`` on this vehicle; notes and warnings (pure)."""
    speed = config.speed_mps
    assert speed is not None
    notes: list[str] = []
    warnings: list[str] = []
    family = vehicle_family(mav_type)
    thr = outputs.throttle_channel
    ardupilot = _ardupilot(autopilot)
    if family == "plane":
        if not ardupilot:
            raise ConfigError(
                "--speed on a PX4 fixed wing: not supported (its ALTCTL throttle stick maps "
                "FW_AIRSPD_MIN/TRIM/MAX); use --throttle-pwm"
            )
        for lo_name, hi_name in AIRSPEED_PARAMS:
            lo, hi = _positive(params, lo_name), _positive(params, hi_name)
            if lo is not None and hi is not None:
                break
        else:
            raise ConfigError(
                "--speed on a plane: AIRSPEED_MIN / AIRSPEED_MAX (ARSPD_FBW_MIN/MAX) not read"
            )
        channel = _channel(thr, params, ARDUPILOT_THROTTLE)
        reversed_ = bool(params.get(f"RC{thr}_REVERSED") or 0.0)
        try:
            stick = AirspeedStick(lo, hi, channel, reversed_, _positive(params, AIRSPEED_STALL))
        except ValueError as exc:
            raise ConfigError(f"--speed on a plane: {exc}") from None
        if stick.clamped(speed) != speed:
            warnings.append(
                f"--speed {speed:g} m/s is outside {lo_name}/{hi_name} {lo:g}…{hi:g} m/s: "
                f"the plane holds {stick.target_mps(speed):g}"
            )
        if mode not in AIRSPEED_MODES:
            warnings.append(
                f"mode {mode}: the throttle stick is the throttle here, not an airspeed "
                f"demand (only in {' and '.join(sorted(AIRSPEED_MODES))}): use --mode FBWB"
            )
        held = f"{stick.target_mps(speed):g} m/s at {stick.update(speed, 0.0, 0.0)} µs"
        notes.append(f"speed {speed:g} m/s held as airspeed {held}: {stick.describe()}")
        return stick, notes, warnings
    if ardupilot:
        channel = _channel(thr, params, ARDUPILOT_THROTTLE)
    elif outputs.kind == "manual-control":
        channel = ThrottleChannel(THROTTLE_SCALE.trim_us, THROTTLE_SCALE.max_us, 0, 1000)
    else:
        channel = _channel(thr, params, ThrottleChannel(1500, 2000, 0, 1000))
    ff, why = _feed_forward(config, channel, params, ardupilot)
    controller = SpeedController(config.speed, channel, ff)
    notes.append(f"speed {speed:g} m/s held as {controller.describe()} ({why})")
    return controller, notes, warnings


def _feed_forward(
    config: Config, channel: ThrottleChannel, params: Params, ardupilot: bool
) -> tuple[float, str]:
    """k_ff (throttle fraction per m/s) and where it came from, in this order: the config,
    --throttle-pwm with --speed, the vehicle's parameters, the default."""
    if config.speed.ff_per_mps is not None:
        return config.speed.ff_per_mps, "[speed] ff_per_mps: given"
    speed, pwm = config.speed_mps, config.throttle_pwm_us
    assert speed is not None
    if pwm is not None:
        return channel.fraction(pwm) / speed, f"--throttle-pwm {pwm} µs taken for {speed:g} m/s"
    if ardupilot:
        cruise_mps, cruise_pct = (_positive(params, n) for n in CRUISE_PARAMS)
        if cruise_mps is not None and cruise_pct is not None:
            why = f"CRUISE_THROTTLE {cruise_pct:g} % / CRUISE_SPEED {cruise_mps:g} m/s"
            return cruise_pct / 100.0 / cruise_mps, why
    else:
        full_mps = _positive(params, PX4_MAX_THR_SPEED)
        if full_mps is not None:
            return 1.0 / full_mps, f"1 / {PX4_MAX_THR_SPEED} {full_mps:g} m/s"
    return DEFAULT_FF_PER_MPS, "the vehicle's throttle per speed not read: the default"


async def read_speed_hold(
    link: MavlinkLink, config: Config, outputs: Outputs, mode: str | None
) -> SpeedHold:
    """Read what ``choose`` needs from the vehicle; log the choice; the SpeedHold."""
    vehicle = link.vehicle
    assert vehicle is not None
    kind = (vehicle.mav_type, vehicle.autopilot)
    params = await read_params(link, wanted(config, *kind, outputs))
    hold, notes, warnings = choose(config, *kind, outputs, mode, params)
    for note in notes:
        log.info(note)
    for warning in warnings:
        log.warning(warning)
    return hold
