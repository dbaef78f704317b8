"""End to end in a 30 % crosswind (plane) and current (boat): ``gpsnav sim --law track`` over
the real UDP link to the fake vehicle flies the square without a loop back at any corner,
through every waypoint on the true track, and measures the wind the vehicle was given.

Without the wind (``--no-estimate-wind``) the same square loops back at a corner: its
downwind arcs are (1 + 0.3)² = 1.69 times wider over the ground than the still-air ones it
plans, so the waypoint is missed and planned again (the loop is what this test catches).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest
from helpers import HOME, offsets, run_sim, write_wpl

from gpsnav.guidance.geodesy import distance_m

REACH_M = 3.0
"""The navigator's default reach radius R (m)."""
WIND_FROM_DEG = 270.0
"""From the west: across the square's first (northbound) leg, downwind on its second."""
VEHICLES = {
    # profile: (cruise speed m/s, square side m: 10 (plane), 7 (boat) turn radii, sim flags)
    "plane": (15.0, 600.0, ("--channel", "4")),
    "boat": (2.0, 150.0, ()),
}


def true_track(gpx: Path) -> list[tuple[float, float]]:
    """The fake vehicle's true positions (lat_deg, lon_deg) from the sim's GPX track."""
    ns = {"g": "http://www.topografix.com/GPX/1/1"}
    pts = ET.parse(gpx).getroot().findall(".//g:trkpt", ns)
    return [(float(p.attrib["lat"]), float(p.attrib["lon"])) for p in pts]


def fly_square(
    tmp_path: Path, profile: str, *extra: str, wind: float = 0.3
) -> tuple[dict[str, Any], list[Any]]:
    """The square of ``VEHICLES[profile]`` in a wind of ``wind`` × cruise speed from 270°:
    (summary, [waypoints, true track])."""
    speed, side, flags = VEHICLES[profile]
    square = offsets(HOME, (0.0, side), (90.0, side), (180.0, side), (270.0, side))
    mission = write_wpl(tmp_path / "square.waypoints", square)
    name = f"{profile}{wind:g}" + "".join(extra)
    gpx = tmp_path / f"{name}.gpx"
    summary = run_sim(
        tmp_path, "--mission", str(mission), f"--home={HOME[0]},{HOME[1]},0,0",
        "--profile", profile, *flags, "--law", "track", "--seed", "1",
        "--wind", f"{wind * speed:g}@{WIND_FROM_DEG:g}",
        "--time-limit", f"{8 * 4 * side / speed:.0f}",
        "--gpx", str(gpx), *extra, name=name,
    )  # fmt: skip
    return summary, [square, true_track(gpx)]


@pytest.mark.parametrize("profile", ["plane", "boat"])
def test_the_square_in_30_percent_wind_has_no_loop_back(tmp_path: Path, profile: str) -> None:
    summary, (square, track) = fly_square(tmp_path, profile)
    assert summary["all_reached"] is True
    assert [r["how"] for r in summary["reached"]] == ["area"] * 4
    for wp in square:  # through every waypoint on the TRUE track, not only the law's fix
        assert min(distance_m(*wp, *p) for p in track) < REACH_M
    # no loop: one loop at the downwind ground radius would add 2π · 1.69 r ≈ 1 side (+25 %)
    assert summary["loop_backs"] == 0
    assert summary["path_length_m"] < 1.05 * summary["ideal_length_m"]
    # it measured the wind it was given (a 30 % wind from 270°) and the air (water) speed
    speed = VEHICLES[profile][0]
    wind = summary["wind"]
    assert wind["speed_mps"] == pytest.approx(0.3 * speed, rel=0.1)
    assert abs(wind["from_deg"] - WIND_FROM_DEG) < 5.0
    assert wind["air_speed_mps"] == pytest.approx(speed, rel=0.03)
    # and the air (water) turn radius, not the wider ground one (true: plane 60.6, boat 20.7 m)
    true_r = {"plane": 60.6, "boat": 20.7}[profile]
    assert summary["turn_radius_m"] == pytest.approx(true_r, rel=0.05)


def test_without_the_wind_the_plane_loops_back_at_a_corner(tmp_path: Path) -> None:
    # the case the test above must catch: still-air arcs downwind are not flyable
    summary, _ = fly_square(tmp_path, "plane", "--no-estimate-wind")
    assert summary["loop_backs"] > 0
    assert summary["path_length_m"] > 1.15 * summary["ideal_length_m"]
    assert summary["wind"]["speed_mps"] == 0.0


def test_calm_plans_and_steers_as_without_the_wind_estimate(tmp_path: Path) -> None:
    # no wind: the fit stays under its dead band, so the seeded run is the same to the metre
    runs = [
        fly_square(tmp_path, "plane", *extra, wind=0.0)[0]
        for extra in ((), ("--no-estimate-wind",))
    ]
    keys = ("reached", "path_length_m", "xtrack_rms_m", "turn_radius_m", "steering_reversals",
            "loop_backs")  # fmt: skip
    assert {k: runs[0][k] for k in keys} == {k: runs[1][k] for k in keys}
    assert runs[0]["wind"]["speed_mps"] == 0.0
