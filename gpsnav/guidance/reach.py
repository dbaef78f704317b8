"""When a target counts as reached: the paper's reaching area (eq. 4) and "passed it".

GPS error is about 3 m, so a target is reached inside an area of radius R around it; inside
the area the law stops steering toward it, which removes the jitter of chasing GPS noise
(the paper's Algorithm 2). A vehicle whose turn circle is larger than R may never enter the
area, so a target also counts as reached once the vehicle has crossed the line through it
perpendicular to the leg (SPEC §2).
"""

from __future__ import annotations

from gpsnav.guidance.geodesy import enu_offset_m, reach_box_deg, wrap180


def in_reach_box(
    lat: float, lon: float, target_lat: float, target_lon: float, radius_m: float
) -> bool:
    """The paper's test (eq. 4): |dLat| < X and |dLon| < X, X = R / R_earth (deg).

    The paper's text writes ``|dLat|`` twice: a typo, the second is dLon (SPEC §1.4). Like the
    paper, one X serves both axes, so the box is narrower east-west by cos(latitude).
    """
    x_deg = reach_box_deg(radius_m)
    return abs(target_lat - lat) < x_deg and abs(wrap180(target_lon - lon)) < x_deg


def leg_vector_m(
    from_lat: float, from_lon: float, target_lat: float, target_lon: float
) -> tuple[float, float, float]:
    """(east_m, north_m, length_m) of the leg's start seen from its target (enu_offset_m).

    Constant along a leg, so the law computes it once per leg instead of once per fix.
    """
    leg_e, leg_n = enu_offset_m(target_lat, target_lon, from_lat, from_lon)
    return leg_e, leg_n, (leg_e * leg_e + leg_n * leg_n) ** 0.5


def along_leg_m(
    leg: tuple[float, float, float], target_lat: float, target_lon: float, lat: float, lon: float
) -> float:
    """along_track_m for a leg given by its ``leg_vector_m`` (m past the target, + = past)."""
    leg_e, leg_n, leg_len = leg
    if leg_len == 0.0:
        return 0.0
    pos_e, pos_n = enu_offset_m(target_lat, target_lon, lat, lon)
    # leg_e/leg_n point from the target back to the leg's start: past the target is negative
    return -(pos_e * leg_e + pos_n * leg_n) / leg_len


def along_track_m(
    from_lat: float, from_lon: float, target_lat: float, target_lon: float, lat: float, lon: float
) -> float:
    """Signed distance (m) of a point past the target, measured along the leg's direction.

    Negative before the line through the target perpendicular to the leg, positive after.
    Local flat earth around the target (enu_offset_m); 0 for a leg of zero length.
    """
    leg = leg_vector_m(from_lat, from_lon, target_lat, target_lon)
    return along_leg_m(leg, target_lat, target_lon, lat, lon)


def cross_track_m(
    from_lat: float, from_lon: float, target_lat: float, target_lon: float, lat: float, lon: float
) -> float:
    """Signed distance (m) of a point from the leg's line; positive right of the leg."""
    leg_e, leg_n, leg_len = leg_vector_m(from_lat, from_lon, target_lat, target_lon)
    pos_e, pos_n = enu_offset_m(target_lat, target_lon, lat, lon)
    if leg_len == 0.0:
        return float((pos_e * pos_e + pos_n * pos_n) ** 0.5)
    # travel direction u = −leg/|leg|; its right-hand normal is (u_n, −u_e); xtrack = pos · it
    return (pos_n * leg_e - pos_e * leg_n) / leg_len


def passed_waypoint(
    from_lat: float, from_lon: float, target_lat: float, target_lon: float, lat: float, lon: float
) -> bool:
    """True once the point has crossed the line through the target perpendicular to the leg."""
    return along_track_m(from_lat, from_lon, target_lat, target_lon, lat, lon) > 0.0
