"""The service in phases: one phase field, the user's Config never rebound, the vehicle's
decisions in a frozen SetUp, and the Service small enough to read (issue 25)."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import pytest
from helpers import STEER_CH, fly

from gpsnav.service.runner import Service

RUNNER = Path(__file__).resolve().parents[1] / "gpsnav" / "service" / "runner.py"


@pytest.mark.timeout(60)
def test_a_run_goes_through_its_phases_and_keeps_the_users_config(tmp_path: Path) -> None:
    phases: list[str] = []

    def at_fix(service: Service, _vehicle: object, _now_s: float) -> None:
        if not phases or phases[-1] != service.phase:
            phases.append(service.phase)

    flight = fly(tmp_path, at_fix=at_fix)
    service = flight.service
    assert service is not None and flight.summary["all_reached"], flight.summary
    assert phases == ["navigating"]  # every answered fix: after the configuration
    assert service.phase == "stopping"
    # what the user asked is left as it was; what the vehicle decided is the set-up
    assert service.config.channel is None and service.config.servo is None
    setup = service.setup
    assert setup is not None and setup.channel == STEER_CH and setup.output is service.sender.output
    with pytest.raises(dataclasses.FrozenInstanceError):
        setup.channel = 2  # type: ignore[misc]
    assert service.nav.config.channel == setup.channel  # the navigator drives the set-up's


def test_the_service_class_stays_small() -> None:
    tree = ast.parse(RUNNER.read_text(encoding="utf-8"))
    (cls,) = [n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "Service"]
    assert cls.end_lineno is not None and cls.end_lineno - cls.lineno + 1 < 400
    for node in cls.body:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            assert node.end_lineno is not None
            assert node.end_lineno - node.lineno + 1 <= 45, node.name
    # one phase field: none of the flags it replaced comes back
    names = {n.attr for n in ast.walk(cls) if isinstance(n, ast.Attribute)}
    assert not names & {"_configured", "_first_fix", "_stop"}
    stores = [
        n.lineno for n in ast.walk(cls)
        if isinstance(n, ast.Attribute) and n.attr == "config" and isinstance(n.ctx, ast.Store)
    ]  # fmt: skip
    assert len(stores) == 1  # in __init__ only
