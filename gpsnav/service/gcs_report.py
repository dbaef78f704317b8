"""What gpsnav tells the ground station: each state change and target event as a STATUSTEXT.

The navigator's transitions (navigator.py: steering, holding, released, standby, waiting,
link-lost, done, each with its reason) and its target events (a waypoint reached, how; one
given up by the orbit guard) become short texts with a MAV_SEVERITY, said through ``say``
(gpsnav.link.statustext.StatusTextSender.say, which adds the "gpsnav: " prefix). With no
MAVLink link (the duty-serial output) there is nobody to tell: ``say`` is None and nothing
is said. The words are pure functions (``transition_text``, ``event_text``), tested alone.

Severities, as ArduPilot's own texts use them: NOTICE for what the operator should see
happen (steering, standby, a takeover, the mission's end), WARNING for what went wrong and is
being handled (fix lost, link lost, a target given up), ERROR for a refusal (the run ends
without steering), INFO for routine progress (waypoints reached, waiting).
"""

from __future__ import annotations

from collections.abc import Callable

from gpsnav.guidance.law import Reached
from gpsnav.guidance.mission import Mission
from gpsnav.link.transport import mavlink2
from gpsnav.service.navigator import GivenUp, NavEvent, Transition

__all__ = ["GcsReport", "Say", "event_text", "transition_text"]

Say = Callable[[int, str], None]
"""``say(severity, text)``: send ``text`` to the ground station at MAV_SEVERITY ``severity``."""

NOTICE = mavlink2.MAV_SEVERITY_NOTICE
INFO = mavlink2.MAV_SEVERITY_INFO
WARNING = mavlink2.MAV_SEVERITY_WARNING
ERROR = mavlink2.MAV_SEVERITY_ERROR

_START_REASON = "no heartbeat yet"
"""The navigator's reason before the first heartbeat: leaving it is the start, no link news."""


def _target(mission: Mission, index: int | None) -> str:
    return f" to {mission.label(index)}" if index is not None else ""


def transition_text(
    t: Transition, old_reason: str, mission: Mission, target: int | None
) -> tuple[int, str] | None:
    """(MAV_SEVERITY, text) for the navigator's change ``t`` (from ``t.old`` whose reason was
    ``old_reason``), ``target`` the active waypoint's index (None: none); None: nothing to say."""
    new, why = t.new, t.reason
    if new == "steering":
        if t.old == "link-lost" and old_reason != _START_REASON:
            return NOTICE, f"link back, steering{_target(mission, target)}"
        if t.old in ("holding", "released") and old_reason.startswith("fix lost"):
            return NOTICE, f"fix back, steering{_target(mission, target)}"
        if t.old == "released" and old_reason.startswith("pilot"):
            return NOTICE, f"pilot handed back, steering{_target(mission, target)}"
        return NOTICE, f"steering{_target(mission, target)}"
    if new == "holding":
        if why.startswith("fix lost"):
            return WARNING, f"{why}: rudder neutral"
        return INFO, f"holding: {why}"
    if new == "released":
        if why.startswith("pilot"):
            return NOTICE, "released: pilot took over"
        return WARNING, f"released to the pilot: {why}"
    if new == "standby":
        return NOTICE, f"standby: {why}"
    if new == "waiting":
        return INFO, why
    if new == "link-lost":
        if why == _START_REASON:
            return None
        return WARNING, f"link lost: {why}, not steering"
    # done
    if why.startswith("refused"):
        return ERROR, why
    if why == "mission complete":
        return NOTICE, "mission complete, servo released"
    return NOTICE, f"done: {why}"


def event_text(e: NavEvent, mission: Mission) -> tuple[int, str]:
    """(MAV_SEVERITY, text) for a target reached or given up."""
    label = mission.label(e.index)
    if isinstance(e, GivenUp):
        return WARNING, f"gave up {label}: circled without closing in, {e.dist_m:.0f} m to go"
    if isinstance(e, Reached) and e.how == "cut" and e.miss_m is not None:
        return INFO, f"waypoint {label} reached (cut, {e.miss_m:.0f} m off)"
    return INFO, f"waypoint {label} reached ({e.how})"


class GcsReport:
    """The navigator's news to ``say`` (None: nobody to tell). ``target()`` gives the active
    waypoint's index at the time of a transition (None when there is none)."""

    def __init__(self, mission: Mission | None, target: Callable[[], int | None]) -> None:
        self.mission = mission
        """The mission flown (None until the vehicle's is downloaded: nothing to tell yet)."""
        self.say: Say | None = None
        """Set once there is a MAVLink link to the ground station (the service)."""
        self._target = target
        self._last_reason = _START_REASON
        self._lost: tuple[float, int, str] | None = None  # (since s, the link-lost words)

    def transition(self, t: Transition) -> None:
        """The navigator changed state (Navigator ``on_transition``).

        The link-lost text is kept until the link is back (what is sent into a dead link,
        a silent radio or a UDP peer gone, is lost): then it goes first, with how long."""
        old_reason, self._last_reason = self._last_reason, t.reason
        if self.say is None or self.mission is None:
            return
        said = transition_text(t, old_reason, self.mission, self._target())
        if t.new == "link-lost" and said is not None:
            self._lost = (t.time_s, *said)
            return
        self._link_news(t.time_s)
        if said is not None:
            self.say(*said)

    def _link_news(self, now_s: float | None) -> None:
        """Say the kept link-lost text, with its duration to ``now_s`` (s; None: unknown)."""
        if self._lost is None or self.say is None:
            return
        since_s, severity, text = self._lost
        self._lost = None
        back = "not steering" if now_s is None else f"back {now_s - since_s:.1f} s later"
        self.say(severity, text.replace("not steering", back, 1))

    def event(self, e: NavEvent) -> None:
        """A target was reached or given up (Navigator ``on_event``)."""
        if self.say is not None and self.mission is not None:
            self.say(*event_text(e, self.mission))

    def refused(self, why: str) -> None:
        """The run ends before steering: the vehicle's set-up refused it (``why``)."""
        if self.say is not None:
            self.say(ERROR, f"refused: {why}")

    def stopped(self, why: str) -> None:
        """The run was stopped before its end (a signal, ``why``): the servo is released."""
        if self.say is not None:
            self._link_news(None)
            self.say(NOTICE, f"stopped ({why}), servo released")
