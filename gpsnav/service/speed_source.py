"""Which ground speed the speed hold (gpsnav.pwm.speed) runs on: the autopilot's own velocity
estimate, or the GPS fixes' speed.

Against an ArduPilot Rover whose GPS gpsnav steers on (GPS_RAW_INT), gpsnav asks for
GLOBAL_POSITION_INT at ``SpeedParams.velocity_rate_hz`` and updates the speed hold on each one
(its vx, vy: the EKF's velocity, which ArduPilot's own AR_AttitudeControl speed loop runs on),
sending the throttle at once; the fixes still steer. The estimate is IMU-aided, so it has
none of the GPS's lag, and it comes faster than the fixes: on the GPS speed alone the loop
sees each change some 0.4 s late at 5 Hz (the receiver's lag, the stream's phase, a fix
period's hold), which a vehicle answering its throttle in under a second (SITL's motorboat)
turns into a limit cycle with ArduPilot's own gains.

The fixes' speed drives instead while the estimate is not coming (never asked, refused, or
stopped: ``VELOCITY_STALE_S``), with an NMEA or gpsd GPS (the autopilot's estimate may not
be of that GPS), on a plane (its throttle stick asks for an airspeed: no speed is used),
against a lock-step vehicle (``gpsnav sim``: it takes any override as the answer to its
next fix, so only fixes may be answered) and on PX4 (its SIH rover held the speed worse on
its estimate than on the fixes: docs/speed.md).
"""

from __future__ import annotations

import logging

from gpsnav.config import Config
from gpsnav.guidance.mission import Mission
from gpsnav.link.mavlink import MavlinkLink, mavlink2
from gpsnav.service.vehicle_setup import vehicle_family

log = logging.getLogger("gpsnav.service")

VELOCITY_STALE_S = 0.5
"""The estimate drives the speed hold while its last two came within this (s, service
clock) of each other and of now; else the fixes' GPS speed does."""


def velocity_rate_hz(
    config: Config, mav_type: int, autopilot: int, external_gps: bool, lock_step: bool
) -> float:
    """The GLOBAL_POSITION_INT rate (Hz) to ask for the speed hold; 0: run it on the fixes."""
    if config.speed_mps is None or external_gps or lock_step:
        return 0.0
    if vehicle_family(mav_type) == "plane" or autopilot != mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA:
        return 0.0
    return config.speed.velocity_rate_hz


class SpeedSource:
    """Which speed drives the speed hold now (module doc). State: whether the estimate is
    used at all (``use_velocity``, set once it is asked for) and when the last two came."""

    def __init__(self) -> None:
        self.use_velocity = False
        self._last_s: tuple[float | None, float | None] = (None, None)

    def velocity(self, now_s: float) -> bool:
        """An estimate came at ``now_s`` (s): True if it is to drive the speed hold."""
        if not self.use_velocity:
            return False
        self._last_s = (self._last_s[1], now_s)
        return True

    def fixes_drive(self, now_s: float) -> bool:
        """True while the fixes' GPS speed is to drive the speed hold at ``now_s`` (s)."""
        before, last = self._last_s
        if before is None or last is None:
            return True
        return last - before > VELOCITY_STALE_S or now_s - last > VELOCITY_STALE_S


async def ask_velocity(link: MavlinkLink, rate_hz: float) -> None:
    """Ask for GLOBAL_POSITION_INT at ``rate_hz``; log how the speed is measured."""
    how = await link.request_message_interval(mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, rate_hz)
    log.info(
        "speed measured by the autopilot's velocity estimate (GLOBAL_POSITION_INT at %g Hz, "
        "asked by %s), the GPS speed while it does not come",
        rate_hz, how,
    )  # fmt: skip


def warn_unheld_speeds(mission: Mission, config: Config) -> None:
    """The mission sets speeds (DO_CHANGE_SPEED) that no --speed will hold: say so."""
    at = [mission.label(k) for k, w in enumerate(mission.waypoints) if w.speed_mps]
    if at and config.speed_mps is None:
        throttle = "open loop" if config.throttle_pwm_us is not None else "the pilot's"
        log.warning(
            "the mission sets speeds (DO_CHANGE_SPEED) from %s on: not held without "
            "--speed (the throttle stays %s)", at[0], throttle,
        )  # fmt: skip
