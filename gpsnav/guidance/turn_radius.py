"""Online estimate of the vehicle's turn radius at the deflection limit, from its own turns.

The track law needs the vehicle's maximum curvature κ_max = 1 / r (r = turn radius at the
deflection limit) to turn a curvature into a byte, and r to plan flyable paths. The user
gives a prior (per vehicle type); this measures it.

Model: the path curvature is proportional to the byte offset x = 127 − duty (byte steps,
+ = right): κ = b · x [1/m], so r = 1 / (b · limit). That holds for a coordinated turn
(ω = d · ω_max, κ = ω / v) and, to 0.3 % at gpsnav's ±20 limit, for a bicycle
(κ = tan(d · δ_max) / L). Between two fixes the vehicle turns Δψ (rad, from the GPS
courses) over Δs = v̄ · Δt (m); when the commands that flew that interval were steady
(the last ``steady_fixes`` commands within one step of each other, |x̄| ≥ min_fraction ·
limit) the interval is a sample: b ≈ sign(x̄) · Δψ / (Δs · x̄). The samples are pooled as
a ratio of sums with the prior as pseudo-data worth ``prior_weight_deg`` of turning:

    b̂ = (A0 + Σ sign(x̄ᵢ) Δψᵢ) / (A0 / b0 + Σ Δsᵢ · |x̄ᵢ|),   A0 = prior weight (rad),

so the estimate starts at the prior and is dominated by the vehicle after a turn or two.
It stays at the prior until ``min_turned_deg`` of turning has been measured: a few short
corrections on a noisy course say nothing about r. GPS course noise averages out in Σ Δψ
(no sample is selected by its Δψ). A run of consecutive samples (one steady turn) adds the
least-squares slope of its courses on its Σ Δs · |x| times that sum, not its last course
minus its first: the endpoints' course noise would otherwise read straight into r
(docs/quality.md has the measurements behind both rules).

A banked turn's radius grows as V² (r = V² / (g tan φ)): with ``ref_speed_mps`` V_ref set,
each interval's Δs is counted as Δs · (V_ref / v̄)², the path that turns as much at V_ref,
so the estimate is of the radius at V_ref, and ``radius_at_m(V)`` is it times (V / V_ref)².

Pure: numbers in, numbers out. State: the last fix, the last commands, the two sums.
"""

from __future__ import annotations

import math
from collections import deque

from gpsnav.guidance.geodesy import wrap180
from gpsnav.pwm.duty import NEUTRAL_BYTE


class TurnRadiusEstimate:
    """Turn radius (m) at the deflection limit, from (course, speed, byte sent) per fix."""

    def __init__(
        self,
        prior_m: float,
        limit: int,
        *,
        prior_weight_deg: float = 10.0,
        min_fraction: float = 0.5,
        min_speed_mps: float = 1.5,
        steady_fixes: int = 3,
        max_gap_s: float = 1.0,
        dead_zone_steps: float = 0.0,
        min_turned_deg: float = 30.0,
        ref_speed_mps: float | None = None,
    ) -> None:
        if not (math.isfinite(prior_m) and prior_m > 0.0) or limit <= 0:
            raise ValueError(f"prior radius must be > 0 m and limit > 0, got {prior_m}, {limit}")
        if not 0.0 <= dead_zone_steps < limit:
            raise ValueError(f"dead zone {dead_zone_steps} steps outside 0..{limit}")
        self.limit = limit
        self.dead_zone_steps = dead_zone_steps
        """Byte offsets up to this do not turn the vehicle (ArduPilot's RCn_DZ): the model is
        κ = b · (|x| − dead zone), the radius is at the limit's offset beyond it."""
        self._span = limit - dead_zone_steps  # the offsets that turn it, up to the limit
        self.prior_m = prior_m
        self.min_fraction = min_fraction
        self.min_speed_mps = min_speed_mps
        self.max_gap_s = max_gap_s
        self.min_turned_deg = min_turned_deg
        if ref_speed_mps is not None and not ref_speed_mps > 0.0:
            raise ValueError(f"reference speed must be > 0 m/s, got {ref_speed_mps}")
        self.ref_speed_mps = ref_speed_mps
        """The speed (m/s) the radius is estimated at, the radius ∝ V² (a banked turn's);
        None: a radius that does not depend on the speed (a bicycle's)."""
        a0 = math.radians(prior_weight_deg)
        b0 = 1.0 / (prior_m * self._span)  # curvature per byte step (1/m)
        self._angle_rad = a0  # Σ sign(x) Δψ, with the prior's pseudo-angle
        self._dist_steps = a0 / b0  # Σ Δs · |x| (m · steps), with the prior's
        self._last: tuple[float, float, float] | None = None  # (time_s, course_deg, speed)
        self._commands: deque[int] = deque(maxlen=steady_fixes)  # offsets sent, oldest first
        self.samples = 0
        """Intervals used so far."""
        self._turned_rad = 0.0  # Σ sign(x) Δψ of the closed runs, without the prior's
        self._run = _Run()  # the run of consecutive samples going on

    @property
    def radius_m(self) -> float:
        """Current estimate (m) of the turn radius at the deflection limit (at ``ref_speed_mps``
        with one)."""
        run_rad = self._run.turned_rad()  # (once: the law reads this several times a fix)
        angle_rad = self._angle_rad + run_rad
        if angle_rad <= 0.0 or math.degrees(self._turned_rad + run_rad) < self.min_turned_deg:
            return self.prior_m
        return (self._dist_steps + self._run.z) / (angle_rad * self._span)

    def radius_at_m(self, speed_mps: float | None) -> float:
        """The radius (m) at ``speed_mps`` (m/s): ``radius_m`` · (V / V_ref)² with a reference
        speed, else (or with no speed) ``radius_m``."""
        if self.ref_speed_mps is None or speed_mps is None:
            return self.radius_m
        return self.radius_m * (speed_mps / self.ref_speed_mps) ** 2

    @property
    def turned_deg(self) -> float:
        """Turning (deg) measured so far, the way the rudder turned (GPS course noise cancels
        in the sum)."""
        return math.degrees(self._turned_rad + self._run.turned_rad())

    def update(
        self, time_s: float, course_deg: float | None, speed_mps: float, duty: int | None
    ) -> None:
        """One fix (s, deg or None, m/s) and the byte sent in answer to it (None: not steering).

        The interval from the previous fix to this one is a sample if the commands before
        it were steady, large enough and sent while moving fast enough for a clean course.
        """
        last, self._last = self._last, None
        if course_deg is None or speed_mps < self.min_speed_mps:
            self._commands.clear()
            return
        self._last = (time_s, course_deg, speed_mps)
        if last is not None and 0.0 < time_s - last[0] <= self.max_gap_s:
            self._sample(last, time_s, course_deg, speed_mps)
        if duty is None:
            self._commands.clear()
        else:
            self._commands.append(NEUTRAL_BYTE - duty)

    def _sample(
        self, last: tuple[float, float, float], time_s: float, course_deg: float, speed_mps: float
    ) -> None:
        cmds = self._commands
        if len(cmds) < (cmds.maxlen or 1) or max(cmds) - min(cmds) > 1:
            return
        x = sum(cmds) / len(cmds)
        x = math.copysign(max(0.0, abs(x) - self.dead_zone_steps), x)  # the offset that turns
        if abs(x) < self.min_fraction * self._span:
            return
        dpsi_rad = math.radians(wrap180(course_deg - last[1]))
        mean_mps = 0.5 * (speed_mps + last[2])
        ds_m = mean_mps * (time_s - last[0])
        if self.ref_speed_mps is not None:  # the path that turns as much at V_ref
            ds_m *= (self.ref_speed_mps / mean_mps) ** 2
        run = self._run
        if run.end_s != last[0] or run.sign != (x > 0):  # not the run's next interval
            self._close_run()
            run = self._run = _Run(sign=x > 0)
        run.add(time_s, dpsi_rad if x > 0 else -dpsi_rad, ds_m * abs(x))
        self.samples += 1

    def _close_run(self) -> None:
        turned = self._run.turned_rad()
        self._angle_rad += turned
        self._turned_rad += turned
        self._dist_steps += self._run.z


class _Run:
    """Consecutive samples (one steady turn): the turning of the run is the least-squares
    slope of the course ψ_j (rad, the way the rudder turns) on z_j = Σ Δs·|x| (m·steps) times
    the run's z, not its last course minus its first. With white course noise σ on n fixes
    that is σ·√(12/n) of the run's turning instead of σ·√2 (the fake boat's 90° turn: ~80
    fixes at σ ≈ 1°, 1.4° → 0.4°)."""

    def __init__(self, sign: bool = True) -> None:
        self.sign = sign
        self.end_s = math.nan  # time (s) of its last fix
        self.z = 0.0  # its Σ Δs·|x| (m·steps)
        self._psi = 0.0  # course (rad) at its last fix, from its first
        self._n, self._sz, self._sp, self._szz, self._szp = 1, 0.0, 0.0, 0.0, 0.0

    def add(self, time_s: float, dpsi_rad: float, dz: float) -> None:
        """One more interval: turned ``dpsi_rad`` over ``dz`` (m·steps), ending at ``time_s``."""
        self.end_s = time_s
        self.z += dz
        self._psi += dpsi_rad
        self._n += 1
        self._sz += self.z
        self._sp += self._psi
        self._szz += self.z * self.z
        self._szp += self.z * self._psi

    def turned_rad(self) -> float:
        """The run's turning (rad): the fitted slope × its z; 0 before its first interval."""
        n = self._n
        szz = self._szz - self._sz * self._sz / n
        if n < 2 or szz <= 0.0:
            return 0.0
        return (self._szp - self._sz * self._sp / n) / szz * self.z


FULL_LOCK_STEER_DEG = 35.0
"""Steering lock (deg) assumed at 100 % steering when a full-lock radius is scaled down to
the deflection limit: ArduPilot SITL's Rover model's (SIM_Rover max_wheel_turn) and the fake
rover's. A bicycle's tan makes the scaled radius exact for that lock and wider than the truth
for SITL's model (10.0 m for its 8.1 m at gpsnav's limit): a prior that errs wide."""


def radius_at_limit_m(
    full_lock_radius_m: float, fraction: float, lock_deg: float = FULL_LOCK_STEER_DEG
) -> float:
    """The turn radius (m) at ``fraction`` (0..1] of full steering, from the radius at 100 %
    (ArduPilot Rover's TURN_RADIUS, m), for a bicycle steered in proportion:
    r = r_full · tan(δ) / tan(fraction · δ), δ = ``lock_deg``."""
    if not (full_lock_radius_m > 0.0 and 0.0 < fraction <= 1.0 and 0.0 < lock_deg < 90.0):
        raise ValueError(f"bad full-lock radius {full_lock_radius_m} m or fraction {fraction}")
    lock = math.radians(lock_deg)
    return full_lock_radius_m * math.tan(lock) / math.tan(fraction * lock)
