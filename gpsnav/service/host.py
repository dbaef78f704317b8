"""What the sessions (sessions.py) and the inbox (inbox.py) use of the service: a Protocol,
so that they are given an interface, not the Service class (runner.py imports them; they do
not import it: the import graph stays acyclic, tests/test_import_graph.py)."""

from __future__ import annotations

from collections.abc import Coroutine
from typing import Any, Protocol

from gpsnav.config import Config
from gpsnav.guidance.mission import Mission
from gpsnav.link.fix import Fix
from gpsnav.link.mavlink import MavlinkLink
from gpsnav.link.output import SteeringOutput
from gpsnav.link.statustext import StatusTextSender
from gpsnav.service.clock import Clock
from gpsnav.service.ending import SafeEnd
from gpsnav.service.gcs_report import GcsReport
from gpsnav.service.navigator import Navigator, Values
from gpsnav.service.pacing import Pacing
from gpsnav.service.records import RunRecord
from gpsnav.service.sending import Sender
from gpsnav.service.session import Phase, SetUp
from gpsnav.service.vehicle_mission import VehicleMission


class Host(Protocol):
    """The service as its sessions and its inbox see it (gpsnav.service.runner.Service)."""

    config: Config
    setup: SetUp | None
    phase: Phase
    pacing: Pacing
    clock: Clock
    gcs: GcsReport
    record: RunRecord
    sender: Sender
    safe_end: SafeEnd
    link: MavlinkLink | None
    texts: StatusTextSender | None
    target: tuple[int, int] | None
    vehicle_modes: tuple[int, int]
    vehicle_mission: VehicleMission | None
    given_output: SteeringOutput | None
    external_gps: bool

    @property
    def nav(self) -> Navigator: ...

    @property
    def navigating(self) -> bool: ...

    @property
    def mission_known(self) -> bool: ...

    def send(self, values: Values | None, arrival_s: float | None = None) -> None: ...

    def spawn(self, work: Coroutine[Any, Any, None]) -> None: ...

    def steer_block(self) -> str | None: ...

    def on_fix(self, fix: Fix, now: float, arrival_s: float) -> None: ...

    def on_link_state(self, up: bool, reason: str) -> None: ...

    def enter(self, phase: Phase) -> None: ...

    def adopt(self, setup: SetUp) -> None: ...

    def configured(self) -> None: ...

    def use_mission(self, mission: Mission, index: int, why: str = "") -> None: ...
