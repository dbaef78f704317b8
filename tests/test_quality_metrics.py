"""benchmarks/quality.py's metrics on made-up true tracks whose answer is known: the leg cut at
the waypoint's closest approach, the control overshoot, the telemetry's waypoint numbers."""

from __future__ import annotations

import pytest

from benchmarks.quality import GAIN_SEEDS, MISSIONS, design, leg_metrics, split_track
from gpsnav.guidance.geodesy import destination

HOME = (15.5, 32.53)
R_M = 27.0


def _leg(points_m: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """(along m, right-of-line m) points of a northbound leg from HOME → (lat, lon)."""
    out = []
    for along, right in points_m:
        p = destination(*HOME, 0.0, along)
        out.append(destination(*p, 90.0, right) if right >= 0 else destination(*p, 270.0, -right))
    return out


END = destination(*HOME, 0.0, 300.0)


def test_overshoot_is_the_crossing_while_converging_after_the_turn() -> None:
    # out 10 m to the left after the turn, back across the line by 4 m, then settled
    track = _leg([(0, 0), (20, -10), (50, -6), (80, 0), (100, 4), (130, 1), (150, 0), (300, 0)])
    m = leg_metrics(HOME, END, track, R_M)
    assert m["swing_out_m"] == pytest.approx(10.0, abs=0.1)
    assert m["overshoot_m"] == pytest.approx(4.0, abs=0.1)


def test_leaving_the_line_for_the_next_turn_is_not_overshoot() -> None:
    # converged from the left without crossing; the second half swings right for the next turn
    track = _leg([(0, 0), (20, -10), (80, -1), (150, 0), (250, 12), (300, 0)])
    m = leg_metrics(HOME, END, track, R_M)
    assert m["overshoot_m"] == 0.0
    # passing the start point 2 m to the right (inside the reach radius) is no first side
    track = _leg([(0, 2), (5, 2), (20, -10), (80, -1), (110, 3), (300, 0)])
    assert leg_metrics(HOME, END, track, R_M)["overshoot_m"] == pytest.approx(3.0, abs=0.1)


def test_a_leg_shorter_than_two_radii_has_no_overshoot() -> None:
    end = destination(*HOME, 0.0, 40.0)  # < 2 r: a loop crosses it both ways
    track = _leg([(0, 0), (10, -20), (30, 25), (40, 0)])
    assert leg_metrics(HOME, end, track, R_M)["overshoot_m"] is None


def test_legs_are_cut_at_the_closest_approach_and_the_csv_numbers_from_one() -> None:
    wps = [destination(*HOME, 0.0, 100.0), destination(*HOME, 0.0, 200.0)]
    track = _leg([(float(a), 0.0) for a in range(0, 201, 2)])
    # the reaching fix 6 m short of waypoint 1 (number 1 in the file), the next leg's rows after
    reach = destination(*HOME, 0.0, 94.0)
    rows = [
        {"waypoint": "1", "state": "steering", "lat_deg": "15.5", "lon_deg": "32.53"},
        {"waypoint": "2", "state": "steering", "lat_deg": str(reach[0]), "lon_deg": str(reach[1])},
        {"waypoint": "", "state": "done", "lat_deg": str(wps[1][0]), "lon_deg": str(wps[1][1])},
    ]
    legs = split_track(rows, track, wps)
    assert len(legs) == 3  # the two legs, and what was flown after the last waypoint
    assert legs[0][-1] == pytest.approx(wps[0], abs=1e-7)  # at the waypoint, not the fix
    assert legs[1][0] == legs[0][-1]


def test_mission_turns() -> None:
    assert MISSIONS["straight"].turns == 0
    assert MISSIONS["uturn"].turns == 1
    assert MISSIONS["square"].turns == 3


def test_seeds_multiply_every_block_but_the_gain_block() -> None:
    one, three = design(False, (1,)), design(False, (1, 2, 3))
    for name, runs in one.items():
        want = len(runs) * (len(GAIN_SEEDS) if name == "gain" else 3)
        assert len(three[name]) == want, name
    assert {s.seed for s in three["baseline"]} == {1, 2, 3}
