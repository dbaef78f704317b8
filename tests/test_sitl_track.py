"""The track law (``--law track``) on real ArduPilot Rover SITL, against ArduPilot's own AUTO
on the same missions (a 120 m square, tests/data/sitl/rover_square.waypoints, and the README's
mission): issue 12's Rover SITL goals from the default prior, scored alike by an independent
observer (benchmarks.sitl_auto.run_rover, tests/sitl.py mission_numbers). 100–370 s of vehicle
time a run, ~4 min of wall time for the four tests.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from sitl import needs_sitl

from benchmarks.sitl_auto import ROVER_MISSIONS, run_rover, waypoints

PATH_OVER_LEGS_MAX = 1.03
"""Issue 12: through every waypoint, path ≤ 1.03 × the legs."""
WAYPOINT_MISS_MAX_M = 1.0
"""Issue 12: through every waypoint, each within 1 m (the observer's closest approach)."""
SITL_RADIUS_M = 8.1
"""Rover SITL's turn radius at gpsnav's ±20 limit (measured): the prior from its TURN_RADIUS
(0.9 m at full steering, scaled: 10.0 m) must not be below it."""


TRACK_SPEEDUP = 5.0
"""SITL speedup for gpsnav's runs (AUTO's: the harness's 20). SITL does not wait for gpsnav:
whatever CPU a fix takes holds the last command for that × the speedup. At 20, with other
work on the 2 cores (the test suite beside it), the square flown with --turn-radius 9 missed
a corner by 1.33 m and the README mission looped at its first corner (0.36–0.69 m and no loop
on an idle machine); at 5 a stall costs a quarter. Before b7c7f21 made the planner ~16×
faster a plan alone (50–120 ms) held the command 1–2.4 s of vehicle time at 20."""


def fly(tmp_path: Path, mission: str, who: str, speed: float | None = None) -> dict[str, Any]:
    """``mission`` (benchmarks.sitl_auto.ROVER_MISSIONS) flown by ``who`` (ROVER_WHO) on a
    fresh SITL at ``speed`` (None: the harness's speedup)."""
    workdir = tmp_path / who
    workdir.mkdir()
    row = run_rover(mission, who, workdir, speed=speed)
    print(json.dumps(row))
    return row


@pytest.mark.timeout(600)
@pytest.mark.parametrize("mission", ["square", "readme"])
@needs_sitl("ardurover")
def test_cutting_corners_the_track_law_is_no_longer_nor_slower_than_auto(
    tmp_path: Path, mission: str
) -> None:
    # from the default prior (the vehicle's TURN_RADIUS), 04:00-05:00 UTC: square 0.970 x legs
    # against AUTO's 0.983, readme 0.977 against 0.994
    auto = fly(tmp_path, mission, "auto")
    cut = fly(tmp_path, mission, "track-cut", TRACK_SPEEDUP)
    n = len(waypoints(ROVER_MISSIONS[mission])[0])
    assert auto["reached"] == cut["reached"] == f"{n}/{n}", (auto, cut)
    assert cut["how"] == ["cut"] * (n - 1) + ["area"], cut  # every corner cut
    assert cut["path_over_legs"] <= auto["path_over_legs"], (cut, auto)
    assert cut["time_s"] <= auto["time_s"], (cut, auto)


@pytest.mark.timeout(400)
@pytest.mark.parametrize("mission", ["square", "readme"])
@needs_sitl("ardurover")
def test_through_every_waypoint_the_track_law_passes_within_a_metre(
    tmp_path: Path, mission: str
) -> None:
    # from the default prior: SITL's TURN_RADIUS 0.9 m → 10.0 m at the limit (8.1 m true);
    # from the fake rover's 27 m the square missed its first corner by 0.78-1.53 m
    row = fly(tmp_path, mission, "track", TRACK_SPEEDUP)
    assert row["prior_m"] is not None and SITL_RADIUS_M <= row["prior_m"] < 1.3 * SITL_RADIUS_M
    assert set(row["how"]) == {"area"}, row
    assert row["worst_miss_m"] <= WAYPOINT_MISS_MAX_M, row
    assert row["path_over_legs"] <= PATH_OVER_LEGS_MAX, row
