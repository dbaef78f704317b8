"""Start-up: the GPS source the config names; against an autopilot, the steering output
chosen from what the vehicle said and the start-up work that runs beside steering (stream
requests, arming retries, the steering dead zone read once armed), as coroutines.

The decisions themselves (channels, limits, modes) are in gpsnav.service.vehicle_setup.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Callable
from typing import Any

from gpsnav.config import Config
from gpsnav.link.fix import OnFix
from gpsnav.link.mavlink import MavlinkLink, mavlink2
from gpsnav.link.output import ManualControlOutput, RcOverrideOutput, SteeringOutput
from gpsnav.link.reconnect import OnState
from gpsnav.pwm.servo import ServoChannel
from gpsnav.service.navigator import Navigator
from gpsnav.service.vehicle_setup import PARAM_READ_TIMEOUT_S, Outputs, arm

log = logging.getLogger("gpsnav.service")

ARM_RETRY_S = 1.0
"""With --arm: wall seconds between arming attempts while the pre-arm checks refuse."""
GPS_REQUEST_RATE_HZ = 5.0
"""GPS_RAW_INT rate asked of the autopilot (Hz): a typical receiver's update rate."""
SYS_STATUS_RATE_HZ = 1.0
"""SYS_STATUS rate asked of a plane whose wind is fitted (Hz): its sensor health, which
says whether VFR_HUD.airspeed is measured, changes seldom."""
TURN_RADIUS = "TURN_RADIUS"
"""ArduPilot Rover's turn radius (m) at 100 % steering (its Steering mode's V² / R; 0.9 m by
default, and SITL's Rover model turns on 0.9 m at full lock): the track law's prior, scaled to
its deflection limit (ArduPlane has no such parameter)."""
ARMED_WAIT_S = 5.0
"""Wait (s) per HEARTBEAT wait for the vehicle to be armed before reading its dead zone."""


def steering_output(
    out: Outputs, link: MavlinkLink, target: tuple[int, int], config: Config
) -> SteeringOutput:
    """The output ``out`` chose: MANUAL_CONTROL, or RC override on ``config``'s channels."""
    if out.kind == "manual-control":
        return ManualControlOutput(link, target[0])
    assert config.channel is not None and config.servo is not None
    return RcOverrideOutput(
        link, target, config.channel, config.servo, config.throttle_channel, dict(out.hold)
    )


async def open_gps(config: Config, on_fix: OnFix, on_state: OnState) -> Any:
    """The NMEA or gpsd source ``config`` names, open (None: the autopilot's GPS_RAW_INT)."""
    if config.nmea:
        from gpsnav.link.sources import open_nmea_source

        return await open_nmea_source(config.nmea, on_fix, baud=config.nmea_baud)
    if config.gps != "mavlink":
        from gpsnav.link.gpsd import open_gpsd_source

        return await open_gpsd_source(config.gps, on_fix, on_state=on_state)
    return None


def is_armed(base_mode: int) -> bool:
    """HEARTBEAT ``base_mode`` says armed."""
    return bool(base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)


async def request_streams(
    link: MavlinkLink, rc_rate_hz: float | None, gps: bool, air_speed: bool = False
) -> None:
    """Ask for RC_CHANNELS at ``rc_rate_hz`` (None: not at all, no takeover switch to watch:
    each one would be decoded for nothing, at both ends of a lock-step run), GPS_RAW_INT
    when ``gps``, and when ``air_speed`` (a plane whose wind is fitted) VFR_HUD at the fix
    rate and SYS_STATUS (whether an airspeed sensor is there and healthy) at
    SYS_STATUS_RATE_HZ; log how."""
    requests = []
    if air_speed:
        requests += [
            link.request_message_interval(mavlink2.MAVLINK_MSG_ID_VFR_HUD, GPS_REQUEST_RATE_HZ),
            link.request_message_interval(mavlink2.MAVLINK_MSG_ID_SYS_STATUS, SYS_STATUS_RATE_HZ),
        ]
    if rc_rate_hz is not None:
        rc = mavlink2.MAVLINK_MSG_ID_RC_CHANNELS
        requests.append(link.request_message_interval(rc, rc_rate_hz))
    if gps:
        requests.append(
            link.request_message_interval(mavlink2.MAVLINK_MSG_ID_GPS_RAW_INT, GPS_REQUEST_RATE_HZ)
        )
    if requests:
        how = await asyncio.gather(*requests)
        log.info("streams requested (%s)", ", ".join(how))


def _armed_from(system: int) -> Callable[[Any], bool]:
    """A HEARTBEAT predicate: from ``system`` and armed."""

    def armed(msg: Any) -> bool:
        return msg.get_srcSystem() == system and is_armed(msg.base_mode)

    return armed


async def keep_arming(link: MavlinkLink, target: tuple[int, int], timeout_s: float) -> None:
    """--arm refused (pre-arm checks still running): ask again until armed or ``timeout_s``."""
    log.info("asking to arm every %g s for up to %g s", ARM_RETRY_S, timeout_s)
    deadline = time.monotonic() + timeout_s
    armed = _armed_from(target[0])
    while time.monotonic() < deadline:
        if await link.wait_message("HEARTBEAT", armed, ARM_RETRY_S) is not None:
            log.info("vehicle armed")
            return
        if await arm(link, target) == 0:  # MAV_RESULT_ACCEPTED
            log.info("vehicle armed (--arm)")
            return
    log.warning("not armed after %g s of asking: arm it from a ground station", timeout_s)


async def read_steering_params(
    link: MavlinkLink,
    system: int,
    armed: bool,
    channel: int,
    servo: ServoChannel,
    nav: Navigator,
    ground: bool = False,
) -> None:
    """The steering parameters the track law uses, read once the vehicle is armed: the
    channel's dead zone RCn_DZ (ArduPilot sets its default, 30 µs on Rover, in its first
    second; a read at boot, SITL's at once, gets 0) and, on a ``ground`` vehicle (Rover: a
    rover or a boat), TURN_RADIUS for the track law's prior radius."""
    if not armed:
        while await link.wait_message("HEARTBEAT", _armed_from(system), ARMED_WAIT_S) is None:
            pass
    name = f"RC{channel}_DZ"
    values = await link.read_params([name, *[TURN_RADIUS] * ground], PARAM_READ_TIMEOUT_S)
    value = values.get(name)
    if value is None:
        log.info("%s not read: the track law assumes no steering dead zone", name)
    full_lock_m = values.get(TURN_RADIUS)
    if full_lock_m is not None:
        prior_m = nav.facts.vehicle_turn_radius(full_lock_m, int(value or 0), servo)
        if prior_m is not None:
            log.info(
                "%s %.2f m at full steering: the track law's prior is %.1f m at its limit",
                TURN_RADIUS, full_lock_m, prior_m,
            )  # fmt: skip
    if value is None:
        return
    steps = nav.facts.steering_dead_zone(int(value), servo)
    if steps:
        log.info(
            "steering dead zone ±%d µs (%s) = %.1f byte steps: pulses within it do not "
            "steer, the track law's commands start at its edge", value, name, steps,
        )  # fmt: skip
