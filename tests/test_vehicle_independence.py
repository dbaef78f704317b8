"""The fake vehicle's independence rule (fake_vehicle/__init__.py), checked in a fresh
interpreter: importing the vehicle loads none of gpsnav's law, service, link, CLI or sim."""

from __future__ import annotations

import functools
import json
import subprocess
import sys

import pytest

FORBIDDEN_PREFIXES = (
    "gpsnav.guidance.law",
    "gpsnav.service",
    "gpsnav.link",
    "gpsnav.cli",
    "gpsnav.sim",
)
ALLOWED_GPSNAV = {
    "gpsnav",
    "gpsnav.guidance",
    "gpsnav.guidance.geodesy",
    "gpsnav.pwm",
    "gpsnav.pwm.duty",
    "gpsnav.pwm.frame",
    "gpsnav.pwm.servo",
}

_PROBE = """
import json, sys
import fake_vehicle.vehicle, fake_vehicle.__main__, fake_vehicle.mcu
print(json.dumps(sorted(m for m in sys.modules if m.split(".")[0] in ("gpsnav", "pymavlink"))))
"""


@functools.cache
def _loaded() -> frozenset[str]:
    """The gpsnav and pymavlink modules importing the vehicle loads, in a fresh interpreter."""
    out = subprocess.run(
        [sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=50, check=True
    )
    return frozenset(json.loads(out.stdout.strip().splitlines()[-1]))


def _is_forbidden(module: str) -> bool:
    return any(module == p or module.startswith(p + ".") for p in FORBIDDEN_PREFIXES)


@pytest.mark.timeout(60)
def test_importing_the_vehicle_loads_only_the_shared_leaves() -> None:
    loaded = {m for m in _loaded() if m.split(".")[0] == "gpsnav"}
    assert [m for m in sorted(loaded) if _is_forbidden(m)] == []
    assert loaded <= ALLOWED_GPSNAV, f"not in the rule: {loaded - ALLOWED_GPSNAV}"


def test_the_probe_can_fail() -> None:
    """The check itself: the modules a navigator run loads are caught."""
    assert _is_forbidden("gpsnav.guidance.law")
    assert _is_forbidden("gpsnav.service.runner")
    assert _is_forbidden("gpsnav.link")
    assert _is_forbidden("gpsnav.sim")
    assert not _is_forbidden("gpsnav.guidance.geodesy")
    assert not _is_forbidden("gpsnav.simple")  # a prefix is a package, not a string start


@pytest.mark.timeout(60)
def test_the_vehicle_starts_without_mavutil() -> None:
    """mavutil (its MAVLink 1 dialect, ssl) is a sixth of the vehicle's start-up, which
    ``gpsnav sim`` waits for; a mission file loads it when it is given."""
    assert "pymavlink.mavutil" not in _loaded()
    assert "pymavlink.dialects.v20.ardupilotmega" in _loaded()  # the probe saw pymavlink
