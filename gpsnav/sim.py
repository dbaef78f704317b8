"""``gpsnav sim``: fly a mission against the bundled fake vehicle, in its own process.

The vehicle is ``python -m fake_vehicle`` in its own process (started ahead, before the
service is imported: gpsnav.sim_vehicle) and talks to the navigator over real UDP on
127.0.0.1, exactly as ``gpsnav run`` talks to an autopilot; the service runs on the
vehicle's clock, lock-step by default, so a run is deterministic and as fast as the link
allows. Without ``--mission`` the bundled mission is uploaded to the vehicle first (as a
ground station would) and flown from there, as ``gpsnav run`` without ``--mission`` flies
the autopilot's; ``--mission FILE`` is flown as ``gpsnav run --mission FILE`` flies it.
"""

from __future__ import annotations

import argparse
import asyncio
import importlib
import importlib.resources
import logging
import sys
import time
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

from gpsnav.config import Config
from gpsnav.guidance.mission import Mission, Waypoint
from gpsnav.link.mission_protocol import upload_mission
from gpsnav.link.missions import load_mission, mission_items
from gpsnav.link.output import DutySerialOutput
from gpsnav.service.clock import Clock, VehicleClock
from gpsnav.service.runner import Service
from gpsnav.sim_vehicle import VEHICLE_READY_TIMEOUT_S, SimVehicle

log = logging.getLogger("gpsnav.sim")

LOCKSTEP_IDLE_SPEEDUP = 50.0
"""Simulated seconds per wall second the lock-step vehicle runs at while nothing is answered."""
LOCKSTEP_TIMEOUT_S = 10.0
"""Wall seconds the lock-step vehicle waits for an answer. The navigator answers every fix
once it runs, but not while it configures itself at start: the vehicle must wait for it then,
on a loaded machine too, for a run to be repeatable. (A vehicle left disarmed or in a mode RC
does not steer gets no answer: it advances one fix per timeout.)"""
SIM_TRACK_STREAM = "GLOBAL_POSITION_INT"
SIM_STREAM_RATES_HZ = {
    SIM_TRACK_STREAM: 5.0,
    "SERVO_OUTPUT_RAW": 2.0,
    "ATTITUDE": 1.0,
    "VFR_HUD": 1.0,
    "SYS_STATUS": 1.0,
    "SYSTEM_TIME": 1.0,
    "RC_CHANNELS": 1.0,
}
"""Streams (Hz of simulated time) of the fake vehicle in gpsnav sim: the navigator asks for
what it reads itself (GPS_RAW_INT; RC_CHANNELS for a takeover switch, VFR_HUD and SYS_STATUS
for a plane's airspeed, at its own rates) and takes the summary's track from the true position
(SIM_TRACK_STREAM) at the GPS rate; the others are for a watching ground station."""
LOCKSTEP_WATCH_RATE_HZ = 0.2
"""In lock-step, every stream but SIM_TRACK_STREAM at this rate (Hz of simulated time): at the
run's 300-600× that is still 60-120 a wall second for a watching ground station. Each message
is packed by one process and decoded by the other within a fix's round trip (at the rates
above 1.4 a fix, a quarter of the messages); what the navigator reads is unchanged, and so is
its telemetry, byte for byte."""
SIM_PHYSICS_DT_S = 0.1
"""The fake vehicle's endpoint step in gpsnav sim (s). Its model integrates exactly in
sub-steps of ≤ 0.02 s whatever the step, so the step only sets when an override takes effect
and when streams go out; in lock-step an answer takes effect at its fix's tick either way.
The bundled mission's summary is the same to the digit at 0.02 and 0.1 s (rover and plane),
and the larger step costs less CPU per simulated second."""
PROGRESS_EVERY_S = 30.0
"""Simulated seconds between progress lines."""


def bundled_mission_path() -> Path:
    """The example mission shipped in the package (a loop around Khartoum)."""
    return Path(str(importlib.resources.files("gpsnav") / "data" / "khartoum.waypoints"))


def parse_home(text: str) -> tuple[float, float, float, float]:
    """``LAT,LON[,ALT[,HDG]]`` (deg, deg, m, deg) → a tuple; ValueError names the problem."""
    parts = [p.strip() for p in text.split(",")]
    if not 2 <= len(parts) <= 4:
        raise ValueError(f"--home {text!r}: expected LAT,LON[,ALT[,HDG]]")
    try:
        values = [float(p) for p in parts] + [0.0] * (4 - len(parts))
    except ValueError:
        raise ValueError(f"--home {text!r}: not numbers") from None
    lat, lon, alt, hdg = values
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise ValueError(f"--home {text!r}: latitude or longitude out of range")
    return lat, lon, alt, hdg


def _need(module: str, what: str) -> None:
    """ValueError naming the extra to install when ``module`` is missing."""
    try:
        importlib.import_module(module)
    except ImportError:
        raise ValueError(f"{what} needs {module}: pip install 'gpsnav[sim]'") from None


class SimPacing:
    """The service's pacing against a simulated vehicle (gpsnav.service.pacing.Pacing).

    Time is the vehicle's (a VehicleClock); the ticker runs the timers only while the
    vehicle is silent, and the timers run through every jump of the vehicle's clock as they
    would have in real time. In lock-step the vehicle waits for each fix's answer: the
    navigator does not refresh between fixes (a refresh would be taken as the answer), and
    the clock stands still while a fix is owed.
    """

    def __init__(self, clock: VehicleClock, lockstep: bool = True) -> None:
        self.clock: Clock = clock
        self.vehicle_clock = clock
        self.unsolicited_to_all = lockstep
        self.refresh_between_fixes = not lockstep
        self.facts_before_steering = lockstep

    def timers_due(self) -> bool:
        """Only while the vehicle is silent: otherwise its messages run the timers."""
        return self.vehicle_clock.extrapolating()

    def skipped_ticks(self, before_s: float, now_s: float, period_s: float) -> Iterator[float]:
        """Every ``period_s`` after ``before_s`` and before ``now_s`` (s): the vehicle's clock
        jumped over a silence (lock-step: it ran on while the service waited)."""
        t_s = before_s + period_s
        while t_s < now_s:
            yield t_s
            t_s += period_s

    def fix_owed(self, owed: bool) -> None:
        """A lock-step vehicle stands still while its fix is unanswered: so does its clock."""
        self.vehicle_clock.owe_answer(owed)


class _Progress:
    """A progress line every PROGRESS_EVERY_S simulated seconds and at each waypoint."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self._next_s = 0.0
        self._reached = 0

    def __call__(self, service: Service, now_s: float) -> None:
        law = service.nav.law
        if self.quiet or (now_s < self._next_s and len(law.reached) == self._reached):
            return
        self._next_s = now_s + PROGRESS_EVERY_S
        self._reached = len(law.reached)
        step = service.nav.last_step
        dist = f"{step.dist_m:6.1f} m" if step is not None and step.dist_m is not None else "   -"
        k = min(law.index, len(law.waypoints) - 1)
        print(
            f"  t={now_s:7.1f} s  waypoint {service.mission.label(k)} ({k + 1}/"
            f"{len(law.waypoints)})  {dist} to go  {service.nav.state}",
            file=sys.stderr,
        )


async def run_sim(args: argparse.Namespace, config: Config, vehicle: SimVehicle) -> dict[str, Any]:
    """Run the service against the fake vehicle (spawned ahead: gpsnav.sim_vehicle) and
    ask it to exit; the summary. The caller owns the vehicle and waits for its exit."""
    if args.plot:
        _need("matplotlib", "--plot")
    given = config.mission not in (None, "vehicle")
    mission_path = Path(config.mission) if given and config.mission else bundled_mission_path()
    mission = load_mission(mission_path, route=config.gpx_route, gpx_points=config.gpx_points)
    home = start_point(args.home, mission, mission_path, config)
    start = Waypoint(*home[:3])
    duty_serial = getattr(args, "output", "rc-override") == "duty-serial"
    clock = VehicleClock(idle_speedup=1.0 if args.realtime else LOCKSTEP_IDLE_SPEEDUP)
    limit = _TimeLimit(args.time_limit, _Progress(args.quiet))
    # the service binds a port the OS chooses; the vehicle is told it once it is bound
    # no --mission: the bundled mission is uploaded to the vehicle (as a ground station does)
    # and the service downloads and flies it, as gpsnav run without --mission does; a file is
    # flown as gpsnav run --mission FILE flies it (its own numbers and skipped items)
    upload = None if given else mission
    lockstep = not args.realtime
    service = Service(
        replace(
            config,
            connect="udpin:127.0.0.1:0",
            # the releases' gap in the vehicle's time: its clock runs on at the idle speed-up
            release_spacing_s=config.release_spacing_s
            / (LOCKSTEP_IDLE_SPEEDUP if lockstep else 1.0),
        ),
        mission if given else None,
        pacing=SimPacing(clock, lockstep=lockstep),
        start=start,
        progress=limit.at_fix,
        keep_track=bool(args.plot or args.gpx),
    )
    watch = asyncio.get_running_loop().create_task(limit.watch(clock, service))
    argv = vehicle_argv(args, config, home)

    async def start_vehicle() -> str | None:
        """Start the vehicle sending to the service's bound port; the NMEA pty, if any."""
        link = service.link
        bound = link.local_address if link is not None else None
        assert link is not None and bound is not None, "the link is bound before this hook"
        out = [*argv, "--out", f"udpout:127.0.0.1:{bound[1]}"]
        # listening before the vehicle runs: its first heartbeat tells where to upload
        heard = asyncio.ensure_future(link.wait_heartbeat(VEHICLE_READY_TIMEOUT_S))
        try:
            nmea_path, mcu_path = await vehicle.start(out, args.gps == "nmea", duty_serial)
        except BaseException:
            # the link may close under it first: retrieved here, the vehicle's failure is news
            heard.cancel()
            heard.add_done_callback(lambda f: f.cancelled() or f.exception())
            raise
        if mcu_path is not None:  # the duty frames to the vehicle's servo controller
            serial = DutySerialOutput(f"duty-serial:{mcu_path}")
            await serial.start()
            vehicle.add_output(serial)
            service.use_output(serial)
        if lockstep and not args.two_cores:
            vehicle.share_core()  # until terminate
        hb = await heard
        if upload is not None:  # as a ground station does: home first, as ArduPilot keeps it
            items = mission_items(upload, home_first=True)
            await upload_mission(link, (hb.system, hb.component), items)
        return nmea_path

    wall0 = time.perf_counter()
    try:
        summary = await service.run(start_vehicle)
        wall_end = time.perf_counter()
    finally:
        watch.cancel()
        vehicle.terminate()  # it exits while the summary is written (the caller waits)
    sim_s = limit.stopped_at_s if limit.stopped_at_s is not None else clock.now()
    summary.update({
        "mission": str(mission_path.name),
        "sim_time_s": round(sim_s, 3),
        "wall_time_s": round(wall_end - wall0, 3),
        "speedup": _speedup(service, sim_s, wall_end),
        "profile": args.profile,
        "seed": args.seed,
        "gps": args.gps,
        "output": "duty-serial" if duty_serial else "rc-override",
    })  # fmt: skip
    _print_summary(summary)
    _write_files(args, service, mission, start)
    return summary


def start_point(
    home: str | None, mission: Mission, mission_path: Path, config: Config
) -> tuple[float, float, float, float]:
    """Where the vehicle starts (deg, deg, m, heading deg): ``--home``, else the mission's
    home. ValueError when there is none, or when the first waypoint is implausibly far."""
    if home:
        lat, lon, alt, hdg = parse_home(home)
    elif mission.home is not None:
        lat, lon, alt, hdg = mission.home.lat_deg, mission.home.lon_deg, mission.home.alt_m, 0.0
    else:
        raise ValueError(f"{mission_path}: the mission has no home: give --home LAT,LON")
    far = None if config.allow_far_start else mission.far_start(lat, lon, config.far_start_m)
    if far is not None:
        raise ValueError(f"{mission_path.name}: {far}")
    return lat, lon, alt, hdg


def vehicle_argv(
    args: argparse.Namespace, config: Config, home: tuple[float, float, float, float]
) -> list[str]:
    """The fake vehicle's options (without its ``--out``, which needs the bound port)."""
    lat, lon, alt, hdg = home
    cmd = [f"--home={lat},{lon},{alt},{hdg}",  # "=": a negative latitude is not an option
           "--profile", args.profile,
           "--seed", str(args.seed)]  # fmt: skip
    if not args.realtime:
        cmd += ["--lockstep", "--speedup", str(LOCKSTEP_IDLE_SPEEDUP),
                "--lockstep-timeout", str(LOCKSTEP_TIMEOUT_S),
                "--lockstep-start-wait", str(LOCKSTEP_TIMEOUT_S)]  # fmt: skip
    cmd += ["--physics-dt", str(SIM_PHYSICS_DT_S)]
    for name, rate_hz in SIM_STREAM_RATES_HZ.items():
        if not args.realtime and name != SIM_TRACK_STREAM:
            rate_hz = LOCKSTEP_WATCH_RATE_HZ
        cmd += ["--rate", f"{name}={rate_hz:g}"]
    if args.wind:
        cmd += ["--wind", args.wind]
    if args.pilot_throttle is not None:
        cmd += ["--pilot-throttle", str(args.pilot_throttle)]
    if args.gps == "nmea":
        cmd += ["--nmea-out", "pty"]
    if getattr(args, "output", "rc-override") == "duty-serial":
        cmd += ["--servo-mcu"]
    cmd += args.vehicle_arg
    if config.signing_key:
        from gpsnav.link.mavlink import signing_key_from_arg

        cmd += ["--signing-key", signing_key_from_arg(config.signing_key).hex()]
    return cmd


class _TimeLimit:
    """Stops the service at ``limit_s`` simulated seconds; runs the progress at each fix."""

    def __init__(self, limit_s: float, progress: _Progress) -> None:
        self.limit_s = limit_s
        self.progress = progress
        self.stopped_at_s: float | None = None

    def at_fix(self, service: Service, now_s: float) -> None:
        """At each fix: the limit in simulated time, at the fix that reaches it (a
        wall-clock poll of the clock overshoots by the lock-step speedup)."""
        self.progress(service, now_s)
        self._check(service, now_s)

    async def watch(self, clock: VehicleClock, service: Service) -> None:
        """The limit while no fixes come (at_fix stops at the limit exactly otherwise)."""
        while clock.now() < self.limit_s:
            await asyncio.sleep(0.05)
        self._check(service, clock.now())

    def _check(self, service: Service, now_s: float) -> None:
        if now_s >= self.limit_s and self.stopped_at_s is None:
            self.stopped_at_s = now_s
            service.stop(f"time limit of {self.limit_s:g} simulated seconds")


def _write_files(
    args: argparse.Namespace, service: Service, mission: Mission, start: Waypoint
) -> None:
    """``--plot`` and ``--gpx``."""
    if args.plot:
        from gpsnav.plot import plot_run

        law = service.nav.law
        plot_run(
            args.plot, mission, start, service.record, service.config.guidance.reach_radius_m,
            planned=law.plans,
        )  # fmt: skip
    if args.gpx:
        _write_gpx(args.gpx, service.record.track, mission)


def _speedup(service: Service, sim_end_s: float, wall_end_s: float) -> float | None:
    """Simulated seconds per wall second from the first fix to the end: how fast the
    simulation runs, without the start-up (processes, imports, configuration) that
    ``wall_time_s`` includes."""
    if service.started_at is None:
        return None
    sim0_s, wall0_s = service.started_at
    wall_s = wall_end_s - wall0_s
    return round((sim_end_s - sim0_s) / wall_s, 1) if wall_s > 0 else None


def _print_summary(s: dict[str, Any]) -> None:
    reached = ", ".join(f"#{r['seq']}:{r['how']}@{r['time_s']:.0f}s" for r in s["reached"])
    given_up = "".join(
        f"\n  waypoint #{g['seq']} given up at {g['time_s']:.0f} s: circled without getting "
        f"closer ({g['dist_m']} m to go)"
        for g in s["given_up"]
    )
    skipped = "".join(
        f"\n  skipped: {k['command']}{'' if k['seq'] is None else ' #' + str(k['seq'])}: "
        f"{k['reason']}"
        for k in s["skipped"]
    )
    lat = s["latency_ms"]
    print(
        f"gpsnav sim: {s['mission']}: {len(s['reached'])}/{s['waypoints']} waypoints "
        f"({reached}) in {s['sim_time_s']:.1f} s simulated, {s['wall_time_s']:.2f} s wall "
        f"({s['speedup']}x)\n"
        f"  path {s['path_length_m']:.0f} m vs {s['ideal_length_m']:.0f} m ideal "
        f"(ratio {s['path_ratio']}), cross-track rms {s['xtrack_rms_m']} m max "
        f"{s['xtrack_max_m']} m, {s['steering_reversals']} rudder reversals\n"
        f"  {s['fixes']} fixes, {s['overrides_sent']} overrides, latency p50 {lat['p50']} ms "
        f"p99 {lat['p99']} ms; stopped: {s['stopped_because']}{given_up}{skipped}",
        file=sys.stderr,
    )


def _write_gpx(path: str, track: list[tuple[float, float, float]], mission: Mission) -> None:
    import gpxpy.gpx

    gpx = gpxpy.gpx.GPX()
    trk = gpxpy.gpx.GPXTrack(name="gpsnav sim")
    seg = gpxpy.gpx.GPXTrackSegment()
    seg.points.extend(gpxpy.gpx.GPXTrackPoint(lat, lon) for _, lat, lon in track)
    trk.segments.append(seg)
    gpx.tracks.append(trk)
    for i, wp in enumerate(mission.waypoints):
        gpx.waypoints.append(
            gpxpy.gpx.GPXWaypoint(wp.lat_deg, wp.lon_deg, name=f"WP{mission.seq(i)}")
        )
    Path(path).write_text(gpx.to_xml(), encoding="utf-8")
