"""One session per output kind: how a run opens its output and configures the vehicle.

``MavlinkSession``: the link to an autopilot (RC override or MANUAL_CONTROL): wait for its
heartbeat, download its mission when it is the one flown, read its outputs and adopt the
set-up they decide, apply --mode and --arm. ``DutySerialSession``: the paper's own hardware,
the duty byte over a serial line to the servo controller (firmware/), no autopilot to ask.

Each has ``open()`` (the output, started), ``configure()`` (ends with the service's
``configured()``) and ``close()`` (after the release). The set-up both share (telemetry,
start-up hook, GPS source, signals, the release) is the service's (runner.py).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from gpsnav.config import Config, ConfigError
from gpsnav.link.mavlink import MavlinkLink, mavlink2, signing_key_from_arg
from gpsnav.link.missions import MissionError
from gpsnav.link.output import DutySerialOutput, RcOverrideOutput
from gpsnav.link.signing import signing_advice
from gpsnav.link.statustext import StatusTextSender
from gpsnav.service.host import Host
from gpsnav.service.session import SetUp
from gpsnav.service.speed_setup import read_speed_hold
from gpsnav.service.speed_source import ask_velocity, velocity_rate_hz
from gpsnav.service.startup import (
    is_armed,
    keep_arming,
    read_steering_params,
    request_streams,
    steering_output,
)
from gpsnav.service.vehicle_mission import VehicleMission
from gpsnav.service.vehicle_setup import (
    GROUND_TYPES,
    Outputs,
    mode_and_arm,
    read_outputs,
    vehicle_family,
    vehicle_mode_name,
)

log = logging.getLogger("gpsnav.service")


class MavlinkSession:
    """The autopilot over MAVLink: the link, the vehicle's heartbeat, its configuration."""

    def __init__(self, service: Host, on_message: Callable[[Any, float], None]) -> None:
        self.service = service
        self._on_message = on_message  # (the service's inbox)

    async def open(self) -> None:
        """The link to the autopilot, started, and STATUSTEXT on it."""
        s, c = self.service, self.service.config
        key = signing_key_from_arg(c.signing_key) if c.signing_key else None
        s.link = MavlinkLink(
            c.connect, on_message=self._read, on_state=s.on_link_state, baud=c.baud,
            source_system=c.source_system, source_component=c.source_component,
            signing_key=key, require_signed=c.require_signed, tlog_path=c.tlog,
            clock=time.perf_counter,
        )  # fmt: skip
        s.link.on_batch_end = s.sender.batch_end  # one read's commands sent as it ends
        s.texts = StatusTextSender(s.link)
        s.gcs.say = s.texts.say
        await s.link.start()

    def _read(self, msg: Any, arrival_s: float) -> None:
        """One message of a read to the inbox; what it decides goes at the read's end."""
        self.service.sender.reading = True
        self._on_message(msg, arrival_s)

    async def configure(self) -> None:
        """Wait for the vehicle, download its mission if it is to be flown, configure it."""
        s, c = self.service, self.service.config
        link, texts = s.link, s.texts
        assert link is not None and texts is not None
        log.info("waiting for a vehicle heartbeat on %s", c.connect)
        # (gpsnav sim may have found the vehicle already, to upload the mission to it)
        hb = link.vehicle or await link.wait_heartbeat(c.heartbeat_timeout_s)
        s.enter("configuring")
        s.target = s.target or (hb.system, hb.component)
        texts.system = s.target[0]  # our texts as a component of the vehicle
        log.info(
            "vehicle %d/%d: MAV_TYPE %d, autopilot %d",
            hb.system, hb.component, hb.mav_type, hb.autopilot,
        )  # fmt: skip
        try:
            if not s.mission_known:
                await self._download_mission()
            await self._configure_vehicle()
        except (ConfigError, MissionError) as e:
            s.gcs.refused(str(e))
            raise

    def close(self) -> None:
        """The last texts (the end, the release), then the link."""
        s = self.service
        if s.texts is not None:
            s.texts.close()
        if s.link is not None:
            s.link.close()

    def _vehicle(self) -> tuple[MavlinkLink, tuple[int, int]]:
        s = self.service
        assert s.link is not None and s.target is not None and s.link.vehicle is not None
        return s.link, s.target

    async def _download_mission(self) -> None:
        """The vehicle's mission (``mission`` None): download, start at its current item."""
        s = self.service
        link, target = self._vehicle()
        assert link.vehicle is not None
        vm = s.vehicle_mission = VehicleMission(
            link, target, link.vehicle.autopilot, s.use_mission,
            lambda index, why: s.nav.go_to(index, s.clock.now(), why), s.spawn,
        )  # fmt: skip
        mission = await vm.download()
        s.use_mission(mission, *await vm.first_index(s.config.start_at))

    async def _configure_vehicle(self) -> None:
        """Read the vehicle's outputs and adopt the set-up they decide; the streams, the
        arming retries and the dead zone run on in the background."""
        s, c = self.service, self.service.config
        link, target = self._vehicle()
        vehicle = link.vehicle
        assert vehicle is not None
        # the streams are asked for in the background: their acks need not hold up steering;
        # RC_CHANNELS only for a takeover switch
        rc_rate_hz = c.rate_hz if c.switch_channel is not None else None
        plane = vehicle_family(vehicle.mav_type) == "plane"
        air_speed = plane and c.law == "track" and c.track.estimate_wind  # for the wind fit
        s.spawn(request_streams(link, rc_rate_hz, gps=not s.external_gps, air_speed=air_speed))
        mode = c.set_mode.upper() if c.set_mode else vehicle_mode_name(vehicle)
        out = await read_outputs(link, c, vehicle.mav_type, mode, vehicle.autopilot)
        advice = signing_advice(link.counts, c.signing_key is not None)
        if advice is not None:
            log.warning(advice)
        s.nav.facts.vehicle_type(
            vehicle.mav_type, out.plane_stick, out.bank, out.roll, out.l1_period_s
        )
        lock_step = not s.pacing.refresh_between_fixes
        tick_hz = c.track.turn_tick_hz if c.law == "track" and c.track.cut_within_m else 0.0
        if out.bank is not None and tick_hz > 0.0 and not lock_step:
            s.spawn(self._ask_turn_ticks(link, tick_hz))
        driven = replace(
            c, channel=out.channel, servo=out.servo, throttle_channel=out.throttle_channel
        )
        output = s.given_output
        if output is None:
            output = steering_output(out, link, target, driven)
        s.adopt(SetUp(out.channel, out.servo, out.throttle_channel, output, out.plane_stick))
        if c.speed_mps is not None:
            s.nav.speed_hold = await read_speed_hold(link, driven, out, mode)
            kind = (vehicle.mav_type, vehicle.autopilot)
            rate_hz = velocity_rate_hz(c, *kind, s.external_gps, lock_step)
            if rate_hz > 0.0:
                s.nav.speed_source.use_velocity = True
                s.spawn(ask_velocity(link, rate_hz))
        await self._read_steering_facts(out)
        await self._set_mode_and_arm(driven)
        s.configured()

    @staticmethod
    async def _ask_turn_ticks(link: MavlinkLink, rate_hz: float) -> None:
        """Ask for the position stream whose messages time a corner's roll-in between fixes
        (TrackParams.turn_tick_hz); log it."""
        msg_id = mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
        how = await link.request_message_interval(msg_id, rate_hz)
        log.info(
            "a corner's roll-in timed between fixes on GLOBAL_POSITION_INT at %g Hz "
            "(asked by %s)", rate_hz, how,
        )  # fmt: skip

    async def _read_steering_facts(self, out: Outputs) -> None:
        """The steering channel's dead zone and the full-lock radius, for a law that models
        them, read once the vehicle is armed (ArduPilot RC override): in the background, or
        before the first fix is answered where the pacing asks (a lock-step vehicle's fixes
        wait for that answer, so the law has them from its first fix on in every run)."""
        s, setup = self.service, self.service.setup
        link, target = self._vehicle()
        assert link.vehicle is not None and setup is not None
        ardupilot = link.vehicle.autopilot == mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA
        # a plane's roll stick in FBWA/FBWB/CRUISE has none: the bank demand is the stick
        # × ROLL_LIMIT_DEG from trim (SITL: 20 µs → 2.6° of 65°, 79 µs → 10.2°), RC1_DZ aside
        roll = out.plane_stick == "roll"
        rc = isinstance(setup.output, RcOverrideOutput)
        if s.nav.law.steering_facts and ardupilot and rc and not roll:
            armed = is_armed(s.vehicle_modes[0])
            ground = link.vehicle.mav_type in GROUND_TYPES
            read = read_steering_params(
                link, target[0], armed, setup.channel, setup.servo, s.nav, ground
            )
            if armed and s.pacing.facts_before_steering:
                await read
            else:
                s.spawn(read)

    async def _set_mode_and_arm(self, driven: Config) -> None:
        """Apply --mode and --arm (``driven``: the config on the set-up's channels); the end
        mode and the GCS watch start beside steering."""
        s = self.service
        link, target = self._vehicle()
        vehicle = link.vehicle
        assert vehicle is not None
        if vehicle.autopilot == mavlink2.MAV_AUTOPILOT_PX4 and (driven.arm or driven.set_mode):
            # PX4 arms and enters a stick mode only while it has stick input
            s.sender.hold_centred(driven.refresh_period_s)
        kind = (vehicle.mav_type, vehicle.autopilot)
        s.spawn(s.safe_end.start(link, target, kind, s.nav))  # end mode, GCS watch
        s.vehicle_modes = await mode_and_arm(link, driven, target, kind, s.vehicle_modes)
        if driven.arm and not is_armed(s.vehicle_modes[0]):
            s.spawn(keep_arming(link, target, driven.arm_timeout_s))


class DutySerialSession:
    """The paper's own hardware: GPS from NMEA or gpsd, the duty byte over a serial line to
    the servo controller (firmware/), no MAVLink. The controller detects the pilot's takeover
    itself and falls back to neutral, then the pilot, when the frames stop; the serial line
    stands for the link (link-lost when it is down)."""

    def __init__(self, service: Host) -> None:
        self.service = service
        self.output = DutySerialOutput(service.config.output, on_state=service.on_link_state)

    async def open(self) -> None:
        """The serial line to the servo controller, started."""
        await self.output.start()

    async def configure(self) -> None:
        """No vehicle to ask: the config's channels (the defaults where it names none)."""
        s = self.service
        s.enter("configuring")
        s.adopt(SetUp.from_config(s.config, self.output))
        s.configured()

    def close(self) -> None:
        """The serial line."""
        self.output.close()
