"""Navigation quality: fly ``gpsnav sim`` over a designed matrix and compare with Dubins.

``python -m benchmarks.quality [--quick] [--workers N]`` flies each run in lock-step (its
own ``gpsnav sim`` and fake vehicle), computes per-run and per-leg metrics from the run's
``--json`` summary, ``--telemetry`` CSV (one row per GPS fix) and ``--gpx`` (the true
track), writes every number to ``docs/quality.json``, regenerates the tables between the
markers in ``docs/quality.md`` and plots the best and worst runs into ``docs/img/``.
``--quick`` (a smaller design) and ``--only KEY=V[,V]`` (only the runs whose RunSpec field
KEY is one of the values, repeatable: ``--only law=track --only mission=square,inside``)
write to ``--out`` (a temp directory), never over the committed docs.

The design (a full cross product is ~2000 runs, too slow on 2 cores): a baseline (every
mission × both profiles, calm, great-circle bearing, default gain and dead band), then one
factor varied at a time, plus the interactions that matter: bearing × latitude (the
bearing methods on the missions at 70° N, across the antimeridian, in the south and at
15° N), wind × profile (crosswind for the plane, which drifts, and the rover, which must
not), and gain × dead band (the defaults to choose) on the missions with turns.

Missions are generated in units of the vehicle's turn radius r at the deflection limit
(rover ≈ 27 m, plane ≈ 61 m), so the two profiles fly the same shapes, relatively.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from itertools import pairwise
from pathlib import Path
from typing import Any

from fake_vehicle.model import PROFILES
from gpsnav.guidance.dubins import dubins_mission_legs_m, dubins_mission_optimum_m
from gpsnav.guidance.geodesy import EARTH_RADIUS_M, destination, distance_m
from gpsnav.guidance.reach import along_track_m, cross_track_m
from gpsnav.pwm.duty import DEFAULT_GAIN, DEFAULT_LIMIT, NEUTRAL_BYTE
from gpsnav.pwm.servo import ServoChannel

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs"
SEEDS = (1, 2, 3)
"""Seeds of every block but the gain block (``--seeds`` overrides): path varies < 1 % between
seeds, but per-leg worsts do not (seed 1 alone hid a 1.6 m first-leg cross-track)."""
QUICK_SEEDS = (1,)
WORKERS = 2
DEFAULT_DEAD_BAND_DEG = 2.0
"""The baseline's dead band: GuidanceParams' default when this report was designed (the
report then moved the default to 5°); kept so that the matrix and its rule stay comparable."""
GAINS = (0.25, 0.5, 1.0, 2.0)
"""Byte steps per degree around DEFAULT_GAIN = 0.5."""
DEAD_BANDS_DEG = (2.0, 5.0)
GAIN_SEEDS = (1,)
"""The paper's gain × dead-band block flies one seed (it chose the defaults; 48 runs)."""
LAWS = ("paper", "track")
ALL_PROFILES = ("rover", "plane", "boat")
STRAIGHT_MIN_R = 3.0
"""A leg is a straight leg when its longest run within SETTLE_BAND_M of the leg line is at
least this many turn radii long; its cross-track RMS is taken over that run."""
WIND_FRACTION = 0.3
"""Crosswind speed as a fraction of the vehicle's cruise speed."""
WIND_FROM_DEG = 270.0
"""From the west: across the missions' first (northbound) legs."""
GPS_RATE_HZ = 5.0
"""The fake vehicle's default fix rate: one telemetry row per fix."""
SETTLE_BAND_M = 3.0
"""A leg is settled once the track stays within this cross-track (m): the reach radius."""
HEADING_SETTLED_DEG = 5.0
"""A leg's steering is settled once |heading error| stays at or below this (deg)."""
APPROACH_M = 20.0
"""Closer than this (m) to its waypoint a fix's heading error is noise, not steering."""
OVERSHOOT_MIN_R = 2.0
"""Overshoot is measured on legs of at least this many turn radii: a shorter leg has no line
the vehicle can converge onto after a turn (it cannot even turn 90° within it)."""
SIDE_THRESHOLD_M = 0.5
"""Cross-track (m) beyond which the track is counted on one side of the leg line."""
TIME_LIMIT_FACTOR = 4.0
"""A run is stopped after this many times the straight-line flying time (+ 60 s)."""
PLANE_RUDDER_CHANNEL = 4
"""The fake plane steers with its rudder on RCMAP_YAW (ArduPlane default 4); gpsnav's
default channel 1 is the rover's steering (RCMAP_ROLL), the plane's ailerons."""
HOME_LAT_DEG, HOME_LON_DEG = 15.5, 32.53
"""Where the ordinary missions start (the bundled Khartoum loop's home)."""


# -- turn radius ------------------------------------------------------------------------


def turn_radius_m(profile_name: str, limit: int = DEFAULT_LIMIT) -> float:
    """Tightest turn radius (m) at the deflection limit, the tighter (right) side.

    Byte 127 − limit → pulse (µs) → deflection d; bicycle: r = L / tan(d · δ_max) (radius
    independent of speed); coordinated turn: r = v / (d · ω_max) at cruise speed. The
    tighter side makes the Dubins path a lower bound for turns either way.
    """
    servo = ServoChannel()
    d = servo.us_to_deflection(servo.byte_to_us(NEUTRAL_BYTE - limit))
    p = PROFILES[profile_name]
    if p.wheelbase_m is not None and p.max_steer_deg is not None:
        return p.wheelbase_m / math.tan(math.radians(d * p.max_steer_deg))
    assert p.max_yaw_rate_dps is not None
    return p.cruise_speed_mps / math.radians(d * p.max_yaw_rate_dps)


# -- missions ---------------------------------------------------------------------------


@dataclass(frozen=True)
class MissionSpec:
    """A mission shape: a start and legs (course_deg, length in turn radii) chained."""

    name: str
    what: str
    lat_deg: float
    lon_deg: float
    start_course_deg: float
    legs: tuple[tuple[float, float], ...]
    """(course_deg, length in units of the turn radius r) from the previous point."""
    lon_offset_r: float = 0.0
    """Start this many r west of lon_deg (the antimeridian mission starts west of 180°)."""

    @property
    def turns(self) -> int:
        """Turns of the mission: course changes over 1° from the start course leg to leg."""
        courses = [self.start_course_deg, *(c for c, _ in self.legs)]
        return sum(abs((b - a + 180.0) % 360.0 - 180.0) > 1.0 for a, b in pairwise(courses))

    def build(
        self, radius_m: float
    ) -> tuple[tuple[float, float, float], list[tuple[float, float]]]:
        """((lat, lon, course) start, [(lat, lon)] waypoints) for a turn radius (m)."""
        lon = self.lon_deg - math.degrees(
            self.lon_offset_r * radius_m / (EARTH_RADIUS_M * math.cos(math.radians(self.lat_deg)))
        )
        point = (self.lat_deg, lon)
        waypoints = []
        for course_deg, length_r in self.legs:
            point = destination(*point, course_deg, length_r * radius_m)
            waypoints.append(point)
        return (self.lat_deg, lon, self.start_course_deg), waypoints


_ZIGZAG = tuple((15.0 if k % 2 == 0 else 165.0, 6.0) for k in range(6))
_SQUARE = ((0.0, 10.0), (90.0, 10.0), (180.0, 10.0), (270.0, 10.0))
_DIAMOND = ((45.0, 10.0), (135.0, 10.0), (225.0, 10.0), (315.0, 10.0))
MISSIONS: dict[str, MissionSpec] = {
    m.name: m
    for m in (
        MissionSpec("straight", "one 15 r leg ahead", HOME_LAT_DEG, HOME_LON_DEG, 0.0,
                    ((0.0, 15.0),)),
        MissionSpec("square", "10 r square, right turns", HOME_LAT_DEG, HOME_LON_DEG, 0.0,
                    _SQUARE),
        MissionSpec("uturn", "waypoint 8 r behind the start, then 8 r on", HOME_LAT_DEG,
                    HOME_LON_DEG, 0.0, ((180.0, 8.0), (180.0, 8.0))),
        MissionSpec("zigzag", "six 6 r legs with 150° turns", HOME_LAT_DEG, HOME_LON_DEG, 15.0,
                    _ZIGZAG),
        MissionSpec("inside", "4 r lead-in, then a 0.8 r square inside the turn circle",
                    HOME_LAT_DEG, HOME_LON_DEG, 0.0,
                    ((0.0, 4.0), (90.0, 0.8), (180.0, 0.8), (270.0, 0.8))),
        MissionSpec("north70", "10 r diamond (diagonal legs) at 70° N", 70.0, 20.0, 45.0,
                    _DIAMOND),
        MissionSpec("antimeridian", "15 r east across 180°, then 10 r north-east", 0.5, 180.0,
                    90.0, ((90.0, 15.0), (45.0, 10.0)), lon_offset_r=5.0),
        MissionSpec("south", "10 r diamond at 34° S", -33.9, 18.4, 45.0, _DIAMOND),
    )
}  # fmt: skip


def write_waypoints(
    path: Path, start: tuple[float, float, float], wps: Sequence[tuple[float, float]]
) -> None:
    """A QGC WPL 110 file: home (row 0) at the start, then NAV_WAYPOINT rows."""
    rows = ["QGC WPL 110", f"0\t1\t0\t16\t0\t0\t0\t0\t{start[0]:.9f}\t{start[1]:.9f}\t0\t1"]
    rows += [f"{i}\t0\t3\t16\t0\t0\t0\t0\t{lat:.9f}\t{lon:.9f}\t0\t1"
             for i, (lat, lon) in enumerate(wps, 1)]  # fmt: skip
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")


# -- the design -------------------------------------------------------------------------


@dataclass(frozen=True)
class RunSpec:
    """One ``gpsnav sim`` run."""

    mission: str
    profile: str
    wind: bool = False
    bearing: str = "great-circle"
    gain: float = DEFAULT_GAIN
    dead_band_deg: float = DEFAULT_DEAD_BAND_DEG
    seed: int = 1
    law: str = "paper"
    """"paper" or "track" (gpsnav sim --law)."""
    cut: bool = False
    """The track law with --cut-corners."""

    @property
    def config(self) -> tuple[Any, ...]:
        """Everything but the seed: the group the seeds are aggregated over."""
        return (self.mission, self.profile, self.wind, self.bearing, self.gain,
                self.dead_band_deg, self.law, self.cut)  # fmt: skip

    @property
    def label(self) -> str:
        wind = " wind" if self.wind else ""
        law = f" {self.law}" + (" cut" if self.cut else "")
        return (f"{self.mission}/{self.profile}{wind}{law} {self.bearing} K={self.gain:g} "
                f"db={self.dead_band_deg:g} seed {self.seed}")  # fmt: skip


CONFIG_KEYS = ("mission", "profile", "wind", "bearing", "gain", "dead_band_deg", "law", "cut")
"""The names of RunSpec.config's items."""


def design(quick: bool, seeds: Sequence[int] | None = None) -> dict[str, list[RunSpec]]:
    """The blocks of the matrix: name → runs (a run may appear in several blocks); ``seeds``
    (default SEEDS, QUICK_SEEDS) for every block but the paper's gain block (GAIN_SEEDS)."""
    seeds = seeds or (QUICK_SEEDS if quick else SEEDS)
    profiles = ("rover", "plane")
    blocks: dict[str, list[RunSpec]] = defaultdict(list)
    for m in MISSIONS:
        for p in ALL_PROFILES:
            for law in LAWS:
                blocks["baseline"] += [RunSpec(m, p, law=law, seed=s) for s in seeds]
    for m in ("square", "north70") if not quick else ("square",):
        for p in profiles:
            blocks["cut"] += [RunSpec(m, p, law="track", cut=True, seed=s) for s in seeds]
    for m in ("straight", "square") if not quick else ("square",):
        for p in ("plane", "boat"):
            for law in LAWS:
                for w in (False, True):
                    blocks["drift"] += [RunSpec(m, p, wind=w, law=law, seed=s) for s in seeds]
    bearing_missions = ("north70", "antimeridian")
    for m in bearing_missions:
        for p in profiles:
            for b in ("great-circle", "equirect", "paper"):
                blocks["bearing"] += [RunSpec(m, p, bearing=b, seed=s) for s in seeds]
    wind_missions = ("square", "zigzag") if not quick else ("square",)
    for m in wind_missions:
        for p in profiles:
            for w in (False, True):
                blocks["wind"] += [RunSpec(m, p, wind=w, seed=s) for s in seeds]
    gains = GAINS if not quick else (0.25, 0.5, 2.0)
    bands = DEAD_BANDS_DEG if not quick else (DEFAULT_DEAD_BAND_DEG,)
    for m in ("square", "zigzag"):
        for p in profiles:
            for k in gains:
                for db in bands:
                    blocks["gain"] += [
                        RunSpec(m, p, gain=k, dead_band_deg=db, seed=s) for s in GAIN_SEEDS
                    ]
    return dict(blocks)


# -- one run ----------------------------------------------------------------------------


def only(blocks: dict[str, list[RunSpec]], filters: Sequence[str]) -> dict[str, list[RunSpec]]:
    """The blocks' runs whose fields match every ``KEY=V[,V]`` filter (values as text)."""
    wanted: dict[str, set[str]] = {}
    for f in filters:
        key, sep, values = f.partition("=")
        if not sep or key not in RunSpec.__dataclass_fields__:
            raise SystemExit(f"--only {f!r}: expected KEY=V[,V] with KEY one of "
                             f"{', '.join(RunSpec.__dataclass_fields__)}")  # fmt: skip
        wanted[key] = set(values.split(","))

    def keep(spec: RunSpec) -> bool:
        return all(str(getattr(spec, k)).lower() in {v.lower() for v in vs}
                   for k, vs in wanted.items())  # fmt: skip

    return {name: [s for s in runs if keep(s)] for name, runs in blocks.items()}


def gpsnav_cmd() -> list[str]:
    """argv prefix of ``gpsnav``: the script beside this interpreter, else ``-m gpsnav.cli``."""
    script = Path(sys.executable).with_name("gpsnav")
    return [str(script)] if script.exists() else [sys.executable, "-m", "gpsnav.cli"]


def fly(
    spec: RunSpec, workdir: Path, plot: Path | None = None, keep: list[Any] | None = None
) -> dict[str, Any]:
    """Fly one run and return its metrics (or its error); ``keep`` gets the true track."""
    radius_m = turn_radius_m(spec.profile)
    start, wps = MISSIONS[spec.mission].build(radius_m)
    run_dir = Path(tempfile.mkdtemp(prefix="run-", dir=workdir))
    mission_path = run_dir / f"{spec.mission}.waypoints"
    write_waypoints(mission_path, start, wps)
    prof = PROFILES[spec.profile]
    gc_m = sum(distance_m(*a, *b) for a, b in pairwise([start[:2], *wps]))
    time_limit_s = TIME_LIMIT_FACTOR * gc_m / prof.cruise_speed_mps + 60.0
    cmd = gpsnav_cmd() + [
        "sim", "--mission", str(mission_path), f"--home={start[0]},{start[1]},0,{start[2]}",
        "--profile", spec.profile, "--bearing", spec.bearing, "--gain", str(spec.gain),
        "--dead-band", str(spec.dead_band_deg), "--seed", str(spec.seed),
        "--time-limit", f"{time_limit_s:.0f}", "--json", str(run_dir / "summary.json"),
        "--telemetry", str(run_dir / "telemetry.csv"), "--gpx", str(run_dir / "track.gpx"), "-q",
    ]  # fmt: skip
    if spec.profile == "plane":
        cmd += ["--channel", str(PLANE_RUDDER_CHANNEL)]
    if spec.law != "paper":
        cmd += ["--law", spec.law] + (["--cut-corners"] if spec.cut else [])
    if spec.wind:
        cmd += ["--wind", f"{WIND_FRACTION * prof.cruise_speed_mps:g}@{WIND_FROM_DEG:g}"]
    if plot is not None:
        cmd += ["--plot", str(plot)]
    wall0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=REPO)
    wall_s = time.perf_counter() - wall0
    out: dict[str, Any] = {"spec": asdict(spec), "wall_s": round(wall_s, 2)}
    if proc.returncode not in (0, 1) or not (run_dir / "summary.json").exists():
        out["error"] = f"exit {proc.returncode}: {proc.stderr.strip()[-400:]}"
        return out
    summary = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
    rows = read_telemetry(run_dir / "telemetry.csv")
    track = read_gpx_track(run_dir / "track.gpx")
    out.update(metrics(spec, radius_m, start, wps, summary, rows, track))
    if keep is not None:
        keep.extend(track)
    return out


def read_telemetry(path: Path) -> list[dict[str, str]]:
    """The telemetry CSV rows (one per fix) as dicts."""
    with path.open(encoding="utf-8", newline="") as f:
        return list(csv.DictReader(f))


_TRKPT = re.compile(r'<trkpt lat="([-0-9.]+)" lon="([-0-9.]+)"')


def read_gpx_track(path: Path) -> list[tuple[float, float]]:
    """The true track (lat_deg, lon_deg) from the run's GPX, in order."""
    text = path.read_text(encoding="utf-8")
    return [(float(a), float(b)) for a, b in _TRKPT.findall(text)]


# -- metrics ----------------------------------------------------------------------------


def _fix_leg(row: dict[str, str], n_wps: int) -> int | None:
    """Active waypoint index of a telemetry row; n_wps once done; None before the start.

    The CSV's waypoint column is the mission file's own number, which ``write_waypoints``
    gives as index + 1 (row 0 is home)."""
    if row["waypoint"] != "":
        return int(row["waypoint"]) - 1
    return n_wps if row["state"] == "done" else None


CUT_SEARCH_M = 10.0
"""Where waypoint k was reached, the true track is searched this far (m, along the track) on
either side of the point nearest the reaching fix for its closest approach to the waypoint:
fix error, latency and the law's lead put the reaching fix a few metres off that approach."""


def split_track(
    rows: list[dict[str, str]], track: list[tuple[float, float]], wps: list[tuple[float, float]]
) -> list[list[tuple[float, float]]]:
    """The true track cut into legs at each waypoint's closest approach.

    The reach is where the telemetry's active waypoint first moves past k; the true point
    nearest that fix is searched forward from the previous cut (the first local minimum of the
    distance once within CUT_SEARCH_M, else the nearest point overall); the cut is the point
    of the true track nearest waypoint k within CUT_SEARCH_M of track on either side of it.
    (Cutting at the point nearest the fix put up to a few metres of the approach into the
    next leg, or of the departure into this one: the track's crossing of the line there
    read as overshoot, and the leg's closest approach could fall outside it.)
    """
    n_wps = len(wps)
    cuts = [0]
    legs_of_rows = [_fix_leg(r, n_wps) for r in rows]
    for k in range(n_wps):
        i = next((j for j, w in enumerate(legs_of_rows) if w is not None and w > k), None)
        if i is None or not track:
            break
        lat, lon = float(rows[i]["lat_deg"]), float(rows[i]["lon_deg"])
        dists = [distance_m(lat, lon, *p) for p in track[cuts[-1] :]]
        j = next((j for j, d in enumerate(dists) if d < CUT_SEARCH_M), None)
        if j is None:
            j = min(range(len(dists)), key=dists.__getitem__)
        else:
            while j + 1 < len(dists) and dists[j + 1] <= dists[j]:
                j += 1
        j += cuts[-1]
        lo = hi = j
        walked = 0.0
        while lo > cuts[-1] and walked < CUT_SEARCH_M:
            walked += distance_m(*track[lo - 1], *track[lo])
            lo -= 1
        walked = 0.0
        while hi + 1 < len(track) and walked < CUT_SEARCH_M:
            walked += distance_m(*track[hi], *track[hi + 1])
            hi += 1
        cuts.append(min(range(lo, hi + 1), key=lambda m: distance_m(*wps[k], *track[m])))
    cuts.append(len(track) - 1)
    return [track[a : b + 1] for a, b in pairwise(cuts)]


def leg_metrics(
    leg_from: tuple[float, float],
    leg_to: tuple[float, float],
    seg: list[tuple[float, float]],
    radius_m: float,
) -> dict[str, Any]:
    """Geometry of one leg's true track: length, cross-track, swing-out, overshoot, settling.

    The track leaves the leg line first on one side (after a turn: the outside of the turn);
    ``swing_out_m`` is the largest excursion on that side before it first crosses the line;
    ``overshoot_m`` is the control overshoot of converging onto the line after that turn: the
    largest excursion on the other side after crossing, in the leg's first half (the second
    half is the approach to the next waypoint: a path that enters the next turn from its
    outside crosses the line there by design, as the Dubins optimum does when the turns
    alternate); None on legs shorter than OVERSHOOT_MIN_R turn radii, which have no line to
    converge on (a loop through points inside the turn circle crosses it both ways).
    ``settling_m`` is the distance along the leg after which |cross-track| stays below
    SETTLE_BAND_M (None: never).
    """
    length = sum(distance_m(*a, *b) for a, b in pairwise(seg))
    xt = [cross_track_m(*leg_from, *leg_to, lat, lon) for lat, lon in seg]
    leg_len = distance_m(*leg_from, *leg_to)
    first_half = [
        x
        for x, p in zip(xt, seg, strict=True)
        if leg_len + along_track_m(*leg_from, *leg_to, *p) <= 0.5 * leg_len
    ]
    first_side = next((math.copysign(1.0, x) for x in xt if abs(x) > SIDE_THRESHOLD_M), 0.0)
    swing = over = 0.0
    crossed = False
    for x in xt:
        if first_side * x > 0:
            if not crossed:
                swing = max(swing, first_side * x)
        elif -first_side * x > SIDE_THRESHOLD_M:
            crossed = True
    # (its side from the first excursion beyond the reach radius: within it, the track can
    # pass the waypoint on either side)
    side = next((math.copysign(1.0, x) for x in first_half if abs(x) > SETTLE_BAND_M), 0.0)
    crossed = False
    for x in first_half:
        if -side * x > SIDE_THRESHOLD_M:
            crossed = True
        if crossed:
            over = max(over, -side * x)
    leg_len = distance_m(*leg_from, *leg_to)
    # the straight part: the longest run of the track within SETTLE_BAND_M of the line
    best: tuple[int, int] = (0, 0)
    i0 = 0
    for i, x in enumerate([*xt, math.inf]):
        if not abs(x) < SETTLE_BAND_M:
            if i - i0 > best[1] - best[0]:
                best = (i0, i)
            i0 = i + 1
    # ... from its first settling on the line to where it last leaves it (the ramps in from
    # and out to SETTLE_BAND_M are the join after a turn and the departure for the next one)
    on = [i for i in range(*best) if abs(xt[i]) <= SIDE_THRESHOLD_M]
    if on:
        best = (on[0], on[-1] + 1)
    run = xt[best[0] : best[1]]
    run_m = sum(distance_m(*a, *b) for a, b in pairwise(seg[best[0] : best[1]]))
    last_out = max((i for i, x in enumerate(xt) if abs(x) > SETTLE_BAND_M), default=None)
    if last_out is None:
        settling: float | None = 0.0
    elif last_out >= len(xt) - 1:
        settling = None
    else:
        lat, lon = seg[last_out]
        settling = leg_len + along_track_m(*leg_from, *leg_to, lat, lon)
    return {
        "length_m": round(length, 2),
        "gc_m": round(leg_len, 2),
        "xtrack_rms_m": round(math.sqrt(sum(x * x for x in xt) / len(xt)), 2) if xt else None,
        "xtrack_max_m": round(max(abs(x) for x in xt), 2) if xt else None,
        "swing_out_m": round(swing, 2),
        "overshoot_m": round(over, 2) if leg_len >= OVERSHOOT_MIN_R * radius_m else None,
        "settling_m": None if settling is None else round(max(0.0, settling), 1),
        "straight_m": round(run_m, 1),
        "straight_xt_rms_m": round(math.sqrt(sum(x * x for x in run) / len(run)), 3)
        if run
        else None,
    }


def heading_settling_m(
    leg_from: tuple[float, float], leg_to: tuple[float, float], rows: list[dict[str, str]]
) -> float | None:
    """Distance (m) along the leg after which |heading error| stays ≤ HEADING_SETTLED_DEG.

    The paper's law steers for the waypoint, not for the leg line, so after a turn it
    settles on a course to the waypoint while the cross-track decays only as it closes in;
    this measures that (fix positions, from the telemetry). The last APPROACH_M before the
    waypoint are left out: there GPS noise swings the bearing to it. None: never settled.
    """
    rows = [r for r in rows if r["dist_m"] and float(r["dist_m"]) > APPROACH_M]
    errs = [abs(float(r["error_deg"])) if r["error_deg"] else 0.0 for r in rows]
    last_out = max((i for i, e in enumerate(errs) if e > HEADING_SETTLED_DEG), default=None)
    if last_out is None:
        return 0.0
    if last_out >= len(rows) - 1:
        return None
    lat, lon = float(rows[last_out]["lat_deg"]), float(rows[last_out]["lon_deg"])
    along = distance_m(*leg_from, *leg_to) + along_track_m(*leg_from, *leg_to, lat, lon)
    return round(max(0.0, along), 1)


def closest_m(point: tuple[float, float], track: list[tuple[float, float]]) -> float:
    """Closest approach (m) of a track (lat, lon) to a point, on the chords between samples."""
    from gpsnav.guidance.geodesy import enu_offset_m

    pts = [enu_offset_m(*point, *p) for p in track]
    best = math.hypot(*pts[0])
    for (ae, an), (be, bn) in pairwise(pts):
        de, dn = be - ae, bn - an
        span = de * de + dn * dn
        f = 0.0 if span == 0.0 else max(0.0, min(1.0, -(ae * de + an * dn) / span))
        best = min(best, math.hypot(ae + f * de, an + f * dn))
    return best


def _reversals(duties: Iterable[int]) -> int:
    """Sign changes of the rudder (byte − 127), neutral bytes skipped."""
    count, last = 0, 0
    for d in duties:
        side = (d > NEUTRAL_BYTE) - (d < NEUTRAL_BYTE)
        if side:
            count += last != 0 and side != last
            last = side
    return count


def metrics(
    spec: RunSpec,
    radius_m: float,
    start: tuple[float, float, float],
    wps: list[tuple[float, float]],
    summary: dict[str, Any],
    rows: list[dict[str, str]],
    track: list[tuple[float, float]],
) -> dict[str, Any]:
    """Per-run and per-leg numbers of one flown run."""
    n = len(wps)
    dubins_legs = dubins_mission_legs_m(start, wps, radius_m)
    dubins_m = sum(dubins_legs)
    optimum_m = dubins_mission_optimum_m(start, wps, radius_m)
    at_limit = {NEUTRAL_BYTE - DEFAULT_LIMIT, NEUTRAL_BYTE + DEFAULT_LIMIT}
    steering = [r for r in rows if r["state"] == "steering"]
    legs = []
    segments = split_track(rows, track, wps)
    points = [start[:2], *wps]
    for k in range(n):
        seg = segments[k] if k < len(segments) else []
        leg_rows = [r for r in steering if _fix_leg(r, n) == k]
        m = leg_metrics(points[k], points[k + 1], seg, radius_m) if len(seg) > 1 else {}
        if seg:  # closest approach of the true track to the waypoint (a "passed" can miss it),
            # between its 5 Hz samples too (a plane moves 3 m a sample)
            m["miss_m"] = round(closest_m(points[k + 1], seg), 2)
        m["heading_settling_m"] = heading_settling_m(points[k], points[k + 1], leg_rows)
        duties = [int(r["duty"]) for r in leg_rows]
        reached = next((r for r in summary["reached"] if r["index"] == k), None)
        m.update({
            "leg": k,
            "reached": reached["how"] if reached else None,
            "dubins_m": round(dubins_legs[k], 2),
            "dubins_ratio": round(m["length_m"] / dubins_legs[k], 4)
            if m.get("length_m") and reached else None,
            "time_s": round(len(leg_rows) / GPS_RATE_HZ, 1),
            "reversals": _reversals(duties),
            "limit_s": round(sum(d in at_limit for d in duties) / GPS_RATE_HZ, 1),
        })  # fmt: skip
        legs.append(m)
    duties = [int(r["duty"]) for r in steering]
    path_m = summary["path_length_m"]
    straight = [
        leg["straight_xt_rms_m"]
        for leg in legs
        if leg.get("straight_xt_rms_m") is not None
        and leg.get("straight_m", 0.0) >= STRAIGHT_MIN_R * radius_m
    ]
    complete = bool(summary["all_reached"])
    return {
        "radius_m": round(radius_m, 2),
        "complete": complete,
        "reached": f"{len(summary['reached'])}/{n}",
        "how": [r["how"] for r in summary["reached"]],
        "sim_time_s": summary["sim_time_s"],
        "steer_time_s": round(len(steering) / GPS_RATE_HZ, 1),
        "path_m": path_m,
        "gc_m": summary["ideal_length_m"],
        "dubins_m": round(dubins_m, 2),
        "dubins_opt_m": round(optimum_m, 2),
        "gc_ratio": summary["path_ratio"] if complete else None,
        "dubins_ratio": round(path_m / dubins_m, 4) if complete else None,
        "dubins_opt_ratio": round(path_m / optimum_m, 4) if complete else None,
        "xtrack_rms_m": summary["xtrack_rms_m"],
        "xtrack_max_m": summary["xtrack_max_m"],
        "reversals": summary["steering_reversals"],
        "reversals_per_km": round(summary["steering_reversals"] / (path_m / 1000.0), 2)
        if path_m
        else None,
        "limit_s": round(sum(d in at_limit for d in duties) / GPS_RATE_HZ, 1),
        "limit_frac": round(sum(d in at_limit for d in duties) / len(duties), 3) if duties else 0,
        "overshoot_max_m": max(
            (leg["overshoot_m"] for leg in legs if leg.get("overshoot_m") is not None),
            default=None,
        ),
        "swing_out_max_m": max((leg.get("swing_out_m", 0.0) for leg in legs), default=0.0),
        "miss_max_m": max((leg.get("miss_m", 0.0) for leg in legs), default=0.0),
        "passed": sum(r["how"] == "passed" for r in summary["reached"]),
        "straight_legs": len(straight),
        "straight_xt_rms_max_m": max(straight) if straight else None,
        "reversals_leg_max": max((leg["reversals"] for leg in legs), default=0),
        "radius_est_m": summary.get("turn_radius_m"),
        "radius_err": round(summary["turn_radius_m"] / radius_m - 1.0, 4)
        if summary.get("turn_radius_m")
        else None,
        "legs": legs,
    }


# -- aggregation and the report ---------------------------------------------------------


def _mean(values: Iterable[float | None]) -> float | None:
    vals = [v for v in values if v is not None]
    return statistics.fmean(vals) if vals else None


def _spread(values: Iterable[float | None]) -> float | None:
    vals = [v for v in values if v is not None]
    return max(vals) - min(vals) if len(vals) > 1 else None


AGG_FIELDS = ("gc_ratio", "dubins_ratio", "dubins_opt_ratio", "sim_time_s", "xtrack_rms_m",
              "xtrack_max_m", "swing_out_max_m", "overshoot_max_m", "miss_max_m",
              "reversals_per_km",
              "limit_frac", "straight_xt_rms_max_m", "reversals_leg_max", "passed",
              "radius_err")  # fmt: skip


def aggregate(runs: list[dict[str, Any]]) -> dict[tuple[Any, ...], dict[str, Any]]:
    """Seeds of one configuration → mean (and spread) of each metric, completions counted."""
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = defaultdict(list)
    for r in runs:
        groups[RunSpec(**r["spec"]).config].append(r)
    out = {}
    for cfg, rs in groups.items():
        ok = [r for r in rs if "error" not in r]
        agg: dict[str, Any] = {
            "runs": len(rs),
            "complete": sum(r.get("complete", False) for r in ok),
        }
        agg["errors"] = len(rs) - len(ok)
        for f in AGG_FIELDS:
            agg[f] = _mean(r.get(f) for r in ok)
            agg[f + "_spread"] = _spread(r.get(f) for r in ok)
        agg["how"] = sorted({h for r in ok for h in r.get("how", [])})
        out[cfg] = agg
    return out


def _fmt(x: float | None, digits: int = 3) -> str:
    return "–" if x is None else f"{x:.{digits}f}"


def _row(cfg: tuple[Any, ...], a: dict[str, Any], keys: Sequence[str]) -> str:
    mission, profile, wind, bearing, gain, db, law, cut = cfg
    cells = {"mission": mission, "profile": profile, "wind": "30 %" if wind else "calm",
             "bearing": bearing, "gain": f"{gain:g}", "db": f"{db:g}",
             "law": law + (" cut" if cut else "")}  # fmt: skip
    head = [cells[k] for k in keys]
    body = [
        f"{a['complete']}/{a['runs']}",
        _fmt(a["gc_ratio"]),
        _fmt(a["dubins_ratio"]),
        _fmt(a["dubins_opt_ratio"]),
        _fmt(a["sim_time_s"], 0),
        _fmt(a["xtrack_rms_m"], 1),
        _fmt(a["xtrack_max_m"], 1),
        _fmt(a["swing_out_max_m"], 1),
        _fmt(a["overshoot_max_m"], 1),
        _fmt(a["miss_max_m"], 1),
        _fmt(a["reversals_per_km"], 1),
        _fmt(None if a["limit_frac"] is None else 100 * a["limit_frac"], 0),
        _fmt(a["straight_xt_rms_max_m"], 2),
        _fmt(a["reversals_leg_max"], 1),
    ]
    return "| " + " | ".join(head + body) + " |"


_COLS = ("done", "path/GC", "path/Dubins", "path/Dubins opt", "time s", "xt rms m",
         "xt max m", "swing m", "oversh. m", "miss m", "rev/km", "limit %",
         "straight xt m", "rev/leg")  # fmt: skip


def table(
    agg: dict[tuple[Any, ...], dict[str, Any]], cfgs: Iterable[tuple[Any, ...]], keys: Sequence[str]
) -> str:
    """A markdown table of aggregated configurations, with the factor columns ``keys``."""
    names = {"mission": "mission", "profile": "profile", "wind": "wind", "bearing": "bearing",
             "gain": "K", "db": "dead band °", "law": "law"}  # fmt: skip
    header = [names[k] for k in keys] + list(_COLS)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    seen = set()
    for cfg in cfgs:
        if cfg in agg and cfg not in seen:
            seen.add(cfg)
            lines.append(_row(cfg, agg[cfg], keys))
    return "\n".join(lines)


def choose_defaults(agg: dict[tuple[Any, ...], dict[str, Any]]) -> dict[str, Any]:
    """Gain and dead band: shortest mean Dubins ratio over the gain block's missions and
    profiles, among the settings that complete every run and reverse the rudder no more
    often than the current default (no oscillation)."""
    by_setting: dict[tuple[float, float], list[dict[str, Any]]] = defaultdict(list)
    for (mission, _profile, wind, bearing, gain, db, law, _cut), a in agg.items():
        if (mission in ("square", "zigzag") and not wind and bearing == "great-circle"
                and law == "paper"):  # fmt: skip
            by_setting[(gain, db)].append(a)
    scores = {}
    for setting, group in by_setting.items():
        scores[setting] = {
            "dubins_ratio": _mean(a["dubins_ratio"] for a in group),
            "reversals_per_km": _mean(a["reversals_per_km"] for a in group),
            "overshoot_max_m": _mean(a["overshoot_max_m"] for a in group),
            "all_complete": all(a["complete"] == a["runs"] for a in group),
            "configs": len(group),
        }
    current = scores.get((DEFAULT_GAIN, DEFAULT_DEAD_BAND_DEG))
    limit = current["reversals_per_km"] if current and current["reversals_per_km"] else math.inf
    ok = {
        s: v
        for s, v in scores.items()
        if v["all_complete"]
        and v["dubins_ratio"] is not None
        and (v["reversals_per_km"] or 0.0) <= limit * 1.0001
    }
    best = min(ok, key=lambda s: ok[s]["dubins_ratio"] or math.inf) if ok else None
    return {
        "rule": "min mean path/Dubins over square+zigzag × rover+plane, all runs complete, "
        "rudder reversals per km ≤ the current default's",
        "scores": {f"K={g:g} db={d:g}": v for (g, d), v in sorted(scores.items())},
        "current": {"gain": DEFAULT_GAIN, "dead_band_deg": DEFAULT_DEAD_BAND_DEG},
        "best": None if best is None else {"gain": best[0], "dead_band_deg": best[1]},
    }


RADIUS_GOAL_TURNS = 2
"""The issue's radius goal holds "after the first two turns": missions with at least two."""
GOALS = (
    ("reached inside R, 0 passed (runs)", "inside", None),
    ("path ÷ Dubins opt, worst mission (≤ 1.02)", "opt", 1.02),
    ("straight-leg cross-track RMS, worst leg (≤ 1 m)", "xt", 1.0),
    ("rudder reversals per leg, worst leg (≤ 2)", "rev", 2.0),
    ("overshoot past the leg line, worst (≤ 2 m)", "over", 2.0),
    ("30 % crosswind / current: straight-leg xt RMS (≤ 2 m)", "drift", 2.0),
    (
        "turn-radius estimate at the end, missions with ≥ 2 turns, worst |error| (≤ 5 %)",
        "radius",
        0.05,
    ),
)
"""Issue 12's goals: (what, key, bound); the track law must meet each, calm unless said."""


def goal_values(
    runs: list[dict[str, Any]], blocks: dict[str, list[RunSpec]]
) -> dict[tuple[str, str], dict[str, Any]]:
    """(law, profile) → the value of each goal's key over the baseline (calm) and drift runs."""
    calm = {s.config for s in blocks.get("baseline", [])}
    out: dict[tuple[str, str], dict[str, Any]] = {}
    ok = [r for r in runs if "error" not in r]
    for law in LAWS:
        for prof in ALL_PROFILES:
            mine = [r for r in ok if r["spec"]["law"] == law and r["spec"]["profile"] == prof
                    and not r["spec"]["cut"]]  # fmt: skip
            base = [r for r in mine if RunSpec(**r["spec"]).config in calm]
            if not base:
                continue
            inside = sum(r["complete"] and r["passed"] == 0 and r["miss_max_m"] <= 3.0
                         for r in base)  # fmt: skip
            by_mission: dict[str, list[float]] = defaultdict(list)
            for r in base:
                if r.get("dubins_opt_ratio"):
                    by_mission[r["spec"]["mission"]].append(r["dubins_opt_ratio"])
            worst = max(by_mission, key=lambda m: statistics.fmean(by_mission[m]), default=None)
            drift = [r["straight_xt_rms_max_m"] for r in mine if r["spec"]["wind"]
                     and r.get("straight_xt_rms_max_m") is not None]  # fmt: skip
            radius = [abs(r["radius_err"]) for r in base if r.get("radius_err") is not None
                      and MISSIONS[r["spec"]["mission"]].turns >= RADIUS_GOAL_TURNS]  # fmt: skip
            out[(law, prof)] = {
                "inside": f"{inside}/{len(base)}",
                "opt": None if worst is None else statistics.fmean(by_mission[worst]),
                "opt_worst": worst,
                "xt": max((r["straight_xt_rms_max_m"] for r in base
                           if r.get("straight_xt_rms_max_m") is not None), default=None),
                "rev": max(r["reversals_leg_max"] for r in base),
                "over": max((r["overshoot_max_m"] for r in base
                             if r["overshoot_max_m"] is not None), default=None),
                "drift": max(drift) if drift else None,
                "radius": max(radius) if radius else None,
            }  # fmt: skip
    return out


def goals_table(values: dict[tuple[str, str], dict[str, Any]]) -> str:
    """Markdown: a row per goal, a column per law × profile; the track law's cells marked."""
    cols = [c for c in ((law, p) for law in LAWS for p in ALL_PROFILES) if c in values]
    head = "| goal | " + " | ".join(f"{law} {p}" for law, p in cols) + " |"
    lines = [head, "|" + "---|" * (len(cols) + 1)]
    for what, key, bound in GOALS:
        cells = []
        for col in cols:
            v = values[col][key]
            if v is None:
                cells.append("–")
                continue
            if key == "inside":
                n, total = v.split("/")
                text, met = v, n == total
            elif key == "radius":
                text, met = f"{100 * v:.1f} %", v <= (bound or 0)
            elif key == "opt":
                text, met = f"{v:.3f} ({values[col]['opt_worst']})", v <= (bound or 0)
            else:
                text, met = (f"{v:.2f}" if key != "rev" else f"{v:g}"), v <= (bound or 0)
            mark = (" ✓" if met else " ✗") if col[0] == "track" else ""
            cells.append(text + mark)
        lines.append(f"| {what} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


BEGIN, END = "<!-- generated by benchmarks/quality.py: begin -->", "<!-- generated: end -->"


def report_tables(blocks: dict[str, list[RunSpec]], agg: dict[tuple[Any, ...], dict[str, Any]],
                  meta: dict[str, Any], defaults: dict[str, Any]) -> str:  # fmt: skip
    """The generated part of docs/quality.md: one table per block of the design."""

    def cfgs(name: str) -> list[tuple[Any, ...]]:
        return [s.config for s in blocks.get(name, [])]

    quick = (" --quick" if meta["quick"] else "") + "".join(
        f" --only {f}" for f in meta.get("only", [])
    )
    best = defaults["best"]
    parts = [
        f"Generated {meta['date']} by `python -m benchmarks.quality{quick}`"
        f": {meta['runs']} runs ({meta['errors']} errors), seeds {meta['seeds']}, "
        f"{meta['workers']} workers, {meta['wall_s']:.0f} s wall. Turn radius at the "
        f"deflection limit: rover {meta['radius_m']['rover']:.1f} m, plane "
        f"{meta['radius_m']['plane']:.1f} m, boat {meta['radius_m']['boat']:.1f} m. Means over "
        "seeds (the gain block: seed 1); `done` = runs that reached "
        "every waypoint; ratios only over completed runs; `swing` = largest excursion to the "
        "outside of a turn, `oversh.` = largest excursion past the leg line after crossing it "
        "in the leg's first half (converging after a turn); "
        "`limit %` = share of steering fixes at the deflection limit (duty 107 or 147).",
        "### Issue 12's goals: the paper's law and the track law (calm, unless said)",
        goals_table(meta["goals"]),
        "✓ / ✗: the track law meets the goal or not. `straight xt` = cross-track RMS of the "
        "true track over a leg's longest run within 3 m of its line, legs where that run is at "
        f"least {STRAIGHT_MIN_R:g} turn radii (a straight leg after its first settling); "
        "`rev/leg` = rudder reversals on the worst leg; `overshoot` = the largest excursion "
        "past a leg line after crossing it while converging onto it after a turn (the leg's "
        f"first half; legs of at least {OVERSHOOT_MIN_R:g} turn radii); the radius error is "
        "the track law's estimate at the end of each run on a mission with at least "
        f'{RADIUS_GOAL_TURNS} turns (the issue\'s "after the first two turns") against the '
        "model's true radius.",
        "### Baseline (calm, great-circle, K = 0.5, dead band 2°), both laws",
        table(agg, cfgs("baseline"), ("mission", "profile", "law")),
        "### Cut corners (track law, --cut-corners; waypoints count as `cut`)",
        table(agg, cfgs("cut"), ("mission", "profile", "law")),
        f"### Crosswind (plane) and current (boat): {WIND_FRACTION:.0%} of cruise from "
        f"{WIND_FROM_DEG:g}°, both laws",
        table(agg, sorted(set(cfgs("drift"))), ("mission", "profile", "wind", "law")),
        "### Bearing method × latitude",
        table(agg, sorted(set(cfgs("bearing"))), ("mission", "profile", "bearing")),
        f"### Wind: {WIND_FRACTION:.0%} of cruise speed from {WIND_FROM_DEG:g}° × profile",
        table(agg, sorted(set(cfgs("wind"))), ("mission", "profile", "wind")),
        "### Gain × dead band (square and zigzag, calm, great-circle)",
        table(agg, sorted(set(cfgs("gain"))), ("mission", "profile", "gain", "db")),
        "### Gain and dead band, pooled over square + zigzag × rover + plane",
        "| setting | path/Dubins | rev/km | overshoot m | all done |\n|---|---|---|---|---|\n"
        + "\n".join(
            f"| {k} | {_fmt(v['dubins_ratio'])} | {_fmt(v['reversals_per_km'], 1)} | "
            f"{_fmt(v['overshoot_max_m'], 1)} | {'yes' if v['all_complete'] else 'no'} |"
            for k, v in defaults["scores"].items()
        ),
        f"Rule: {defaults['rule']}. Current: K = {DEFAULT_GAIN:g}, dead band "
        f"{DEFAULT_DEAD_BAND_DEG:g}°. Best by the rule: "
        + (
            "none"
            if defaults["best"] is None
            else f"K = {best['gain']:g}, dead band {best['dead_band_deg']:g}°"
        )
        + ".",
    ]
    return "\n\n".join(parts)


def write_report(text: str, path: Path) -> None:
    """Replace the generated part of docs/quality.md (the prose around it is kept)."""
    old = (
        path.read_text(encoding="utf-8")
        if path.exists()
        else f"# Navigation quality\n\n{BEGIN}\n{END}\n"
    )
    if BEGIN not in old or END not in old:
        old = old.rstrip() + f"\n\n{BEGIN}\n{END}\n"
    head, rest = old.split(BEGIN, 1)
    tail = rest.split(END, 1)[1]
    path.write_text(f"{head}{BEGIN}\n{text}\n{END}{tail}", encoding="utf-8")


# -- main -------------------------------------------------------------------------------


def fly_matrix(
    specs: list[RunSpec], workers: int, img: Path, plot: bool = True
) -> tuple[list[dict[str, Any]], dict[str, Any], float, dict[tuple[Any, ...], Any], dict[str, Any]]:
    """Fly every run on ``workers`` threads (each a ``gpsnav sim`` process pair) and plot the
    best and worst: (runs, plots, wall_s, aggregate, defaults)."""
    print(f"quality: {len(specs)} runs on {workers} workers", file=sys.stderr)
    wall0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="gpsnav-quality-") as tmp:
        work = Path(tmp)
        done = 0

        def one(spec: RunSpec) -> dict[str, Any]:
            nonlocal done
            r = fly(spec, work)
            done += 1
            status = r.get("error") or f"{r['reached']} path/Dubins {r['dubins_ratio']}"
            print(f"  [{done}/{len(specs)}] {spec.label}: {status}", file=sys.stderr)
            return r

        with ThreadPoolExecutor(max_workers=workers) as pool:
            runs = list(pool.map(one, specs))
        wall_s = time.perf_counter() - wall0
        agg = aggregate(runs)
        defaults = choose_defaults(agg)
        # plots: best and worst completed runs by path / Dubins (rerun with --plot)
        # (only runs that entered every reach area: a "passed" waypoint was not flown through,
        # so the Dubins path through it is not a bound of that run)
        ranked = sorted(
            (r for r in runs if r.get("dubins_ratio") and set(r["how"]) == {"area"}),
            key=lambda r: r["dubins_ratio"],
        )
        img.mkdir(parents=True, exist_ok=True)
        plots = {}
        for name, r in (("best", ranked[0]), ("worst", ranked[-1])) if ranked and plot else ():
            png = img / f"quality_{name}.png"
            fly(RunSpec(**r["spec"]), work, plot=png)
            shown = png.relative_to(REPO) if png.is_relative_to(REPO) else png
            plots[name] = {"png": str(shown),
                           "spec": r["spec"], "dubins_ratio": r["dubins_ratio"]}  # fmt: skip
        for name, mission, profile, wind in COMPARE_PLOTS if plot else ():  # both laws
            tracks: dict[str, list[tuple[float, float]]] = {}
            for law in LAWS:
                tracks[law] = []
                fly(RunSpec(mission, profile, wind=wind, law=law), work, keep=tracks[law])
            png = img / f"quality_{name}.png"
            plot_compare(png, RunSpec(mission, profile, wind=wind), tracks)
            shown = png.relative_to(REPO) if png.is_relative_to(REPO) else png
            plots[name] = {"png": str(shown), "mission": mission, "profile": profile,
                           "wind": wind}  # fmt: skip
    return runs, plots, wall_s, agg, defaults


COMPARE_PLOTS = (("zigzag", "zigzag", "rover", False), ("square_wind", "square", "plane", True))
"""(png name, mission, profile, wind): flown by both laws, seed 1, drawn on one plot."""


def plot_compare(png: Path, spec: RunSpec, tracks: dict[str, list[tuple[float, float]]]) -> None:
    """Both laws' true tracks over the mission's legs and reach circles (m east/north)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    from gpsnav.guidance.geodesy import enu_offset_m

    start, wps = MISSIONS[spec.mission].build(turn_radius_m(spec.profile))

    def en(p: tuple[float, float]) -> tuple[float, float]:
        return enu_offset_m(start[0], start[1], p[0], p[1])

    fig, ax = plt.subplots(figsize=(8, 8))
    route = [en(start[:2]), *(en(w) for w in wps)]
    ax.plot(*zip(*route, strict=True), ":", color="0.5", label="legs")
    colours = {"paper": "tab:red", "track": "tab:blue"}
    for law, track in tracks.items():
        if track:
            ax.plot(*zip(*(en(p) for p in track), strict=True), color=colours[law], lw=1.3,
                    label=f"{law} law")  # fmt: skip
    for i, (e, n) in enumerate(route[1:]):
        ax.add_patch(Circle((e, n), 3.0, color="tab:green", alpha=0.4))
        ax.annotate(f"WP{i + 1}", (e, n), textcoords="offset points", xytext=(5, 5))
    ax.plot(0, 0, "o", color="k", label="start")
    wind = (f", {WIND_FRACTION:.0%} crosswind from {WIND_FROM_DEG:g}°" if spec.wind
            else ", calm")  # fmt: skip
    ax.set_title(f"{spec.mission} ({MISSIONS[spec.mission].what}), {spec.profile}{wind}")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """Run the matrix, write docs/quality.json, the tables in docs/quality.md and two plots."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks.quality", description=__doc__)
    ap.add_argument("--quick", action="store_true", help="one seed, a smaller design")
    ap.add_argument("--workers", type=int, default=WORKERS)
    ap.add_argument("--json", metavar="OUT", help="default: docs/quality.json (--quick: see --out)")
    ap.add_argument("--report", metavar="MD", help="default: docs/quality.md (--quick: --out)")
    ap.add_argument("--img", metavar="DIR", help="default: docs/img (--quick: --out/img)")
    ap.add_argument(
        "--out", metavar="DIR", default=str(Path(tempfile.gettempdir()) / "gpsnav-quality-quick"),
        help="where a --quick run writes (default %(default)s): never over the committed docs",
    )  # fmt: skip
    ap.add_argument("--from-json", metavar="JSON", help="no flying: redo the report from it")
    ap.add_argument(
        "--seeds", metavar="N[,N]", type=lambda v: tuple(int(x) for x in v.split(",")),
        help="fly these seeds (default 1,2,3); goals take the worst run, opt the seeds' mean",
    )  # fmt: skip
    ap.add_argument(
        "--only", metavar="KEY=V[,V]", action="append", default=[],
        help="fly only the runs whose RunSpec field KEY is one of the values (repeatable, "
        "e.g. --only law=track --only mission=square,inside); writes like --quick (--out)",
    )  # fmt: skip
    args = ap.parse_args(argv)
    partial = args.quick or bool(args.only)
    where = Path(args.out) if partial else DOCS
    if partial:
        where.mkdir(parents=True, exist_ok=True)
        report = where / "quality.md"
        if not report.exists() and (DOCS / "quality.md").exists():  # the prose, to fill in
            report.write_text((DOCS / "quality.md").read_text(encoding="utf-8"), "utf-8")
    args.json = args.json or str(where / "quality.json")
    args.report = args.report or str(where / "quality.md")
    args.img = args.img or str(where / "img")
    blocks = only(design(args.quick, args.seeds), args.only)
    specs = list(dict.fromkeys(s for b in blocks.values() for s in b))  # unique, in order
    if args.from_json:  # rebuild the report from a previous run's numbers
        old = json.loads(Path(args.from_json).read_text(encoding="utf-8"))
        runs, plots, wall_s = old["runs"], old["plots"], old["meta"]["wall_s"]
        agg = aggregate(runs)
        defaults = choose_defaults(agg)
    else:
        runs, plots, wall_s, agg, defaults = fly_matrix(
            specs, args.workers, Path(args.img), plot=not args.only
        )
    meta: dict[str, Any] = {
        "date": time.strftime("%Y-%m-%d"),
        "quick": args.quick,
        "only": args.only,
        "runs": len(runs),
        "errors": sum("error" in r for r in runs),
        "seeds": sorted({r["spec"]["seed"] for r in runs}),
        "workers": args.workers,
        "wall_s": round(wall_s, 1),
        "cpus": os.cpu_count(),
        "radius_m": {p: round(turn_radius_m(p), 2) for p in ALL_PROFILES},
        "missions": {k: asdict(v) for k, v in MISSIONS.items()},
        "wind": {"fraction_of_cruise": WIND_FRACTION, "from_deg": WIND_FROM_DEG},
    }
    values = goal_values(runs, blocks)
    meta["goals"] = values
    result = {
        "meta": {**meta, "goals": {f"{k[0]} {k[1]}": v for k, v in values.items()}},
        "blocks": {k: [s.label for s in v] for k, v in blocks.items()},
        "aggregate": [
            {
                "config": dict(zip(CONFIG_KEYS, cfg, strict=True)),
                **a,
            }
            for cfg, a in agg.items()
        ],  # fmt: skip
        "defaults": defaults,
        "plots": plots,
        "runs": runs,
    }
    Path(args.json).write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    write_report(report_tables(blocks, agg, meta, defaults), Path(args.report))
    print(json.dumps({"runs": len(runs), "errors": meta["errors"], "wall_s": meta["wall_s"],
                      "defaults": defaults["best"], "plots": plots}))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
