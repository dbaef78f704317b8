"""The speed on the straight legs of a track, from positions and their times (the observer's
GLOBAL_POSITION_INT in SITL, the vehicle's in the fake): the numbers ``--speed`` is held to.

A leg is the track between the passes of two successive waypoints (``sitl.ordered_passes``);
its straight part is where the track is farther than ``margin_m`` from both ends and heads
within ``heading_tol_deg`` of the leg's bearing. The speed there is measured over windows of
``window_s`` (s of the vehicle's clock): distance between the window's ends ÷ its time.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from sitl import ordered_passes

from gpsnav.guidance.geodesy import bearing_deg, distance_m, heading_error_deg

Track = Sequence[tuple[float, float, float]]
"""(vehicle s, lat deg, lon deg), in time order."""


def straight_leg_speeds(
    points: Track,
    start: tuple[float, float],
    waypoints: Sequence[tuple[float, float]],
    margin_m: float = 15.0,
    window_s: float = 2.0,
    heading_tol_deg: float = 10.0,
) -> list[dict[str, Any]]:
    """Per leg (from ``start`` through ``waypoints``): its number (1 = to the first
    waypoint), the count of windows on its straight part and their mean / min / max speed
    (m/s); a leg with no straight part is left out."""
    passes = [j for j, _ in ordered_passes(points, waypoints)]
    bounds = [0, *passes]
    route = [start, *waypoints]
    out: list[dict[str, Any]] = []
    for k in range(len(waypoints)):
        a, b = route[k], route[k + 1]
        leg_deg = bearing_deg(*a, *b)
        seg = points[bounds[k] : bounds[k + 1] + 1]
        speeds = []
        j = 0
        for t0, lat0, lon0 in seg:
            while j < len(seg) and seg[j][0] < t0 + window_s:
                j += 1
            if j >= len(seg):
                break
            t1, lat1, lon1 = seg[j]
            ends = (lat0, lon0), (lat1, lon1)
            if any(min(distance_m(*p, *a), distance_m(*p, *b)) < margin_m for p in ends):
                continue
            dist = distance_m(lat0, lon0, lat1, lon1)
            off_deg = heading_error_deg(leg_deg, bearing_deg(*ends[0], *ends[1])) if dist else 180
            if abs(off_deg) > heading_tol_deg:
                continue
            speeds.append(dist / (t1 - t0))
        if speeds:
            out.append({
                "leg": k + 1,
                "windows": len(speeds),
                "mean_mps": round(sum(speeds) / len(speeds), 3),
                "min_mps": round(min(speeds), 3),
                "max_mps": round(max(speeds), 3),
            })  # fmt: skip
    return out


def worst_error(legs: Sequence[dict[str, Any]], demand_mps: Sequence[float] | float) -> float:
    """The largest |speed − demand| (m/s) of any window on any leg (``demand_mps`` per leg,
    numbered as ``legs``, or one for all)."""
    worst = 0.0
    for leg in legs:
        d = demand_mps if isinstance(demand_mps, float | int) else demand_mps[leg["leg"] - 1]
        worst = max(worst, abs(leg["min_mps"] - d), abs(leg["max_mps"] - d))
    return worst
