"""The run's summary: the ``--json`` fields of the mission, the navigator and the record
(the service adds its sources' counts; ``gpsnav sim`` the simulator's fields)."""

from __future__ import annotations

from typing import Any

from gpsnav.guidance.mission import Mission, Waypoint
from gpsnav.service.navigator import Navigator
from gpsnav.service.records import RunRecord


def run_summary(
    mission: Mission,
    nav: Navigator,
    record: RunRecord,
    start: Waypoint | None,
    stopped_because: str,
    events: list[dict[str, Any]],
) -> dict[str, Any]:
    """Waypoints reached and given up, the track's numbers, why it stopped, the events;
    ``start`` (deg, m) is where the vehicle started if known before the first fix."""
    law = nav.law
    origin = law.origin
    start = start or (Waypoint(*origin) if origin is not None else mission.home)
    out: dict[str, Any] = {"mission": mission.name}
    out.update(record.summary(law.reached, len(law.waypoints), mission.ideal_length_m(start)))
    for r in out["reached"]:
        r["seq"] = mission.seq(r["index"])
    out["given_up"] = [
        {"index": g.index, "seq": mission.seq(g.index), "time_s": round(g.time_s, 3),
         "lat_deg": round(g.lat_deg, 7), "lon_deg": round(g.lon_deg, 7),
         "dist_m": round(g.dist_m, 1), "why": "orbit"}
        for g in nav.given_up
    ]  # fmt: skip
    out["orbits"] = len(nav.given_up)
    out["implausible_fixes"] = nav.gate.rejected
    out["skipped"] = [
        {"seq": k.seq, "command": k.command, "reason": k.reason} for k in mission.skipped
    ]
    status = law.status()
    if status is not None:  # its turn radius at the end: measured, or the prior
        out["turn_radius_m"] = round(status.turn_radius_m, 2)
        out["loop_backs"] = status.loop_backs  # waypoints missed and flown back to
        if status.corner_passes_m:  # corners turned at the bank limit (--cut-within)
            out["corner_passes_m"] = [round(p, 2) for p in status.corner_passes_m]
        w = status.wind  # the wind / current it measured at the end (0: calm, or none)
        if w is not None:
            out["wind"] = {
                "speed_mps": round(w.speed_mps, 2),
                "from_deg": round(w.from_deg, 1),
                "air_speed_mps": round(w.air_speed_mps, 2) if w.speed_mps else None,
            }
            raw = status.wind_fitted  # before the dead band; fitted against a measured airspeed?
            if raw is not None:
                out["wind"]["fitted_mps"] = round(raw.speed_mps, 2)
                out["wind"]["fitted_air_speed_mps"] = round(raw.air_speed_mps, 2)
                out["wind"]["measured_air"] = raw.measured_air
    out["stopped_because"] = stopped_because
    out["events"] = events
    return out


def active_leg(nav: Navigator) -> tuple[float, float, float, float] | None:
    """The leg being flown (start lat, lon; target lat, lon; deg), None when there is none."""
    law = nav.law
    if law.done or law.leg_start is None:
        return None
    wp = law.waypoints[law.index]
    return (law.leg_start[0], law.leg_start[1], wp.lat_deg, wp.lon_deg)
