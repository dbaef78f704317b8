"""End to end: MAVLink 2 signing, spoofed GPS, and every mission format through the CLI.

Signing: a key on both sides flies the mission; with ``--require-signed`` unsigned
GPS_RAW_INT injected from another socket under the vehicle's own system id changes nothing.
Missions: each format loads through ``gpsnav sim --mission``; each broken file is refused
with exit status 2 and its line number.
"""

from __future__ import annotations

import csv
import os
import re
import subprocess
from pathlib import Path
from typing import Any

import pytest
from helpers import Flight, assert_completes, fly, gpsnav_cmd, run_sim
from pymavlink import mavutil

from fake_vehicle.vehicle import FakeVehicle
from gpsnav.cli import main
from gpsnav.guidance.geodesy import destination
from gpsnav.service.runner import Service

KEY_HEX = "42" * 32
"""A 32-byte MAVLink 2 signing key, as 64 hex digits."""
MISSIONS = Path(__file__).parent / "data" / "missions"
SPOOF_OFFSET_M = 8.0
"""How far east of the true position the spoofed fixes claim the vehicle is (m): close enough
that the fix plausibility gate (gpsnav.guidance.plausibility) cannot tell; only signing can."""


# --- signing ------------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_signed_link_completes_the_mission(tmp_path: Path) -> None:
    # the vehicle signs everything and accepts only signed overrides; we require signed input
    s = run_sim(tmp_path, "--signing-key", KEY_HEX, "--require-signed")
    assert_completes(s)


class Spoofer:
    """Unsigned GPS_RAW_INT under the vehicle's system id, to the navigator's port."""

    def __init__(self) -> None:
        self.conn: Any = None
        self.sent = 0
        self.positions: set[tuple[str, str]] = set()
        """Every spoofed (lat, lon) as the telemetry CSV writes a fix's (7 decimals)."""

    def __call__(self, service: Service, vehicle: FakeVehicle, now_s: float) -> None:
        if self.conn is None:
            assert service.link is not None and service.link.local_address is not None
            port = service.link.local_address[1]
            self.conn = mavutil.mavlink_connection(
                f"udpout:127.0.0.1:{port}", source_system=1, source_component=1
            )
        fix = vehicle.snapshot().last_fix
        if fix is None or now_s < 5.0:
            return
        lat, lon = destination(fix.lat_deg, fix.lon_deg, 90.0, SPOOF_OFFSET_M)
        lat_e7, lon_e7 = round(lat * 1e7), round(lon * 1e7)
        self.positions.add((f"{lat_e7 * 1e-7:.7f}", f"{lon_e7 * 1e-7:.7f}"))
        for _ in range(2):
            self.conn.mav.gps_raw_int_send(
                round(now_s * 1e6), 3, lat_e7, lon_e7, 380_000, 80, 65535, 800, 9000, 12
            )
            self.sent += 1

    def close(self) -> None:
        if self.conn is not None:
            self.conn.close()


def signed_flight(
    tmp_path: Path, require_signed: bool, spoof: Spoofer | None, telemetry: Path | None = None
) -> Flight:
    key = bytes.fromhex(KEY_HEX)
    config: dict[str, Any] = {"signing_key": KEY_HEX, "require_signed": require_signed}
    if telemetry is not None:
        config["telemetry_csv"] = str(telemetry)
    try:
        return fly(tmp_path, vehicle={"signing_key": key}, config=config, at_fix=spoof)
    finally:
        if spoof is not None:
            spoof.close()


def navigated_on(telemetry: Path) -> set[tuple[str, str]]:
    """Every (lat, lon) the navigator took a fix at, from its telemetry CSV."""
    with telemetry.open(newline="", encoding="utf-8") as f:
        return {(row["lat_deg"], row["lon_deg"]) for row in csv.DictReader(f)}


def track(f: Flight) -> tuple[Any, ...]:
    s = f.summary
    return (s["reached"], s["path_length_m"], s["fixes"], s["xtrack_max_m"])


@pytest.mark.timeout(60)
def test_unsigned_spoofed_gps_is_ignored_with_require_signed(tmp_path: Path) -> None:
    baseline = signed_flight(tmp_path, require_signed=True, spoof=None)
    spoof = Spoofer()
    telemetry = tmp_path / "spoofed.csv"
    spoofed = signed_flight(tmp_path, require_signed=True, spoof=spoof, telemetry=telemetry)
    assert spoof.sent > 100
    assert not navigated_on(telemetry) & spoof.positions
    assert spoofed.service is not None and spoofed.service.link is not None
    counts = spoofed.service.link.counts
    assert counts["unsigned"] >= spoof.sent - 2, counts  # (the last ones may still be in flight)
    # nothing of it reached the navigator: the same fixes, the same track, fix by fix
    assert spoofed.summary["all_reached"] is True
    assert track(spoofed) == track(baseline)


@pytest.mark.timeout(60)
def test_without_require_signed_the_spoof_would_be_taken(tmp_path: Path) -> None:
    # the control of the test above: the same spoof, accepted, reaches the navigator (how
    # many spoofed fixes it takes depends on when they arrive, so only that it takes them)
    spoof = Spoofer()
    telemetry = tmp_path / "spoofed.csv"
    spoofed = signed_flight(tmp_path, require_signed=False, spoof=spoof, telemetry=telemetry)
    assert spoof.sent > 100
    assert spoofed.service is not None and spoofed.service.link is not None
    assert spoofed.service.link.counts["unsigned"] == 0  # nothing was refused
    assert navigated_on(telemetry) & spoof.positions  # fixes 400 m east of the vehicle


# --- mission formats ----------------------------------------------------------------------


@pytest.mark.timeout(60)
@pytest.mark.parametrize(
    ("name", "home"),
    [
        ("mission_planner.waypoints", None),  # QGC WPL 110, row 0 is home
        ("qgc.plan", None),  # plannedHomePosition
        ("route.gpx", "15.5300,32.5600"),
        ("waypoints_only.gpx", "15.5390,32.5700"),
        ("header.csv", "15.5490,32.5800"),
        ("no_header.csv", "15.5590,32.5900"),
    ],
)
def test_each_mission_format_flies(tmp_path: Path, name: str, home: str | None) -> None:
    args = ["--mission", str(MISSIONS / name), "--time-limit", "400"]
    s = run_sim(tmp_path, *args, *(["--home", home] if home else []))
    assert_completes(s)
    assert s["mission"] == name and s["waypoints"] >= 2


BROKEN = {
    "ambiguous_header.csv": 1,
    "bad_header.waypoints": 1,
    "bad_lat.gpx": 5,
    "bad_number.waypoints": 4,
    "complex_item.plan": 14,
    "lat_out_of_range.csv": 3,
    "notes.txt": 1,
    "syntax_error.gpx": 5,
    "syntax_error.plan": 6,
    "too_few_fields.waypoints": 3,
    "bad_hemisphere.csv": 2,
    "bad_namespace.gpx": 3,
    "contradicting_hemisphere.csv": 3,
    "old_survey.mission": 1,
    "plan_version_2.plan": 1,
    "structure_scan.plan": 31,
    # whole-file problems: no line to name
    "empty.waypoints": None,
    "image.png": None,
    "no_points.gpx": None,
    "no_positions.waypoints": None,
}


def test_every_broken_file_is_listed() -> None:
    assert sorted(p.name for p in (MISSIONS / "broken").iterdir()) == sorted(BROKEN)


@pytest.mark.parametrize("name", sorted(BROKEN))
def test_broken_mission_is_refused_with_its_line(
    name: str, capsys: pytest.CaptureFixture[str]
) -> None:
    path = MISSIONS / "broken" / name
    rc = main(["sim", "-q", "--mission", str(path), "--home", "15.5,32.5"])
    err = capsys.readouterr().err
    assert rc == 2, err
    line = BROKEN[name]
    if line is None:
        assert f"{path}: " in err
    else:
        assert re.search(rf"{re.escape(str(path))}:{line}: ", err), err
    assert "gpsnav sim:" not in err  # refused before any vehicle was started


def test_broken_mission_exit_status_of_the_real_command(tmp_path: Path) -> None:
    path = MISSIONS / "broken" / "bad_number.waypoints"
    for command in ("sim", "run"):
        extra = ["--connect", "udpin:127.0.0.1:0"] if command == "run" else []
        proc = subprocess.run(
            gpsnav_cmd(command, *extra, "--mission", str(path)),
            capture_output=True, text=True, timeout=30, env={**os.environ, "MAVLINK20": "1"},
        )  # fmt: skip
        assert proc.returncode == 2, proc.stderr
        assert f"{path}:4: field 'x'" in proc.stderr
