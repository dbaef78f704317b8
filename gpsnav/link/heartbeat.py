"""Who is the vehicle: the one "is this a vehicle heartbeat" rule, and what a heartbeat says."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

# MAVLink 2 framing: must be set before pymavlink's mavutil is imported anywhere.
os.environ["MAVLINK20"] = "1"

from pymavlink.dialects.v20 import ardupilotmega as mavlink2  # noqa: E402

__all__ = [
    "NON_VEHICLE_TYPES",
    "Heartbeat",
    "is_vehicle_heartbeat",
    "mavlink2",
    "not_vehicle_reason",
]

NON_VEHICLE_TYPES = frozenset(
    {
        mavlink2.MAV_TYPE_GCS,
        mavlink2.MAV_TYPE_ONBOARD_CONTROLLER,
        mavlink2.MAV_TYPE_GIMBAL,
        mavlink2.MAV_TYPE_ADSB,
    }
)
"""Heartbeat types that are not the vehicle (ground stations, companions, gimbals, ADS-B)."""


@dataclass(frozen=True, slots=True)
class Heartbeat:
    """Who the vehicle is, from its HEARTBEAT: ids, MAV_TYPE, MAV_AUTOPILOT and mode fields."""

    system: int
    component: int
    mav_type: int
    autopilot: int
    base_mode: int
    custom_mode: int

    @classmethod
    def of(cls, msg: Any) -> Heartbeat:
        """The fields of a HEARTBEAT message."""
        return cls(
            system=msg.get_srcSystem(),
            component=msg.get_srcComponent(),
            mav_type=msg.type,
            autopilot=msg.autopilot,
            base_mode=msg.base_mode,
            custom_mode=msg.custom_mode,
        )


def not_vehicle_reason(
    msg: Any, own_ids: tuple[int, int] | None = None, system: int | None = None
) -> str | None:
    """Why ``msg`` is not a vehicle's HEARTBEAT, or None when it is one: an autopilot (not a
    GCS, companion, gimbal or ADS-B), not our own ``own_ids`` (system, component), and from
    ``system`` when one is given.
    """
    if msg.get_type() != "HEARTBEAT":
        return f"not a heartbeat ({msg.get_type()})"
    src = (msg.get_srcSystem(), msg.get_srcComponent())
    if own_ids is not None and src == own_ids:
        return "our own"
    if msg.type in NON_VEHICLE_TYPES or msg.autopilot == mavlink2.MAV_AUTOPILOT_INVALID:
        return f"{src[0]}/{src[1]} (type {msg.type})"
    if system is not None and src[0] != system:
        return f"{src[0]}/{src[1]} (not system {system})"
    return None


def is_vehicle_heartbeat(
    msg: Any, own_ids: tuple[int, int] | None = None, system: int | None = None
) -> bool:
    """A HEARTBEAT from the vehicle's autopilot (see ``not_vehicle_reason``)."""
    return not_vehicle_reason(msg, own_ids, system) is None
