"""Speed in metres per second → throttle µs: a PI speed controller on the ground speed,
and the airspeed map of a plane's throttle stick. Pure: numbers in, numbers out.

The throttle is a forward fraction u ∈ [0, 1] of a throttle channel (ThrottleChannel):
0 = stopped at trim, 1 = full ahead at max; reverse is never commanded.

Ground vehicles (``SpeedController``), as ArduPilot's AR_AttitudeControl::
get_throttle_out_speed does it, one update per speed measurement (see S2):

    S1  v_d ← v_d,prev ± a_max · dt          demand slewed at a_max (m/s², ATC_ACCEL_MAX),
                                               from min(demand, v) at the first update
    S2  e   = v_d − v                          speed error (m/s), v the ground speed: the
                                               autopilot's estimate where it sends one
                                               (SpeedParams.velocity_rate_hz), else the GPS's
    S3  u_ff = k_ff · v_d                      feed-forward (k_ff: throttle fraction per m/s,
                                               CRUISE_THROTTLE / CRUISE_SPEED)
    S4  i  ← i + k_i · e · dt                  integrator, |i| ≤ i_max; frozen while u sits at
                                               a limit that e would push it further into (the
                                               anti-windup of AR_AttitudeControl's limit flags)
    S5  u  = clamp(u_ff + k_p · e + i, 0, 1)

A plane in ArduPlane FBWB or CRUISE (``AirspeedStick``) holds an airspeed itself: its
throttle stick is the demand, Plane::calc_airspeed_errors. ArduPlane reads the stick as a
whole percentage c from the channel's minimum plus its dead zone (RC_Channel::
pwm_to_range_dz, integer division; RC3_DZ is 30 µs on Plane by default) and asks for
min + (max − min) · c / 100 (AIRSPEED_MIN/MAX, whole m/s), at least AIRSPEED_STALL when set.
With e = RCn_MIN + RCn_DZ and M = RCn_MAX, so:

    A1  c  = clamp(round(100 · (v_d − v_min) / (v_max − v_min)), 0, 100)
    A2  µs = e + ⌈c · (M − e) / 100⌉ … e + ⌈(c + 1) · (M − e) / 100⌉ − 1 give c exactly
             (c = 0: e itself): the middle of that band is sent; a reversed channel mirrors it
    A3  v  = max(v_min + (v_max − v_min) · c / 100, v_stall)   the airspeed the plane holds

The demand is met to within half a step (v_max − v_min) / 200 (0.1 m/s for 10…30 m/s). It is
the *airspeed* v_d, not the ground speed: in wind the two differ by the wind along the track.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from gpsnav.tunable import check_ranges, tunable


@dataclass(frozen=True)
class SpeedParams:
    """The speed controller's knobs (the ``[speed]`` table); ArduPilot Rover's ATC_SPEED_*
    defaults, per throttle fraction (0..1 of trim → max)."""

    kp: float = tunable(
        0.2, help="k_p: throttle fraction per m/s of speed error (ATC_SPEED_P)", units="1/(m/s)",
        min=0, no_flag="a controller gain: set it in [speed] in --config",
    )  # fmt: skip
    """k_p (S5), throttle fraction per m/s of error. Raise it for a quicker answer to a
    speed change; too high and the speed oscillates at the GPS rate."""
    ki: float = tunable(
        0.2, help="k_i: throttle fraction per m/s of error per second (ATC_SPEED_I)",
        units="1/m", min=0, no_flag="a controller gain: set it in [speed] in --config",
    )  # fmt: skip
    """k_i (S4): removes the steady error the feed-forward leaves (a wrong k_ff, a slope, a
    current). Raise it when the speed settles slowly below the demand."""
    i_max: float = tunable(
        1.0, help="|integrator| limit, throttle fraction (ATC_SPEED_IMAX)", min=0, max=1,
        no_flag="a controller limit: set it in [speed] in --config",
    )  # fmt: skip
    """The integrator's bound (S4), a throttle fraction."""
    accel_max_mps2: float = tunable(
        1.0, help="the demand changes at most this fast (ATC_ACCEL_MAX); 0 = at once",
        units="m/s²", min=0, no_flag="a controller limit: set it in [speed] in --config",
    )  # fmt: skip
    """a_max (S1): a start (from the speed at the first update) or a DO_CHANGE_SPEED ramps
    the demand at this rate, so the integrator does not wind up while the vehicle
    accelerates. 0 = no ramp."""
    ff_per_mps: float | None = tunable(
        None, help="k_ff: throttle fraction per m/s of demand", units="1/(m/s)", min=0,
        no_flag="a prior: set it in [speed] in --config; unset, the vehicle's "
        "CRUISE_THROTTLE / CRUISE_SPEED or --throttle-pwm / --speed",
    )  # fmt: skip
    """k_ff (S3); None = from the vehicle (ArduPilot's CRUISE_THROTTLE / CRUISE_SPEED, PX4's
    1 / RO_MAX_THR_SPEED) or from ``throttle_pwm_us`` given with ``speed_mps`` (that
    throttle is taken to give that speed), else ``DEFAULT_FF_PER_MPS``."""
    velocity_rate_hz: float = tunable(
        10.0, help="v from the autopilot's velocity estimate (GLOBAL_POSITION_INT) at this "
        "rate; 0 = the GPS fixes' speed", units="Hz", min=0, max=50,
        no_flag="a controller input: set it in [speed] in --config",
    )  # fmt: skip
    """Where v (S2) comes from against an ArduPilot Rover whose GPS gpsnav steers on: its
    own velocity estimate (GLOBAL_POSITION_INT vx, vy, as AR_AttitudeControl runs on the
    EKF's), asked at this rate, one update each, while it comes; else the GPS fixes' speed,
    once per fix (always on PX4, NMEA, gpsd and in ``gpsnav sim``). The estimate has none of
    the GPS's lag and comes more often: the loop's delay, not its gains, is what a quick
    vehicle (a boat answering its throttle within ~0.7 s) cannot stand. Lower it for a slow
    link; 0 holds on the fixes' speed."""

    def __post_init__(self) -> None:
        check_ranges(self)


DEFAULT_FF_PER_MPS = 0.1
"""k_ff (1/(m/s)) when neither the vehicle nor the config says: 10 m/s at full throttle.
The integrator takes up the rest (k_i 0.2: a 1 m/s shortfall adds 0.2 a second)."""
SHORT_FOR_S = 5.0
"""Full throttle and still below the demand for this long (s): the vehicle cannot go that
fast (``SpeedController.short_of``)."""
STICK_STEPS = 100
"""ArduPlane's throttle stick range (RC_Channel set_range(100)): whole percent (A1)."""
MAX_STEP_S = 1.0
"""A gap between updates longer than this (s) restarts the integration (dt = 0), as
AR_AttitudeControl's AR_ATTCONTROL_TIMEOUT_MS: a fix loss, a hand-back."""


@dataclass(frozen=True)
class ThrottleChannel:
    """A throttle channel's µs: stopped at ``trim_us``, full ahead at ``max_us``; throttle
    starts at the edge of the dead zone ``dead_zone_us`` above trim (ArduPilot's RC3_DZ:
    Rover scales its throttle from there, RC_Channel::pwm_to_angle_dz_trim)."""

    trim_us: int = 1500
    max_us: int = 1900
    dead_zone_us: int = 0
    min_us: int = 1100

    def __post_init__(self) -> None:
        if not self.min_us <= self.trim_us < self.max_us - self.dead_zone_us:
            raise ValueError(
                f"throttle channel {self.min_us}/{self.trim_us}/{self.max_us} µs, dead zone "
                f"{self.dead_zone_us} µs: needs min ≤ trim < max − dead zone"
            )

    def us(self, fraction: float) -> int:
        """µs of forward throttle ``fraction`` (0..1; 0 is trim, stopped)."""
        u = min(1.0, max(0.0, fraction))
        if u == 0.0:
            return self.trim_us
        edge = self.trim_us + self.dead_zone_us
        return round(edge + u * (self.max_us - edge))

    def fraction(self, us: int) -> float:
        """The forward throttle fraction (0..1) that ``us`` commands (0 in the dead zone)."""
        edge = self.trim_us + self.dead_zone_us
        return min(1.0, max(0.0, (us - edge) / (self.max_us - edge)))


class SpeedHold(Protocol):
    """Anything that turns a demanded speed into a throttle µs, one fix at a time."""

    def update(self, demand_mps: float, speed_mps: float, time_s: float) -> int:
        """The throttle (µs) for ``demand_mps`` at ground speed ``speed_mps`` (m/s) at
        ``time_s`` (s, the fixes' clock)."""
        ...

    def describe(self) -> str:
        """One line for the log: what is held and how."""
        ...

    def short_of(self, time_s: float) -> bool:
        """True once the throttle has been at full for SHORT_FOR_S below the demand."""
        ...


class SpeedController:
    """The PI speed controller of the module doc (S1–S5) on one ThrottleChannel.

    State, as AR_AttitudeControl keeps ``_desired_speed``, ``_speed_last_ms`` and the PID's
    integrator: the slewed demand ``demand_mps``, the integrator ``i`` and the last update's
    time; the last output ``fraction``."""

    def __init__(self, params: SpeedParams, channel: ThrottleChannel, ff_per_mps: float) -> None:
        if not (math.isfinite(ff_per_mps) and ff_per_mps >= 0.0):
            raise ValueError(f"feed-forward {ff_per_mps!r} per m/s: needs a finite value ≥ 0")
        self.params = params
        self.channel = channel
        self.ff_per_mps = ff_per_mps
        self.demand_mps: float | None = None
        self.i = 0.0
        self.fraction = 0.0
        self._last_s: float | None = None
        self._full_since_s: float | None = None  # at full throttle below the demand since

    def update(self, demand_mps: float, speed_mps: float, time_s: float) -> int:
        """S1–S5 for one fix; the throttle µs."""
        p = self.params
        last = self._last_s
        dt = 0.0 if last is None or not 0.0 <= time_s - last <= MAX_STEP_S else time_s - last
        self._last_s = time_s
        v_d = self._slewed(demand_mps, dt, speed_mps)
        error = v_d - speed_mps
        base = self.ff_per_mps * v_d + p.kp * error
        i = min(p.i_max, max(-p.i_max, self.i + p.ki * error * dt))
        if not self._winds_up(base + self.i, error):
            self.i = i
        self.fraction = min(1.0, max(0.0, base + self.i))
        short = self.fraction == 1.0 and error > 0.0
        if not short:
            self._full_since_s = None
        elif self._full_since_s is None:
            self._full_since_s = time_s
        return self.channel.us(self.fraction)

    def short_of(self, time_s: float) -> bool:
        since = self._full_since_s
        return since is not None and time_s - since >= SHORT_FOR_S

    def _slewed(self, demand_mps: float, dt: float, speed_mps: float) -> float:
        """S1: the demand moved towards ``demand_mps`` by at most a_max · dt; a first update
        starts it from the speed ``speed_mps`` (m/s) when that is below the demand, so a start
        ramps too (a_max 0 takes the demand at once)."""
        prev, a_max = self.demand_mps, self.params.accel_max_mps2
        if a_max == 0.0:
            v_d = demand_mps
        elif prev is None:
            v_d = min(demand_mps, max(0.0, speed_mps))
        elif dt == 0.0:
            v_d = prev
        else:
            step = a_max * dt
            v_d = min(prev + step, max(prev - step, demand_mps))
        self.demand_mps = v_d
        return v_d

    @staticmethod
    def _winds_up(u: float, error: float) -> bool:
        """Anti-windup (S4): the output already at a limit the error would push past."""
        return (u >= 1.0 and error > 0.0) or (u <= 0.0 and error < 0.0)

    def describe(self) -> str:
        p = self.params
        return (
            f"ground speed by PI on the throttle: k_ff {self.ff_per_mps:.3f}/(m/s), "
            f"k_p {p.kp:g}, k_i {p.ki:g}, ramp {p.accel_max_mps2:g} m/s², "
            f"{self.channel.trim_us}+{self.channel.dead_zone_us}…{self.channel.max_us} µs"
        )


class AirspeedStick:
    """A1–A3: a plane's throttle stick as its airspeed demand (ArduPlane FBWB / CRUISE); the
    autopilot holds it. No state: the range, the channel and the floor, in m/s and µs."""

    def __init__(
        self,
        min_mps: float,
        max_mps: float,
        channel: ThrottleChannel,
        reversed_: bool = False,
        stall_mps: float | None = None,
    ) -> None:
        edge = channel.min_us + channel.dead_zone_us
        if not 0.0 < min_mps < max_mps or not channel.max_us - edge >= STICK_STEPS:
            raise ValueError(
                f"airspeed {min_mps:g}…{max_mps:g} m/s on {edge}…{channel.max_us} µs: needs "
                f"0 < min < max and {STICK_STEPS} µs or more above the dead zone"
            )
        self.min_mps, self.max_mps = min_mps, max_mps
        self.channel = channel
        self.reversed = reversed_
        self.stall_mps = stall_mps
        self.edge_us = edge
        """e (A2): the stick reads 0 up to here (µs)."""

    def steps(self, demand_mps: float) -> int:
        """A1: the whole percentage c (0…100) of the stick nearest to ``demand_mps``."""
        c = round(STICK_STEPS * (demand_mps - self.min_mps) / (self.max_mps - self.min_mps))
        return min(STICK_STEPS, max(0, c))

    def target_mps(self, demand_mps: float) -> float:
        """A3: the airspeed (m/s) ArduPlane holds for the stick ``update`` sends."""
        c = self.steps(demand_mps)
        v = self.min_mps + (self.max_mps - self.min_mps) * c / STICK_STEPS
        return v if self.stall_mps is None else max(v, self.stall_mps)

    def stick_us(self, steps: int) -> int:
        """A2: the µs in the middle of the band ArduPlane reads as ``steps`` percent."""
        edge, top = self.edge_us, self.channel.max_us
        span = top - edge
        if steps <= 0:
            us = edge
        else:
            first = edge + -(-steps * span // STICK_STEPS)  # ⌈·⌉ in integers
            last = top if steps >= STICK_STEPS else edge + -(-(steps + 1) * span // STICK_STEPS) - 1
            us = (first + last) // 2
        # RC_Channel mirrors a reversed channel about its range: r = max − (p − min)
        return self.channel.max_us - (us - self.channel.min_us) if self.reversed else us

    def update(self, demand_mps: float, speed_mps: float, time_s: float) -> int:
        """A1–A2 (the ground speed and time are not used: the plane holds its airspeed)."""
        return self.stick_us(self.steps(demand_mps))

    def short_of(self, time_s: float) -> bool:
        """Never: the plane's own speed loop answers for the airspeed."""
        return False

    def clamped(self, demand_mps: float) -> float:
        """The airspeed (m/s) nearest to ``demand_mps`` within AIRSPEED_MIN…MAX."""
        return min(self.max_mps, max(self.min_mps, demand_mps))

    def describe(self) -> str:
        step_mps = (self.max_mps - self.min_mps) / STICK_STEPS
        stall = "" if self.stall_mps is None else f", at least {self.stall_mps:g} (AIRSPEED_STALL)"
        rev = ", reversed" if self.reversed else ""
        return (
            f"airspeed by the throttle stick (FBWB/CRUISE): {self.min_mps:g}…{self.max_mps:g} "
            f"m/s on {self.edge_us}…{self.channel.max_us} µs{rev} (AIRSPEED_MIN/MAX, RCn_MIN + "
            f"DZ…MAX) in steps of {step_mps:g} m/s{stall}; the ground speed differs by the wind"
        )
