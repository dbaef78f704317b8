"""gpsnav command line: ``gpsnav run`` against an autopilot, ``gpsnav sim`` against the fake one.

Only parses arguments and config, builds the pieces and starts them. Flags override the
``--config`` TOML file, which overrides the defaults in gpsnav.config.Config.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import logging
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

from gpsnav import __version__
from gpsnav.config import Config, ConfigError, load_config
from gpsnav.guidance.geodesy import BEARING_METHODS

log = logging.getLogger("gpsnav")

# flag → (Config field, nested table or None); a flag left out keeps the file / default value
_CONFIG_FLAGS: dict[str, tuple[str, str | None]] = {
    "connect": ("connect", None),
    "baud": ("baud", None),
    "nmea": ("nmea", None),
    "nmea_baud": ("nmea_baud", None),
    "sysid": ("source_system", None),
    "compid": ("source_component", None),
    "signing_key": ("signing_key", None),
    "channel": ("channel", None),
    "throttle_channel": ("throttle_channel", None),
    "throttle_pwm": ("throttle_pwm_us", None),
    "turn_throttle_pwm": ("turn_throttle_pwm_us", None),
    "turn_error": ("turn_error_deg", None),
    "mode": ("set_mode", None),
    "rate": ("rate_hz", None),
    "gps_timeout": ("gps_timeout_s", None),
    "link_timeout": ("link_timeout_s", None),
    "heartbeat_timeout": ("heartbeat_timeout_s", None),
    "switch_channel": ("switch_channel", None),
    "telemetry": ("telemetry_csv", None),
    "tlog": ("tlog", None),
    "bearing": ("bearing", "guidance"),
    "gain": ("gain", "guidance"),
    "radius": ("reach_radius_m", "guidance"),
    "reach_area": ("reach_area", "guidance"),
    "dead_band": ("dead_band_deg", "guidance"),
    "limit": ("limit", "guidance"),
    "min_speed": ("min_speed_mps", "guidance"),
}


def _navigator_flags(p: argparse.ArgumentParser) -> None:
    """Flags shared by ``run`` and ``sim`` (every one maps to a Config field)."""
    p.add_argument("--config", metavar="FILE", help="TOML file with any Config field")
    g = p.add_argument_group("guidance (the paper's law)")
    g.add_argument("--bearing", choices=BEARING_METHODS, help="target-heading method")
    g.add_argument("--gain", type=float, metavar="K", help="byte steps per degree (eq. 5)")
    g.add_argument("--radius", type=float, metavar="M", help="reach radius R in metres")
    g.add_argument("--reach-area", choices=("circle", "box"), help="circle, or the paper's box")
    g.add_argument("--dead-band", type=float, metavar="DEG", help="neutral below this error")
    g.add_argument("--limit", type=int, metavar="N", help="deflection limit, byte steps")
    g.add_argument("--min-speed", type=float, metavar="MPS", help="hold neutral below this")
    o = p.add_argument_group("output")
    o.add_argument(
        "--channel", type=int, metavar="N", help="steering/rudder RC channel (default: RCMAP)"
    )
    o.add_argument(
        "--throttle-channel", type=int, metavar="N", help="throttle RC channel (RCMAP_THROTTLE)"
    )
    o.add_argument("--throttle-pwm", type=int, metavar="US", help="cruise throttle (µs)")
    o.add_argument(
        "--turn-throttle-pwm", type=int, metavar="US", help="throttle (µs) in sharp turns"
    )
    o.add_argument(
        "--turn-error", type=float, metavar="DEG", help="sharp turn: |heading error| ≥ this"
    )
    o.add_argument("--mode", metavar="NAME", help="set this ArduPilot mode at start (MANUAL)")
    o.add_argument("--arm", action="store_true", help="arm the vehicle at start")
    o.add_argument("--rate", type=float, metavar="HZ", help="override refresh rate")
    o.add_argument("--sysid", type=int, help="our MAVLink system id (default 255)")
    o.add_argument("--compid", type=int, help="our MAVLink component id (default 190)")
    s = p.add_argument_group("safety")
    s.add_argument("--gps-timeout", type=float, metavar="S", help="fix lost after this")
    s.add_argument("--link-timeout", type=float, metavar="S", help="link lost after this")
    s.add_argument("--heartbeat-timeout", type=float, metavar="S", help="wait at start")
    s.add_argument("--switch-channel", type=int, metavar="N", help="pilot takeover switch")
    s.add_argument("--no-resume", action="store_true", help="stop for good at a takeover")
    s.add_argument("--signing-key", metavar="HEX|@FILE|PASSPHRASE", help="MAVLink 2 signing")
    s.add_argument("--require-signed", action="store_true", help="ignore unsigned input")
    r = p.add_argument_group("records")
    r.add_argument("--telemetry", metavar="CSV", help="one row per fix")
    r.add_argument("--tlog", metavar="FILE", help="MAVLink traffic, both directions")
    r.add_argument("--json", metavar="OUT", help="write the summary as JSON")
    p.add_argument("-v", "--verbose", action="count", default=0, help="more log output")
    p.add_argument("-q", "--quiet", action="store_true", help="warnings only")


def build_parser() -> argparse.ArgumentParser:
    """The ``gpsnav`` argument parser."""
    parser = argparse.ArgumentParser(
        prog="gpsnav",
        description="GPS navigator: steers a MAVLink vehicle to waypoints with "
        "RC_CHANNELS_OVERRIDE, by the SUST JECS 2015 guidance law.",
    )
    parser.add_argument("--version", action="version", version=f"gpsnav {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="navigate a real autopilot (or SITL)")
    run.add_argument(
        "--connect",
        metavar="URL",
        help="udpin:0.0.0.0:14550, udpout:H:P, tcp:H:P, tcpin:H:P, /dev/ttyUSB0",
    )
    run.add_argument("--baud", type=int, help="serial baud rate of --connect")
    run.add_argument(
        "--mission", required=True, metavar="FILE", help=".waypoints, .plan, .gpx or lat,lon .csv"
    )
    run.add_argument(
        "--nmea", metavar="SRC", help="GPS from NMEA: /dev/ttyACM0, udpin:, tcp:, FILE"
    )
    run.add_argument("--nmea-baud", type=int, help="serial baud rate of --nmea")
    _navigator_flags(run)

    sim = sub.add_parser("sim", help="dry-run a mission against the bundled fake vehicle")
    sim.add_argument("--mission", metavar="FILE", help="default: the bundled Khartoum loop")
    sim.add_argument("--home", metavar="LAT,LON[,ALT,HDG]", help="default: the mission's home")
    sim.add_argument("--profile", choices=("rover", "plane", "boat"), default="rover")
    sim.add_argument("--wind", metavar="SPEED_MPS@FROM_DEG", help="e.g. 3@270")
    sim.add_argument(
        "--gps",
        choices=("mavlink", "nmea"),
        default="mavlink",
        help="GPS_RAW_INT, or NMEA through the vehicle's pseudo-terminal",
    )
    sim.add_argument("--seed", type=int, default=1, help="the vehicle's random seed")
    sim.add_argument(
        "--pilot-throttle",
        type=int,
        metavar="US",
        help="the pilot's throttle stick (µs); default: cruise; 1500 = a parked rover",
    )
    sim.add_argument("--realtime", action="store_true", help="real time instead of lock-step")
    sim.add_argument(
        "--time-limit",
        type=float,
        default=1800.0,
        metavar="S",
        help="give up after this many simulated seconds",
    )
    sim.add_argument(
        "--vehicle-arg",
        action="append",
        default=[],
        metavar="ARG",
        help="pass an argument to fake-vehicle (repeat), e.g. --fault …",
    )
    sim.add_argument("--plot", metavar="OUT.png", help="track and rudder plot")
    sim.add_argument("--gpx", metavar="OUT.gpx", help="the flown track as GPX")
    _navigator_flags(sim)
    return parser


def config_from_args(args: argparse.Namespace) -> Config:
    """Defaults ← ``--config`` file ← flags."""
    config = load_config(args.config) if args.config else Config()
    top: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    for flag, (name, table) in _CONFIG_FLAGS.items():
        value = getattr(args, flag, None)
        if value is None:
            continue
        if table is None:
            top[name] = value
        else:
            nested.setdefault(table, {})[name] = value
    if getattr(args, "no_resume", False):
        top["resume"] = False
    if getattr(args, "require_signed", False):
        top["require_signed"] = True
    if getattr(args, "arm", False):
        top["arm"] = True
    try:
        for table, values in nested.items():
            top[table] = replace(getattr(config, table), **values)
        return replace(config, **top)
    except (TypeError, ValueError) as exc:
        raise ConfigError(str(exc)) from None


def _setup_logging(args: argparse.Namespace) -> None:
    level = logging.WARNING if args.quiet else logging.DEBUG if args.verbose > 1 else logging.INFO
    logging.basicConfig(
        level=level,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        datefmt="%H:%M:%S",
        stream=sys.stderr,
    )


def _write_json(path: str | None, summary: dict[str, Any]) -> None:
    if path:
        Path(path).write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``gpsnav`` script; returns the exit status."""
    args = build_parser().parse_args(argv)
    _setup_logging(args)
    from gpsnav.link.mavlink import LinkError
    from gpsnav.link.missions import MissionError

    try:
        config = config_from_args(args)
        if args.command == "run":
            return _run(args, config)
        from gpsnav.sim import run_sim

        summary = asyncio.run(run_sim(args, config))
        _write_json(args.json, summary)
        return 0 if summary.get("all_reached") else 1
    except (ConfigError, MissionError, LinkError, ValueError, OSError) as exc:
        print(f"gpsnav: error: {exc}", file=sys.stderr)
        return 2


def _run(args: argparse.Namespace, config: Config) -> int:
    from gpsnav.link.missions import load_mission
    from gpsnav.service.runner import Service

    mission = load_mission(args.mission)
    summary = asyncio.run(Service(config, mission).run())
    _write_json(args.json, summary)
    log.info("summary: %s", json.dumps({k: v for k, v in summary.items() if k != "events"}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
