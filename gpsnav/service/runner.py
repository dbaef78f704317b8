"""The asyncio service: connect, wait for the vehicle, stream GPS, steer, release.

Reads as the task it does (as MAVSDK's examples): open the link, wait for the autopilot's
heartbeat, ask for GPS_RAW_INT and RC_CHANNELS, check that the autopilot will accept our
overrides, then answer every fix with an override and refresh it at a steady rate until the
mission is complete or we are told to stop — and always hand the servo back on the way out.

The service's parts, one job each: ``navigator.py`` (the state machine: what to send),
``sending.py`` (what goes out, when), ``gcs_report.py`` (what the ground station is told,
in STATUSTEXT), ``startup.py`` (the GPS source, the steering output,
the start-up work beside steering), ``vehicle_setup.py`` (what the vehicle's parameters and
modes decide), ``summary.py`` (the ``--json`` fields), ``clock.py`` and ``pacing.py`` (time).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import signal
import time
from collections.abc import Awaitable, Callable, Coroutine, Iterable
from dataclasses import replace
from pathlib import Path
from typing import IO, Any, TypeVar

from gpsnav.config import Config, ConfigError
from gpsnav.guidance.mission import Mission, Waypoint
from gpsnav.link.fix import Fix
from gpsnav.link.gps import fix_from_gps_raw_int
from gpsnav.link.heartbeat import is_vehicle_heartbeat
from gpsnav.link.mavlink import MavlinkLink, mavlink2, signing_key_from_arg
from gpsnav.link.missions import MissionError
from gpsnav.link.output import RELEASE, DutySerialOutput, RcOverrideOutput, SteeringOutput
from gpsnav.link.signing import signing_advice
from gpsnav.link.statustext import StatusTextSender
from gpsnav.service.clock import Clock, MonotonicClock
from gpsnav.service.ending import SafeEnd
from gpsnav.service.gcs_report import GcsReport
from gpsnav.service.navigator import Navigator, Transition, Values
from gpsnav.service.pacing import Pacing, RealTime
from gpsnav.service.records import RunRecord, TelemetryCsv
from gpsnav.service.sending import Sender
from gpsnav.service.speed_setup import read_speed_hold
from gpsnav.service.startup import (
    is_armed,
    keep_arming,
    open_gps,
    read_steering_params,
    request_streams,
    steering_output,
)
from gpsnav.service.summary import active_leg, run_summary
from gpsnav.service.vehicle_mission import VehicleMission
from gpsnav.service.vehicle_setup import (
    GROUND_TYPES,
    ClockRatio,
    mode_and_arm,
    read_outputs,
    refresh_period_for,
    steer_block,
    vehicle_mode_name,
)

log = logging.getLogger("gpsnav.service")

Progress = Callable[["Service", float], None]
_T = TypeVar("_T")


class Service:
    """One navigation run against one autopilot link (and optionally an NMEA receiver)."""

    def __init__(
        self,
        config: Config,
        mission: Mission | None,
        *,
        pacing: Pacing | None = None,
        start: Waypoint | None = None,
        progress: Progress | None = None,
        tick_period_s: float | None = None,
        keep_track: bool = False,
    ) -> None:
        self.config = config
        self._mission = mission
        self.mission_from_vehicle = mission is None  # the vehicle's (downloaded), not a file's
        self.vehicle_mission: VehicleMission | None = None
        self.pacing: Pacing = pacing or RealTime()
        """How time runs: the wall clock (``gpsnav run``) or a simulation (gpsnav.sim)."""
        self.clock: Clock = self.pacing.clock
        self.start = start
        """Where the vehicle starts, when known before the first fix (``gpsnav sim``)."""
        self._refresh_period_s: float | None = None  # on the vehicle's clock rate, once known
        self.gcs = GcsReport(mission, lambda: self._nav.active_index if self._nav else None)
        """What the ground station is told (STATUSTEXT once there is a MAVLink link)."""
        self._nav = None if mission is None else self._navigator(mission)
        self.record = RunRecord(keep_track=keep_track)
        self.progress = progress
        self.link: MavlinkLink | None = None
        self.texts: StatusTextSender | None = None
        self._given_output: SteeringOutput | None = None
        self.sender = Sender(self.record)
        """Where the navigator's commands go (its output chosen once the vehicle is known)."""
        self.target: tuple[int, int] | None = None
        self.events: list[dict[str, Any]] = []
        self.nmea_counts: dict[str, int] = {}
        """The GPS source's counts (NMEA reader or gpsd client)."""
        self.output_counts: dict[str, int] = {}
        self._tick_period_given_s = tick_period_s
        self._tick_period_s = tick_period_s or min(0.05, config.refresh_period_s / 2)
        # on the wall clock, the refresh follows the vehicle's clock rate (SITL --speedup)
        self.clock_ratio = ClockRatio() if isinstance(self.clock, MonotonicClock) else None
        self._vehicle_modes = (0, 0)  # (base_mode, custom_mode) of the last heartbeat
        self._configured = False
        # The navigator starts at the first fix after the vehicle is configured; until then
        # fixes go unanswered (the pacing is told: a simulated vehicle waits), so a run does
        # not depend on how long the configuration took.
        self._navigating = False
        self._first_fix: tuple[Fix, float, float] | None = None
        self.started_at: tuple[float, float] | None = None
        """(service clock s, perf_counter s) when navigation began: start-up ends there."""
        self._telemetry: TelemetryCsv | None = None
        self._telemetry_file: IO[str] | None = None
        self._tasks: list[asyncio.Task[None]] = []
        """Start-up work running beside steering (streams, arming, dead zone)."""
        self._plane_stick: str | None = None  # the plane's stick gpsnav chose at start
        self.safe_end = SafeEnd(config, self._send, self.stop, self._spawn, self.gcs)
        self._stop = asyncio.Event()
        self._stop_reason = ""

    @property
    def mission(self) -> Mission:
        """The mission flown (the vehicle's: once downloaded, then the latest upload)."""
        return _known(self._mission)

    @property
    def nav(self) -> Navigator:
        """The navigator (for the vehicle's mission: once it is downloaded)."""
        return _known(self._nav)

    def _navigator(self, mission: Mission) -> Navigator:
        nav = Navigator(
            self.config, mission, on_transition=self._on_transition,
            refresh_between_fixes=self.pacing.refresh_between_fixes, on_event=self.gcs.event,
        )  # fmt: skip
        nav.refresh_period_s = self._refresh_period_s or nav.refresh_period_s  # (clock ratio)
        return nav

    async def _download_mission(self) -> None:
        """The vehicle's mission (``mission`` None): download, start at its current item."""
        link = self.link
        assert link is not None and self.target is not None and link.vehicle is not None
        vm = self.vehicle_mission = VehicleMission(
            link, self.target, link.vehicle.autopilot, self._use_mission,
            lambda index, why: self.nav.go_to(index, self.clock.now(), why), self._spawn,
        )  # fmt: skip
        mission = await vm.download()
        self._use_mission(mission, *await vm.first_index(self.config.start_at))

    def _use_mission(self, mission: Mission, index: int, why: str = "") -> None:
        """Fly ``mission`` from target ``index``: the vehicle's, downloaded or a new upload."""
        self._mission = self.gcs.mission = mission
        if self._nav is not None:
            self._nav.set_mission(mission, index, self.clock.now())
            return
        self._nav = self._navigator(mission)
        if index:
            self._nav.go_to(index, self.clock.now(), why)

    # --- the task --------------------------------------------------------------------------

    async def run(
        self, on_listening: Callable[[], Awaitable[str | None]] | None = None
    ) -> dict[str, Any]:
        """Navigate until the mission is complete or a stop is asked; returns the summary.

        ``on_listening`` is awaited once the link is open, before waiting for the vehicle
        (``gpsnav sim`` starts the vehicle there, so the vehicle's first fix is heard); it
        returns the NMEA source it created, if any, to read instead of ``config.nmea``.
        """
        c = self.config
        if c.output.startswith("duty-serial:"):
            return await self._run_without_autopilot(on_listening)
        key = signing_key_from_arg(c.signing_key) if c.signing_key else None
        self.link = MavlinkLink(
            c.connect, on_message=self._on_message, on_state=self._on_link_state, baud=c.baud,
            source_system=c.source_system, source_component=c.source_component,
            signing_key=key, require_signed=c.require_signed, tlog_path=c.tlog,
            clock=time.perf_counter,
        )  # fmt: skip
        self.texts = StatusTextSender(self.link)
        self.gcs.say = self.texts.say
        self._open_telemetry()
        self._signal_handlers(install=True)
        nmea = None
        try:
            await self.link.start()
            created = await on_listening() if on_listening is not None else None
            if created:
                self.config = c = replace(c, nmea=created)
            # every input open before the vehicle is waited for: no first fix is missed
            nmea = await open_gps(self.config, self._on_gps_fix, self._on_gps_state)
            log.info("waiting for a vehicle heartbeat on %s", c.connect)
            # (gpsnav sim may have found the vehicle already, to upload the mission to it)
            hb = self.link.vehicle or await self.link.wait_heartbeat(c.heartbeat_timeout_s)
            self.target = self.target or (hb.system, hb.component)
            self.texts.system = self.target[0]  # our texts as a component of the vehicle
            log.info(
                "vehicle %d/%d: MAV_TYPE %d, autopilot %d",
                hb.system,
                hb.component,
                hb.mav_type,
                hb.autopilot,
            )
            try:
                if self._nav is None:
                    await self._download_mission()
                await self._configure_vehicle()
            except (ConfigError, MissionError) as e:
                self.gcs.refused(str(e))
                raise
            await self._steer_until_stopped()
        finally:
            await self._release_and_close(nmea)
        return self.summary()

    async def _run_without_autopilot(
        self, on_listening: Callable[[], Awaitable[str | None]] | None
    ) -> dict[str, Any]:
        """The paper's own hardware: GPS from NMEA or gpsd, the duty byte over a serial line
        to the servo controller (firmware/), no MAVLink. The controller detects the pilot's
        takeover itself and falls back to neutral, then the pilot, when the frames stop; the
        serial port stands for the link (link-lost when it is down)."""
        self.config = c = self.config.with_output_defaults()
        self.nav.set_outputs(c)
        out = DutySerialOutput(c.output, on_state=self._on_link_state)
        self._open_telemetry()
        self._signal_handlers(install=True)
        gps = None
        try:
            await out.start()
            self.sender.output = out
            created = await on_listening() if on_listening is not None else None
            if created:
                self.config = replace(self.config, nmea=created)
            gps = await open_gps(self.config, self._on_gps_fix, self._on_gps_state)
            self._configured = True
            await self._steer_until_stopped()
        finally:
            await self._release_and_close(gps)
            out.close()
        return self.summary()

    def _open_telemetry(self) -> None:
        path = self.config.telemetry_csv
        if path:
            # open for the whole run; closed in _release_and_close
            self._telemetry_file = Path(path).open("w", newline="", encoding="utf-8")  # noqa: SIM115
            self._telemetry = TelemetryCsv(self._telemetry_file, lambda i: self.mission.seq(i))

    async def _steer_until_stopped(self) -> None:
        ticker = asyncio.create_task(self._ticker())
        try:
            await self._stop.wait()
        finally:
            self.sender.stop_centred()
            await _cancel([ticker, *self._tasks])

    def use_output(self, output: SteeringOutput) -> None:
        """Send the commands to ``output`` (started) instead of the vehicle's RC override;
        before the vehicle is configured (``gpsnav sim``: the fake vehicle's servo controller
        on its pty, from the start-up hook)."""
        self._given_output = output

    def stop(self, reason: str) -> None:
        """Ask the run to end (releases the servo on the way out)."""
        if not self._stop.is_set():
            self._stop_reason = reason
            log.info("stopping: %s", reason)
            self._stop.set()

    async def _configure_vehicle(self) -> None:
        """Read the vehicle's outputs, choose the steering output, apply --mode / --arm;
        the streams, the arming retries and the dead zone run on in the background."""
        link, target, c = self.link, self.target, self.config
        assert link is not None and target is not None and link.vehicle is not None
        # the streams are asked for in the background: their acks need not hold up steering
        self._spawn(request_streams(link, c.rate_hz, gps=not c.external_gps))
        vehicle = link.vehicle
        mode = c.set_mode.upper() if c.set_mode else vehicle_mode_name(vehicle)
        out = await read_outputs(link, c, vehicle.mav_type, mode, vehicle.autopilot)
        advice = signing_advice(link.counts, c.signing_key is not None)
        if advice is not None:
            log.warning(advice)
        self._plane_stick = out.plane_stick
        self.nav.vehicle_type(vehicle.mav_type, out.plane_stick, out.bank)
        self.config = c = replace(
            c, channel=out.channel, servo=out.servo, throttle_channel=out.throttle_channel
        )
        self.nav.set_outputs(c)
        if c.speed_mps is not None:
            self.nav.speed_hold = await read_speed_hold(link, c, out, mode)
        assert c.channel is not None and c.servo is not None
        output = self._given_output
        if output is None:
            output = steering_output(out, link, target, c)
        if isinstance(output, RcOverrideOutput):
            output.unsolicited_to_all = self.pacing.unsolicited_to_all
        self.sender.output = output
        ardupilot = vehicle.autopilot == mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA
        # a plane's roll stick in FBWA/FBWB/CRUISE has none: the bank demand is the stick
        # × ROLL_LIMIT_DEG from trim (SITL: 20 µs → 2.6° of 65°, 79 µs → 10.2°), RC1_DZ aside
        roll = out.plane_stick == "roll"
        if c.law == "track" and ardupilot and isinstance(output, RcOverrideOutput) and not roll:
            armed = is_armed(self._vehicle_modes[0])
            ground = vehicle.mav_type in GROUND_TYPES
            read = read_steering_params(
                link, target[0], armed, c.channel, c.servo, self.nav, ground
            )
            if armed and self.pacing.facts_before_steering:
                await read  # lock-step: the law has them from the first fix on, every run
            else:
                self._spawn(read)
        if vehicle.autopilot == mavlink2.MAV_AUTOPILOT_PX4 and (c.arm or c.set_mode):
            # PX4 arms and enters a stick mode only while it has stick input
            self.sender.hold_centred(c.refresh_period_s)
        kind = (vehicle.mav_type, vehicle.autopilot)
        self._spawn(self.safe_end.start(link, target, kind, self.nav))  # end mode, GCS watch
        self._vehicle_modes = await mode_and_arm(link, c, target, kind, self._vehicle_modes)
        if c.arm and not is_armed(self._vehicle_modes[0]):
            self._spawn(keep_arming(link, target, c.arm_timeout_s))
        self._configured = True
        if self._first_fix is not None:
            self._start_navigating(*self._first_fix)

    def _spawn(self, work: Coroutine[Any, Any, None]) -> None:
        """Run start-up ``work`` beside steering; cancelled when the run ends."""
        self._tasks.append(asyncio.create_task(work))

    @property
    def _serial_out(self) -> DutySerialOutput | None:
        """The serial line to the servo controller, when that is the output."""
        out = self.sender.output
        return out if isinstance(out, DutySerialOutput) else None

    def _start_navigating(self, fix: Fix, now: float, arrival_s: float) -> None:
        """Hand the navigator its first fix, with the vehicle's state as of then."""
        self._navigating = True
        self._first_fix = None
        self.started_at = (now, time.perf_counter())
        self.nav.heard(now)
        self._send(self.nav.on_heartbeat(now))
        self._send(self.nav.standby(self._steer_block(), now))
        self._on_fix(fix, now, arrival_s)

    def _steer_block(self) -> str | None:
        """Why the vehicle's arming or mode keeps us from steering (None: it does not)."""
        if self.link is None and self._serial_out is not None:
            return None  # no autopilot: nothing else decides whether we may steer
        vehicle = self.link.vehicle if self.link is not None else None
        if vehicle is None:
            return "no vehicle"
        return steer_block(
            vehicle.mav_type, vehicle.autopilot, *self._vehicle_modes, self._plane_stick
        )

    def _on_clock_ratio(self, ratio: float) -> None:
        """The vehicle's clock runs ``ratio`` × wall time: refresh often enough in its time."""
        period_s = self._refresh_period_s = refresh_period_for(self.config.rate_hz, ratio)
        if self._nav is not None:  # (else the navigator takes it when it is made)
            self._nav.refresh_period_s = period_s
        self._tick_period_s = self._tick_period_given_s or min(0.05, period_s / 2)
        log.info(
            "vehicle clock runs %.2f× wall time (time_boot_ms): override refresh %.0f Hz "
            "wall = %.1f Hz of vehicle time",
            ratio,
            1.0 / period_s,
            1.0 / (period_s * ratio),
        )

    async def _ticker(self) -> None:
        """Run the navigator's timers between messages: refresh, timeouts."""
        while True:
            await asyncio.sleep(self._tick_period_s)
            if not self.pacing.timers_due():
                continue  # the vehicle's messages drive the clock and the timers
            now = self.clock.now()
            out = self._serial_out
            if self._navigating and self.link is None and out is not None and out.up:
                self.nav.heard(now)  # the serial line to the controller is the link
            self._send(self.nav.tick(now))
            self.safe_end.tick(now)
            if self.nav.done:
                self.safe_end.finish(self.nav)

    async def _release_and_close(self, nmea: Any) -> None:
        """Hand every driven channel back (several times), then close everything."""
        link = self.link
        await _cancel([t for t in self._tasks if not t.done()])  # a start-up refused half-way
        c = self.config
        release = self._nav.release_values() if self._nav is not None else RELEASE
        await self.sender.release(release, c.release_repeats, c.release_spacing_s)
        if nmea is not None:
            self.nmea_counts = dict(nmea.counts)
            nmea.close()
        if self._serial_out is not None:
            self.output_counts = dict(self._serial_out.counts)
        if self.texts is not None:
            if self._stop_reason and self._nav is not None and not self._nav.done:
                self.gcs.stopped(self._stop_reason)
            self.texts.close()  # the last texts (the end, the release) before the link goes
        if link is not None:
            link.close()
        if self._telemetry_file is not None:
            self._telemetry_file.close()
        self._signal_handlers(install=False)

    # --- inputs ----------------------------------------------------------------------------

    def _on_message(self, msg: Any, arrival_s: float) -> None:
        if self._stop.is_set():
            return  # stopping: nothing more is steered, the release is the last word
        if msg.get_type() == "HEARTBEAT":  # all the end mode and the GCS watch read
            self.safe_end.on_message(msg, self.clock.now())
        if self.target is None:
            if not is_vehicle_heartbeat(msg):
                return
            # adopt the vehicle at its first heartbeat, so its first fix is answered too
            self.target = (msg.get_srcSystem(), msg.get_srcComponent())
        if msg.get_srcSystem() != self.target[0]:
            return
        if msg.get_srcComponent() == self.config.source_component != self.target[1]:
            return  # our own texts (sent as the vehicle's component), routed back: not news
        now = self._observe_clock(msg, arrival_s)
        if self._navigating:
            self.nav.heard(now)  # any message proves the link, as MAVProxy judges it
        kind = msg.get_type()
        out: Values | None
        if kind == "STATUSTEXT":
            log.info("vehicle says: %s", msg.text)
            return
        if kind == "MISSION_CURRENT" and self.vehicle_mission is not None:
            self.vehicle_mission.observe(msg, now)
        if kind == "GPS_RAW_INT" and not self.config.external_gps:
            self._on_fix(fix_from_gps_raw_int(msg), now, arrival_s)
            return
        if kind == "HEARTBEAT":
            if msg.get_srcComponent() != self.target[1]:
                return
            self._vehicle_modes = (msg.base_mode, msg.custom_mode)
            if not self._navigating:
                return
            self._send(self.nav.on_heartbeat(now))
            out = self.nav.standby(self._steer_block(), now)
        elif not self._navigating:
            return
        elif kind == "RC_CHANNELS" and self.config.switch_channel is not None:
            out = self.nav.on_rc_channels(
                getattr(msg, f"chan{self.config.switch_channel}_raw"), now
            )
        else:
            if kind == "GLOBAL_POSITION_INT":
                self.record.position(now, msg.lat * 1e-7, msg.lon * 1e-7, active_leg(self.nav))
            out = self.nav.tick(now)
        self._send(out)

    def _observe_clock(self, msg: Any, arrival_s: float) -> float:
        """Take the vehicle's time from ``msg`` and run the timer ticks its clock jumped
        over; the service's now (s). Measures the vehicle's clock rate on the wall clock."""
        boot_ms = getattr(msg, "time_boot_ms", None)
        if self.clock_ratio is not None and boot_ms is not None:
            ratio = self.clock_ratio.observe(boot_ms * 1e-3, arrival_s)
            if ratio is not None:
                self._on_clock_ratio(ratio)
        before_s = self.clock.now()
        self.clock.observe(msg)
        now = self.clock.now()
        for t_s in self.pacing.skipped_ticks(before_s, now, self._tick_period_s):
            if self._nav is not None:
                self._send(self._nav.tick(t_s))
        return now

    def _on_gps_fix(self, fix: Fix, arrival_s: float) -> None:
        if self._stop.is_set():
            return
        self._on_fix(fix, self.clock.now(), arrival_s)

    def _on_fix(self, fix: Fix, now: float, arrival_s: float) -> None:
        if not self._navigating:
            if self._configured:
                self._start_navigating(fix, now, arrival_s)
            else:
                self._first_fix = (fix, now, arrival_s)
                self.pacing.fix_owed(fix.valid)
            return
        nav = self.nav
        self.sender.fix_read()
        out = self.safe_end.holding() or nav.on_fix(fix, now)  # (an end under way: neutral)
        if self.vehicle_mission is not None:
            self.vehicle_mission.on_active(None if nav.law.done else nav.law.index, now)
        self.pacing.fix_owed(out is None and fix.valid)
        self._send(out, arrival_s)
        rec = self.record
        rec.fixes += 1
        step = nav.last_step if fix.valid else None
        if step is not None and nav.state == "steering":
            rec.command(now, step.duty)
        if self._telemetry is not None:
            self._telemetry.row(now, fix, step, nav.steer_us, nav.state)
        if self.progress is not None:
            self.progress(self, now)
        if nav.done:
            self.safe_end.finish(nav)  # the end mode first when one is due, then it stops

    def _on_transition(self, t: Transition) -> None:
        self.events.append(
            {"time_s": round(t.time_s, 3), "from": t.old, "to": t.new, "reason": t.reason}
        )
        self.gcs.transition(t)

    def _on_gps_state(self, up: bool, reason: str) -> None:
        if up:
            log.info("GPS up: %s", reason)
        elif not self._stop.is_set():
            log.warning("GPS down: %s", reason)

    def _on_link_state(self, up: bool, reason: str) -> None:
        if up:
            log.info("link up: %s", reason)
            if self.texts is not None:
                self.texts.link_up()  # what waited for the link (its loss) goes now
        elif not self._stop.is_set():  # closing at the end is no news
            log.warning("link down: %s", reason)

    # --- outputs ---------------------------------------------------------------------------

    def _send(self, values: Values | None, arrival_s: float | None = None) -> None:
        self.sender.send(values, arrival_s)

    # --- signals and summary ---------------------------------------------------------------

    def _signal_handlers(self, install: bool) -> None:
        """SIGINT and SIGTERM stop the run (``install``), or no longer do."""
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            # (where asyncio has no signal support it raises a subclass of RuntimeError)
            with contextlib.suppress(RuntimeError, ValueError):
                if install:
                    loop.add_signal_handler(sig, self.stop, f"signal {signal.Signals(sig).name}")
                else:
                    loop.remove_signal_handler(sig)

    def summary(self) -> dict[str, Any]:
        """The run's summary (the ``--json`` fields that do not depend on the simulator)."""
        out = run_summary(
            self.mission, self.nav, self.record, self.start,
            self._stop_reason or self.nav.reason, self.events,
        )  # fmt: skip
        if self.nmea_counts:
            key = "nmea_counts" if self.config.nmea else "gpsd_counts"
            out[key] = self.nmea_counts
        if self.output_counts:
            out["output_counts"] = self.output_counts
        if self.texts is not None:
            out["statustext_counts"] = self.texts.counts
        if self.clock_ratio is not None and self.clock_ratio.ratio is not None:
            out["vehicle_clock_ratio"] = round(self.clock_ratio.ratio, 3)
        out.update(self.safe_end.summary())
        if self.vehicle_mission is not None:
            out.update(self.vehicle_mission.summary())
        return out


def _known(value: _T | None) -> _T:
    """``value``, known once the vehicle's mission is downloaded (RuntimeError before)."""
    if value is None:
        raise RuntimeError("the vehicle's mission is not downloaded yet")
    return value


async def _cancel(tasks: Iterable[asyncio.Task[None]]) -> None:
    """Cancel ``tasks`` and wait for each to end."""
    for task in tasks:
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task
