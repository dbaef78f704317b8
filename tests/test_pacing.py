"""The service's one seam to a simulator: ``gpsnav run`` and ``gpsnav sim`` share the navigator.

runner.py holds the real navigator only; what lock-step needs lives in the pacing object
(gpsnav.service.pacing.RealTime for ``gpsnav run``, gpsnav.sim.SimPacing for ``gpsnav sim``).
"""

from __future__ import annotations

import inspect
import re
from pathlib import Path

import pytest

from gpsnav.config import Config
from gpsnav.guidance.geodesy import destination
from gpsnav.guidance.mission import Mission, Waypoint
from gpsnav.link.nmea import iter_fixes
from gpsnav.service import runner
from gpsnav.service.clock import MonotonicClock, VehicleClock
from gpsnav.service.navigator import Navigator
from gpsnav.service.pacing import RealTime
from gpsnav.service.runner import Service
from gpsnav.sim import SimPacing

LOGS = Path(__file__).parent / "data" / "nmea"


def test_runner_has_no_lockstep_branches() -> None:
    source = inspect.getsource(runner)
    for word in (
        "lockstep",
        "VehicleClock",
        "idle",
        "owe_answer",
        "sim.",
        "isinstance(self.pacing",
    ):
        assert word not in source, word
    assert not re.search(r"if .*refresh_between_fixes", source)


def _services(mission: Mission) -> tuple[Service, Service]:
    run = Service(Config(), mission)  # what gpsnav run builds
    sim = Service(Config(), mission, pacing=SimPacing(VehicleClock()))  # what gpsnav sim builds
    return run, sim


def _near(lat_deg: float, lon_deg: float) -> Mission:
    """A one-waypoint mission 1 km north of (lat_deg, lon_deg)."""
    return Mission((Waypoint(*destination(lat_deg, lon_deg, 0.0, 1000.0)),))


def test_run_paces_by_the_wall_clock_and_does_nothing_else() -> None:
    run, sim = _services(_near(15.5, 32.5))
    assert isinstance(run.pacing, RealTime) and isinstance(run.clock, MonotonicClock)
    assert run.pacing.timers_due() and list(run.pacing.skipped_ticks(0.0, 5.0, 0.05)) == []
    assert sim.clock is sim.pacing.clock and isinstance(sim.clock, VehicleClock)
    assert len(list(sim.pacing.skipped_ticks(0.0, 0.2, 0.05))) == 3


def _logs_with_fixes() -> list[str]:
    return sorted(
        p.name for p in LOGS.glob("*.log") if any(f.valid for f in iter_fixes([p.read_bytes()]))
    )


@pytest.mark.parametrize("log", _logs_with_fixes())
def test_run_and_sim_share_the_navigator_path_unchanged(log: str) -> None:
    # the same real receiver's fixes through the navigator each service builds: the same
    # answers and states, fix by fix; the pacing only decides about refreshes between fixes
    fixes = list(iter_fixes([(LOGS / log).read_bytes()]))
    valid = [f for f in fixes if f.valid]
    run, sim = _services(_near(valid[0].lat_deg, valid[0].lon_deg))
    assert type(run.nav) is type(sim.nav) is Navigator
    answers: list[list[object]] = [[], []]
    for service, out in zip((run, sim), answers, strict=True):
        nav = service.nav
        nav.set_outputs(Config())
        nav.on_heartbeat(0.0)
        nav.standby(None, 0.0)
        for i, f in enumerate(fixes):
            now_s = 0.2 * i
            nav.heard(now_s)
            out.append((nav.on_fix(f, now_s), nav.state, nav.reason, nav.last_step))
    assert answers[0] == answers[1]
    assert any(a is not None for a, *_ in answers[0])
