"""A bank-steered vehicle's roll response, and the lead of a fix on it.

Where the stick commands a bank (ArduPlane FBWA/FBWB/CRUISE, PX4 fixed wing
STABILIZED/ALTCTL), the bank does not follow the stick at once: the autopilot's roll
controller (ArduPlane ``AP_RollController::get_servo_out``, PX4's fixed-wing roll controller)
asks for the roll rate

    p = clamp((φ_d − φ) / τ, ±p_max)   [deg/s]

from the bank error (deg), with τ = RLL2SRV_TCONST / FW_R_TC (s) and p_max = RLL2SRV_RMAX /
FW_R_RMAX (deg/s; 0 = none), read at start. A large step is therefore a ramp at p_max until
|φ_d − φ| = p_max · τ, then a first-order decay with τ (``RollResponse.step``). The ground
curvature follows the bank, κ = tan φ / (tan φ_m · r_g) [1/m] (φ_m the bank at the deflection
limit, r_g the ground radius there: gpsnav.guidance.track_hold ``Rudder``).

The law's fix is led (``Lead.at``) on the arc of the last byte's curvature by ``lead_s``
(GPS latency plus the link's) and, on a bank stick whose response is known, by the course's
delay behind a step of the bank demand to the bank limit φ_m:

    D = ∫₀^∞ (1 − tan φ(t) / tan φ_m) dt   [s]   (``course_delay_s``)

the turn a step to φ_m makes lags the turn at φ_m from the step on by D · V · κ_m. A
first-order bank without a rate limit gives D ≈ τ; ArduPlane SITL's plane.parm (τ 0.25 s,
p_max 90 °/s) at φ_m 60° gives 0.50 s, at 30° 0.28 s. (SITL's bank itself answers ~0.16 s
late and then settles faster than τ, but its course lags a steady 60° turn by 0.39–0.52 s:
tests/test_sitl_plane_roll.py.) Pure: numbers in, numbers out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gpsnav.guidance.track_follow import offset

DELAY_STEP_S = 0.01
"""Integration step (s) of ``course_delay_s`` (τ ≥ 0.1 s: ≥ 10 steps per τ)."""
DELAY_SETTLED = 1e-3
"""``course_delay_s`` stops once the bank is within this fraction of the demand."""
DELAY_MAX_STEPS = 10_000
"""... or after this many steps (100 s), whatever the response."""
MAX_BANK_DEG = 85.0
"""A bank (deg) the delay is computed at most for: tan φ stays finite."""


@dataclass(frozen=True)
class RollResponse:
    """An autopilot's roll response to a bank demand (module doc)."""

    tau_s: float
    """Time constant (s) from demanded to achieved bank (RLL2SRV_TCONST, FW_R_TC)."""
    rate_max_dps: float | None = None
    """Largest roll rate (deg/s) the controller asks for (RLL2SRV_RMAX, FW_R_RMAX); None: no
    limit."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.tau_s) and self.tau_s > 0.0):
            raise ValueError(f"roll time constant {self.tau_s!r} s: must be > 0")
        if self.rate_max_dps is not None and not self.rate_max_dps > 0.0:
            raise ValueError(f"roll rate limit {self.rate_max_dps!r} deg/s: must be > 0 or None")

    def step(self, bank_deg: float, demand_deg: float, dt_s: float) -> float:
        """The bank (deg) ``dt_s`` (s) after ``bank_deg`` under a steady ``demand_deg``: the
        ramp at the rate limit while the error is above rate_max · τ, then exp(−t / τ)."""
        error = demand_deg - bank_deg
        cap = self.rate_max_dps
        if cap is not None and abs(error) > cap * self.tau_s:
            ramp_s = min(dt_s, (abs(error) - cap * self.tau_s) / cap)
            bank_deg += math.copysign(cap * ramp_s, error)
            dt_s -= ramp_s
        return demand_deg + (bank_deg - demand_deg) * math.exp(-dt_s / self.tau_s)


def course_delay_s(response: RollResponse, bank_deg: float) -> float:
    """The course's delay (s) behind a step of the bank demand from 0 to ``bank_deg`` (deg):
    D = ∫ (1 − tan φ(t) / tan φ_d) dt, the time by which the turn made lags a turn at φ_d
    from the step on (κ ∝ tan φ), integrated in DELAY_STEP_S steps until the bank is within
    DELAY_SETTLED of the demand. A first-order bank without a rate limit gives ≈ τ."""
    if bank_deg <= 0.0:
        return 0.0
    tan_d = math.tan(math.radians(min(bank_deg, MAX_BANK_DEG)))
    phi = delay = 0.0
    for _ in range(DELAY_MAX_STEPS):
        nxt = response.step(phi, bank_deg, DELAY_STEP_S)
        delay += (1.0 - math.tan(math.radians(0.5 * (phi + nxt))) / tan_d) * DELAY_STEP_S
        phi = nxt
        if bank_deg - phi < DELAY_SETTLED * bank_deg:
            break
    return delay


def roll_out_s(response: RollResponse, bank_deg: float) -> float:
    """The turn (as time at ``bank_deg``, s) a roll-out from ``bank_deg`` (deg) to level
    still makes: ∫ tan φ(t) / tan φ_0 dt, integrated as ``course_delay_s``. A first-order
    bank without a rate limit gives ≈ τ; a rate-limited one less (tan is steepest at the
    bank the roll-out begins from), where a roll-in's delay is more."""
    if bank_deg <= 0.0:
        return 0.0
    tan_0 = math.tan(math.radians(min(bank_deg, MAX_BANK_DEG)))
    phi, turned = min(bank_deg, MAX_BANK_DEG), 0.0
    for _ in range(DELAY_MAX_STEPS):
        nxt = response.step(phi, 0.0, DELAY_STEP_S)
        turned += math.tan(math.radians(0.5 * (phi + nxt))) / tan_0 * DELAY_STEP_S
        phi = nxt
        if phi < DELAY_SETTLED * bank_deg:
            break
    return turned


class Lead:
    """The fix led by the vehicle's latencies (module doc). State: the horizons (s), the
    roll-in's and the roll-out's, fixed once the stick and its roll response are known
    (``set_roll``)."""

    def __init__(self, lead_s: float) -> None:
        self.lead_s = lead_s
        """GPS latency plus the link's and servo's (s): every vehicle's lead."""
        self.horizon_s = lead_s
        """How far ahead (s) the fix is led: lead_s, plus on a bank stick with a known roll
        response the course's delay behind a step to its bank limit (``course_delay_s``)."""
        self.out_s = lead_s
        """How long (s) before a turn's end its roll-out begins: lead_s, plus on a bank stick
        with a known roll response the turn its roll-out from the limit still makes
        (``roll_out_s``)."""

    def set_roll(self, bank_limit_deg: float, response: RollResponse | None) -> None:
        """A bank stick whose limit banks ``bank_limit_deg`` (deg), rolling as ``response``
        (None: unknown, a rudder's lead)."""
        roll_s = 0.0 if response is None else course_delay_s(response, bank_limit_deg)
        self.horizon_s = self.lead_s + roll_s
        self.out_s = self.lead_s + (
            0.0 if response is None else roll_out_s(response, bank_limit_deg)
        )

    def at(
        self, lat: float, lon: float, course_deg: float, speed_mps: float, kappa: float
    ) -> tuple[tuple[float, float], float]:
        """The led position (deg, deg) and course (deg) of a fix (deg, deg, deg, m/s): on the
        arc of ``kappa`` (1/m), the curvature the last byte commands, ``horizon_s`` ahead."""
        turn_deg = math.degrees(kappa * speed_mps * self.horizon_s)
        led = offset(lat, lon, course_deg + 0.5 * turn_deg, speed_mps * self.horizon_s)
        return led, course_deg + turn_deg
