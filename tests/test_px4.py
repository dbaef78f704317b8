"""PX4's modes, parameters and output choice (pure; the SIH tests check them on the real PX4)."""

from __future__ import annotations

import struct

import pytest

from gpsnav.config import Config, ConfigError
from gpsnav.link.params import param_value
from gpsnav.service import px4
from gpsnav.service.vehicle_setup import choose_px4_outputs, steer_block

PX4_AUTOPILOT, ROVER, PLANE = 12, 10, 1
ARMED = 128 | 1


@pytest.mark.parametrize(
    ("custom_mode", "name"),
    [(50593792, "AUTO.LOITER"), (65536, "MANUAL"), (2 << 16, "ALTCTL"), (7 << 16, "STABILIZED"),
     (4 << 16 | 2 << 24, "AUTO.TAKEOFF"), (6 << 16, "OFFBOARD"), (42 << 16, "42.0")],
)  # fmt: skip
def test_mode_names_from_custom_mode(custom_mode: int, name: str) -> None:
    assert px4.mode_name(custom_mode) == name


def test_mode_numbers_round_trip_and_list_the_names() -> None:
    for name in ("MANUAL", "ALTCTL", "AUTO.LOITER", "auto.takeoff", "LOITER"):
        main, sub = px4.mode_numbers(name)
        assert px4.mode_name(px4.custom_mode(main, sub)).endswith(name.upper())
    with pytest.raises(ValueError, match="not a PX4 mode .*AUTO.MISSION"):
        px4.mode_numbers("HOLD")


def test_standby_rule_for_px4_modes() -> None:
    manual, posctl, loiter = 1 << 16, 3 << 16, 50593792
    assert steer_block(ROVER, PX4_AUTOPILOT, ARMED, manual) is None
    assert steer_block(PLANE, PX4_AUTOPILOT, ARMED, 2 << 16) is None  # ALTCTL: roll stick
    assert "POSCTL" in (steer_block(ROVER, PX4_AUTOPILOT, ARMED, posctl) or "")
    assert "AUTO.LOITER" in (steer_block(PLANE, PX4_AUTOPILOT, ARMED, loiter) or "")
    assert "disarmed" in (steer_block(ROVER, PX4_AUTOPILOT, 1, manual) or "")


def as_px4_int(n: int) -> float:
    """An INT32 parameter as PX4 sends it: its bytes in the float's place."""
    return float(struct.unpack("<f", struct.pack("<i", n))[0])


def test_px4_integer_parameters_are_decoded_bytewise() -> None:
    assert param_value(as_px4_int(1), 6, bytewise=True) == 1.0
    assert param_value(as_px4_int(-1), 6, bytewise=True) == -1.0
    assert param_value(0.5, 9, bytewise=True) == 0.5  # REAL32 as it is
    assert param_value(3.0, 6, bytewise=False) == 3.0  # ArduPilot casts


SIH_DEFAULTS = {"COM_RC_IN_MODE": 1, "RC_CHAN_CNT": 0, "RC_MAP_ROLL": 0, "RC_MAP_THROTTLE": 0}
RC_SET_UP = {"COM_RC_IN_MODE": 0, "RC_CHAN_CNT": 4, "RC_MAP_ROLL": 1, "RC_MAP_THROTTLE": 3,
             "RC1_MIN": 1000, "RC1_TRIM": 1500, "RC1_MAX": 2000, "RC1_REV": -1}  # fmt: skip


def test_out_of_the_box_px4_takes_manual_control() -> None:
    out = choose_px4_outputs(Config(), ROVER, SIH_DEFAULTS)
    assert out.kind == "manual-control"
    assert any("COM_RC_IN_MODE = 1" in n for n in out.notes)


def test_px4_set_up_for_rc_takes_the_override_on_rc_map_roll() -> None:
    out = choose_px4_outputs(Config(throttle_pwm_us=1700), PLANE, RC_SET_UP)
    assert (out.kind, out.channel, out.throttle_channel) == ("rc-override", 1, 3)
    assert out.hold == ()  # no other stick mapped here
    assert (out.servo.min_us, out.servo.max_us, out.servo.reversed) == (1000, 2000, True)


@pytest.mark.parametrize(
    ("output", "params", "says"),
    [("rc-override", SIH_DEFAULTS, "set COM_RC_IN_MODE = 0 (or 2, 3), RC_MAP_ROLL"),
     ("auto", {**SIH_DEFAULTS, "COM_RC_IN_MODE": 0}, "set COM_RC_IN_MODE = 1"),
     ("auto", {**SIH_DEFAULTS, "COM_RC_IN_MODE": 4}, "set COM_RC_IN_MODE = 1"),
     ("manual-control", {**RC_SET_UP, "COM_RC_IN_MODE": 0}, "set COM_RC_IN_MODE = 1")],
)  # fmt: skip
def test_when_px4_would_ignore_the_output_the_error_names_the_parameter(
    output: str, params: dict[str, float], says: str
) -> None:
    with pytest.raises(ConfigError, match=says.replace("(", r"\(").replace(")", r"\)")):
        choose_px4_outputs(Config(output=output), ROVER, params)


def test_manual_control_release_note_reads_the_failsafe() -> None:
    note = px4.release_note({"COM_RC_LOSS_T": 0.5, "NAV_RCL_ACT": 2, "COM_FAIL_ACT_T": 5.0})
    assert "0.5 s" in note and "5 s" in note and "Return" in note


def test_rc_override_to_px4_holds_its_other_sticks_centred() -> None:
    params = {**RC_SET_UP, "RC_MAP_PITCH": 2, "RC_MAP_YAW": 4}
    out = choose_px4_outputs(Config(), ROVER, params)
    assert out.kind == "rc-override" and dict(out.hold) == {2: 1500, 4: 1500, 3: 1500}


@pytest.mark.parametrize(
    ("bank_deg", "params", "limit", "phi_deg"),
    [(30.0, {"FW_MAN_R_MAX": 45.0, "FW_R_LIM": 50.0}, 84, 29.8),  # 127 · 30 / 45 = 84.7
     (60.0, {"FW_MAN_R_MAX": 45.0, "FW_R_LIM": 50.0}, 127, 45.0),  # the stick's full scale
     (60.0, {"FW_MAN_R_MAX": 55.0, "FW_R_LIM": 40.0}, 92, 39.8),  # never above FW_R_LIM
     (30.0, {"FW_MAN_R_MAX": 45.0}, 84, 29.8)],  # FW_R_LIM unread: the stick's scale only
)  # fmt: skip
def test_a_px4_fixed_wing_in_altctl_is_limited_as_a_bank_from_fw_man_r_max_and_fw_r_lim(
    bank_deg: float, params: dict[str, float], limit: int, phi_deg: float
) -> None:
    config = Config(law="track", bank_limit_deg=bank_deg)
    for mode in ("ALTCTL", "STABILIZED"):
        out = choose_px4_outputs(config, PLANE, {**SIH_DEFAULTS, **params}, mode)
        assert out.bank is not None, out.notes
        assert (out.bank[0], round(out.bank[1], 1)) == (limit, phi_deg)
        assert any(n.startswith(f"bank limit {phi_deg:.1f}° on the roll stick") for n in out.notes)


@pytest.mark.parametrize(
    ("config", "mav_type", "mode", "params"),
    [(Config(law="track"), PLANE, "MANUAL", {"FW_MAN_R_MAX": 45.0}),  # the ailerons direct
     (Config(law="track"), PLANE, "ALTCTL", {}),  # FW_MAN_R_MAX unread
     (Config(law="paper"), PLANE, "ALTCTL", {"FW_MAN_R_MAX": 45.0}),  # the paper's law
     (Config(law="track"), ROVER, "MANUAL", {"FW_MAN_R_MAX": 45.0})],
)  # fmt: skip
def test_px4_keeps_the_papers_limit_where_the_stick_commands_no_bank(
    config: Config, mav_type: int, mode: str, params: dict[str, float]
) -> None:
    assert choose_px4_outputs(config, mav_type, {**SIH_DEFAULTS, **params}, mode).bank is None
