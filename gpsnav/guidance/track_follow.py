"""The track law's follower: where the vehicle is on its planned path, and L1 onto it.

Projection. On the current segment (line or arc) of the path (gpsnav.guidance.dubins
``Segment``, flat frame at the waypoint, m): cross-track e (m, + = right of the path), path
course χ_p (deg) and curvature κ_p (1/m, + = right); past a segment's end the next one is
current, past the last the path is over (its line, or its arc's tangent line, still steers).

Lateral guidance (Park, Deyst & How 2004; ArduPilot's AP_L1_Control). With the ground speed
V (m/s) and course χ, L1 = ζ · T · V / π (m), Nu1 = asin(clamp(e / L1, ±sin capture_deg)),
Nu2 = χ − χ_p and η = −(Nu1 + Nu2) (rad, + = turn right), the commanded curvature is

    κ = 4 ζ² / L1 · sin(clamp(η, ±90°)) + κ̄_p   [1/m],

κ̄_p the path's mean curvature over the V · Δt the byte is held (``mean_curvature``).

State: ``Path`` keeps the current segment, the angle swept on an arc and the closest
approach to the waypoint; ``L1Lateral`` keeps ``last_Nu`` (the last η, for the ±180° guard,
AP_L1's ``_last_Nu``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gpsnav.guidance.dubins import Segment, line_segment, path_length_m
from gpsnav.guidance.geodesy import EARTH_RADIUS_M, distance_m, enu_offset_m, wrap180, wrap360
from gpsnav.guidance.law import GuidanceParams
from gpsnav.guidance.mission import Waypoint
from gpsnav.guidance.reach import in_reach_box
from gpsnav.guidance.track_params import TrackParams
from gpsnav.guidance.track_planner import u

Vec = tuple[float, float]

SAMPLE_M = 2.0
"""Spacing (m) of the points of a plan kept for plots."""


@dataclass
class Path:
    """The path to the active waypoint in the frame at ``anchor`` (its lat, lon), and how far
    along it the vehicle is."""

    anchor: tuple[float, float]
    segments: list[Segment]
    cut_miss_m: float | None = None
    """Set when the path ends where a cut corner's turn begins: the planned miss (m)."""
    holds_line: bool = False
    """The plan holds the leg line (a leg of at least line_min_r planning radii)."""
    corner: bool = False
    """The path ends on the first half of a corner cut ``--cut-within`` (track_inset)."""
    joined: int = -1
    """The last segment whose start the line hold judged (``join_l1``)."""
    ground_radius_m: float = 0.0
    """The ground radius (m) its arcs were planned with (r_p; wider in wind)."""
    index: int = 0
    swept_rad: float = 0.0
    over: bool = False
    closest_m: float = math.inf
    """Closest approach (m) to the waypoint so far, between fixes too."""
    last_en: tuple[float, float] | None = None
    """The last filtered position (m) in this frame."""

    progress_m: float = 0.0
    """How far along the current segment (m)."""
    radius_m: float = math.inf
    """The turn-radius estimate (m) when the plan was made."""

    def radius_moved(self, radius_m: float, change: float) -> bool:
        """The radius estimate (m) has moved more than ``change`` (a fraction) from this
        plan's, and the plan is not over: it is made again with the radius of now."""
        return not self.over and abs(radius_m / self.radius_m - 1.0) > change

    def placed_again(self, old: Path) -> bool:
        """This plan, made from a surer position, replaces ``old`` (the same plan made from
        a noisier one): it arrives on the same course (to 0.1°: the legs after it are as
        costed) and is no longer than the rest of ``old``."""
        end, old_end = self.end_pose(), old.end_pose()
        if end is None or old_end is None or round(end[2], 1) != round(old_end[2], 1):
            return False
        return path_length_m(self.segments) <= old.remaining_m()

    def remaining_m(self) -> float:
        """Length (m) of the path still ahead."""
        ahead = sum(s.length_m for s in self.segments[self.index + 1 :])
        if not self.segments:
            return 0.0
        return ahead + max(0.0, self.segments[self.index].length_m - self.progress_m)

    def end_pose(self) -> tuple[float, float, float] | None:
        """(lat_deg, lon_deg, course_deg) where the path ends, None for an empty path."""
        if not self.segments:
            return None
        e, n = self.segments[-1].end
        lat, lon = shift(self.anchor[0], self.anchor[1], e, n)
        return lat, lon, wrap360(self.segments[-1].end_course_deg)

    def sampled(self) -> list[tuple[float, float]]:
        """The path as (lat, lon) points every ~SAMPLE_M."""
        out = []
        for seg in self.segments:
            n = max(1, math.ceil(seg.length_m / SAMPLE_M))
            for i in range(n + 1):
                e, nn = point_on(seg, seg.length_m * i / n)
                out.append(shift(self.anchor[0], self.anchor[1], e, nn))
        return out


def follow(plan: Path, lat: float, lon: float) -> tuple[float, float, float]:
    """Project onto the plan: (cross-track m + = right, path course deg, curvature 1/m).

    Moves to the next segment once past the end of this one; past the end of the last,
    the plan is over (its line, or its arc's tangent line, still steers)."""
    e, n = enu_offset_m(plan.anchor[0], plan.anchor[1], lat, lon)
    if not plan.segments:
        plan.over = True
        return 0.0, 0.0, 0.0
    while True:
        seg = plan.segments[plan.index]
        xt, course, kappa, progress = project(seg, plan, e, n)
        plan.progress_m = progress
        if progress < seg.length_m:
            return xt, course, kappa
        if plan.index + 1 < len(plan.segments):
            plan.index += 1
            plan.swept_rad = 0.0
            continue
        plan.over = True
        if seg.turn != 0:  # past the end of an arc: its tangent line steers
            end = seg.end
            return project(line_segment(end, seg.end_course_deg, 0.0), plan, e, n)[:3]
        return xt, course, kappa


def project(seg: Segment, plan: Path, e: float, n: float) -> tuple[float, float, float, float]:
    """(cross-track m, course deg, curvature 1/m, progress m) of (e, n) on a segment."""
    if seg.turn == 0:
        c = math.radians(seg.course_deg)
        de, dn = e - seg.start_e, n - seg.start_n
        along = de * math.sin(c) + dn * math.cos(c)
        xt = de * math.cos(c) - dn * math.sin(c)  # · u(ψ + 90°): + = right
        return xt, seg.course_deg, 0.0, along
    ve, vn = e - seg.centre_e, n - seg.centre_n
    dist = math.hypot(ve, vn)
    course = math.degrees(math.atan2(ve, vn)) + 90.0 * seg.turn
    raw_deg = seg.turn * (course - seg.course_deg) - math.degrees(plan.swept_rad)
    plan.swept_rad += math.radians(wrap180(raw_deg))
    xt = seg.turn * (seg.radius_m - dist)
    return xt, course, seg.turn / seg.radius_m, plan.swept_rad * seg.radius_m


def mean_curvature(plan: Path | None, kappa_now: float, ahead_m: float) -> float:
    """The path's mean curvature (1/m) over the next ``ahead_m`` from the led point: the
    byte is held that long, so an arc that ends (or begins) within it is commanded only
    for its part of it; beyond the plan's end its last curvature goes on."""
    if plan is None or plan.over or ahead_m <= 0.0 or not plan.segments:
        return kappa_now
    total, left, start = 0.0, ahead_m, plan.progress_m
    for seg in plan.segments[plan.index :]:
        kappa = seg.turn / seg.radius_m if seg.turn else 0.0
        run = min(left, max(0.0, seg.length_m - start))
        total += kappa * run
        left -= run
        start = 0.0
        if left <= 0.0:
            break
    if left > 0.0:
        total += kappa * left
    return total / ahead_m


class L1Lateral:
    """L1 lateral guidance (module doc): the distance L1, the gain 4 ζ² / L1 and the guarded
    angle η. State: ``last_Nu``, the last η (rad)."""

    def __init__(self, track: TrackParams, indecision_deg: float) -> None:
        self.track = track
        self.indecision_deg = indecision_deg
        self.max_period_s: float | None = None
        """The vehicle type's longest default period (s), None = no cap."""
        self.min_period_s: float | None = None
        """A bank stick's shortest default period (s): its autopilot's own (ArduPlane
        NAVL1_PERIOD, PX4 NPFG_PERIOD), tuned to its roll; None = no floor."""
        self.last_Nu = 0.0  # noqa: N815 - AP_L1's name for the last η (rad), the ±180° guard

    def dist_m(self, speed_mps: float, radius_m: float) -> float:
        """L1 = ζ T V / π (m); with no period set, the turn radius, at most the L1 distance
        of the vehicle type's longest period (``max_period_s``) and at least that of the
        autopilot's own (``min_period_s``): on a steep bank the turn radius is a period
        (π r / ζ V, ~7 s at 60° and 22 m/s) that weaves under a plane's 0.5 s roll-in."""
        t = self.track
        if t.period_s is None:
            dist_m = radius_m
            if self.max_period_s is not None:
                dist_m = min(dist_m, t.damping * self.max_period_s * speed_mps / math.pi)
            if self.min_period_s is not None:
                dist_m = max(dist_m, t.damping * self.min_period_s * speed_mps / math.pi)
            return max(1.0, dist_m)
        return max(1.0, t.damping * t.period_s * speed_mps / math.pi)

    def gain(self, speed_mps: float, radius_m: float) -> float:
        """4 ζ² / L1 (1/m): the curvature commanded per unit sin(η)."""
        return 4.0 * self.track.damping**2 / self.dist_m(speed_mps, radius_m)

    def angle(
        self, xt_m: float, course_deg: float, path_deg: float, speed_mps: float, radius_m: float
    ) -> float:
        """η (rad, + = turn right) from the cross-track and the course error, guarded."""
        s1 = max(-1.0, min(1.0, xt_m / self.dist_m(speed_mps, radius_m)))
        cap = math.sin(math.radians(self.track.capture_deg))
        nu1 = math.asin(max(-cap, min(cap, s1)))
        nu2 = math.radians(wrap180(course_deg - path_deg))
        eta = math.radians(wrap180(-math.degrees(nu1 + nu2)))
        eta = self.prevent_indecision(eta)
        self.last_Nu = eta
        return eta

    def prevent_indecision(self, eta: float) -> float:
        """The paper's ±180° guard (AP_L1's _prevent_indecision): with the path almost
        behind, a flip of the turn side is refused; the angle then reads > 180° that way."""
        limit = math.radians(self.indecision_deg)
        if abs(eta) > limit and eta * self.last_Nu < 0.0:
            return eta + 2.0 * math.pi if eta < 0.0 else eta - 2.0 * math.pi
        return eta


def inside(lat: float, lon: float, wp: Waypoint, params: GuidanceParams) -> bool:
    """Whether a point (deg) is inside the waypoint's reach area (the paper's circle or box)."""
    if params.reach_area == "box":
        return in_reach_box(lat, lon, wp.lat_deg, wp.lon_deg, params.reach_radius_m)
    return distance_m(lat, lon, wp.lat_deg, wp.lon_deg) < params.reach_radius_m


def approach(
    plan: Path,
    lat: float,
    lon: float,
    wp: Waypoint,
    lead: tuple[float, float],
    params: GuidanceParams,
) -> bool:
    """Track the closest approach to the waypoint (the plan's origin), between fixes too
    (a plane at 15 m/s moves 3 m a fix) and on to the led point (the path's end is judged
    there); True once it came inside the reach area."""
    en = enu_offset_m(plan.anchor[0], plan.anchor[1], lat, lon)
    ahead = enu_offset_m(plan.anchor[0], plan.anchor[1], *lead)
    if params.reach_area == "box":
        if inside(lat, lon, wp, params) or inside(*lead, wp, params):
            plan.closest_m = 0.0
    else:
        a = plan.last_en or en
        near = min(dist_to_chord_m(a, en), dist_to_chord_m(en, ahead))
        plan.closest_m = min(plan.closest_m, near)
    plan.last_en = en
    return plan.closest_m < params.reach_radius_m


def shift(lat: float, lon: float, de_m: float, dn_m: float) -> tuple[float, float]:
    """The point (deg) de_m east and dn_m north: the inverse of ``enu_offset_m``."""
    new_lat = lat + math.degrees(dn_m / EARTH_RADIUS_M)
    new_lon = lon + math.degrees(de_m / (EARTH_RADIUS_M * math.cos(math.radians(lat))))
    return new_lat, wrap180(new_lon)


def offset(lat: float, lon: float, course_deg: float, dist_m: float) -> tuple[float, float]:
    """The point (deg) dist_m along course_deg (flat, over a few metres)."""
    c = math.radians(course_deg)
    return shift(lat, lon, dist_m * math.sin(c), dist_m * math.cos(c))


def dist_to_chord_m(a: Vec, b: Vec) -> float:
    """Distance (m) from the origin to the segment a–b (m)."""
    de, dn = b[0] - a[0], b[1] - a[1]
    span = de * de + dn * dn
    f = 0.0 if span == 0.0 else max(0.0, min(1.0, -(a[0] * de + a[1] * dn) / span))
    return math.hypot(a[0] + f * de, a[1] + f * dn)


def point_on(seg: Segment, s_m: float) -> Vec:
    """The point (m) s_m along a segment."""
    if seg.turn == 0:
        ue, un = u(seg.course_deg)
        return seg.start_e + s_m * ue, seg.start_n + s_m * un
    course = seg.course_deg + seg.turn * math.degrees(s_m / seg.radius_m)
    oe, on = u(course + 90.0 * seg.turn)
    return seg.centre_e - seg.radius_m * oe, seg.centre_n - seg.radius_m * on
