"""gpsnav against ArduPilot's own AUTO mode, on the same missions in the same SITL.

For each vehicle (Rover, boat, Plane) two fresh SITL runs: gpsnav flies the mission the SITL
tests fly (the README's Rover example; the plane loop in CRUISE after TAKEOFF), then the same
mission is uploaded (MISSION_ITEM_INT) and flown in AUTO. An independent observer records
the track (GLOBAL_POSITION_INT); both are scored alike (tests/sitl.py ``mission_numbers``):
waypoints reached, each waypoint's closest approach and the worst, path ÷ legs (from home
through every waypoint) and the vehicle time. Prints one JSON object per run and a table.

    GPSNAV_SITL_DIR=…/sitl python -m benchmarks.sitl_auto      # about 3 minutes

``--plane-square``: issue 12's plane goal, the 1 km square (tests/data/sitl/plane_square.
waypoints) flown by gpsnav's track law and the paper's law in FBWB at cruise throttle and by
ArduPlane's AUTO, each corner's pass scored in mission order (about 2 minutes a repeat).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import statistics
import sys
import tempfile
import time
from itertools import pairwise
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))

from sitl import (  # noqa: E402
    MISSION,
    PILOT_US,
    PLANE_SQUARE_SPEEDUP,
    PLANE_SQUARE_THROTTLE_US,
    README_ROVER,
    SQUARE_END_M,
    Observer,
    Sitl,
    driven_window,
    last_position_s,
    mission_numbers,
    path_over_optimum,
    settle_cruise,
    skip_reason,
    square_span,
    take_off_plane,
    track,
)

from gpsnav.guidance.geodesy import distance_m  # noqa: E402
from gpsnav.link.mavlink import mavlink2 as mav2  # noqa: E402
from gpsnav.link.missions import load_mission  # noqa: E402

PLANE_MISSION = REPO / "tests" / "data" / "sitl" / "plane_loop.waypoints"
PLANE_ALT_M = 50.0
WATCH = {"RC_CHANNELS": 10.0, "GLOBAL_POSITION_INT": 10.0, "VFR_HUD": 2.0, "ATTITUDE": 10.0}
RUN_TIMEOUT_S = 300.0
SQUARE_MISSION = REPO / "tests" / "data" / "sitl" / "plane_square.waypoints"
"""Issue 12's plane goal: a 1 km square (every corner a 90° right turn), flown in FBWB."""


def waypoints(path: Path) -> tuple[list[tuple[float, float]], tuple[float, float]]:
    """The mission's waypoints and home (deg)."""
    m = load_mission(str(path))
    assert m.home is not None
    return [(w.lat_deg, w.lon_deg) for w in m.waypoints], (m.home.lat_deg, m.home.lon_deg)


def upload(obs: Observer, points: list[tuple[float, float]], alt_m: float) -> None:
    """Upload a home item and NAV_WAYPOINTs (MISSION_COUNT, answer MISSION_REQUEST[_INT])."""
    items = [points[0], *points]  # item 0 is home (ArduPilot overwrites it)
    since = obs.mark()
    obs.conn.mav.mission_count_send(*obs.target, len(items), 0)
    for seq in range(len(items)):
        obs.wait(("MISSION_REQUEST_INT", "MISSION_REQUEST"), lambda m, s=seq: m.seq == s, 10, since)
        lat, lon = items[seq]
        obs.conn.mav.mission_item_int_send(
            *obs.target, seq, mav2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            mav2.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0,
            int(lat * 1e7), int(lon * 1e7), alt_m,
        )  # fmt: skip
    ack = obs.wait("MISSION_ACK", None, 10, since)
    assert ack.type == mav2.MAV_MISSION_ACCEPTED, ack


def take_off(obs: Observer, mode: str) -> None:
    """FBWA, arm, TAKEOFF to TKOFF_ALT, then ``mode``."""
    obs.set_mode("FBWA")
    obs.arm()
    obs.set_mode("TAKEOFF")
    obs.wait("VFR_HUD", lambda m: m.alt >= 381 + 40, 60)
    obs.set_mode(mode)


def fly_auto(obs: Observer, points: list[tuple[float, float]]) -> tuple[float, float, int]:
    """AUTO through the uploaded mission: (start s, end s) of vehicle time, items reached."""
    since = obs.mark()
    for _ in range(30):  # refused until the EKF uses the GPS (a few s after arming)
        try:
            obs.set_mode("AUTO")
            break
        except AssertionError:
            obs.wait("HEARTBEAT", None, 5)
    start = obs.wait("GLOBAL_POSITION_INT", None, 10, since).time_boot_ms * 1e-3
    last = len(points)
    obs.wait("MISSION_ITEM_REACHED", lambda m: m.seq == last, RUN_TIMEOUT_S, since)
    end = obs.wait("GLOBAL_POSITION_INT", None, 10).time_boot_ms * 1e-3
    reached = {m.seq for _, m in obs.history("MISSION_ITEM_REACHED", since)}
    return start, end, len(reached & set(range(1, last + 1)))


def run(vehicle: str, how: str, workdir: Path) -> dict[str, Any]:
    """One run: ``vehicle`` rover|motorboat|plane, ``how`` gpsnav|auto."""
    binary = "arduplane" if vehicle == "plane" else "ardurover"
    path = PLANE_MISSION if vehicle == "plane" else MISSION
    points, home = waypoints(path)
    with Sitl(binary, vehicle, workdir) as sitl:
        if vehicle == "plane":
            obs = sitl.observer(serial=0)
            obs.streams(WATCH)
            take_off(obs, "CRUISE" if how == "gpsnav" else "FBWA")
        if how == "gpsnav":
            args = ["--mission", str(path)] if vehicle == "plane" else list(README_ROVER)
            nav = sitl.gpsnav(*args, serial=1 if vehicle == "plane" else 0)
            if vehicle != "plane":
                obs = sitl.observer()
                obs.streams(WATCH)
            summary = nav.wait(RUN_TIMEOUT_S)
            pilot = {1: 1500} if vehicle == "plane" else PILOT_US
            window = driven_window(obs, pilot)
            reached = len(summary["reached"])
        else:
            if vehicle != "plane":
                obs = sitl.observer(serial=0)
                obs.streams(WATCH)
                obs.set_mode("MANUAL")
                obs.arm()
            upload(obs, points, PLANE_ALT_M if vehicle == "plane" else 0.0)
            *window_, reached = fly_auto(obs, points)
            window = (window_[0], window_[1])
        numbers = mission_numbers(track(obs, window), points, home)
    return {"vehicle": vehicle, "how": how, "reached": f"{reached}/{len(points)}", **numbers}


# --- Rover: gpsnav's two laws against AUTO (eng-rover's part) ---------------------------------

ROVER_SQUARE = REPO / "tests" / "data" / "sitl" / "rover_square.waypoints"
ROVER_MISSIONS = {"readme": MISSION, "square": ROVER_SQUARE}
"""The Rover missions: the one the SITL tests fly (legs 207–350 m) and a 120 m square."""
ROVER_WHO = {
    "paper": (),
    "track": ("--law", "track"),
    "track-cut": ("--law", "track", "--cut-corners"),
    "auto": None,
    "track-r8": ("--law", "track", "--turn-radius", "8"),
    "track-r9": ("--law", "track", "--turn-radius", "9"),
    "track-cut-r8": ("--law", "track", "--cut-corners", "--turn-radius", "8"),
}
"""Who drives: gpsnav with its flags after the README example's, or ArduPilot's AUTO; -r8,
-r9: the prior turn radius given as about SITL's (8.1 m measured at the limit) instead of
the fake rover's 27 m (the estimate learns it only in turns). The default: the first four."""


def rover_gpsnav_args(mission: Path, who: str) -> list[str]:
    """The README's Rover example on ``mission`` with ``who``'s law flags."""
    flags = ROVER_WHO[who]
    assert flags is not None
    assert README_ROVER[0] == "--mission"
    return ["--mission", str(mission), *README_ROVER[2:], *flags]


def run_rover(
    mission: str, who: str, workdir: Path, model: str = "rover", speed: float | None = None
) -> dict[str, Any]:
    """One Rover run of ``mission`` (ROVER_MISSIONS) by ``who`` (ROVER_WHO) at SITL speedup
    ``speed`` (None: the harness's): the observer's numbers (mission_numbers), and gpsnav's
    own summary figures."""
    path = ROVER_MISSIONS[mission]
    points, home = waypoints(path)
    extra: dict[str, Any] = {}
    with Sitl("ardurover", model, workdir, speed=speed) as sitl:
        if who == "auto":
            obs = sitl.observer(serial=0)
            obs.streams(WATCH)
            obs.set_mode("MANUAL")
            obs.arm()
            upload(obs, points, 0.0)
            start_s, end_s, reached = fly_auto(obs, points)
            window = (start_s, end_s)
        else:
            args = rover_gpsnav_args(path, who)
            nav = sitl.gpsnav(*args, "--telemetry", str(workdir / "run.csv"))
            obs = sitl.observer()
            obs.streams(WATCH)
            summary = nav.wait(RUN_TIMEOUT_S)
            window = driven_window(obs, PILOT_US)
            reached = sum(1 for r in summary["reached"] if r["how"] != "passed")
            extra = {
                "lapsed": lapsed(obs, window),
                "how": [r["how"] for r in summary["reached"]],
                "prior_m": logged_prior_m(nav.log.text()),
                "turn_radius_m": summary.get("turn_radius_m"),
            }
        numbers = mission_numbers(track(obs, window), points, home)
    return {
        "model": model, "mission": mission, "who": who, "reached": f"{reached}/{len(points)}",
        **numbers, **extra,
    }  # fmt: skip


def logged_prior_m(log_text: str) -> float | None:
    """The track law's prior turn radius (m) taken from the vehicle's TURN_RADIUS, as gpsnav
    logged it; None when it took none."""
    marker = "the track law's prior is "
    for line in log_text.splitlines():
        if marker in line:
            return float(line.split(marker)[1].split(" m")[0])
    return None


def lapsed(obs: Observer, window: tuple[float, float]) -> int:
    """RC_CHANNELS (10 Hz) within ``window`` showing the pilot's centred throttle: gpsnav's
    override had lapsed (not refreshed for RC_OVERRIDE_TIME of vehicle time)."""
    return sum(
        1
        for _, m in obs.history("RC_CHANNELS")
        if window[0] <= m.time_boot_ms * 1e-3 <= window[1] and m.chan3_raw == PILOT_US[3]
    )


def rover_table(rows: list[dict[str, Any]]) -> str:
    """The Rover rows as a markdown table."""
    out = [
        "| mission | who | reached | worst miss (m) | path ÷ legs | vehicle time (s) |",
        "|---|---|---|---|---|---|",
    ]
    out += [
        f"| {r['mission']} | {r['who']} | {r['reached']} | {r['worst_miss_m']} |"
        f" {r['path_over_legs']} | {r['time_s']} |"
        for r in rows
    ]
    return "\n".join(out)


def rover_main(
    missions: list[str],
    who: list[str],
    keep: Path | None,
    speed: float | None = None,
    model: str = "rover",
) -> int:
    """Every Rover mission by every driver; JSON lines and a markdown table. ``keep``: copy
    each run's scratch directory (logs, telemetry CSV) there."""
    reason = skip_reason("ardurover")
    if reason:
        print(json.dumps({"skipped": reason}))
        return 0
    rows = []
    with tempfile.TemporaryDirectory(prefix="gpsnav-sitl-rover-") as tmp:
        for mission in missions:
            for i, w in enumerate(who):
                workdir = Path(tmp) / f"{mission}-{w}" / str(i)
                workdir.mkdir(parents=True)
                try:
                    row = run_rover(mission, w, workdir, model, speed)
                finally:
                    if keep is not None:
                        shutil.copytree(workdir, keep / f"{mission}-{w}-{i}", dirs_exist_ok=True)
                print(json.dumps(row), flush=True)
                rows.append(row)
    print(rover_table(rows))
    return 0


# --- Plane: the 1 km square in FBWB, gpsnav's two laws against AUTO (eng-plane's part) ------

PLANE_SQUARE_WHO = ("track", "paper", "auto")
"""gpsnav --law track, gpsnav --law paper (both FBWB at cruise throttle), ArduPlane's AUTO."""
AUTO_THROTTLE_US = 1500
"""The pilot's throttle stick while AUTO flies the square: half stick, where ArduPlane's
THROTTLE_NUDGE adds nothing to AIRSPEED_CRUISE (above half it raises AUTO's airspeed towards
AIRSPEED_MAX: at FBWB's cruise stick, 1600 µs, AUTO flew 23.3 m/s where FBWB flew 21.6)."""
LEVEL_ROLL_DEG = 2.0
"""Wings level (|roll| below this, deg): the straight legs, whose airspeed both flights share."""
CORNER_GOAL_M = 10.0
"""Issue 12: every corner of the square within this (m); gpsnav's reach radius there."""


def plane_square(
    how: str, workdir: Path, extra: list[str] | None = None, speedup: float | None = None
) -> dict[str, Any]:
    """The 1 km square on ArduPlane: ``how`` track|paper (gpsnav ``--law``, FBWB at cruise
    throttle) or auto (ArduPlane's AUTO); scored from the observer's track alike. SITL at
    ``speedup`` (default PLANE_SQUARE_SPEEDUP). The square's time and path are the same span
    for both (tests/sitl.py ``square_span``): from the pass of the first corner to the first
    position within SQUARE_END_M of the last, whatever each counts as its end."""
    points, home = waypoints(SQUARE_MISSION)
    with Sitl("arduplane", "plane", workdir, speed=speedup or PLANE_SQUARE_SPEEDUP) as sitl:
        obs = sitl.observer(serial=0)
        obs.streams(WATCH)
        # both start from a steady cruise in FBWB at AUTO's airspeed, AIRSPEED_CRUISE
        take_off_plane(obs, sitl, "FBWB", PLANE_SQUARE_THROTTLE_US)
        settle_cruise(obs)
        if how == "auto":
            sitl.pilot(3, AUTO_THROTTLE_US)  # no THROTTLE_NUDGE: AUTO at AIRSPEED_CRUISE
            upload(obs, points, PLANE_ALT_M)
            *window_, reached = fly_auto(obs, points)
            window = (window_[0], window_[1])
            out: dict[str, Any] = {}
        else:
            args = [
                "--mission",
                str(SQUARE_MISSION),
                "--law",
                how,
                "--radius",
                f"{CORNER_GOAL_M:g}",
            ]
            args += extra or []
            args += ["--telemetry", str(workdir / "telemetry.csv")]
            summary = sitl.gpsnav(*args, serial=1).wait(RUN_TIMEOUT_S)
            window = (driven_window(obs, {1: 1500})[0], last_position_s(obs, time.monotonic()))
            reached = len(summary["reached"])
            out = {"turn_radius_m": summary.get("turn_radius_m")}
            out["how_reached"] = [r.get("how") for r in summary["reached"]]
        flown = track(obs, window)
        numbers = mission_numbers(flown, points, home, ordered=True)
        # the square from its first corner's pass to SQUARE_END_M before its end, alike
        span_s, span_m = square_span(flown, points)
        square_m = sum(distance_m(*a, *b) for a, b in pairwise(points)) - SQUARE_END_M
        out["square_path_over_legs"] = round(span_m / square_m, 4)
        out["square_time_s"] = round(span_s, 2)
        out["square_m"] = round(span_m, 1)
        if out.get("turn_radius_m"):  # the optimum at the radius gpsnav flew
            out["path_over_optimum"] = round(
                path_over_optimum(flown, points, out["turn_radius_m"]), 4
            )
        _, lat0, lon0 = flown[0]
        out["start_m"] = round(distance_m(lat0, lon0, *home), 1)  # where the run began
        level = [a for _, roll, a in write_flight(obs, window, workdir / "observed.csv")]
        out["level_airspeed_mps"] = round(statistics.median(level), 2) if level else None
        hud = [m for _, m in obs.history("VFR_HUD")]
        out["airspeed_mps"] = round(sum(m.airspeed for m in hud[-20:]) / max(1, len(hud[-20:])), 1)
    return {
        "mission": "plane square 1 km",
        "how": how,
        "reached": f"{reached}/{len(points)}",
        **numbers,
        **out,
    }


def write_flight(
    obs: Observer, window: tuple[float, float], path: Path
) -> list[tuple[float, float, float]]:
    """The observer's flight in ``window`` (vehicle s) as CSV, one row per GLOBAL_POSITION_INT:
    vehicle s, lat, lon (deg), ground course (deg), roll (deg, the last ATTITUDE before it),
    airspeed (m/s, the last VFR_HUD): where the time goes, per second. Returns (vehicle s,
    roll deg, airspeed m/s) of the rows flown wings level (|roll| < LEVEL_ROLL_DEG)."""
    merged = sorted(
        (t, i, kind, m)
        for kind in ("GLOBAL_POSITION_INT", "ATTITUDE", "VFR_HUD")
        for i, (t, m) in enumerate(obs.history(kind))
    )  # in arrival order (VFR_HUD has no vehicle time)
    roll_deg = airspeed = float("nan")
    lines = ["time_s,lat_deg,lon_deg,course_deg,roll_deg,airspeed_mps"]
    level: list[tuple[float, float, float]] = []
    for _, _, kind, m in merged:
        if kind == "ATTITUDE":
            roll_deg = math.degrees(m.roll)
        elif kind == "VFR_HUD":
            airspeed = m.airspeed
        elif window[0] <= m.time_boot_ms * 1e-3 <= window[1]:
            course = math.degrees(math.atan2(m.vy, m.vx)) % 360.0
            lines.append(
                f"{m.time_boot_ms * 1e-3:.2f},{m.lat * 1e-7:.7f},{m.lon * 1e-7:.7f},"
                f"{course:.1f},{roll_deg:.1f},{airspeed:.2f}"
            )
            if abs(roll_deg) < LEVEL_ROLL_DEG:
                level.append((m.time_boot_ms * 1e-3, roll_deg, airspeed))
    path.write_text("\n".join(lines) + "\n")
    return level


def plane_square_table(rows: list[dict[str, Any]]) -> str:
    """The markdown table of the plane square runs (docs/quality.md's ArduPilot SITL part):
    the corners are every waypoint but the last (the first corner again, where it ends)."""
    out = [
        f"| who | corners within {CORNER_GOAL_M:g} m | worst corner miss (m) |"
        " corner misses (m) | end miss (m) | path ÷ legs | the square's path ÷ its legs |"
        " vehicle time (s) | the square's time (s) | path ÷ optimum | level airspeed (m/s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        corners = r["misses_m"][:-1]
        within = sum(m <= CORNER_GOAL_M for m in corners)
        out.append(
            f"| {r['how']} | {within}/{len(corners)} | {max(corners):g} |"
            f" {', '.join(f'{m:g}' for m in corners)} | {r['misses_m'][-1]:g} |"
            f" {r['path_over_legs']} | {r['square_path_over_legs']} | {r['time_s']} |"
            f" {r['square_time_s']} | {r.get('path_over_optimum', '')} |"
            f" {r['level_airspeed_mps']} |"
        )
    return "\n".join(out)


def plane_square_main(
    who: list[str],
    repeat: int,
    keep: Path | None = None,
    speedup: float | None = None,
    extra: list[str] | None = None,
) -> int:
    """``who`` on the square, ``repeat`` times each; JSON lines, then the table. ``keep``:
    each run's scratch directory (SITL and gpsnav logs, telemetry) is copied there."""
    reason = skip_reason("arduplane")
    if reason:
        print(json.dumps({"skipped": reason}))
        return 0
    rows = []
    with tempfile.TemporaryDirectory(prefix="gpsnav-sitl-square-") as tmp:
        for i in range(repeat):
            for how in who:
                workdir = Path(tmp) / f"{how}-{i}"
                workdir.mkdir()
                row = plane_square(how, workdir, extra, speedup)
                if keep is not None:
                    shutil.copytree(workdir, keep / workdir.name, dirs_exist_ok=True)
                print(json.dumps(row), flush=True)
                rows.append(row)
    print(plane_square_table(rows))
    return 0


def main(argv: list[str] | None = None) -> int:
    """``--rover``: the Rover laws table (rover_main); ``--plane-square``: the plane square
    table (plane_square_main); else every vehicle, gpsnav then AUTO."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rover", action="store_true", help="gpsnav's laws and AUTO on Rover only")
    ap.add_argument(
        "--plane-square", action="store_true",
        help="gpsnav's two laws and AUTO on ArduPlane's 1 km square (FBWB, cruise throttle)",
    )  # fmt: skip
    ap.add_argument("--mission", action="append", choices=sorted(ROVER_MISSIONS))
    ap.add_argument(
        "--who", action="append", choices=list(dict.fromkeys([*ROVER_WHO, *PLANE_SQUARE_WHO]))
    )
    ap.add_argument("--keep", type=Path, help="copy each run's scratch directory here")
    ap.add_argument("--speedup", type=float, help="SITL speedup (default: the harness's)")
    ap.add_argument("--model", default="rover", choices=("rover", "motorboat"), help="--rover's")
    ap.add_argument("--repeat", type=int, default=1, help="plane square runs of each (default 1)")
    ap.add_argument(
        "--gpsnav-arg", action="append", metavar="ARG",
        help="--plane-square: one more argument for gpsnav (e.g. --gpsnav-arg=--bank-limit-deg=55)",
    )  # fmt: skip
    args = ap.parse_args(argv)
    if args.rover:
        return rover_main(
            args.mission or list(ROVER_MISSIONS), args.who or list(ROVER_WHO)[:4], args.keep,
            args.speedup, args.model,
        )  # fmt: skip
    if args.plane_square:
        who = args.who or list(PLANE_SQUARE_WHO)
        return plane_square_main(who, args.repeat, args.keep, args.speedup, args.gpsnav_arg)
    return vehicles_main()


def vehicles_main() -> int:
    """Every vehicle, gpsnav then AUTO; JSON lines and a markdown table."""
    for binary in ("ardurover", "arduplane"):
        reason = skip_reason(binary)
        if reason:
            print(json.dumps({"skipped": reason}))
            return 0
    rows = []
    with tempfile.TemporaryDirectory(prefix="gpsnav-sitl-auto-") as tmp:
        for vehicle in ("rover", "motorboat", "plane"):
            for how in ("gpsnav", "auto"):
                workdir = Path(tmp) / f"{vehicle}-{how}"
                workdir.mkdir()
                row = run(vehicle, how, workdir)
                print(json.dumps(row), flush=True)
                rows.append(row)
    print("| vehicle | who | reached | worst miss (m) | path ÷ legs | vehicle time (s) |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['vehicle']} | {r['how']} | {r['reached']} | {r['worst_miss_m']} |"
            f" {r['path_over_legs']} | {r['time_s']} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
