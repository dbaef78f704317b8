"""Config: defaults in one place, TOML over them, clear errors naming the file and key."""

from __future__ import annotations

import contextlib
import dataclasses
import io
from pathlib import Path
from typing import Any

import pytest

from gpsnav.cli import build_parser, config_from_args, main
from gpsnav.config import Config, ConfigError, load_config
from gpsnav.guidance.law import GuidanceParams
from gpsnav.pwm.servo import ServoChannel
from gpsnav.tunable import Tunable, spec_of


def test_defaults() -> None:
    c = Config()
    assert (c.source_system, c.source_component, c.rate_hz) == (255, 191, 10.0)
    assert c.channel is None and c.servo is None  # taken from the vehicle at start
    assert c.guidance.reach_radius_m == 3.0
    d = c.with_output_defaults()
    assert (d.channel, d.servo.trim_us if d.servo else None) == (1, 1500)


def test_toml_overrides_defaults(tmp_path: Path) -> None:
    f = tmp_path / "nav.toml"
    f.write_text(
        'channel = 4\nrate_hz = 20.0\n[guidance]\ngain = 0.8\nbearing = "paper"\n'
        "[servo]\nreversed = true\n"
    )
    c = load_config(f)
    assert (c.channel, c.rate_hz) == (4, 20.0)
    assert (c.guidance.gain, c.guidance.bearing, c.guidance.reach_radius_m) == (0.8, "paper", 3.0)
    assert c.servo.reversed and c.servo.max_us == 1900


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("chanel = 2\n", "unknown key(s) chanel"),
        ("[guidance]\ngian = 1\n", "[guidance]: unknown key(s) gian"),
        ("channel = 40\n", "channel = 40: not 1..18"),
        ("[guidance]\nbearing = 'flat'\n", "bearing must be one of"),
        ("channel = \n", "not valid TOML"),
        ("throttle_channel = 3\n", "needs throttle_pwm_us"),
        ("guidance = 3\n", "must be a table"),
    ],
)
def test_bad_files_are_refused_by_name(tmp_path: Path, text: str, needle: str) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_config(f)
    assert needle in str(err.value)
    assert "bad.toml" in str(err.value)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "nope.toml")


# --- one place: the CLI is built from Config's metadata ------------------------------------


def _all_fields() -> list[tuple[str, dataclasses.Field[Any], Tunable | None, Any]]:
    """(dotted name, field, spec, default) of every Config field and of its nested tables."""
    out = []
    for cls, prefix in ((Config, ""), (GuidanceParams, "guidance."), (ServoChannel, "servo.")):
        defaults = cls()
        for f in dataclasses.fields(cls):
            out.append((prefix + f.name, f, spec_of(f), getattr(defaults, f.name)))
    return out


def _help(command: str) -> str:
    """``gpsnav COMMAND --help`` as one line (argparse wraps at the terminal width)."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit):
        build_parser().parse_args([command, "--help"])
    return " ".join(out.getvalue().split())


@pytest.mark.parametrize("name", [n for n, *_ in _all_fields() if not n.startswith("servo.")])
def test_every_config_field_has_a_flag_or_a_reason_and_help_shows_its_default(name: str) -> None:
    _, f, spec, default = next(x for x in _all_fields() if x[0] == name)
    assert spec is not None, f"{name}: declare it with gpsnav.tunable.tunable(...)"
    if spec.flag is None:
        assert spec.no_flag and len(spec.no_flag) > 10, f"{name}: say why it has no flag"
        return
    for command in spec.commands:
        body = _help(command).split("options:", 1)[1]
        at = body.index(f"{spec.flag} ")
        shown = body[body.index("(default: ", at) :]
        assert shown.startswith(f"(default: {spec.default_shown(default)}"), (command, name)
        if spec.units and spec.default_text is None:
            assert shown.startswith(f"(default: {spec.default_shown(default)} {spec.units}")
    if isinstance(default, float) and spec.default_text is None:
        assert spec.default_shown(default) == f"{default:g}"


def test_servo_table_is_file_only_and_the_sim_defaults_are_shown() -> None:
    assert spec_of(next(f for f in dataclasses.fields(Config) if f.name == "servo")).no_flag
    sim = _help("sim")
    for text in ("(default: 1800 s)", "(default: rover)", "(default: mavlink)", "(default: 1)"):
        assert text in sim
    assert "(default: udpin:0.0.0.0:14550)" in _help("run")


def test_flags_override_the_file_and_reach_the_nested_tables(tmp_path: Path) -> None:
    f = tmp_path / "nav.toml"
    f.write_text("rate_hz = 20.0\nresume = true\n[guidance]\ngain = 0.8\ndead_band_deg = 2.0\n")
    argv = ["sim", "--config", str(f), "--gain", "0.6", "--radius", "5", "--no-resume"]
    c = config_from_args(build_parser().parse_args([*argv, "--sysid", "254", "--arm"]))
    assert (c.rate_hz, c.resume, c.arm, c.source_system) == (20.0, False, True, 254)
    assert (c.guidance.gain, c.guidance.reach_radius_m, c.guidance.dead_band_deg) == (0.6, 5, 2)
    assert config_from_args(build_parser().parse_args(["sim"])) == Config()


@pytest.mark.parametrize(
    ("changes", "needle"),
    [
        ({"rate_hz": 0.0}, "rate_hz = 0.0: not > 0 Hz"),
        ({"turn_error_deg": 0.0}, "turn_error_deg = 0.0: not (0, 180] deg"),
        ({"switch_channel": 19}, "switch_channel = 19: not 1..18"),
        ({"throttle_pwm_us": 2300}, "throttle_pwm_us = 2300: not 800..2200 µs"),
        ({"source_component": 0}, "source_component = 0: not 1..255"),
        ({"release_repeats": 0}, "release_repeats = 0: not >= 1"),
    ],
)
def test_ranges_come_from_the_metadata(changes: dict[str, Any], needle: str) -> None:
    with pytest.raises(ConfigError) as err:
        Config(**changes)
    assert needle in str(err.value)


@pytest.mark.parametrize(
    ("changes", "needle"),
    [
        ({"gain": 0.0}, "gain = 0.0: not > 0 byte/deg"),
        ({"dead_band_deg": 180.0}, "dead_band_deg = 180.0: not [0, 180) deg"),
        ({"limit": 128}, "limit = 128: not 0..127 byte steps"),
        ({"reach_area": "square"}, "reach_area must be one of ('circle', 'box')"),
    ],
)
def test_guidance_ranges_come_from_the_metadata(changes: dict[str, Any], needle: str) -> None:
    with pytest.raises(ValueError) as err:
        GuidanceParams(**changes)
    assert needle in str(err.value)


def test_a_cli_flag_out_of_range_is_a_clear_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sim", "--rate", "0"]) == 2
    assert "rate_hz = 0.0: not > 0 Hz" in capsys.readouterr().err
