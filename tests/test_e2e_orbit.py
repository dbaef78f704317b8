"""End to end through ``gpsnav sim``: never an endless orbit, the limit in simulated time,
a first waypoint far from the vehicle refused."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest
from helpers import HOME, VehicleLink, gpsnav_cmd, run_sim

from gpsnav.guidance.geodesy import destination

pytestmark = pytest.mark.timeout(120)


def test_the_duplicated_waypoint_of_the_issue_completes(tmp_path: Path) -> None:
    # the issue's repro: the last two rows are the same point (as ArduPilot's sprayer mission)
    csv = tmp_path / "dup.csv"
    csv.write_text(
        "lat,lon\n40.071364,-105.230440\n40.071319,-105.230331\n40.071319,-105.230331\n",
        encoding="utf-8",
    )
    s = run_sim(tmp_path, "--mission", str(csv), "--home=40.071375,-105.229789")
    assert s["all_reached"] and s["orbits"] == 0
    assert [r["seq"] for r in s["reached"]] == [1, 2, 3]
    assert s["path_length_m"] < 300.0  # circling flew 2482 m for these 66 m
    assert s["sim_time_s"] < 60.0


def test_a_target_that_cannot_be_reached_is_given_up_not_orbited(tmp_path: Path) -> None:
    # a plane with passing off, a target 12 m to the side: inside its turn circle
    (tmp_path / "nopass.toml").write_text("[guidance]\nreach_by_passing = false\n")
    a, b = destination(*HOME, 90.0, 12.0), destination(*HOME, 0.0, 300.0)
    csv = tmp_path / "tight.csv"
    csv.write_text(f"lat,lon\n{a[0]:.7f},{a[1]:.7f}\n{b[0]:.7f},{b[1]:.7f}\n", encoding="utf-8")
    s = run_sim(
        tmp_path, "--profile", "plane", "--config", str(tmp_path / "nopass.toml"),
        "--mission", str(csv), f"--home={HOME[0]},{HOME[1]}", "--time-limit", "600",
        expect_rc=1,
    )  # fmt: skip
    assert s["orbits"] == 1 and [g["seq"] for g in s["given_up"]] == [1]
    assert [r["seq"] for r in s["reached"]] == [2]
    assert s["stopped_because"] == "mission complete" and s["sim_time_s"] < 200.0
    assert "waypoint #1 given up" in s["_stderr"]


def test_the_time_limit_is_simulated_time(tmp_path: Path) -> None:
    s = run_sim(tmp_path, "--time-limit", "5", expect_rc=1)
    assert s["stopped_because"] == "time limit of 5 simulated seconds"
    assert 5.0 <= s["sim_time_s"] <= 5.3  # the first fix at or after 5 s (fixes at 5 Hz)


def test_a_first_waypoint_far_from_the_vehicle_is_refused_unless_told(tmp_path: Path) -> None:
    import subprocess

    far = destination(*HOME, 45.0, 80_000.0)
    csv = tmp_path / "far.csv"
    csv.write_text(f"lat,lon\n{far[0]:.7f},{far[1]:.7f}\n", encoding="utf-8")
    cmd = gpsnav_cmd("sim", "-q", "--mission", str(csv), f"--home={HOME[0]},{HOME[1]}")
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "waypoint #1 is 80.0 km from the vehicle" in proc.stderr
    s = run_sim(
        tmp_path, "--mission", str(csv), f"--home={HOME[0]},{HOME[1]}", "--allow-far-start",
        "--time-limit", "3", expect_rc=1,
    )  # fmt: skip
    assert s["stopped_because"].startswith("time limit")


def test_gpsnav_run_refuses_a_far_first_waypoint_and_never_steers(
    tmp_path: Path, vehicle_factory: Callable[..., VehicleLink]
) -> None:
    # the vehicle at HOME, waypoint 1 80 km away: refused at the first fix, exit 2
    import subprocess

    far = destination(*HOME, 45.0, 80_000.0)
    csv = tmp_path / "far.csv"
    csv.write_text(f"lat,lon\n{far[0]:.7f},{far[1]:.7f}\n", encoding="utf-8")
    link = vehicle_factory(
        outs=["udpin:127.0.0.1:0"], speedup=2.0, home_lat_deg=HOME[0], home_lon_deg=HOME[1]
    )
    port = link.vehicle.mavlink_addresses[1].rsplit(":", 1)[1]
    out = tmp_path / "run.json"
    proc = subprocess.run(
        gpsnav_cmd("run", "--connect", f"udpout:127.0.0.1:{port}", "--mission", str(csv),
                   "--json", str(out)),
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr[-2000:]
    s = json.loads(out.read_text())
    assert s["stopped_because"].startswith("refused: waypoint #1 is 80.0 km from the vehicle")
    assert s["reached"] == [] and link.vehicle.snapshot().overrides == {}
