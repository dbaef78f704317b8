"""What pyproject.toml claims: one version string, the Python version checked, and a
``pip install gpsnav`` without extras that runs ``gpsnav run``."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import gpsnav

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
DESK_ONLY = ("matplotlib", "mavsdk")
"""Packages of the extras (--plot, the tests): never needed by gpsnav run or gpsnav sim."""


def test_one_version_string() -> None:
    project = PYPROJECT["project"]
    assert "version" not in project and "version" in project["dynamic"]
    assert PYPROJECT["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "gpsnav.__version__"}
    assert gpsnav.__version__.count(".") == 2


def test_the_oldest_python_claimed_is_the_one_checked() -> None:
    oldest = PYPROJECT["project"]["requires-python"].removeprefix(">=")
    assert PYPROJECT["tool"]["mypy"]["python_version"] == oldest
    assert PYPROJECT["tool"]["ruff"]["target-version"] == "py" + oldest.replace(".", "")


def test_the_core_dependencies_leave_the_desk_packages_to_the_extras() -> None:
    core = " ".join(PYPROJECT["project"]["dependencies"])
    extras = PYPROJECT["project"]["optional-dependencies"]
    for name in DESK_ONLY:
        assert name not in core
    assert "gpsnav[sim]" in extras["test"] and "gpsnav[test]" in extras["dev"]
    assert any(d.startswith("mavsdk>=4") and "<5" in d for d in extras["test"])


BLOCK = f"""
import sys
from importlib.abc import MetaPathFinder

class NotInstalled(MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {DESK_ONLY!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}} (blocked by the test)")
        return None

sys.meta_path.insert(0, NotInstalled())
for name in list(sys.modules):
    if name.split(".")[0] in {DESK_ONLY!r}:
        del sys.modules[name]
from gpsnav.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_gpsnav_run_works_without_the_extras(tmp_path: Path) -> None:
    # as far as a run goes without an autopilot: config, mission, link and NMEA source open,
    # then the clear error that no heartbeat came
    argv = ["run", "--mission", str(ROOT / "gpsnav" / "data" / "khartoum.waypoints"),
            "--nmea", str(ROOT / "tests" / "data" / "nmea" / "mt3339.log"),
            "--connect", "udpin:127.0.0.1:0", "--heartbeat-timeout", "0.3", "-q"]  # fmt: skip
    done = subprocess.run(
        [sys.executable, "-c", BLOCK, *argv], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 2, done.stderr
    assert "no vehicle heartbeat" in done.stderr
    assert "ModuleNotFoundError" not in done.stderr


def test_gpsnav_sim_plot_without_the_extras_names_the_extra(tmp_path: Path) -> None:
    argv = ["sim", "-q", "--plot", str(tmp_path / "track.png")]
    done = subprocess.run(
        [sys.executable, "-c", BLOCK, *argv], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 2
    assert "pip install 'gpsnav[sim]'" in done.stderr
