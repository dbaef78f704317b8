"""The end of a run: the mode the vehicle is left in, set and confirmed, then the release.

When the mission is complete (every waypoint reached, or the rest given up by the orbit
guard) gpsnav leaves the vehicle as the autopilot's own AUTO would (``--on-complete``), and
when the operator's ground station falls silent it does what the autopilot's GCS failsafe
would (``--on-gcs-loss``, gpsnav.service.gcs_failsafe). Both go the same way, in this order:

1. steering neutral (a ground vehicle's throttle at stop) on the override, refreshed;
2. MAV_CMD_DO_SET_MODE with the vehicle's own mode number (ArduPilot: mavutil's table; PX4:
   main and sub mode), its COMMAND_ACK awaited;
3. a HEARTBEAT from the vehicle showing that mode (the confirmation);
4. the override released — also when 2 or 3 failed or took longer than END_TIMEOUT_S: the
   servo is never left overridden.

``end_plan`` (pure) decides the mode; ``Ending`` runs the steps beside the service;
``SafeEnd`` is the service's one hook for both ends (its parameters, the GCS watch, the end).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections.abc import Callable, Coroutine, Mapping
from dataclasses import dataclass
from typing import Any

from gpsnav.config import Config
from gpsnav.link.mavlink import MavlinkLink, mavlink2
from gpsnav.link.output import Command
from gpsnav.pwm.duty import NEUTRAL_BYTE
from gpsnav.service import px4
from gpsnav.service.gcs_failsafe import GcsWatch, gcs_failsafe, params_for
from gpsnav.service.gcs_report import GcsReport
from gpsnav.service.navigator import Navigator
from gpsnav.service.sending import NEUTRAL_THROTTLE_US
from gpsnav.service.vehicle_setup import (
    COMMAND_TIMEOUT_S,
    PARAM_READ_TIMEOUT_S,
    mode_number,
    vehicle_family,
)

log = logging.getLogger("gpsnav.service")

Params = Mapping[str, float | None]

ON_COMPLETE_CHOICES = ("auto", "release", "hold", "loiter", "rtl")
"""``--on-complete`` values: auto = as the vehicle's own AUTO ends a mission."""
END_TIMEOUT_S = 6.0
"""Wall seconds for the mode to be set and confirmed before the release goes anyway: two
COMMAND_ACK waits of 2 s (vehicle_setup.COMMAND_TIMEOUT_S) and a heartbeat (1 Hz)."""
CONFIRM_TIMEOUT_S = 2.5
"""Wall seconds to wait for a heartbeat in the new mode once it was accepted (1 Hz beats)."""
HOLD_PERIOD_S = 0.1
"""Wall seconds between refreshes of the neutral command while the mode is being set."""
MIS_DONE_BEHAVE = {0: "HOLD", 1: "LOITER", 2: "HOLD", 3: None}
"""ArduPilot Rover's MIS_DONE_BEHAVE (what its AUTO does after the last item: 0 Hold,
1 Loiter, 2 Acro, 3 Manual) → the end mode; Acro is no mode to leave a vehicle in without
a pilot (HOLD instead), Manual is the release."""


def outcome_text(key: str, out: Outcome) -> tuple[int, str]:
    """(MAV_SEVERITY, text) telling the ground station how end ``key`` went."""
    if key == "on_gcs_loss":  # the release is told as the run stops (gcs_report.stopped)
        said = "releasing" if out.mode is None else f"{out.mode} set"
        if out.mode is not None and not out.confirmed:
            said = f"{out.mode} NOT set ({out.note})"
        return mavlink2.MAV_SEVERITY_WARNING, f"operator's GCS lost: {said}"
    if out.mode is None:
        return mavlink2.MAV_SEVERITY_NOTICE, "servo released, mode left alone"
    said = f"{out.mode} set" if out.confirmed else f"{out.mode} NOT set ({out.note})"
    severity = mavlink2.MAV_SEVERITY_NOTICE if out.confirmed else mavlink2.MAV_SEVERITY_WARNING
    return severity, f"{said}, servo released"


Spawn = Callable[[Coroutine[Any, Any, None]], None]
"""Runs a coroutine beside steering (the service's, cancelled when the run ends)."""


@dataclass(frozen=True)
class EndPlan:
    """The mode to set (``name`` as the vehicle calls it; None: release only), the
    DO_SET_MODE parameters after the flag, the HEARTBEAT custom_mode confirming it, why."""

    name: str | None
    mode_params: tuple[float, ...]
    custom_mode: int | None
    why: str


def _release(why: str) -> EndPlan:
    return EndPlan(None, (), None, why)


def end_plan(choice: str, mav_type: int, autopilot: int, params: Params) -> EndPlan:
    """The end mode for ``choice`` (ON_COMPLETE_CHOICES) on this vehicle; ``params`` the
    vehicle's values read at start (MIS_DONE_BEHAVE; missing ones count as unread).

    auto: ArduPilot Rover as its MIS_DONE_BEHAVE says (unread: HOLD), a boat LOITER (Rover's
    HOLD stops the motor and a boat drifts off with the wind and current; LOITER holds the
    spot), Plane LOITER (circles where it is, WP_LOITER_RAD), PX4 AUTO.LOITER (its Hold).
    hold on a plane (no HOLD mode) is its LOITER."""
    family = vehicle_family(mav_type)
    if choice == "release":
        return _release("--on-complete release: the override is released, the mode left")
    if family is None:
        return _release(f"MAV_TYPE {mav_type} is no rover, boat or plane: released only")
    if autopilot == mavlink2.MAV_AUTOPILOT_PX4:
        px4_name = "AUTO.RTL" if choice == "rtl" else "AUTO.LOITER"
        main, sub = px4.mode_numbers(px4_name)
        why = f"{choice}: PX4 {px4_name}" + (" (its Hold)" if sub == 3 else "")
        return EndPlan(px4_name, (float(main), float(sub)), px4.custom_mode(main, sub), why)
    if autopilot != mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA:
        return _release(f"autopilot {autopilot}: ArduPilot and PX4 modes only, released only")
    name: str | None = None
    if choice == "auto":
        if family == "plane":
            name, why = "LOITER", "auto: a plane circles where it is (as ArduPlane's AUTO ends)"
        elif mav_type == mavlink2.MAV_TYPE_SURFACE_BOAT:
            name, why = "LOITER", "auto: a boat in HOLD drifts; LOITER holds its position"
        else:
            behave = params.get("MIS_DONE_BEHAVE")
            if behave is None or int(behave) not in MIS_DONE_BEHAVE:
                name, why = "HOLD", "auto: a rover stops (MIS_DONE_BEHAVE not read: Hold)"
            else:
                name = MIS_DONE_BEHAVE[int(behave)]
                why = f"auto: as the rover's own AUTO ends (MIS_DONE_BEHAVE = {int(behave)})"
                if name is None:
                    return _release(why + ": Manual, released only")
    elif choice == "hold" and family == "plane":
        name, why = "LOITER", "hold: a plane has no HOLD, it circles (LOITER)"
    else:
        name, why = choice.upper(), f"{choice}: {choice.upper()}"
    assert name is not None
    number = mode_number(mav_type, name)
    return EndPlan(name, (float(number),), number, why)


PX4_HOLD_EXCEPT = 1 << 1
"""COM_RCL_EXCEPT's bit for Hold (AUTO.LOITER): no manual-control-loss failsafe in it."""
PX4_END_PARAMS = ("COM_RCL_EXCEPT", "NAV_RCL_ACT")


def px4_end_warning(mode: str | None, params: Params) -> str | None:
    """Why PX4 will not stay in ``mode`` once gpsnav's stick stops (None: it will): its
    manual-control-loss failsafe also acts in Hold unless COM_RCL_EXCEPT exempts it
    (measured on SIH: Hold for COM_FAIL_ACT_T, then NAV_RCL_ACT's Return)."""
    if mode != "AUTO.LOITER":
        return None
    act, exc = params.get("NAV_RCL_ACT"), params.get("COM_RCL_EXCEPT")
    if act is not None and int(act) == 0:
        return None
    if exc is not None and int(exc) & PX4_HOLD_EXCEPT:
        return None
    action = px4.RCL_ACTIONS.get(int(act), f"NAV_RCL_ACT {int(act)}") if act is not None else "?"
    return (
        f"PX4 counts gpsnav's released stick as manual control lost, in Hold too "
        f"(COM_RCL_EXCEPT = {'not read' if exc is None else int(exc)}): after its timeouts it "
        f"leaves AUTO.LOITER for {action} (NAV_RCL_ACT); set COM_RCL_EXCEPT bit 1 (+2) to stay"
    )


@dataclass
class Outcome:
    """What happened to one end: the mode asked, whether the vehicle took it (ack, then its
    heartbeat), how long it took (wall s), why it ended."""

    reason: str
    mode: str | None
    accepted: bool | None = None
    confirmed: bool = False
    time_s: float | None = None
    note: str = ""
    warning: str = ""
    """What the vehicle will do on its own after the release, when it leaves the mode."""

    def as_dict(self) -> dict[str, Any]:
        """The summary's ``on_complete`` / ``on_gcs_loss`` field."""
        return {
            "reason": self.reason,
            "mode": self.mode,
            "accepted": self.accepted,
            "confirmed": self.confirmed,
            "time_s": None if self.time_s is None else round(self.time_s, 3),
            "note": self.note,
            **({"warning": self.warning} if self.warning else {}),
        }


class Ending:
    """One end of the run at a time: neutral, the mode, its confirmation, then ``stop``.

    ``send`` carries a command to the steering output at once, ``stop(reason)`` ends the run
    (the service's release and close follow), ``spawn`` runs the end beside steering (the
    service cancels it when the run is stopped otherwise). ``on_message`` must see every
    message from the link: the heartbeat that confirms the mode ends it at once, in the
    order the messages came (a lock-step simulator's next fix is not answered after it).
    ``outcomes`` keeps each end by its key."""

    def __init__(
        self,
        link: MavlinkLink,
        target: tuple[int, int],
        ground: bool,
        send: Callable[[Command], None],
        stop: Callable[[str], None],
        spawn: Spawn,
    ) -> None:
        self.link = link
        self.target = target
        self.ground = ground
        self._send = send
        self._stop = stop
        self._spawn = spawn
        self.outcomes: dict[str, Outcome] = {}
        self.busy = False
        """True once an end is under way (the run is ending)."""
        self._hold_command: Command | None = None
        self._last_hold_s = float("-inf")  # perf_counter s of the last neutral sent
        self._current: tuple[str, EndPlan, Outcome, float] | None = None  # key, plan, out, t0
        self._want: int | None = None  # the custom_mode awaited, once the command went
        self._confirmed = asyncio.Event()
        self.on_outcome: Callable[[str, Outcome], None] | None = None
        """Told each finished end (the STATUSTEXT part can say it to the ground station)."""

    def begin(self, key: str, plan: EndPlan, reason: str, throttle_us: int | None) -> None:
        """Start the end ``key`` (on_complete / on_gcs_loss) for ``reason``; once only."""
        if self.busy:
            return
        self.busy = True
        level = logging.WARNING if key == "on_gcs_loss" else logging.INFO
        log.log(level, "%s: %s → %s", key, reason, plan.why)
        out = self.outcomes[key] = Outcome(reason, plan.name)
        self._current = (key, plan, out, time.perf_counter())
        if plan.name is None:
            self._finish()
            return
        # a ground vehicle stops while the mode is set; a plane keeps its airspeed demand
        stop_us = throttle_us
        if self.ground and throttle_us is not None:
            stop_us = NEUTRAL_THROTTLE_US
        self._hold_command = Command(NEUTRAL_BYTE, stop_us)
        self._spawn(self._end(plan, out))

    def on_message(self, msg: Any) -> None:
        """A message from the link: the vehicle's heartbeat in the awaited mode confirms it."""
        if self._want is None or msg.get_type() != "HEARTBEAT":
            return
        if (msg.get_srcSystem(), msg.get_srcComponent()) != self.target:
            return
        if msg.custom_mode == self._want and self._current is not None:
            out = self._current[2]
            out.accepted, out.confirmed, out.note = True, True, ""  # shown: so it was taken
            self._finish()

    def holding(self) -> Command | None:
        """The neutral command that answers a fix while the mode is being set (None: none).
        Each fix answered at once: a lock-step simulator steps on its answer."""
        if self._hold_command is not None:
            self._last_hold_s = time.perf_counter()
        return self._hold_command

    def _finish(self) -> None:
        """Log the outcome, stop the neutral, stop the run (once)."""
        if self._current is None:
            return
        key, plan, out, start = self._current
        self._current, self._want, self._hold_command = None, None, None
        self._confirmed.set()
        if plan.name is not None:
            out.time_s = time.perf_counter() - start
            if out.confirmed:
                log.info("%s: mode %s set and confirmed in %.2f s", key, plan.name, out.time_s)
            else:
                log.warning(
                    "%s: mode %s NOT set (%s): releasing the override anyway",
                    key, plan.name, out.note,
                )  # fmt: skip
        if self.on_outcome is not None:
            self.on_outcome(key, out)
        self._stop(out.reason)

    async def _end(self, plan: EndPlan, out: Outcome) -> None:
        hold = asyncio.create_task(self._hold())
        try:
            await asyncio.wait_for(self._set(plan, out), END_TIMEOUT_S)
        except asyncio.TimeoutError:
            out.note = out.note or f"no confirmation within {END_TIMEOUT_S:g} s"
        finally:
            hold.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await hold
        self._finish()

    async def _hold(self) -> None:
        """The refresh between fixes: neutral again when no fix was answered for a while."""
        while self._hold_command is not None:
            if time.perf_counter() - self._last_hold_s >= HOLD_PERIOD_S:
                self._last_hold_s = time.perf_counter()
                self._send(self._hold_command)
            await asyncio.sleep(HOLD_PERIOD_S / 2)

    async def _set(self, plan: EndPlan, out: Outcome) -> None:
        """DO_SET_MODE until acknowledged and confirmed (``on_message``), twice at most: PX4
        acknowledges a mode a failsafe still holds elsewhere."""
        flag = float(mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
        for _ in range(2):
            self._want = plan.custom_mode  # from now on a heartbeat in it confirms it
            result = await self.link.commands.command_long(
                self.target, mavlink2.MAV_CMD_DO_SET_MODE, (flag, *plan.mode_params),
                ack_timeout_s=COMMAND_TIMEOUT_S,
            )  # fmt: skip
            if self._confirmed.is_set():
                return
            out.accepted = result == mavlink2.MAV_RESULT_ACCEPTED
            if not out.accepted:
                out.note = "no COMMAND_ACK" if result is None else f"refused: MAV_RESULT {result}"
                return
            with contextlib.suppress(asyncio.TimeoutError):
                await asyncio.wait_for(self._confirmed.wait(), CONFIRM_TIMEOUT_S)
                return
            out.note = "accepted, but no heartbeat showed it"


class SafeEnd:
    """The service's hooks for the end of a run, each one line there: ``start`` once the
    vehicle is known (the parameters read beside steering), ``on_message`` for every message
    (the operator's GCS, the end mode's confirmation), ``tick`` (the GCS's silence),
    ``holding`` (the answer to a fix while an end is under way), ``finish`` when the
    navigator is done, ``summary``. Without a vehicle (duty-serial) ``finish`` just stops."""

    def __init__(
        self,
        config: Config,
        send: Callable[[Command], None],
        stop: Callable[[str], None],
        spawn: Spawn,
        report: GcsReport | None = None,
    ) -> None:
        self.config = config
        self.nav: Navigator | None = None
        self._send, self._stop, self._spawn = send, stop, spawn
        self.report = report
        """The ground station's texts: how each end went (gcs_report.py's ``say``)."""
        self.link: MavlinkLink | None = None
        self.mav_type = self.autopilot = 0
        self.ending: Ending | None = None
        """The end's steps, once the vehicle is known (``start``)."""
        self.params: dict[str, float | None] = {}
        self.watch: GcsWatch | None = None
        self._released_only = False  # a complete mission with --on-complete release

    def start(
        self,
        link: MavlinkLink,
        target: tuple[int, int],
        vehicle: tuple[int, int],
        nav: Navigator,
    ) -> Coroutine[Any, Any, None]:
        """The vehicle (MAV_TYPE, MAV_AUTOPILOT) and its ``nav`` are known: the end mode will
        follow a complete mission (unless --on-complete release); returns the parameter read
        to run beside steering."""
        self.link, (self.mav_type, self.autopilot), self.nav = link, vehicle, nav
        ground = vehicle_family(self.mav_type) == "rover"
        self.ending = Ending(link, target, ground, self._send, self._stop, self._spawn)
        self.ending.on_outcome = self._tell
        nav.hold_at_end = self.config.on_complete != "release"
        if self.report is not None:
            self.report.end_mode_follows = nav.hold_at_end
        return self._read_params()

    def _tell(self, key: str, out: Outcome) -> None:
        if self.report is not None and self.report.say is not None:
            self.report.say(*outcome_text(key, out))

    async def _read_params(self) -> None:
        """Read what decides the ends (MIS_DONE_BEHAVE, the GCS failsafe's parameters) and
        start watching the operator's GCS when its failsafe is on."""
        c, link = self.config, self.link
        assert link is not None
        names = list(params_for(self.autopilot, self.mav_type))
        if self.autopilot == mavlink2.MAV_AUTOPILOT_PX4 and c.on_complete != "release":
            names += PX4_END_PARAMS
        ardupilot = self.autopilot == mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA
        if ardupilot and vehicle_family(self.mav_type) == "rover" and c.on_complete == "auto":
            names.append("MIS_DONE_BEHAVE")
        if names:
            self.params = await link.read_params(names, PARAM_READ_TIMEOUT_S)
        fs = gcs_failsafe(
            c.on_gcs_loss, c.gcs_timeout_s, self.autopilot, self.mav_type, self.params
        )
        if fs is None:
            said = ", ".join(f"{k} = {v:g}" for k, v in self.params.items() if v is not None)
            if self.autopilot == mavlink2.MAV_AUTOPILOT_PX4 and c.on_gcs_loss == "auto":
                said += "; PX4's own data-link failsafe still sees its GCS go: gpsnav is no GCS"
            log.info("operator's GCS not watched (--on-gcs-loss %s; %s)", c.on_gcs_loss, said)
            return
        self.watch = GcsWatch((c.source_system, c.source_component), fs)
        log.info(
            "watching the operator's GCS heartbeat: lost after %g s silent → %s (%s)",
            fs.timeout_s, fs.action, fs.why,
        )  # fmt: skip
        if c.source_component == mavlink2.MAV_COMP_ID_MISSIONPLANNER:
            log.warning(
                "gpsnav sends as component %d, as Mission Planner and QGroundControl do: "
                "ArduPilot forwards no heartbeat of a GCS with our ids to us, so such a GCS "
                "is never heard (give --compid %d)",
                c.source_component, mavlink2.MAV_COMP_ID_ONBOARD_COMPUTER,
            )  # fmt: skip

    def on_message(self, msg: Any, now_s: float) -> None:
        """Every message from the link: the vehicle's heartbeat may confirm an end mode; a
        GCS heartbeat that is not ours is the operator's."""
        if self.ending is not None and self.ending.busy:
            self.ending.on_message(msg)
        if self.watch is None or msg.get_type() != "HEARTBEAT":
            return
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        first = src not in self.watch.heard_s
        if self.watch.heartbeat(src, msg.type, now_s) and first:
            log.info("operator's GCS heard: system %d component %d", *src)

    def tick(self, now_s: float) -> None:
        """Timers: the operator's GCS silent for the timeout → its failsafe's end."""
        why = self.watch.lost(now_s) if self.watch is not None else None
        if why is None or self.ending is None or self.ending.busy:
            return
        assert self.watch is not None and self.nav is not None
        plan = end_plan(self.watch.failsafe.action, self.mav_type, self.autopilot, self.params)
        self.ending.begin("on_gcs_loss", plan, why, self.nav.throttle_us)

    def holding(self) -> Command | None:
        """The answer to a fix while an end is under way (None: the navigator's)."""
        return self.ending.holding() if self.ending is not None else None

    def finish(self, nav: Navigator) -> None:
        """``nav`` is done: a complete mission's end mode first (it stops the run once set or
        failed), else the run stops now (refused, the pilot's, release only)."""
        ending = self.ending
        if ending is not None and ending.busy:
            return
        if ending is None or not nav.law.done or not nav.hold_at_end:
            if ending is not None and nav.law.done and not self._released_only:
                self._released_only = True
                ending.outcomes["on_complete"] = Outcome(nav.reason, None, note="release")
            self._stop(nav.reason)
            return
        plan = end_plan(self.config.on_complete, self.mav_type, self.autopilot, self.params)
        ending.begin("on_complete", plan, nav.reason, nav.throttle_us)
        warning = None
        if self.autopilot == mavlink2.MAV_AUTOPILOT_PX4:
            warning = px4_end_warning(plan.name, self.params)
        if warning is not None:
            log.warning("%s", warning)
            ending.outcomes["on_complete"].warning = warning

    def summary(self) -> dict[str, Any]:
        """The summary's ``on_complete`` / ``on_gcs_loss`` fields (those that happened) and
        ``gcs_watched`` (when the operator's GCS was watched)."""
        ends = self.ending.outcomes if self.ending is not None else {}
        out: dict[str, Any] = {k: o.as_dict() for k, o in ends.items()}
        if self.watch is not None:
            out["gcs_watched"] = {
                "timeout_s": self.watch.failsafe.timeout_s,
                "action": self.watch.failsafe.action,
                "heard": [f"{s}/{c}" for s, c in self.watch.heard_s],
                "lost_s": self.watch.lost_s,
            }
        return out
