"""The track law on real PX4 SITL (SIH airplane) in ALTCTL: its deflection limit a bank,
read from PX4's own parameters at start (FW_MAN_R_MAX, the bank at full roll stick in
STABILIZED and ALTCTL, capped at FW_R_LIM), and the mission flown with it (issue 21).

PX4 takes off on its own (AUTO.TAKEOFF), then ``gpsnav run --law track --mode ALTCTL``
steers by MANUAL_CONTROL (SIH's default COM_RC_IN_MODE = 1). Scored from the observer's
GLOBAL_POSITION_INT as tests/test_px4_sitl.py scores the paper's law.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from px4_sitl import AIRPLANE, ALTCTL, Px4, needs_px4
from test_px4_sitl import HOME, PLANE_MISS_M, handed_back, in_mode, mission, report, take_off

pytestmark = [pytest.mark.sitl, needs_px4]


@pytest.mark.timeout(400)
def test_the_track_law_banks_a_px4_airplane_within_its_own_limits(tmp_path: Path) -> None:
    csv, points = mission(tmp_path, [(0, 400), (90, 400), (225, 400)])
    with Px4(AIRPLANE, tmp_path, HOME) as px4:
        obs = px4.observer()
        take_off(obs)
        since = obs.mark()
        args = ("--mission", str(csv), "--mode", "ALTCTL", "--law", "track", "--radius", "10")
        run = px4.gpsnav(*args)
        obs.heartbeat(in_mode(ALTCTL), 20, "in ALTCTL")
        summary = run.wait(300)
        end = obs.mark()
        handed_back(obs, end, (ALTCTL, 0))
        text = run.log.text()
        assert "output MANUAL_CONTROL" in text
        # SIH's defaults: FW_MAN_R_MAX 45, FW_R_LIM 50: 30° is 127 · 30 / 45 → ± 84, 29.8°
        assert "bank limit 29.8° on the roll stick (--bank-limit-deg 30, FW_MAN_R_MAX 45, " in text
        roll = next(line for line in text.splitlines() if "roll response τ" in line)
        print(roll)  # the lead gpsnav takes from PX4's roll controller
        assert "(FW_R_TC)" in roll and "(FW_R_RMAX)" in roll, roll
        assert summary["all_reached"], text[-2000:]
        assert summary["loop_backs"] == 0 and summary["given_up"] == [], summary
        track = obs.positions(since)
        assert min(alt for _, _, alt in track) > 5.0  # it flew the whole way
        out = report("airplane-track", summary, points, track, tmp_path)
        assert out["worst_miss_m"] <= PLANE_MISS_M, out
