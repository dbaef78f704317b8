"""Kinematic model of the fake vehicle: servo PWM in, position, heading and GPS fixes out.

Pure: no I/O, no clocks; the caller advances model time with ``step(dt_s, …)``. All
randomness comes from one numpy Generator seeded once, so the same seed and the same calls
give the same run. Angles in degrees at the interface, radians inside; ENU = east, north.

Equations M1–M7 (named M, for model, so that "eq. n" stays the paper's; units in brackets):

M1. Servo input. A pulse p [µs] maps through the channel's min/trim/max to a deflection
   d_cmd ∈ [−1, 1], above trim = right (``ServoChannel.us_to_deflection``; a reversed channel
   mirrors it). The servo follows with a first-order lag, dd/dt = (d_cmd − d) / τ_servo
   [1/s], integrated exactly: d(t + h) = d_cmd + (d − d_cmd) · exp(−h / τ_servo).
M2. Throttle (ArduPilot MANUAL, rover and boat). With trim T, max M, min m and dead zone
   z [µs] (ArduPilot's RC3_DZ, 30): f = 0 for |p − T| ≤ z, f = (p − T − z) / (M − T − z)
   above, f = (p − T + z) / (T − z − m) below (reverse), so f ∈ [−1, 1] is continuous at
   the edge of the dead zone. Target speed v_t = f · v_max [m/s]. The plane is not
   throttle-driven: v_t = v_cruise, or in FBWB / CRUISE the airspeed its throttle stick asks
   for (``airspeed_demand_mps``, read as ArduPlane reads it: fake_vehicle.airspeed).
   Speed lag dv/dt = (v_t − v) / τ_speed, exact as in M1.
M3. Turn rate ω [rad/s]. Bicycle model (rover, boat): ω = v / L · tan(δ), δ = d · δ_max, so
   the steady radius r = L / tan δ [m] does not depend on speed (rear-axle reference
   point; v < 0 reverses and turns the other way, as a car does). Coordinated turn
   (plane, rudder only): ω = d · ω_max, radius r = v / ω [m], bank φ = atan(v ω / g).
   A plane on the roll stick (``bank_steering``, ArduPlane's FBWA/FBWB/CRUISE): the stick is
   a bank demand φ_d = d · φ_max, which the bank φ follows as ArduPlane's roll controller
   makes it: dφ/dt = clamp((φ_d(t − t_d) − φ) / τ_roll, ±p_max) (``roll_delay_s``,
   ``roll_tau_s``, ``roll_rate_max_dps``; without τ_roll φ = φ_d), and
   ω = c · g · tan φ / v, c = ``bank_turn_ratio`` (SITL's plane: 0.72 of a coordinated turn).
   Its air speed swings as the bank changes: v gains k · Δ(1/cos φ − 1) [m/s] (k =
   ``bank_speed_mps``), rolling in it surges, rolling out it dips, and eq. M2's lag takes it
   back to the target (SITL's plane rolling into and out of a 64° bank at 22 m/s: +2.3,
   then −2.5 m/s, back within ~4 s).
M4. Wind / current w = (w_e, w_n) [m/s] blowing *from* θ_w: w = −W (sin θ_w, cos θ_w) plus a
   gust per axis, a first-order Gauss-Markov process g(t + h) = a g + σ √(1 − a²) N(0, 1),
   a = exp(−h / τ_gust), whose stationary σ is the configured one. Ground velocity
   u = v (sin ψ, cos ψ) + w; course over ground χ = atan2(u_e, u_n). A rover's tyres grip
   the road: wind does not move it (``Profile.wind_applies`` is False), u = v (sin ψ, cos ψ).
M5. Integration. Each step is cut into sub-steps h ≤ ``MAX_SUBSTEP_S``. Over one sub-step the
   sub-step means of d and v, exact from M1 and M2 (x̄ = x_t + (x − x_t) · τ/h · (1 − e^(−h/τ))),
   give ω; the heading moves by Δψ = ω h and the vehicle along the exact arc of constant ω:
   a chord of length v h · sin(Δψ/2) / (Δψ/2) along ψ + Δψ/2, plus w h. Steady turns and
   straight lines are therefore exact at any step size, and so is the plane's transient
   (ω linear in d); the rover's tan(δ) makes its transients second-order accurate.
M6. Position. The model moves in metres on a local ENU tangent plane around an anchor;
   ``geodesy.destination`` turns the offset into latitude and longitude, and the anchor
   moves to the vehicle every ``REANCHOR_M`` so the flat-earth error stays below 1 mm; the
   heading turns then by the meridians' convergence (≈ Δλ · sin φ), so that a vehicle
   flying straight follows a great circle, as it does on the earth.
M7. GPS receiver. A fix at time t reports the state at t − latency (linear interpolation
   of the step history). Horizontal position error per axis: first-order Gauss-Markov with
   σ = ``noise_m`` and correlation time ``noise_tau_s`` (0, the default, = white: every fix
   independent, harsher than a real receiver, whose error wanders over tens of seconds);
   altitude the same with ``alt_noise_m``. The velocity is measured (by Doppler) with white
   noise σ_u = k · π/180 [m/s] per axis, k = ``course_noise_deg_at_1mps``; the reported speed
   is |u + noise| and the course its direction, so the course σ ≈ k / v [deg] grows as the
   speed falls, and below ``min_course_speed_mps`` (reported speed) the course is None.
   eph_m defaults to the horizontal DRMS √2 · noise_m [m].
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from gpsnav.guidance.geodesy import bearing_deg, destination, enu_offset_m, wrap180, wrap360
from gpsnav.pwm.servo import ServoChannel

MAX_SUBSTEP_S = 0.02
"""Longest internal integration step (s): the endpoint's 50 Hz step is one sub-step."""

GRAVITY_MPS2 = 9.80665
"""Standard gravity (m/s²), for the roll-stick turn (eq. M3)."""

REANCHOR_M = 200.0
"""Local-plane radius (m) after which the ENU anchor moves to the vehicle (eq. M6)."""

THROTTLE_DEAD_ZONE_US = 30
"""Throttle dead zone either side of trim (µs), ArduPilot's RC3_DZ default (eq. M2)."""

PWM_RANGE_US = (500, 2500)
"""Pulses (µs) a servo can be given; outside it (0 = released, 65535 = unchanged, both
MAVLink override sentinels the endpoint must resolve) ``step`` refuses the input."""

_DEFAULT_SERVO = ServoChannel()  # 1100/1500/1900 µs, ArduPilot's defaults
_NORMALS_BLOCK = 256  # standard normals drawn from the Generator at a time (speed only)


@dataclass(frozen=True)
class Profile:
    """A vehicle's numbers; the turn model is the bicycle when ``wheelbase_m`` is set."""

    name: str
    mav_type: int
    """MAVLink MAV_TYPE for the HEARTBEAT: 10 GROUND_ROVER, 1 FIXED_WING, 11 SURFACE_BOAT."""
    cruise_speed_mps: float
    """Speed (m/s) at the default pilot throttle (``VehicleModel.throttle_us_for_speed``)."""
    max_speed_mps: float
    """Speed (m/s) at full throttle (and in reverse at minimum throttle)."""
    throttle_driven: bool
    """True: speed follows the throttle channel (eq. M2). False: cruise speed when armed."""
    speed_tau_s: float
    """Time constant (s) of the speed's first-order approach to its target."""
    servo_tau_s: float
    """Time constant (s) of the steering servo's first-order lag (eq. M1)."""
    wheelbase_m: float | None = None
    """Bicycle model length L (m): the wheelbase, or a boat's effective pivot length."""
    max_steer_deg: float | None = None
    """Bicycle model: wheel (or rudder) angle δ_max (deg) at full deflection."""
    max_yaw_rate_dps: float | None = None
    """Coordinated-turn model: yaw rate ω_max (deg/s) at full deflection."""
    wind_applies: bool = True
    """Whether wind / current moves the vehicle over ground (False: tyres on a road)."""
    bank_limit_deg: float | None = None
    """A plane on the roll stick (ArduPlane FBWA, FBWB, CRUISE; ``VehicleModel.bank_steering``):
    the bank φ = d · this at deflection d (ArduPlane's ROLL_LIMIT_DEG, no dead zone)."""
    bank_turn_ratio: float = 1.0
    """The turn rate on the roll stick as a fraction of a coordinated turn's g · tan φ / v."""
    bank_speed_mps: float = 0.0
    """On the roll stick: the air speed gained (m/s) per unit change of the load factor
    1/cos φ − 1 (eq. M3; rolling in gains, rolling out loses)."""
    roll_tau_s: float | None = None
    """A plane on the roll stick: the time constant (s) of its bank's approach to the demand
    (ArduPlane's RLL2SRV_TCONST: roll rate = bank error / this); None: the bank is the
    (servo-lagged) demand at once."""
    roll_rate_max_dps: float | None = None
    """A plane on the roll stick: the largest roll rate (deg/s) it rolls at (ArduPlane's
    RLL2SRV_RMAX); None: no limit."""
    roll_delay_s: float = 0.0
    """A plane on the roll stick with ``roll_tau_s``: the dead time (s) before its bank
    answers the stick, beyond the servo lag (SITL's rate loop)."""

    def __post_init__(self) -> None:
        bicycle = self.wheelbase_m is not None and self.max_steer_deg is not None
        if bicycle == (self.max_yaw_rate_dps is not None):
            raise ValueError(
                f"profile {self.name!r}: give wheelbase_m and max_steer_deg (bicycle) "
                "or max_yaw_rate_dps (coordinated turn), not both or neither"
            )
        positive = [self.max_speed_mps, self.speed_tau_s, self.servo_tau_s]
        positive += [x for x in (self.wheelbase_m, self.max_yaw_rate_dps) if x is not None]
        if not all(math.isfinite(x) and x > 0.0 for x in positive):
            raise ValueError(
                f"profile {self.name!r}: speeds, lengths and time constants must be > 0"
            )
        if not 0.0 <= self.cruise_speed_mps <= self.max_speed_mps:
            raise ValueError(f"profile {self.name!r}: cruise speed outside 0..max_speed_mps")
        if self.max_steer_deg is not None and not 0.0 < self.max_steer_deg < 90.0:
            raise ValueError(f"profile {self.name!r}: max_steer_deg outside (0, 90)")

    @property
    def bicycle(self) -> bool:
        """True when the turn follows the bicycle model (eq. M3), False for a coordinated turn."""
        return self.wheelbase_m is not None


PROFILES: dict[str, Profile] = {
    # The paper's road test: a car at ~8 m/s (29 km/h). L = 2.6 m and 35° are a small car's;
    # at gpsnav's limit (±0.157 of full deflection, δ = 5.5°) r = 2.6 / tan 5.5° ≈ 27 m.
    "rover": Profile(
        name="rover",
        mav_type=10,
        cruise_speed_mps=8.0,
        max_speed_mps=12.0,
        throttle_driven=True,
        speed_tau_s=1.5,
        servo_tau_s=0.1,
        wheelbase_m=2.6,
        max_steer_deg=35.0,
        wind_applies=False,
    ),
    # The paper's rudder-only small plane. Full rudder (90 °/s at 15 m/s, bank 67°) is the
    # spiral the paper's ±20 byte limit avoids; at that limit ω = 14.2 °/s, r = v / ω ≈ 61 m,
    # a 21° bank: the plane turns around within ~120 m.
    "plane": Profile(
        name="plane",
        mav_type=1,
        cruise_speed_mps=15.0,
        max_speed_mps=15.0,
        throttle_driven=False,
        speed_tau_s=2.0,
        servo_tau_s=0.05,
        max_yaw_rate_dps=90.0,
        # on the roll stick as ArduPlane SITL (plane.parm's ROLL_LIMIT_DEG 65): ±0.158 banks
        # 10.2°, and it turns at 72 % of the coordinated rate (3.25 °/s at 22.5 m/s, where
        # g · tan φ / v gives 4.5): ~390 m at the limit at 22.5 m/s, 175 m at 15 m/s
        bank_limit_deg=65.0,
        bank_turn_ratio=0.72,
        # SITL: +2.3 / −2.5 m/s rolling into / out of 64° (n − 1 = 1.32); 2.2 peaks at +1.7 /
        # −1.7 rolling into / out of 60° at the roll response's pace (tests/test_wind_airspeed.py)
        bank_speed_mps=2.2,
        # ArduPlane SITL's step of the stick to 60° (plane.parm: RLL2SRV_TCONST 0.25 s,
        # RLL2SRV_RMAX 90 °/s) at 10/50/90 % after 0.24/0.52/0.80 s, to 30° after
        # 0.20/0.36/0.52 s: fitted by 0.16 s of dead time, the ramp at 90 °/s, then 0.125 s
        # (0.23/0.50/0.78 and 0.20/0.34/0.54 s; tests/test_sitl_plane_roll.py)
        roll_tau_s=0.125,
        roll_rate_max_dps=90.0,
        roll_delay_s=0.16,
    ),
    # A ~1.5 m survey boat at 2 m/s; a hull pivots like a bicycle of effective length 2 m
    # (turning circle independent of speed): r ≈ 2.9 m at full rudder, 21 m at the limit.
    "boat": Profile(
        name="boat",
        mav_type=11,
        cruise_speed_mps=2.0,
        max_speed_mps=3.0,
        throttle_driven=True,
        speed_tau_s=3.0,
        servo_tau_s=0.15,
        wheelbase_m=2.0,
        max_steer_deg=35.0,
    ),
}


@dataclass(frozen=True)
class Wind:
    """Wind (plane) or current (boat) (eq. M4); a rover ignores it (``wind_applies``)."""

    speed_mps: float = 0.0
    """Mean speed (m/s)."""
    from_deg: float = 0.0
    """Direction it blows FROM (deg true, meteorological): 270 pushes the vehicle east."""
    gust_mps: float = 0.0
    """σ (m/s) per axis of the Gauss-Markov gust; 0 = steady."""
    gust_tau_s: float = 5.0
    """Correlation time (s) of the gust."""

    def __post_init__(self) -> None:
        if not (self.speed_mps >= 0.0 and self.gust_mps >= 0.0 and self.gust_tau_s > 0.0):
            raise ValueError("wind speed and gust must be >= 0 and gust_tau_s > 0")


@dataclass(frozen=True)
class GpsConfig:
    """The receiver (eq. M7). The fix rate is the caller's: it calls ``gps_fix`` at rate_hz."""

    rate_hz: float = 5.0
    latency_s: float = 0.1
    """A fix reports the position this long (s) before it is output."""
    noise_m: float = 1.5
    """Horizontal σ (m) per axis: ~3 m error at 95 %, the paper's figure."""
    course_noise_deg_at_1mps: float = 2.0
    """k (deg·m/s): course σ ≈ k / v; 0.25° at 8 m/s, 4° at 0.5 m/s (a u-blox's order)."""
    min_course_speed_mps: float = 0.5
    """Below this reported speed (m/s) the course is unknown (None)."""
    satellites: int = 12
    eph_m: float | None = None
    """Horizontal accuracy (m) reported; None = √2 · noise_m, the DRMS of the noise."""
    noise_tau_s: float = 0.0
    """Correlation time (s) of the position error; 0 = white (independent fixes)."""
    alt_noise_m: float = 3.0
    """Vertical σ (m): receivers are about twice as bad vertically."""
    hdop: float = 0.8
    """Dilution of precision reported (unitless; GPS_RAW_INT.eph is hdop · 100)."""
    fix_type: int = 3
    """GPS_RAW_INT fix_type reported: 3 = 3D."""

    def __post_init__(self) -> None:
        values = [self.rate_hz, self.latency_s, self.noise_m, self.course_noise_deg_at_1mps]
        values += [self.min_course_speed_mps, self.noise_tau_s, self.alt_noise_m, self.hdop]
        if not all(math.isfinite(x) and x >= 0.0 for x in values) or self.rate_hz <= 0.0:
            raise ValueError("GPS rate must be > 0, latency, noise and speeds >= 0")


@dataclass
class State:
    """The true state at ``time_s``: what the vehicle does, not what its GPS says."""

    time_s: float
    lat_deg: float
    lon_deg: float
    alt_m: float
    heading_deg: float
    """Where the nose points [0, 360)."""
    speed_mps: float
    """Through the air / water (over ground for a rover); negative in reverse."""
    deflection: float
    """Steering after the servo lag, −1 full left … +1 full right."""
    yaw_rate_dps: float
    """Positive = turning right (deg/s)."""
    ground_speed_mps: float
    course_deg: float
    """Course over ground [0, 360) from the ground velocity; the heading when at rest."""
    armed: bool
    bank_deg: float | None = None
    """A plane on the roll stick with a roll response: its bank (deg, right positive; eq.
    M3); None: a coordinated turn's, atan(v ω / g), or level."""


@dataclass(frozen=True)
class GpsFix:
    """One receiver fix, noise and latency applied."""

    time_s: float
    """Model time (s) at which the receiver outputs the fix."""
    lat_deg: float
    lon_deg: float
    alt_m: float
    speed_mps: float
    """Ground speed (m/s), ≥ 0."""
    course_deg: float | None
    """Course over ground [0, 360), None when slower than ``min_course_speed_mps``."""
    fix_type: int
    satellites: int
    eph_m: float
    hdop: float = 0.8
    position_time_s: float = 0.0
    """Model time (s) the position describes: ``time_s − latency_s``."""


class _Sample(NamedTuple):
    """One step's end, kept for the GPS latency (ENU m around an anchor, velocity m/s)."""

    time_s: float
    anchor: tuple[float, float]
    east_m: float
    north_m: float
    vel_e_mps: float
    vel_n_mps: float


class VehicleModel:
    """One vehicle: ``step`` it with the servo pulses, read ``state`` and ``gps_fix``."""

    def __init__(
        self,
        profile: Profile,
        lat_deg: float,
        lon_deg: float,
        alt_m: float = 0.0,
        heading_deg: float = 0.0,
        *,
        seed: int = 0,
        wind: Wind = Wind(),
        gps: GpsConfig = GpsConfig(),
        steer_servo: ServoChannel = _DEFAULT_SERVO,
        throttle_servo: ServoChannel = _DEFAULT_SERVO,
        speed_mps: float | None = None,
        throttle_dead_zone_us: int = THROTTLE_DEAD_ZONE_US,
    ) -> None:
        """Place the vehicle; ``speed_mps`` None = parked (a plane: flying at cruise)."""
        if not all(math.isfinite(x) for x in (lat_deg, lon_deg, alt_m, heading_deg)):
            raise ValueError("start position and heading must be finite")
        if not -90.0 <= lat_deg <= 90.0:
            raise ValueError(f"latitude {lat_deg!r} outside -90..90")
        if not 0 <= throttle_dead_zone_us < throttle_servo.max_us - throttle_servo.trim_us:
            raise ValueError(f"throttle dead zone {throttle_dead_zone_us} µs too wide")
        self.profile = profile
        self.wind = wind
        self.gps = gps
        self.steer_servo = steer_servo
        self.throttle_servo = throttle_servo
        self.throttle_dead_zone_us = throttle_dead_zone_us
        self._rng = np.random.default_rng(seed)
        self._normals: list[float] = []
        self._normal_i = 0
        self._time_ns = 0  # model time in integer ns: 100 000 steps of 0.02 s give 2000 s exactly
        self._time_s = 0.0
        self._anchor = (lat_deg, lon_deg)
        self._east_m = 0.0
        self._north_m = 0.0
        self._alt_m = alt_m
        self._psi = math.radians(heading_deg)
        if speed_mps is None:
            speed_mps = 0.0 if profile.throttle_driven else profile.cruise_speed_mps
        self._v = speed_mps
        self._d = 0.0
        self._bank_deg = 0.0
        """A plane on the roll stick: its bank (deg, right positive; eq. M3)."""
        self._demands: deque[tuple[float, float]] = deque()
        """A plane on the roll stick: (s since the oldest kept, demand deg) of the sub-steps
        within ``roll_delay_s`` (eq. M3's dead time), the oldest first."""
        self._armed = True
        # wind: mean vector toward from_deg + 180 (eq. M4), gust state per axis
        from_rad = math.radians(wind.from_deg)
        self._wind_e = -wind.speed_mps * math.sin(from_rad) if profile.wind_applies else 0.0
        self._wind_n = -wind.speed_mps * math.cos(from_rad) if profile.wind_applies else 0.0
        self._gusty = profile.wind_applies and wind.gust_mps > 0.0
        self._gust_e = self._gust_n = 0.0
        if self._gusty:  # start from the stationary distribution
            self._gust_e = wind.gust_mps * self._gauss()
            self._gust_n = wind.gust_mps * self._gauss()
        # bicycle: ω = v · tan(d · δ_max) / L; coordinated: ω = d · ω_max (eq. M3)
        self._inv_l = 1.0 / profile.wheelbase_m if profile.wheelbase_m is not None else 0.0
        self._steer_max_rad = math.radians(profile.max_steer_deg or 0.0)
        self._yaw_max_rad = math.radians(profile.max_yaw_rate_dps or 0.0)
        self.bank_steering = False
        """The plane steers on the roll stick (a bank demand), not the rudder (eq. M3)."""
        self._load = 0.0  # the load factor 1/cos φ − 1 at the last sub-step (eq. M3)
        self.airspeed_demand_mps: float | None = None
        """A plane in FBWB / CRUISE: the airspeed (m/s) its throttle stick asks for, its
        target speed (eq. M2); None: the cruise speed (fake_vehicle.airspeed)."""
        # GPS error state (m): east, north, up
        self._gps_err = [0.0, 0.0, 0.0]
        self._gps_err_time_s: float | None = None
        self._history: deque[_Sample] = deque()
        self._record()

    # -- inputs ----------------------------------------------------------------------------

    @property
    def armed(self) -> bool:
        """Armed vehicles move; an unarmed one is held still (speed 0, no drift)."""
        return self._armed

    @armed.setter
    def armed(self, value: bool) -> None:
        self._armed = bool(value)
        if not self._armed:
            self._v = 0.0

    def steer_deflection(self, steer_pwm_us: float) -> float:
        """Steering pulse (µs) → commanded deflection −1 … 1, right positive (eq. M1)."""
        d = self.steer_servo.us_to_deflection(steer_pwm_us)
        return -d if self.steer_servo.reversed else d

    def throttle_fraction(self, throttle_pwm_us: float) -> float:
        """Throttle pulse (µs) → fraction −1 … 1 of max speed, with the dead zone (eq. M2)."""
        s = self.throttle_servo
        f = s.us_to_deflection(throttle_pwm_us)
        z = self.throttle_dead_zone_us
        zf = z / (s.max_us - s.trim_us) if f >= 0.0 else z / (s.trim_us - s.min_us)
        f = math.copysign(max(0.0, abs(f) - zf) / (1.0 - zf), f)
        return -f if s.reversed else f

    def throttle_us_for_speed(self, speed_mps: float) -> int:
        """Throttle pulse (µs) whose target speed is ``speed_mps`` (inverse of eq. M2).

        The endpoint's default pilot throttle is ``throttle_us_for_speed(cruise_speed_mps)``;
        0 m/s gives trim. For the plane, which ignores its throttle, it is the same formula.
        """
        s = self.throttle_servo
        f = max(-1.0, min(1.0, speed_mps / self.profile.max_speed_mps))
        if s.reversed:
            f = -f
        z = self.throttle_dead_zone_us
        if f > 0.0:
            return round(s.trim_us + z + f * (s.max_us - s.trim_us - z))
        if f < 0.0:
            return round(s.trim_us - z + f * (s.trim_us - z - s.min_us))
        return s.trim_us

    # -- physics ---------------------------------------------------------------------------

    def step(self, dt_s: float, steer_pwm_us: int, throttle_pwm_us: int) -> State:
        """Advance the physics by dt_s (s) with these servo outputs (µs); the new state."""
        self.advance(dt_s, steer_pwm_us, throttle_pwm_us)
        return self.state

    def advance(self, dt_s: float, steer_pwm_us: int, throttle_pwm_us: int) -> None:
        """``step`` without building the State (the endpoint reads ``state`` only to send)."""
        if not (math.isfinite(dt_s) and dt_s >= 0.0):
            raise ValueError(f"dt_s must be finite and >= 0, got {dt_s!r}")
        for pwm_us in (steer_pwm_us, throttle_pwm_us):
            if not PWM_RANGE_US[0] <= pwm_us <= PWM_RANGE_US[1]:
                raise ValueError(f"servo pulse {pwm_us!r} µs outside {PWM_RANGE_US} µs")
        if dt_s == 0.0:
            return
        p = self.profile
        d_cmd = self.steer_deflection(steer_pwm_us)
        if not self._armed:
            v_t = 0.0
        elif p.throttle_driven:
            v_t = self.throttle_fraction(throttle_pwm_us) * p.max_speed_mps
        else:
            v_t = (
                p.cruise_speed_mps if self.airspeed_demand_mps is None else self.airspeed_demand_mps
            )
        we, wn = self._step_wind(dt_s)
        n_sub = max(1, math.ceil(dt_s / MAX_SUBSTEP_S - 1e-9))
        h = dt_s / n_sub
        # exact first-order decay over h (eqs. M1, M2) and the factor of the mean over h (eq. M5)
        ks, kv = math.exp(-h / p.servo_tau_s), math.exp(-h / p.speed_tau_s)
        ks_mean, kv_mean = p.servo_tau_s / h * (1.0 - ks), p.speed_tau_s / h * (1.0 - kv)
        d, v, psi, e, n = self._d, self._v, self._psi, self._east_m, self._north_m
        for _ in range(n_sub):
            d_mean = d_cmd + (d - d_cmd) * ks_mean
            d = d_cmd + (d - d_cmd) * ks
            bank_mean = self._roll(d_mean, h)
            if not self._armed:
                continue
            v_mean = v_t + (v - v_t) * kv_mean
            v = v_t + (v - v_t) * kv
            v += self._bank_speed_step(d)
            omega = self._yaw_rate(v_mean, d_mean, bank_mean)
            half = 0.5 * omega * h  # half the heading change (rad)
            # chord of the arc (eq. M5): v h · sin(x)/x, x = Δψ/2; series below 1e-4 rad
            chord = (
                v_mean
                * h
                * (math.sin(half) / half if abs(half) > 1e-4 else 1.0 - half * half / 6.0)
            )
            e += chord * math.sin(psi + half) + we * h
            n += chord * math.cos(psi + half) + wn * h
            psi += 2.0 * half
        self._d, self._v, self._psi = d, v, math.fmod(psi, 2.0 * math.pi)
        self._east_m, self._north_m = e, n
        self._time_ns += round(dt_s * 1e9)
        self._time_s = self._time_ns / 1e9
        if e * e + n * n > REANCHOR_M * REANCHOR_M:
            # move the anchor to the vehicle; a straight line on the plane is the great circle
            # from the old anchor, whose bearing at the new anchor differs by the meridians'
            # convergence: turn ψ by it, so straight flight stays a great circle (eq. M6)
            old, bearing = self._anchor, math.degrees(math.atan2(e, n))
            self._anchor = destination(*old, bearing, math.hypot(e, n))
            arrival_deg = bearing_deg(*self._anchor, *old) + 180.0
            self._psi += math.radians(wrap180(arrival_deg - bearing))
            self._east_m = self._north_m = 0.0
        self._record()

    def _roll(self, deflection: float, h_s: float) -> float | None:
        """A plane on the roll stick with a roll response: the bank moves over ``h_s`` (s)
        toward the stick's demand (eq. M3); returns its mean over the step (deg), else None."""
        p = self.profile
        if not self.bank_steering or p.bank_limit_deg is None or p.roll_tau_s is None:
            self._demands.clear()
            return None
        demand = self._delayed(max(-80.0, min(80.0, deflection * p.bank_limit_deg)), h_s)
        start = self._bank_deg
        error = demand - start
        rate = error / p.roll_tau_s
        cap = p.roll_rate_max_dps
        if cap is not None and abs(rate) > cap:  # rate-limited: a ramp, then the decay
            ramp_s = min(h_s, (abs(error) - cap * p.roll_tau_s) / cap)
            start += math.copysign(cap * ramp_s, error)
            mean_sum = 0.5 * (self._bank_deg + start) * ramp_s
            h_s -= ramp_s
        else:
            mean_sum, ramp_s = 0.0, 0.0
        k = math.exp(-h_s / p.roll_tau_s)
        self._bank_deg = demand + (start - demand) * k
        if h_s > 0.0:  # the exact mean of the exponential part
            mean_sum += (demand + (start - demand) * p.roll_tau_s / h_s * (1.0 - k)) * h_s
        return mean_sum / (ramp_s + h_s) if ramp_s + h_s > 0.0 else self._bank_deg

    def _delayed(self, demand_deg: float, h_s: float) -> float:
        """The bank demand (deg) of ``roll_delay_s`` ago, ``demand_deg`` the one of the
        sub-step of ``h_s`` (s) now; 0 before the first (eq. M3's dead time)."""
        delay_s = self.profile.roll_delay_s
        if delay_s <= 0.0:
            return demand_deg
        q = self._demands
        q.append((h_s, demand_deg))
        held_s = sum(dt for dt, _ in q)
        while len(q) > 1 and held_s - q[0][0] >= delay_s - 1e-9:
            held_s -= q.popleft()[0]
        return q[0][1] if held_s >= delay_s - 1e-9 else 0.0

    def _yaw_rate(self, v_mps: float, deflection: float, bank_deg: float | None = None) -> float:
        """Yaw rate (rad/s, right positive) of the turn model at this speed and deflection
        (a plane on the roll stick: at ``bank_deg``, or the stick's demand when None)."""
        p = self.profile
        if self.bank_steering and p.bank_limit_deg is not None:
            if bank_deg is None:
                bank_deg = deflection * p.bank_limit_deg
            bank = math.radians(max(-80.0, min(80.0, bank_deg)))
            return p.bank_turn_ratio * GRAVITY_MPS2 * math.tan(bank) / max(v_mps, 1.0)
        if self._inv_l:
            return v_mps * math.tan(deflection * self._steer_max_rad) * self._inv_l
        return deflection * self._yaw_max_rad

    def _bank_speed_step(self, deflection: float) -> float:
        """The air speed (m/s) the bank's change since the last sub-step gains (eq. M3)."""
        k = self.profile.bank_speed_mps
        if not (self.bank_steering and k and self.profile.bank_limit_deg is not None):
            self._load = 0.0
            return 0.0
        rolled = self._roll_bank()  # the bank flown (its roll response), else the demand
        bank_deg = deflection * self.profile.bank_limit_deg if rolled is None else rolled
        bank = math.radians(min(80.0, abs(bank_deg)))
        load, self._load = self._load, 1.0 / math.cos(bank) - 1.0
        return k * (self._load - load)

    def _roll_bank(self) -> float | None:
        """The bank (deg) the turn model turns at now; None: the stick's demand (eq. M3)."""
        p = self.profile
        if self.bank_steering and p.bank_limit_deg is not None and p.roll_tau_s is not None:
            return self._bank_deg
        return None

    def _step_wind(self, dt_s: float) -> tuple[float, float]:
        """Wind (east, north) (m/s) for this step: the mean plus the updated gust (eq. M4)."""
        if not self._gusty:
            return self._wind_e, self._wind_n
        a = math.exp(-dt_s / self.wind.gust_tau_s)
        b = self.wind.gust_mps * math.sqrt(1.0 - a * a)
        self._gust_e = a * self._gust_e + b * self._gauss()
        self._gust_n = a * self._gust_n + b * self._gauss()
        return self._wind_e + self._gust_e, self._wind_n + self._gust_n

    def _ground_velocity(self) -> tuple[float, float]:
        """Ground velocity (east, north) (m/s) now: own velocity plus wind; 0 when unarmed."""
        if not self._armed:
            return 0.0, 0.0
        we, wn = self._wind_e + self._gust_e, self._wind_n + self._gust_n
        return self._v * math.sin(self._psi) + we, self._v * math.cos(self._psi) + wn

    def _record(self) -> None:
        """Append the step's end to the history and drop what the GPS latency no longer needs."""
        ve, vn = self._ground_velocity()
        h = self._history
        h.append(_Sample(self._time_s, self._anchor, self._east_m, self._north_m, ve, vn))
        oldest_needed_s = self._time_s - self.gps.latency_s
        while len(h) > 2 and h[1].time_s <= oldest_needed_s:
            h.popleft()

    # -- outputs ---------------------------------------------------------------------------

    @property
    def state(self) -> State:
        """The true state now (a fresh copy; the model does not change it later)."""
        lat, lon = self._latlon(self._anchor, self._east_m, self._north_m)
        ve, vn = self._ground_velocity()
        gs = math.hypot(ve, vn)
        heading = wrap360(math.degrees(self._psi))
        return State(
            time_s=self._time_s,
            lat_deg=lat,
            lon_deg=lon,
            alt_m=self._alt_m,
            heading_deg=heading,
            speed_mps=self._v,
            deflection=self._d,
            yaw_rate_dps=(
                math.degrees(self._yaw_rate(self._v, self._d, self._roll_bank()))
                if self._armed
                else 0.0
            ),
            ground_speed_mps=gs,
            course_deg=wrap360(math.degrees(math.atan2(ve, vn))) if gs > 1e-9 else heading,
            armed=self._armed,
            bank_deg=self._roll_bank(),
        )

    def gps_fix(self) -> GpsFix:
        """The receiver's fix for now (noise and latency applied); draws from the seeded RNG."""
        g = self.gps
        t_pos = self._time_s - g.latency_s
        (lat_a, lon_a), e, n, ve, vn = self._sample_at(t_pos)
        # position error: Gauss-Markov per axis, a = exp(−Δt/τ); τ = 0 → white (eq. M7)
        dt = t_pos - self._gps_err_time_s if self._gps_err_time_s is not None else math.inf
        a = math.exp(-dt / g.noise_tau_s) if g.noise_tau_s > 0.0 and dt < math.inf else 0.0
        b = math.sqrt(1.0 - a * a)
        err = self._gps_err
        for i, sigma in enumerate((g.noise_m, g.noise_m, g.alt_noise_m)):
            err[i] = a * err[i] + b * sigma * self._gauss()
        self._gps_err_time_s = t_pos
        lat, lon = self._latlon((lat_a, lon_a), e + err[0], n + err[1])
        # velocity by Doppler: white noise per axis, σ_u = k · π/180 m/s (eq. M7)
        sigma_u = math.radians(g.course_noise_deg_at_1mps)
        ue, un = ve + sigma_u * self._gauss(), vn + sigma_u * self._gauss()
        speed = math.hypot(ue, un)
        course = (
            wrap360(math.degrees(math.atan2(ue, un))) if speed >= g.min_course_speed_mps else None
        )
        return GpsFix(
            time_s=self._time_s,
            lat_deg=lat,
            lon_deg=lon,
            alt_m=self._alt_m + err[2],
            speed_mps=speed,
            course_deg=course,
            fix_type=g.fix_type,
            satellites=g.satellites,
            eph_m=g.eph_m if g.eph_m is not None else math.sqrt(2.0) * g.noise_m,
            hdop=g.hdop,
            position_time_s=t_pos,
        )

    def _sample_at(self, time_s: float) -> tuple[tuple[float, float], float, float, float, float]:
        """(anchor, east_m, north_m, vel_e, vel_n) at time_s, linear between recorded steps."""
        h = self._history
        if time_s <= h[0].time_s or len(h) == 1:
            s = h[0] if time_s <= h[0].time_s else h[-1]
            return s.anchor, s.east_m, s.north_m, s.vel_e_mps, s.vel_n_mps
        i = 1
        while i < len(h) - 1 and h[i].time_s < time_s:
            i += 1
        s0, s1 = h[i - 1], h[i]
        w = min(1.0, (time_s - s0.time_s) / (s1.time_s - s0.time_s))
        # s1 in s0's frame: the anchors differ after a re-anchor, by < REANCHOR_M + one step
        de, dn = enu_offset_m(*s0.anchor, *s1.anchor) if s1.anchor != s0.anchor else (0.0, 0.0)
        return (
            s0.anchor,
            s0.east_m + w * (s1.east_m + de - s0.east_m),
            s0.north_m + w * (s1.north_m + dn - s0.north_m),
            s0.vel_e_mps + w * (s1.vel_e_mps - s0.vel_e_mps),
            s0.vel_n_mps + w * (s1.vel_n_mps - s0.vel_n_mps),
        )

    @staticmethod
    def _latlon(anchor: tuple[float, float], east_m: float, north_m: float) -> tuple[float, float]:
        """(lat_deg, lon_deg) of an ENU offset (m) from an anchor, by ``geodesy.destination``."""
        if east_m == 0.0 and north_m == 0.0:
            return anchor
        return destination(
            *anchor, math.degrees(math.atan2(east_m, north_m)), math.hypot(east_m, north_m)
        )

    def _gauss(self) -> float:
        """Next standard normal from the seeded Generator, drawn in blocks for speed."""
        if self._normal_i >= len(self._normals):
            self._normals = self._rng.standard_normal(_NORMALS_BLOCK).tolist()
            self._normal_i = 0
        self._normal_i += 1
        return self._normals[self._normal_i - 1]
