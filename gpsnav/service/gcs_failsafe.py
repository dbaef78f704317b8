"""The operator's GCS failsafe, kept meaningful while gpsnav talks to the autopilot. Pure.

ArduPilot counts every HEARTBEAT from its ground-station system id (MAV_GCS_SYSID,
SYSID_MYGCS before 4.7) as its GCS being alive, and gpsnav heartbeats as that id: while
gpsnav runs, the loss of the pilot's own ground station goes unnoticed (measured on Rover
SITL, docs/safe-end.md). So when the vehicle's GCS failsafe is enabled, gpsnav watches the
operator's ground station itself: a HEARTBEAT of MAV_TYPE_GCS from any (system, component)
that is not gpsnav's, which the autopilot forwards from its other links. Once one has been
heard and then none comes for the failsafe's timeout, gpsnav does what the autopilot would
(its failsafe action's mode, gpsnav.service.ending) and hands back. No GCS ever heard:
nothing changes.

``gcs_failsafe`` decides the timeout and the action from the vehicle's parameters and the
flags; ``GcsWatch`` keeps the last heartbeat's time (the service clock, s).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from gpsnav.link.heartbeat import mavlink2
from gpsnav.service.vehicle_setup import vehicle_family

Params = Mapping[str, float | None]

ON_GCS_LOSS_CHOICES = ("auto", "hold", "rtl", "release", "ignore")
"""``--on-gcs-loss``: auto = the vehicle's own failsafe action, when its failsafe is on."""
DEFAULT_TIMEOUT_S = 5.0
"""Timeout (s) when neither the flag nor the vehicle gives one (ArduPilot's FS_GCS_TIMEOUT
default)."""

ROVER_PARAMS = ("FS_GCS_ENABLE", "FS_GCS_TIMEOUT", "FS_ACTION")
"""ArduPilot Rover: failsafe on (0 off, 1 on, 2 on but AUTO continues), timeout s, action."""
PLANE_PARAMS = ("FS_GCS_ENABL", "FS_LONG_TIMEOUT", "FS_LONG_ACTN")
"""ArduPlane: the GCS failsafe is its long failsafe (FS_GCS_ENABL 1 heartbeat, 2 also
RADIO_STATUS), after FS_LONG_TIMEOUT s, FS_LONG_ACTN (0 continue → RTL outside AUTO, 1 RTL,
2 glide, 3 parachute)."""
PX4_PARAMS = ("NAV_DLL_ACT", "COM_DL_LOSS_T")
"""PX4: data-link loss action (0 off, 1 Hold, 2 Return, 3 Land, 5 Terminate, 6 Lockdown) and
timeout s."""

ROVER_ACTIONS = {1: "rtl", 2: "hold", 3: "rtl", 4: "hold", 5: "hold", 6: "loiter"}
"""FS_ACTION → gpsnav's action: 3 SmartRTL-or-RTL and 4 SmartRTL-or-Hold take their
fallback, 5 Terminate is Hold (gpsnav never terminates), 6 Loiter-or-Hold is Loiter."""
PX4_ACTIONS = {1: "hold", 2: "rtl", 3: "hold", 5: "hold", 6: "hold"}
"""NAV_DLL_ACT → action: Land, Terminate and Lockdown are Hold (AUTO.LOITER) for gpsnav."""


def params_for(autopilot: int, mav_type: int) -> tuple[str, ...]:
    """The failsafe parameters to read from this vehicle (none for an unknown one)."""
    family = vehicle_family(mav_type)
    if family is None:
        return ()
    if autopilot == mavlink2.MAV_AUTOPILOT_PX4:
        return PX4_PARAMS
    if autopilot == mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA:
        return PLANE_PARAMS if family == "plane" else ROVER_PARAMS
    return ()


@dataclass(frozen=True)
class GcsFailsafe:
    """Watch the operator's GCS: lost after ``timeout_s`` (s) of silence, then ``action``
    (hold, rtl, loiter: gpsnav.service.ending's choices; release: hand back only)."""

    timeout_s: float
    action: str
    why: str


def _int(params: Params, name: str) -> int | None:
    value = params.get(name)
    return None if value is None else int(value)


def vehicle_failsafe(autopilot: int, mav_type: int, params: Params) -> GcsFailsafe | None:
    """The vehicle's own GCS failsafe from ``params`` (None: off or not read)."""
    names = params_for(autopilot, mav_type)
    if not names:
        return None
    enable_name, timeout_name, action_name = (
        (names[0], names[1], names[0]) if names == PX4_PARAMS else names
    )
    if names == PX4_PARAMS:
        act = _int(params, "NAV_DLL_ACT")
        timeout = params.get("COM_DL_LOSS_T")
        if not act:
            return None
        action = PX4_ACTIONS.get(act, "hold")
        said = f"NAV_DLL_ACT = {act}"
    else:
        enabled = _int(params, enable_name)
        if not enabled:
            return None
        act = _int(params, action_name)
        timeout = params.get(timeout_name)
        if names == PLANE_PARAMS:
            action = "rtl"  # continue (outside AUTO: RTL), RTL; glide and parachute too
        elif act == 0:
            return None  # "Nothing": ArduPilot itself only says so
        else:
            action = ROVER_ACTIONS.get(act if act is not None else 2, "hold")
        said = f"{enable_name} = {enabled}, {action_name} = {act}"
    timeout_s = float(timeout) if timeout is not None and timeout > 0 else DEFAULT_TIMEOUT_S
    return GcsFailsafe(timeout_s, action, f"{said}, {timeout_name} = {timeout_s:g} s")


def gcs_failsafe(
    choice: str, timeout_s: float | None, autopilot: int, mav_type: int, params: Params
) -> GcsFailsafe | None:
    """What gpsnav does when the operator's GCS falls silent; None: nothing (watch off).

    ``choice`` (ON_GCS_LOSS_CHOICES): auto follows the vehicle's failsafe (off when it is
    off) on ArduPilot, whose failsafe gpsnav's heartbeats hide; on PX4, whose own data-link
    failsafe counts MAV_TYPE_GCS heartbeats only and so still acts (measured on SIH), auto
    leaves it to PX4. ignore never acts; hold / rtl / release act even when the vehicle's is
    off. ``timeout_s`` (the flag) overrides the vehicle's timeout."""
    if choice == "ignore":
        return None
    own = vehicle_failsafe(autopilot, mav_type, params)
    if choice == "auto":
        if own is None or autopilot == mavlink2.MAV_AUTOPILOT_PX4:
            return None  # PX4 counts MAV_TYPE_GCS heartbeats only: gpsnav hides nothing
        if timeout_s is not None:
            return GcsFailsafe(timeout_s, own.action, f"{own.why}; --gcs-timeout {timeout_s:g} s")
        return own
    t_s = timeout_s if timeout_s is not None else own.timeout_s if own else DEFAULT_TIMEOUT_S
    return GcsFailsafe(t_s, choice, f"--on-gcs-loss {choice}, after {t_s:g} s")


class GcsWatch:
    """The operator's ground station as heard: the last HEARTBEAT of MAV_TYPE_GCS from a
    (system, component) other than ``own`` (the service clock, s). State: when each GCS
    was last heard; ``lost`` says once per silence."""

    def __init__(self, own: tuple[int, int], failsafe: GcsFailsafe) -> None:
        self.own = own
        self.failsafe = failsafe
        self.heard_s: dict[tuple[int, int], float] = {}
        self.lost_s: tuple[float, float] | None = None
        """(last heard, declared lost) of the last loss, service clock s."""
        self._reported = False

    def heartbeat(self, src: tuple[int, int], mav_type: int, now_s: float) -> bool:
        """A HEARTBEAT from ``src`` of ``mav_type`` at ``now_s``; True when it is the
        operator's (first heard: True as well)."""
        if mav_type != mavlink2.MAV_TYPE_GCS or src == self.own:
            return False
        self.heard_s[src] = now_s
        self._reported = False
        return True

    def lost(self, now_s: float) -> str | None:
        """Why the operator's GCS counts as lost now (once per silence); None while it is
        heard, or when none was ever heard."""
        if not self.heard_s or self._reported:
            return None
        last_s = max(self.heard_s.values())
        if now_s - last_s < self.failsafe.timeout_s:
            return None
        self._reported = True
        self.lost_s = (last_s, now_s)
        who = ", ".join(f"{s}/{c}" for s, c in self.heard_s)
        return (
            f"operator's GCS lost: no heartbeat from {who} for {now_s - last_s:.1f} s "
            f"(timeout {self.failsafe.timeout_s:g} s: {self.failsafe.why})"
        )
