"""Unattended on a companion computer: the systemd unit and the example config in deploy/,
and every ``gpsnav run`` flag reachable from the config file."""

from __future__ import annotations

import configparser
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from gpsnav.cli import config_flags
from gpsnav.config import Config, load_config

REPO = Path(__file__).resolve().parents[1]
UNIT = REPO / "deploy" / "gpsnav.service"
EXAMPLE = REPO / "deploy" / "gpsnav.toml"
STATE_DIR = "/var/lib/gpsnav"

CLI_ONLY = {
    "--help": "argparse's own",
    "--config": "names the config file itself",
    "--verbose": "a shortcut of log_level (-v -v = debug)",
    "--quiet": "a shortcut of log_level (warning)",
}
"""``gpsnav run`` flags with no Config field, each with the reason."""


def unit() -> configparser.ConfigParser:
    parser = configparser.ConfigParser(interpolation=None, strict=True)
    parser.optionxform = str  # type: ignore[assignment,method-assign]  # keys as systemd's
    parser.read_string(UNIT.read_text(encoding="utf-8"))
    return parser


def test_every_run_flag_is_a_config_field_or_cli_only_with_a_reason() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "gpsnav.cli", "run", "--help"],
        capture_output=True, text=True, timeout=30, check=True,
    )  # fmt: skip
    shown = set(re.findall(r"^\s+(?:-\w, )?(--[a-z0-9-]+)", proc.stdout, re.MULTILINE))
    from_config = {spec.flag for _, _, spec in config_flags("run")}
    assert from_config <= shown  # every Config flag is in --help
    assert shown - from_config == set(CLI_ONLY), shown - from_config
    assert "--json" in from_config and "--speed" in from_config


def test_the_example_config_loads_with_gpsnavs_loader() -> None:
    c = load_config(EXAMPLE)
    assert c.connect == "/dev/serial0" and c.baud == 921600
    assert c.speed_mps == 2.0 and c.law == "track" and not c.arm and c.set_mode is None
    assert c.speed.kp == 0.2 and c.guidance.reach_radius_m == 3.0
    # the service may write only its StateDirectory (ProtectSystem=strict)
    for path in (c.telemetry_csv, c.tlog, c.summary_json):
        assert path is not None and path.startswith(STATE_DIR + "/"), path
    assert c != Config()


def test_the_unit_runs_gpsnav_with_the_config_restarts_on_failure_and_logs_to_the_journal() -> None:
    u = unit()
    s = u["Service"]
    assert s["ExecStart"].endswith("/gpsnav run --config /etc/gpsnav/gpsnav.toml")
    assert s["Restart"] == "on-failure"
    assert s["StandardOutput"] == s["StandardError"] == "journal"
    assert s["User"] not in ("", "root") and "dialout" in s["SupplementaryGroups"]
    assert s["KillSignal"] == "SIGTERM"  # gpsnav releases the servo on SIGTERM
    assert "/var/lib/" + s["StateDirectory"] == STATE_DIR == s["WorkingDirectory"]
    assert "network.target" in u["Unit"]["After"].split()
    assert u["Install"]["WantedBy"] == "multi-user.target"


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="no systemd-analyze")
def test_systemd_analyze_verifies_the_unit(tmp_path: Path) -> None:
    # the unit as installed, with this environment's gpsnav for /opt/gpsnav's (verify checks
    # that the program exists)
    gpsnav = Path(sys.executable).parent / "gpsnav"
    text = UNIT.read_text(encoding="utf-8").replace("/opt/gpsnav/bin/gpsnav", str(gpsnav))
    copy = tmp_path / "gpsnav.service"
    copy.write_text(text, encoding="utf-8")
    proc = subprocess.run(
        ["systemd-analyze", "verify", str(copy)], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0, proc.stderr
    assert "gpsnav.service" not in proc.stderr, proc.stderr
