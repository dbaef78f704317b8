"""fake-vehicle: a MAVLink vehicle with a kinematic model, for dry runs, tests and benchmarks.

Prints one line per output when it is ready (``fake-vehicle: mavlink udpout:127.0.0.1:14550
ready``, ``fake-vehicle: nmea pty:/dev/pts/5 ready``), then ``fake-vehicle: running``;
a parent process waits for that line instead of sleeping. SIGTERM / SIGINT exit 0.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace

from fake_vehicle.mcu import McuUnavailable
from fake_vehicle.model import PROFILES, GpsConfig, Wind
from fake_vehicle.vehicle import (
    DEFAULT_HOME,
    DEFAULT_RATES_HZ,
    FAULT_CODES,
    LOCKSTEP_DEFAULT_SPEEDUP,
    FakeVehicle,
    VehicleConfig,
    parse_fault,
)


def _home(text: str) -> tuple[float, float, float, float]:
    parts = [float(x) for x in text.split(",")]
    if not 2 <= len(parts) <= 4:
        raise argparse.ArgumentTypeError("expected LAT,LON[,ALT[,HDG]]")
    return (*parts, *DEFAULT_HOME[len(parts) :])  # type: ignore[return-value]


def _wind(text: str) -> Wind:
    speed, sep, rest = text.partition("@")
    from_deg, _, gust = rest.partition(",")
    try:
        return Wind(float(speed), float(from_deg) if sep else 0.0, float(gust) if gust else 0.0)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected SPEED_MPS@FROM_DEG[,GUST_MPS]: {exc}") from None


def _fault(text: str) -> object:
    try:
        return parse_fault(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _rate(text: str) -> tuple[str, float]:
    name, _, hz = text.partition("=")
    if name not in DEFAULT_RATES_HZ:
        raise argparse.ArgumentTypeError(
            f"unknown stream {name!r}: one of {list(DEFAULT_RATES_HZ)}"
        )
    return name, float(hz)


def _key(text: str) -> bytes:
    try:
        key = bytes.fromhex(text)
    except ValueError:
        raise argparse.ArgumentTypeError("the signing key is 64 hex digits") from None
    if len(key) != 32:
        raise argparse.ArgumentTypeError("the signing key is 32 bytes (64 hex digits)")
    return key


def build_parser() -> argparse.ArgumentParser:
    """The command line; every option maps onto a VehicleConfig field."""
    d = VehicleConfig()
    p = argparse.ArgumentParser(prog="fake-vehicle", description=__doc__.split("\n")[0])
    a = p.add_argument
    a(
        "--out",
        action="append",
        metavar="ADDR",
        help="MAVLink output, repeatable: udpout:H:P, udpin:H:P, tcpin:H:P, pty "
        f"(default {d.outs[0]})",
    )
    a(
        "--nmea-out",
        action="append",
        metavar="ADDR",
        default=[],
        help="NMEA output ($GPRMC+$GPGGA at the GPS rate): pty, udpout:H:P or tcpin:H:P",
    )
    a(
        "--servo-mcu",
        action="store_true",
        help="the steering servo is driven by the servo controller firmware (firmware/) on a "
        "simulated ATmega328P (simavr), its UART on a pty: gpsnav run --output duty-serial:PTY",
    )
    a(
        "--home",
        type=_home,
        default=DEFAULT_HOME,
        metavar="LAT,LON,ALT,HDG",
        help="start position (deg, deg, m MSL, deg true); default %(default)s",
    )
    a("--profile", choices=sorted(PROFILES), default=d.profile)
    a("--seed", type=int, default=d.seed)
    a(
        "--speedup",
        type=float,
        default=None,
        help=f"simulation s per wall s (default 1; {LOCKSTEP_DEFAULT_SPEEDUP:g} in lock-step "
        "while no fix awaits an answer)",
    )
    a(
        "--lockstep",
        action="store_true",
        help="advance to the next GPS fix only once the last one was answered by an override",
    )
    a(
        "--lockstep-timeout",
        type=float,
        default=d.lockstep_timeout_s,
        metavar="S",
        help="lock-step: longest wall-clock wait for an answer (s, default %(default)s)",
    )
    a(
        "--physics-dt",
        type=float,
        default=d.physics_dt_s,
        metavar="S",
        help="fixed physics step (s of simulation time, default %(default)s)",
    )
    a(
        "--lockstep-start-wait",
        type=float,
        default=d.lockstep_start_wait_s,
        metavar="S",
        help="lock-step: hold time at 0 until a client speaks and each NMEA pty has a reader, "
        "at most S wall s (default 0)",
    )
    a(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="exit 0 after this much simulation time (s)",
    )
    a("--wind", type=_wind, default=Wind(), metavar="SPEED_MPS@FROM_DEG[,GUST_MPS]")
    a("--gps-rate", type=float, default=d.gps.rate_hz, metavar="HZ")
    a(
        "--gps-noise",
        type=float,
        default=d.gps.noise_m,
        metavar="M",
        help="horizontal GPS σ per axis (m, default %(default)s)",
    )
    a("--mission", metavar="FILE", help="QGC WPL 110 file: the vehicle's mission at start")
    a(
        "--rate",
        type=_rate,
        action="append",
        default=[],
        metavar="MSG=HZ",
        help=f"stream rate, repeatable, 0 = off: {', '.join(DEFAULT_RATES_HZ)}",
    )
    a(
        "--pilot-throttle",
        type=int,
        default=None,
        metavar="US",
        help="the pilot's throttle stick (µs); default: the cruise speed's; 1500 = parked",
    )
    a("--disarmed", action="store_true", help="start disarmed")
    a("--mode", default=d.mode, help="start mode (ArduPilot name, default %(default)s)")
    a("--sysid", type=int, default=d.sysid)
    a("--gcs-sysid", type=int, default=d.gcs_sysid, help="SYSID_MYGCS (default %(default)s)")
    a("--rc-override-time", type=float, default=d.rc_override_time_s, metavar="S")
    a("--switch-channel", type=int, default=d.switch_channel)
    a("--rc-in", type=int, metavar="PORT", help="UDP port of the pilot's RC input (as SITL's)")
    a(
        "--signing-key",
        type=_key,
        default=None,
        metavar="HEX",
        help="MAVLink 2 signing key (64 hex digits): sign all, accept only signed commands",
    )
    a(
        "--fault",
        type=_fault,
        action="append",
        default=[],
        metavar="KIND[@START_S[:DURATION_S]][=MAGNITUDE]",
        help=f"repeatable; kinds {', '.join(FAULT_CODES)}; e.g. gps-dropout@30:5, "
        "glitch@20:3=50 (m), packet-loss=10 (%%), reboot@40",
    )
    return p  # fmt: skip


def config_from_args(args: argparse.Namespace) -> VehicleConfig:
    """VehicleConfig from parsed arguments."""
    lat, lon, alt, hdg = args.home
    gps = replace(GpsConfig(), rate_hz=args.gps_rate, noise_m=args.gps_noise)
    return VehicleConfig(
        outs=tuple(args.out or VehicleConfig().outs),
        nmea_outs=tuple(args.nmea_out),
        servo_mcu=args.servo_mcu,
        home_lat_deg=lat,
        home_lon_deg=lon,
        home_alt_m=alt,
        home_heading_deg=hdg,
        profile=args.profile,
        seed=args.seed,
        speedup=args.speedup,
        lockstep=args.lockstep,
        lockstep_timeout_s=args.lockstep_timeout,
        lockstep_start_wait_s=args.lockstep_start_wait,
        physics_dt_s=args.physics_dt,
        duration_s=args.duration,
        wind=args.wind,
        gps=gps,
        rates_hz=tuple(args.rate),
        pilot_throttle_us=args.pilot_throttle,
        armed=not args.disarmed,
        mode=args.mode,
        sysid=args.sysid,
        gcs_sysid=args.gcs_sysid,
        rc_override_time_s=args.rc_override_time,
        switch_channel=args.switch_channel,
        rc_in_port=args.rc_in,
        signing_key=args.signing_key,
        faults=tuple(args.fault),
        mission=args.mission,
    )


ARGS_FROM_STDIN = "--args-from-stdin"
"""The only option, alone: the command line is the first line of stdin, a JSON list. A parent
starts the interpreter and these imports before it knows the vehicle's options (gpsnav sim:
the port its service binds), so the two start-ups run side by side."""


def main(argv: list[str] | None = None) -> int:
    """Run the fake vehicle until SIGTERM / SIGINT or --duration; returns the exit status."""
    argv = sys.argv[1:] if argv is None else argv
    if argv == [ARGS_FROM_STDIN]:
        line = sys.stdin.readline()
        if not line:
            return 0  # the parent closed stdin without a command line: nothing to run
        argv = json.loads(line)
        if not isinstance(argv, list) or not all(isinstance(a, str) for a in argv):
            print(
                f"fake-vehicle: {ARGS_FROM_STDIN}: expected a JSON list of strings", file=sys.stderr
            )
            return 2
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        vehicle = FakeVehicle(config_from_args(args))
    except (OSError, ValueError, McuUnavailable) as exc:
        print(f"fake-vehicle: {exc}", file=sys.stderr)
        return 2
    try:
        for address in vehicle.mavlink_addresses:
            print(f"fake-vehicle: mavlink {address} ready", flush=True)
        for address in vehicle.nmea_addresses:
            print(f"fake-vehicle: nmea {address} ready", flush=True)
        if vehicle.mcu is not None:
            print(f"fake-vehicle: servo-mcu pty:{vehicle.mcu.path} ready", flush=True)
        speed = "lock-step" if args.lockstep else f"speedup {args.speedup or 1:g}"
        print(f"fake-vehicle: running ({args.profile}, seed {args.seed}, {speed})", flush=True)
        vehicle.run()
    finally:
        vehicle.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
