"""gpsnav command line: ``gpsnav run`` against an autopilot, ``gpsnav sim`` against the fake one.

Only parses arguments and config, builds the pieces and starts them. Flags override the
``--config`` TOML file, which overrides the defaults in gpsnav.config.Config.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import typing
from dataclasses import replace
from pathlib import Path
from typing import Any

from gpsnav import __version__
from gpsnav.config import Config, ConfigError, load_config
from gpsnav.tunable import Tunable, spec_of

# asyncio, json, logging, the service, the law, numpy and pymavlink are imported by the
# command that needs them, not here: `gpsnav --help` builds its parser from the Config
# dataclasses alone (benchmarks/startup.py: its start-up within 3 × `python -c pass`).

PROFILE_MAV_TYPE = {"rover": 10, "plane": 1, "boat": 11}
"""The fake vehicle's profiles and the MAV_TYPE each reports (gpsnav.guidance.track priors)."""

ConfigPath = tuple[str, ...]
"""A Config field by name, through the nested tables: ("rate_hz",), ("guidance", "gain")."""
GROUP_ORDER = ("link", "guidance (the paper's law)", "output", "safety", "records")
"""--help sections of the Config flags, in this order (a group not listed comes after)."""


_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    """``typing.get_type_hints(cls)``, once per class: evaluating the string annotations of
    every field was most of the time of building the parser (``gpsnav --help``)."""
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


def config_flags(command: str) -> list[tuple[ConfigPath, dataclasses.Field[Any], Tunable]]:
    """Every Config field (nested tables included) with a flag in ``command``, in order."""
    out: list[tuple[ConfigPath, dataclasses.Field[Any], Tunable]] = []

    def walk(cls: type, prefix: ConfigPath) -> None:
        hints = _hints(cls)
        for f in dataclasses.fields(cls):
            spec = spec_of(f)
            if spec is None:
                raise TypeError(f"{cls.__name__}.{f.name} is not declared with tunable()")
            if spec.flag is None:
                nested = hints[f.name]
                if dataclasses.is_dataclass(nested) and isinstance(nested, type):
                    walk(nested, (*prefix, f.name))
                continue
            if command in spec.commands:
                out.append(((*prefix, f.name), f, spec))

    walk(Config, ())
    return out


def _default(f: dataclasses.Field[Any]) -> Any:
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return f.default


def _value_type(hint: Any) -> type:
    """The argparse ``type`` of a field annotated ``hint`` (``X | None`` → X, Literal → str)."""
    args = [a for a in typing.get_args(hint) if a is not type(None)]
    if typing.get_origin(hint) is typing.Literal:
        return str
    if args and typing.get_origin(hint) is not typing.Literal:
        return _value_type(args[0])
    return hint if isinstance(hint, type) else str


def _add_config_flags(p: argparse.ArgumentParser, command: str) -> None:
    """The Config flags of ``command``, each with its default, unit and range in --help."""
    groups: dict[str, argparse._ArgumentGroup] = {}
    flags = config_flags(command)
    order = {g: i for i, g in enumerate(GROUP_ORDER)}
    for path, f, spec in sorted(flags, key=lambda x: order.get(x[2].group, len(order))):
        if spec.group not in groups:
            groups[spec.group] = p.add_argument_group(spec.group)
        g = groups[spec.group]
        assert spec.flag is not None
        default = _default(f)
        hint = _hints(_owner(path))[path[-1]]
        kw: dict[str, Any] = {
            "dest": _dest(path),
            "default": None,
            "help": spec.help_text(default).replace("%", "%%"),
        }
        if hint is bool:
            kw.update(action="store_const", const=not default)
        else:
            metavar = spec.metavar or spec.flag.lstrip("-").upper().replace("-", "_")
            kw.update(type=_value_type(hint), metavar=metavar)
            if spec.choices is not None:
                kw.update(choices=spec.choices, metavar=None)
        g.add_argument(spec.flag, **kw)


def _owner(path: ConfigPath) -> type:
    """The dataclass that declares the last field of ``path``."""
    cls: type = Config
    for name in path[:-1]:
        cls = _hints(cls)[name]
    return cls


def _dest(path: ConfigPath) -> str:
    return "config:" + ".".join(path)


def _navigator_flags(p: argparse.ArgumentParser, command: str) -> None:
    """Flags shared by ``run`` and ``sim``: every Config flag, then the records and logging."""
    p.add_argument("--config", metavar="FILE", help="TOML file with any Config field")
    _add_config_flags(p, command)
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
    _navigator_flags(run, "run")

    mission = sub.add_parser(
        "mission", help="show what the navigator will fly from a mission file (or the "
        "vehicle's mission), and warnings",
    )  # fmt: skip
    mission.add_argument(
        "file", metavar="FILE|vehicle",
        help=".waypoints, .plan, .gpx or lat,lon .csv; vehicle: download it from --connect",
    )  # fmt: skip
    mission.add_argument(
        "--connect", metavar="URL", default=Config.connect,
        help="with vehicle: the autopilot's connection string (default: %(default)s)",
    )  # fmt: skip
    mission.add_argument(
        "--baud", type=int, default=Config.baud, help="with vehicle: serial baud rate of --connect"
    )
    mission.add_argument("--home", metavar="LAT,LON", help="default: the file's home, if any")
    mission.add_argument(
        "--profile",
        choices=tuple(PROFILE_MAV_TYPE),
        default="rover",
        help="whose turn circle the warnings use (default: %(default)s)",
    )
    mission.add_argument(
        "--route", metavar="NAME|N", help="GPX: the route (or track) to show (default: the first)"
    )
    mission.add_argument(
        "--gpx-points",
        choices=("auto", "route", "waypoints", "track"),
        default="auto",
        help="GPX: which points are the mission (default: %(default)s: the route, else the "
        "waypoints, else the track)",
    )
    mission.add_argument("--json", action="store_true", help="print one JSON object")
    mission.set_defaults(quiet=True, verbose=0)

    sim = sub.add_parser("sim", help="dry-run a mission against the bundled fake vehicle")
    sim.add_argument("--home", metavar="LAT,LON[,ALT,HDG]", help="default: the mission's home")
    sim.add_argument(
        "--profile",
        choices=tuple(PROFILE_MAV_TYPE),
        default="rover",
        help="the vehicle's model (default: %(default)s)",
    )
    sim.add_argument("--wind", metavar="SPEED_MPS@FROM_DEG", help="e.g. 3@270 (default: calm)")
    sim.add_argument(
        "--gps",
        choices=("mavlink", "nmea"),
        default="mavlink",
        help="GPS_RAW_INT, or NMEA through the vehicle's pseudo-terminal (default: %(default)s)",
    )
    sim.add_argument(
        "--output",
        choices=("rc-override", "duty-serial"),
        default="rc-override",
        help="RC_CHANNELS_OVERRIDE, or duty frames to the servo controller firmware "
        "(firmware/) on a simulated chip whose measured pulses steer the vehicle (default: "
        "%(default)s)",
    )
    sim.add_argument(
        "--seed", type=int, default=1, help="the vehicle's random seed (default: %(default)s)"
    )
    sim.add_argument(
        "--pilot-throttle",
        type=int,
        metavar="US",
        help="the pilot's throttle stick (µs); default: cruise; 1500 = a parked rover",
    )
    sim.add_argument("--realtime", action="store_true", help="real time instead of lock-step")
    sim.add_argument(
        "--two-cores",
        action="store_true",
        help="lock-step with gpsnav and the vehicle where the OS puts them (default: both on "
        "the CPU gpsnav runs on, once started: they take turns, and a wake-up on the same CPU "
        "is cheaper)",
    )
    sim.add_argument(
        "--time-limit",
        type=float,
        default=1800.0,
        metavar="S",
        help="give up after this many simulated seconds (default: %(default)g s)",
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
    _navigator_flags(sim, "sim")
    return parser


def config_from_args(args: argparse.Namespace) -> Config:
    """Defaults ← ``--config`` file ← flags."""
    config = load_config(args.config) if args.config else Config()
    top: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    for path, _, _ in config_flags(args.command):
        value = getattr(args, _dest(path), None)
        if value is None:
            continue
        if len(path) == 1:
            top[path[0]] = value
        else:
            nested.setdefault(path[0], {})[path[1]] = value
    try:
        for table, values in nested.items():
            top[table] = replace(getattr(config, table), **values)
        return replace(config, **top)
    except (TypeError, ValueError) as exc:
        raise ConfigError(str(exc)) from None


LOG_LEVELS = {"debug": "DEBUG", "info": "INFO", "warning": "WARNING"}
"""Config.log_level → the logging level's name."""


def _setup_logging(args: argparse.Namespace, config: Config | None = None) -> None:
    """Log to stderr at -q / -v -v, else at ``config.log_level`` (INFO without a config)."""
    import logging

    level = LOG_LEVELS[config.log_level] if config is not None else "INFO"
    if args.quiet or args.verbose > 1:
        level = "WARNING" if args.quiet else "DEBUG"
    logging.getLogger().setLevel(level)
    logging.basicConfig(
        level=level,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        datefmt="%H:%M:%S",
        stream=sys.stderr,
    )
    if args.verbose < 2:  # pymavlink logs every packet with a bad signature at INFO
        logging.getLogger("pymavlink").setLevel(logging.WARNING)


def _write_json(path: str | None, summary: dict[str, Any]) -> None:
    import json

    if path:
        Path(path).write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")


def _value_options(parser: argparse.ArgumentParser) -> set[str]:
    """Option strings that take exactly one value, in the parser and its subcommands."""
    out: set[str] = set()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                out |= _value_options(sub)
        elif action.option_strings and action.nargs is None:
            out.update(action.option_strings)
    return out


def _all_options(parser: argparse.ArgumentParser) -> set[str]:
    out: set[str] = set()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                out |= _all_options(sub)
        out.update(action.option_strings)
    return out


def glue_dash_values(parser: argparse.ArgumentParser, argv: list[str]) -> list[str]:
    """``--home -35.3,149.1`` → ``--home=-35.3,149.1``: argparse takes a value that starts
    with "-" (a southern or western position, ``--vehicle-arg --fault=…``) for an option and
    refuses it; a value that is one of our own options is left alone (a forgotten value)."""
    takes_value, ours = _value_options(parser), _all_options(parser)
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else None
        dash_value = nxt is not None and nxt.startswith("-") and nxt.split("=")[0] not in ours
        if tok in takes_value and dash_value:
            out.append(f"{tok}={nxt}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def check_output_paths(paths: dict[str, str | None]) -> None:
    """Refuse, before anything runs, an output path that cannot be written (flag → path)."""
    for flag, name in paths.items():
        if not name:
            continue
        path = Path(name)
        parent = path.parent
        if path.is_dir():
            raise ConfigError(f"{flag} {name}: is a directory, not a file")
        if not parent.is_dir():
            raise ConfigError(f"{flag} {name}: the directory {parent} does not exist")
        writable = os.access(path, os.W_OK) if path.exists() else os.access(parent, os.W_OK)
        if not writable:
            raise ConfigError(f"{flag} {name}: not writable")


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``gpsnav`` script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(glue_dash_values(parser, sys.argv[1:] if argv is None else argv))
    _setup_logging(args)
    import asyncio

    from gpsnav.link.reconnect import LinkError  # light: mavlink.py loads pymavlink (0.2 s)
    from gpsnav.sim_vehicle import VehicleError

    try:
        if args.command == "mission":
            return _mission(args)
        config = config_from_args(args)
        _setup_logging(args, config)
        check_output_paths({
            "--json": config.summary_json, "--telemetry": config.telemetry_csv,
            "--tlog": config.tlog,
            "--plot": getattr(args, "plot", None), "--gpx": getattr(args, "gpx", None),
        })  # fmt: skip
        if args.command == "run":
            return _run(args, config)
        summary = asyncio.run(_sim(args, config))
        _write_json(config.summary_json, summary)
        return 0 if summary.get("all_reached") else 1
    except (
        ConfigError,
        LinkError,
        VehicleError,
        ValueError,
        OSError,
    ) as exc:  # MissionError: a ValueError
        print(f"gpsnav: error: {exc}", file=sys.stderr)
        return 2


async def _sim(args: argparse.Namespace, config: Config) -> dict[str, Any]:
    """``gpsnav sim``: the vehicle's process is started first, so that its interpreter and
    imports run beside gpsnav's own (pymavlink and the service, imported next), not after
    them: nothing before this loads pymavlink."""
    from gpsnav.sim_vehicle import SimVehicle

    vehicle = await SimVehicle.spawn()
    try:
        from gpsnav.sim import run_sim

        return await run_sim(args, config, vehicle)
    finally:
        await vehicle.stop()


def _mission(args: argparse.Namespace) -> int:
    """``gpsnav mission FILE``: what will be flown; 0, or 2 (raised) with the loader's error."""
    import asyncio
    import json
    import logging

    from gpsnav.guidance.mission import Waypoint, describe, mission_text
    from gpsnav.guidance.track import TURN_RADIUS_PRIOR_M
    from gpsnav.link.missions import load_mission
    from gpsnav.sim import parse_home

    loader_log = logging.getLogger("gpsnav.missions")
    level = loader_log.level
    loader_log.setLevel(logging.ERROR)  # its warnings and skipped items are in the report
    try:
        if args.file == "vehicle":
            from gpsnav.service.vehicle_mission import fetch_vehicle_mission

            config = replace(Config(), connect=args.connect, baud=args.baud)
            mission = asyncio.run(fetch_vehicle_mission(config))
        else:
            mission = load_mission(args.file, route=args.route, gpx_points=args.gpx_points)
    finally:
        loader_log.setLevel(level)
    home = mission.home
    if args.home:
        lat, lon, _, _ = parse_home(args.home)
        home = Waypoint(lat, lon)
    radius_m = TURN_RADIUS_PRIOR_M[PROFILE_MAV_TYPE[args.profile]]
    report = describe(mission, home, radius_m, Config().far_start_m, args.profile)
    if args.json:
        print(json.dumps(report))
    else:
        print(mission_text(mission.name, report))
    return 0


def _run(args: argparse.Namespace, config: Config) -> int:
    import asyncio
    import json
    import logging

    from gpsnav.link.missions import load_mission
    from gpsnav.service.runner import Service

    vehicle = config.mission in (None, "vehicle")
    if vehicle and config.output.startswith("duty-serial:"):
        raise ConfigError(
            "--output duty-serial has no autopilot to hold a mission: give --mission FILE"
        )
    mission = (
        None
        if vehicle or config.mission is None
        else load_mission(config.mission, route=config.gpx_route, gpx_points=config.gpx_points)
    )
    summary = asyncio.run(Service(config, mission).run())
    _write_json(config.summary_json, summary)
    record = {k: v for k, v in summary.items() if k != "events"}
    logging.getLogger("gpsnav").info("summary: %s", json.dumps(record))
    return 2 if str(summary.get("stopped_because", "")).startswith("refused") else 0


if __name__ == "__main__":
    sys.exit(main())
