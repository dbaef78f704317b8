"""The fake vehicle's RC input and servo output: the pilot's sticks, RC_CHANNELS_OVERRIDE with
its RC_OVERRIDE_TIME lapse, and the RCn → SERVOn mixing with mode and arming (SPEC §3).
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable
from typing import Any

from fake_vehicle.model import GRAVITY_MPS2, Profile
from gpsnav.pwm.servo import ServoChannel

NUM_RC = 18
"""RC input channels (RC_CHANNELS_OVERRIDE has 18)."""
NUM_SERVO = 16
"""Servo outputs (SERVO_OUTPUT_RAW has 16); RCn/SERVOn params exist for n = 1..8."""
NUM_PARAM_CHANNELS = 8

RC_STEERED_MODES: dict[str, frozenset[str]] = {
    "rover": frozenset({"MANUAL", "ACRO", "STEERING"}),
    "plane": frozenset(
        {"MANUAL", "STABILIZE", "TRAINING", "ACRO", "FBWA", "FBWB", "CRUISE", "AUTOTUNE"}
    ),
}
"""Modes in which the pilot's (or the override's) RC steers; in others steering is neutral."""

PLANE_CIRCLING_MODES = frozenset({"LOITER", "RTL", "AUTO", "GUIDED", "CIRCLE"})
"""Plane modes in which ArduPlane flies its own circle (LOITER at the spot it was entered;
RTL, AUTO and GUIDED once there): the fake banks into a steady right-hand circle of
WP_LOITER_RAD there, as ArduPlane loiters clockwise."""

UINT16_MAX = 65535
_RELEASE_HIGH = 65534  # channels 9–18: release
_CHANNELS = operator.attrgetter(*(f"chan{ch}_raw" for ch in range(1, NUM_RC + 1)))
"""An RC_CHANNELS_OVERRIDE's 18 values, in channel order."""


def dead_zone_deflection(rc: ServoChannel, us: int, dead_zone_us: int) -> float:
    """ArduPilot's pwm_to_angle_dz: RC µs → deflection −1 … 1 (above trim +), 0 within
    ``dead_zone_us`` of trim, linear from the zone's edge to min / max (clamped)."""
    z = dead_zone_us
    if us > rc.trim_us + z:
        return min(1.0, (us - rc.trim_us - z) / (rc.max_us - rc.trim_us - z))
    if us < rc.trim_us - z:
        return max(-1.0, (us - rc.trim_us + z) / (rc.trim_us - z - rc.min_us))
    return 0.0


class RcMixer:
    """RC in (pilot or override) → servo out (µs), cached until an input changes.

    ``outputs_live()`` says whether the vehicle drives its servos (armed, not rebooting);
    ``mode_name()`` is the current mode, which decides whether RC steers.
    """

    def __init__(
        self,
        profile: Profile,
        plane: bool,
        outputs_live: Callable[[], bool],
        mode_name: Callable[[], str],
    ) -> None:
        self.profile = profile
        self._plane = plane
        self._rc_steered = RC_STEERED_MODES["plane" if plane else "rover"]
        self._outputs_live = outputs_live
        self._mode_name = mode_name
        self.pilot_us = [1500] * NUM_RC
        """The pilot's sticks (µs), channel n at index n - 1."""
        self.overrides: dict[int, tuple[int, int, float]] = {}
        """channel → (pwm_us, sysid that set it, vehicle time s when set)."""
        self._cache: list[int | None] | None = None
        self.steer_dead_zone_us = 0
        """Rover and boat: RC steering within this (µs) of trim does not steer, beyond it the
        deflection starts from 0 (ArduPilot's RCn_DZ: 30 on SITL's Rover, which turns 8.1 m
        at 1579 µs and not at all at 1530 µs; the fake's default is 0, see docs/fake-vehicle.md)."""
        self.gcs_sysid = 255
        self.override_timeout_s = 3.0
        self.loiter_deflection = 0.0
        """A plane's roll output (−1 … 1, right +) that flies a circle of WP_LOITER_RAD at
        cruise speed: the bank of that turn over the roll stick's bank limit."""
        self._rudder_ch = self._roll_ch = 1
        self.throttle_ch = 3
        self._rc_cal: list[ServoChannel] = []
        self._servo_cal: list[ServoChannel] = []
        self.external_us: dict[int, int] = {}
        """Servo outputs (µs) driven by something other than the mixing (the servo
        controller of ``--servo-mcu``), reported as they are."""

    def apply_params(self, param: Callable[[str], float]) -> None:
        """Recompute what the hot path uses from the parameters (``param(name)`` → value)."""
        self.gcs_sysid = int(param("SYSID_MYGCS"))
        self.override_timeout_s = param("RC_OVERRIDE_TIME")
        self._roll_ch = int(param("RCMAP_ROLL"))
        self._rudder_ch = int(param("RCMAP_YAW")) if self._plane else self._roll_ch
        self.throttle_ch = int(param("RCMAP_THROTTLE"))
        default = ServoChannel()

        def channel(kind: str, n: int) -> ServoChannel:
            if n > NUM_PARAM_CHANNELS:
                return default
            return ServoChannel(
                int(param(f"{kind}{n}_MIN")),
                int(param(f"{kind}{n}_TRIM")),
                int(param(f"{kind}{n}_MAX")),
                bool(param(f"{kind}{n}_REVERSED")),
            )

        p = self.profile
        if self._plane and p.bank_limit_deg:
            # on the roll stick (eq. M3): ω = v / R = c · g · tan φ / v, φ = d · φ_max
            v_mps, radius_m = p.cruise_speed_mps, param("WP_LOITER_RAD")
            bank_deg = math.degrees(
                math.atan(v_mps**2 / (p.bank_turn_ratio * GRAVITY_MPS2 * radius_m))
            )
            self.loiter_deflection = min(1.0, bank_deg / p.bank_limit_deg)
        steer_dz = f"RC{self._roll_ch}_DZ"
        self.steer_dead_zone_us = 0 if self._plane else int(param(steer_dz))
        self._rc_cal = [channel("RC", n) for n in range(1, NUM_RC + 1)]
        self._servo_cal = [channel("SERVO", n) for n in range(1, NUM_SERVO + 1)]
        self._cache = None

    @property
    def bank_steering(self) -> bool:
        """A plane in a mode where the roll stick banks it (every RC-steered mode but MANUAL,
        as ArduPlane's FBWA, FBWB, CRUISE …): it turns on RCMAP_ROLL, not the rudder."""
        return self._plane and self._mode_name() != "MANUAL"

    @property
    def steer_ch(self) -> int:
        """The channel that turns the vehicle now: a plane's rudder (RCMAP_YAW) in MANUAL,
        its roll stick (RCMAP_ROLL) in the modes that bank it; a rover's RCMAP_ROLL."""
        return self._roll_ch if self.bank_steering else self._rudder_ch

    def invalidate(self) -> None:
        """An input, the mode, arming or a fault changed: compute outputs again when asked."""
        self._cache = None

    def accept_override(self, msg: Any, sysid: int, compid: int, now_s: float) -> bool:
        """Apply an RC_CHANNELS_OVERRIDE; False (nothing changed) when it is not accepted."""
        src = msg.get_srcSystem()
        if (
            src != self.gcs_sysid
            or msg.target_system != sysid
            or msg.target_component not in (compid, 0)
            or self.override_timeout_s == 0.0
        ):
            return False
        for ch, value in enumerate(_CHANNELS(msg), 1):
            if ch <= 8:
                if value == UINT16_MAX:
                    continue
                release = value == 0
            else:
                if value in (0, UINT16_MAX):
                    continue
                release = value == _RELEASE_HIGH
            if release:
                self.overrides.pop(ch, None)
            else:
                self.overrides[ch] = (value, src, now_s)
        return True

    def live_overrides(self, now_s: float) -> dict[int, tuple[int, int, float]]:
        """Overrides still in force, after RC_OVERRIDE_TIME of vehicle time (lapsed ones go)."""
        timeout = self.override_timeout_s
        if timeout == 0.0 and self.overrides:
            self.overrides.clear()
            self._cache = None
        elif timeout > 0.0 and self.overrides:
            for ch in [ch for ch, (_, _, t) in self.overrides.items() if now_s - t >= timeout]:
                del self.overrides[ch]
                self._cache = None
        return self.overrides

    def input_us(self, ch: int) -> int:
        """RC input (µs) of channel ``ch``: the override if one is live, else the pilot's."""
        ov = self.overrides.get(ch)
        return ov[0] if ov is not None else self.pilot_us[ch - 1]

    def output_us(self, ch: int) -> int:
        """Servo output (µs) of channel ``ch`` (1..16), cached until an input changes."""
        cache = self._cache
        if cache is None:
            cache = self._cache = [None] * NUM_SERVO
        us = cache[ch - 1]
        if us is None:  # each channel only when asked: most steps need two of sixteen
            us = cache[ch - 1] = self._compute_output_us(ch)
        return us

    def set_external(self, ch: int, pwm_us: int) -> None:
        """Servo output ``ch`` is driven from outside the mixing, at ``pwm_us`` now."""
        if self.external_us.get(ch) != pwm_us:
            self.external_us[ch] = pwm_us
            self._cache = None

    def _compute_output_us(self, ch: int) -> int:
        """Servo output (µs) of channel ``ch``: RC in (override or pilot) through RCn → SERVOn."""
        external = self.external_us.get(ch)
        if external is not None:
            return external
        servo = self._servo_cal[ch - 1]
        if not self._outputs_live():
            if ch == self.throttle_ch and not self.profile.throttle_driven:
                return servo.min_us
            return servo.trim_us
        mode = self._mode_name()
        if self._plane and ch == self.steer_ch and mode in PLANE_CIRCLING_MODES:
            return servo.deflection_to_us(self.loiter_deflection)
        if (ch == self.steer_ch or ch == self.throttle_ch) and mode not in self._rc_steered:
            return servo.trim_us  # a mode that does not take RC steering holds neutral and stops
        rc = self._rc_cal[ch - 1]
        us = self.input_us(ch)
        if ch == self.steer_ch and self.steer_dead_zone_us > 0:
            x = dead_zone_deflection(rc, us, self.steer_dead_zone_us)
        else:
            x = rc.us_to_deflection(us)
        if rc.reversed != servo.reversed:
            x = -x
        return servo.deflection_to_us(x)
