"""Config: defaults in one place, TOML over them, clear errors naming the file and key."""

from __future__ import annotations

from pathlib import Path

import pytest

from gpsnav.config import Config, ConfigError, load_config


def test_defaults() -> None:
    c = Config()
    assert (c.source_system, c.source_component, c.rate_hz) == (255, 190, 10.0)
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
        ("channel = 40\n", "RC channels are 1..18"),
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
