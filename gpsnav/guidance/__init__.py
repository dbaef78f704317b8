"""The positioning MCU's half: geodesy, bearings, heading error, reaching, the paper's law."""

from gpsnav.guidance.geodesy import (
    BEARING_METHODS,
    EARTH_RADIUS_M,
    BearingMethod,
    bearing_deg,
    ddmm_to_degrees,
    destination,
    distance_m,
    enu_offset_m,
    heading_error_deg,
    wrap180,
    wrap360,
)
from gpsnav.guidance.law import GuidanceLaw, GuidanceParams, Reached, Step
from gpsnav.guidance.mission import Mission, Waypoint
from gpsnav.guidance.reach import (
    along_track_m,
    cross_track_m,
    in_reach_box,
    in_reach_circle,
    passed_waypoint,
)

__all__ = [
    "BEARING_METHODS",
    "EARTH_RADIUS_M",
    "BearingMethod",
    "GuidanceLaw",
    "GuidanceParams",
    "Mission",
    "Reached",
    "Step",
    "Waypoint",
    "along_track_m",
    "bearing_deg",
    "cross_track_m",
    "ddmm_to_degrees",
    "destination",
    "distance_m",
    "enu_offset_m",
    "heading_error_deg",
    "in_reach_box",
    "in_reach_circle",
    "passed_waypoint",
    "wrap180",
    "wrap360",
]
