"""The asyncio service: connect, wait for the vehicle, stream GPS, steer, release.

Reads as the task it does (as MAVSDK's examples): open the link, wait for the autopilot's
heartbeat, ask for GPS_RAW_INT (and RC_CHANNELS for a takeover switch), check that the
autopilot will accept our overrides, then answer every fix with an override and refresh it at
a steady rate until the mission is complete or we are told to stop — and always hand the
servo back on the way out.

One phase field says where a run is (session.py: connecting → configuring → navigating →
stopping). ``Config`` is what the user asked and is never rebound; what the vehicle decided
is a frozen ``SetUp`` (session.py), adopted once. One session per output kind (MAVLink to an
autopilot; duty frames over a serial line to the paper's servo controller) opens its output
and configures; the set-up they share (telemetry file, start-up hook, GPS source, signals)
is written once. Every resource is on one exit stack whose first entry is the hand-back
(release the servo, then close the output), so it runs last, whatever failed before it.
Vehicle messages go through a router (message id → handler), as fake_vehicle's.

The service's parts, one job each: ``navigator.py`` (the state machine: what to send),
``sending.py`` (what goes out, when), ``gcs_report.py`` (what the ground station is told,
in STATUSTEXT), ``startup.py`` (the GPS source, the steering output, the start-up work
beside steering), ``vehicle_setup.py`` (what the vehicle's parameters and modes decide),
``session.py`` (the phases and the set-up), ``summary.py`` (the ``--json`` fields),
``clock.py`` and ``pacing.py`` (time).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections.abc import Awaitable, Callable, Coroutine, Iterable
from dataclasses import replace
from pathlib import Path
from typing import IO, Any, TypeVar

from gpsnav.config import Config
from gpsnav.guidance.mission import Mission, Waypoint
from gpsnav.link.fix import Fix
from gpsnav.link.mavlink import MavlinkLink
from gpsnav.link.output import RELEASE, DutySerialOutput, RcOverrideOutput, SteeringOutput
from gpsnav.link.statustext import StatusTextSender
from gpsnav.service.clock import Clock
from gpsnav.service.ending import SafeEnd
from gpsnav.service.gcs_report import GcsReport
from gpsnav.service.inbox import Inbox
from gpsnav.service.navigator import Navigator, Transition, Values
from gpsnav.service.pacing import Pacing, RealTime
from gpsnav.service.records import RunRecord, TelemetryCsv
from gpsnav.service.sending import Sender
from gpsnav.service.session import Phase, SetUp, stop_on_signals
from gpsnav.service.sessions import DutySerialSession, MavlinkSession
from gpsnav.service.startup import (
    open_gps,
)
from gpsnav.service.summary import run_summary
from gpsnav.service.vehicle_mission import VehicleMission
from gpsnav.service.vehicle_setup import (
    ClockRatio,
    steer_block,
)

log = logging.getLogger("gpsnav.service")

Progress = Callable[["Service", float], None]
OnListening = Callable[[], Awaitable[str | None]]
Handler = Callable[[Any, float, float], Values | None]
"""A vehicle message's handler: (message, service now s, arrival perf_counter s) → command."""
_T = TypeVar("_T")


class Service:
    """One navigation run against one autopilot link (and optionally an NMEA receiver)."""

    config: Config
    """What the user asked (never rebound: what the vehicle decided is ``setup``)."""
    setup: SetUp | None
    """What the vehicle decided (channels, output, stick), once it is configured."""
    phase: Phase
    """Where the run is (gpsnav.service.session.Phase)."""
    pacing: Pacing
    """How time runs: the wall clock (``gpsnav run``) or a simulation (gpsnav.sim)."""
    inbox: Inbox
    """The vehicle's messages, routed by id; the vehicle's time and clock rate."""
    start: Waypoint | None
    """Where the vehicle starts, when known before the first fix (``gpsnav sim``)."""
    gcs: GcsReport
    """What the ground station is told (STATUSTEXT once there is a MAVLink link)."""
    sender: Sender
    """Where the navigator's commands go (its output chosen once the vehicle is known)."""
    nmea_counts: dict[str, int]
    """The GPS source's counts (NMEA reader or gpsd client)."""
    output_counts: dict[str, int]
    """The steering output's counts (a duty-serial line's frames and acks)."""
    external_gps: bool
    """GPS from NMEA or gpsd (the config's, or the start-up hook's), not GPS_RAW_INT."""
    started_at: tuple[float, float] | None
    """(service clock s, perf_counter s) when navigation began: start-up ends there."""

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
        self.config, self.setup, self.phase = config, None, "connecting"
        self._mission = mission
        self.mission_from_vehicle = mission is None  # the vehicle's (downloaded), not a file's
        self.vehicle_mission: VehicleMission | None = None
        self.pacing = pacing or RealTime()
        self.clock: Clock = self.pacing.clock
        self.inbox = Inbox(self, tick_period_s)
        self.start, self.progress = start, progress
        self._nav: Navigator | None = None
        self.gcs = GcsReport(mission, lambda: self._nav.active_index if self._nav else None)
        self._nav = None if mission is None else self._navigator(mission)
        self.record = RunRecord(keep_track=keep_track)
        self.link: MavlinkLink | None = None  # (MavlinkSession's, as its texts)
        self.texts: StatusTextSender | None = None
        self._session: MavlinkSession | DutySerialSession | None = None
        self.given_output: SteeringOutput | None = None
        self.sender = Sender(self.record)
        self.target: tuple[int, int] | None = None
        self.events: list[dict[str, Any]] = []
        self.nmea_counts, self.output_counts = {}, {}
        self.external_gps = config.external_gps
        self._gps_counts_key = "nmea_counts" if config.nmea else "gpsd_counts"
        self.vehicle_modes = (0, 0)  # (base_mode, custom_mode) of the last heartbeat
        # The navigator starts at the first fix once the vehicle is configured; until then
        # fixes go unanswered (the pacing is told: a simulated vehicle waits) and the last
        # one is kept, so a run does not depend on how long the configuration took.
        self._owed_fix: tuple[Fix, float, float] | None = None
        self.started_at = None
        self._telemetry: TelemetryCsv | None = None
        self._tasks: list[asyncio.Task[None]] = []  # start-up work beside steering
        self._tick_handle: asyncio.TimerHandle | None = None  # the next timer tick
        self.safe_end = SafeEnd(config, self.send, self.stop, self.spawn, self.gcs)
        self._stopped = asyncio.Event()  # set with the phase "stopping"
        self._stop_reason = ""

    @property
    def mission(self) -> Mission:
        """The mission flown (the vehicle's: once downloaded, then the latest upload)."""
        return _known(self._mission)

    @property
    def nav(self) -> Navigator:
        """The navigator (for the vehicle's mission: once it is downloaded)."""
        return _known(self._nav)

    @property
    def clock_ratio(self) -> ClockRatio | None:
        """The vehicle's clock rate on the wall clock (None on a simulation's clock)."""
        return self.inbox.clock_ratio

    @property
    def mission_known(self) -> bool:
        """The mission is known (a file's, or the vehicle's once downloaded)."""
        return self._mission is not None

    @property
    def navigating(self) -> bool:
        """The navigator has had its first fix (after the configuration)."""
        return self.started_at is not None

    def _navigator(self, mission: Mission) -> Navigator:
        config = self.setup.drive(self.config) if self.setup is not None else self.config
        nav = Navigator(
            config, mission, on_transition=self._on_transition,
            refresh_between_fixes=self.pacing.refresh_between_fixes, on_event=self.gcs.event,
        )  # fmt: skip
        nav.refresh_period_s = self.inbox.refresh_period_s or nav.refresh_period_s  # (ratio)
        return nav

    def use_mission(self, mission: Mission, index: int, why: str = "") -> None:
        """Fly ``mission`` from target ``index``: the vehicle's, downloaded or a new upload."""
        self._mission = self.gcs.mission = mission
        if self._nav is not None:
            self._nav.set_mission(mission, index, self.clock.now())
            return
        self._nav = self._navigator(mission)
        if index:
            self._nav.go_to(index, self.clock.now(), why)

    # --- the task --------------------------------------------------------------------------

    async def run(self, on_listening: OnListening | None = None) -> dict[str, Any]:
        """Navigate until the mission is complete or a stop is asked; returns the summary.

        ``on_listening`` is awaited once the output is open, before waiting for the vehicle
        (``gpsnav sim`` starts the vehicle there, so the vehicle's first fix is heard); it
        returns the NMEA source it created, if any, to read instead of ``config.nmea``.
        """
        async with contextlib.AsyncExitStack() as stack:
            stack.push_async_callback(self._hand_back)  # first in, so it runs last
            stop_on_signals(self.stop, install=True)  # (off again in the hand-back)
            session = self._session = self._session_for_output()
            await session.open()
            await self._listen(stack, on_listening)
            await session.configure()
            await self._steer_until_stopped()
        return self.summary()

    def _session_for_output(self) -> MavlinkSession | DutySerialSession:
        """The session of the config's output kind: duty frames on a serial line, or MAVLink."""
        if self.config.output.startswith("duty-serial:"):
            return DutySerialSession(self)
        return MavlinkSession(self, self.inbox.on_message)

    async def _listen(self, stack: contextlib.AsyncExitStack, hook: OnListening | None) -> None:
        """The set-up both sessions share: the telemetry file, the start-up ``hook``, the GPS
        source — every input open before the vehicle is waited for: no first fix is missed."""
        path = self.config.telemetry_csv
        if path:
            file = Path(path).open("w", newline="", encoding="utf-8")  # noqa: SIM115
            stack.callback(self._close_telemetry, file)  # (closed before the release)
            self._telemetry = TelemetryCsv(file, lambda i: self.mission.seq(i))
        created = await hook() if hook is not None else None
        gps_config = replace(self.config, nmea=created) if created else self.config
        self._gps_counts_key = "nmea_counts" if gps_config.nmea else "gpsd_counts"
        self.external_gps = gps_config.external_gps
        gps = await open_gps(gps_config, self._on_gps_fix, self._on_gps_state)
        if gps is not None:
            stack.callback(self._close_gps, gps)
        stack.push_async_callback(self._cancel_tasks)  # last in, so it runs first

    def enter(self, phase: Phase) -> None:
        """Go on to ``phase``, unless a stop was asked (stopping is the last phase)."""
        if self.phase != "stopping":
            log.debug("phase %s → %s", self.phase, phase)
            self.phase = phase

    def adopt(self, setup: SetUp) -> None:
        """Steer through ``setup`` from now on: the navigator drives its channels (in
        standby, before any override has gone out), the sender writes to its output."""
        self.setup = setup
        self.nav.set_outputs(setup.drive(self.config))
        if isinstance(setup.output, RcOverrideOutput):
            setup.output.unsolicited_to_all = self.pacing.unsolicited_to_all
        self.sender.output = setup.output

    def configured(self) -> None:
        """Configuration done: navigate from the fix that waited for it, else the next."""
        self.enter("navigating")
        if self.phase == "navigating" and self._owed_fix is not None:
            self._start_navigating(*self._owed_fix)

    async def _steer_until_stopped(self) -> None:
        self._schedule_tick()
        try:
            await self._stopped.wait()
        finally:
            if self._tick_handle is not None:
                self._tick_handle.cancel()
            self.sender.stop_centred()
            await _cancel(list(self._tasks))

    def use_output(self, output: SteeringOutput) -> None:
        """Send the commands to ``output`` (started) instead of the vehicle's RC override;
        before the vehicle is configured (``gpsnav sim``: the fake vehicle's servo controller
        on its pty, from the start-up hook)."""
        self.given_output = output

    def stop(self, reason: str) -> None:
        """Ask the run to end (releases the servo on the way out)."""
        if self.phase != "stopping":
            self._stop_reason = reason
            log.info("stopping: %s", reason)
            self.phase = "stopping"
            self._stopped.set()

    def spawn(self, work: Coroutine[Any, Any, None]) -> None:
        """Run start-up ``work`` beside steering; cancelled when the run ends."""
        self._tasks.append(asyncio.create_task(work))

    @property
    def _serial_out(self) -> DutySerialOutput | None:
        """The serial line to the servo controller, when that is the output."""
        out = self.sender.output
        return out if isinstance(out, DutySerialOutput) else None

    def _start_navigating(self, fix: Fix, now: float, arrival_s: float) -> None:
        """Hand the navigator its first fix, with the vehicle's state as of then."""
        self._owed_fix = None
        self.started_at = (now, time.perf_counter())
        self.nav.heard(now)
        self.send(self.nav.on_heartbeat(now))
        self.send(self.nav.standby(self.steer_block(), now))
        self.on_fix(fix, now, arrival_s)

    def steer_block(self) -> str | None:
        """Why the vehicle's arming or mode keeps us from steering (None: it does not)."""
        if self.link is None and self._serial_out is not None:
            return None  # no autopilot: nothing else decides whether we may steer
        vehicle = self.link.vehicle if self.link is not None else None
        if vehicle is None:
            return "no vehicle"
        stick = self.setup.stick if self.setup is not None else None
        return steer_block(vehicle.mav_type, vehicle.autopilot, *self.vehicle_modes, stick)

    def _schedule_tick(self) -> None:
        """The next timer tick, one tick period (s) from now: a plain timer callback, as a
        task sleeping in a loop costs a future and a second event-loop turn per tick."""
        loop = asyncio.get_running_loop()
        self._tick_handle = loop.call_later(self.inbox.tick_period_s, self._tick)

    def _tick(self) -> None:
        """Run the navigator's timers between messages: refresh, timeouts."""
        try:
            if not self.pacing.timers_due():
                return  # the vehicle's messages drive the clock and the timers
            now = self.clock.now()
            out = self._serial_out
            if self.navigating and self.link is None and out is not None and out.up:
                self.nav.heard(now)  # the serial line to the controller is the link
            self.send(self.nav.tick(now))
            self.safe_end.tick(now)
            if self.nav.done:
                self.safe_end.finish(self.nav)
        finally:
            self._schedule_tick()

    async def _cancel_tasks(self) -> None:
        """The start-up work still running (a start-up refused half-way), cancelled."""
        await _cancel([t for t in self._tasks if not t.done()])

    def _close_telemetry(self, file: IO[str]) -> None:
        self._telemetry = None  # no row after this
        file.close()

    def _close_gps(self, gps: Any) -> None:
        self.nmea_counts = dict(gps.counts)
        gps.close()

    async def _hand_back(self) -> None:
        """Hand every driven channel back (several times), then close the output. The exit
        stack's first entry: it runs last, after the rest is closed, whatever failed."""
        c = self.config
        release = self._nav.release_values() if self._nav is not None else RELEASE
        await self.sender.release(release, c.release_repeats, c.release_spacing_s)
        if self._serial_out is not None:
            self.output_counts = dict(self._serial_out.counts)
        nav = self._nav
        if self.texts is not None and self._stop_reason and nav is not None and not nav.done:
            self.gcs.stopped(self._stop_reason)
        if self._session is not None:
            self._session.close()
        stop_on_signals(self.stop, install=False)

    # --- inputs: vehicle messages, routed by id --------------------------------------------

    # --- inputs: fixes and states ----------------------------------------------------------

    def _on_gps_fix(self, fix: Fix, arrival_s: float) -> None:
        if self.phase == "stopping":
            return
        self.on_fix(fix, self.clock.now(), arrival_s)

    def on_fix(self, fix: Fix, now: float, arrival_s: float) -> None:
        if not self.navigating:
            if self.phase == "navigating":
                self._start_navigating(fix, now, arrival_s)
            else:
                self._owed_fix = (fix, now, arrival_s)
                self.pacing.fix_owed(fix.valid)
            return
        nav = self.nav
        self.sender.fix_read()
        out = self.safe_end.holding() or nav.on_fix(fix, now)  # (an end under way: neutral)
        if self.vehicle_mission is not None:
            self.vehicle_mission.on_active(nav.active_index, now)
        self.pacing.fix_owed(out is None and fix.valid)
        self.send(out, arrival_s)
        self._record_fix(fix, now)
        if nav.done:
            self.safe_end.finish(nav)  # the end mode first when one is due, then it stops

    def _record_fix(self, fix: Fix, now: float) -> None:
        """The fix in the run's record, the telemetry file and the progress."""
        nav, rec = self.nav, self.record
        rec.fixes += 1
        step = nav.last_step if fix.valid else None
        if step is not None and nav.state == "steering":
            rec.command(now, step.duty)
        if self._telemetry is not None:
            self._telemetry.row(now, fix, step, nav.steer_us, nav.state)
        if self.progress is not None:
            self.progress(self, now)

    def _on_transition(self, t: Transition) -> None:
        self.events.append(
            {"time_s": round(t.time_s, 3), "from": t.old, "to": t.new, "reason": t.reason}
        )
        self.gcs.transition(t)

    def _on_gps_state(self, up: bool, reason: str) -> None:
        if up:
            log.info("GPS up: %s", reason)
        elif self.phase != "stopping":
            log.warning("GPS down: %s", reason)

    def on_link_state(self, up: bool, reason: str) -> None:
        if up:
            log.info("link up: %s", reason)
            if self.texts is not None:
                self.texts.link_up()  # what waited for the link (its loss) goes now
        elif self.phase != "stopping":  # closing at the end is no news
            log.warning("link down: %s", reason)

    # --- outputs and summary ---------------------------------------------------------------

    def send(self, values: Values | None, arrival_s: float | None = None) -> None:
        self.sender.send(values, arrival_s)

    def summary(self) -> dict[str, Any]:
        """The run's summary (the ``--json`` fields that do not depend on the simulator)."""
        out = run_summary(
            self.mission, self.nav, self.record, self.start,
            self._stop_reason or self.nav.reason, self.events,
        )  # fmt: skip
        if self.nmea_counts:
            out[self._gps_counts_key] = self.nmea_counts
        if self.output_counts:
            out["output_counts"] = self.output_counts
        if self.texts is not None:
            out["statustext_counts"] = self.texts.counts
        ratio = self.inbox.clock_ratio
        if ratio is not None and ratio.ratio is not None:
            out["vehicle_clock_ratio"] = round(ratio.ratio, 3)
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
