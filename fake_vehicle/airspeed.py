"""A plane's throttle stick as its airspeed demand, as ArduPlane reads it in FBWB and CRUISE.

Pure. Plane::calc_airspeed_errors asks for AIRSPEED_MIN + (AIRSPEED_MAX − AIRSPEED_MIN) · c /
100, with c the stick's whole percent from RC_Channel::pwm_to_range_dz: the pulse p [µs]
clamped to RCn_MIN…RCn_MAX (mirrored when RCn_REVERSED), e = RCn_MIN + RCn_DZ, and
c = ⌊100 · (p − e) / (RCn_MAX − e)⌋ above e, else 0 (integer division, as ArduPlane's). The
demand is at least AIRSPEED_STALL when that is set, and at most AIRSPEED_MAX. Measured on
ArduPlane SITL (plane.parm: 10…30 m/s, RC3 1000…2000, DZ 30): 1600 µs flew 21.57 m/s and
1620 µs 21.98, the 21.6 and 22.0 this gives.
"""

from __future__ import annotations

from collections.abc import Callable

AIRSPEED_MODES = frozenset({"FBWB", "CRUISE"})
"""ArduPlane modes whose throttle stick is the airspeed demand."""
STICK_STEPS = 100
"""The throttle stick's range in ArduPlane (set_range(100)): whole percent."""


class AirspeedStick:
    """The airspeed (m/s) a plane's throttle stick asks for; the parameters it reads kept."""

    def __init__(self) -> None:
        self.min_mps, self.max_mps, self.stall_mps = 10.0, 30.0, 0.0
        self.rc_min_us, self.rc_max_us, self.dead_zone_us = 1100, 1900, 30
        self.reversed = False

    def apply_params(self, param: Callable[[str], float], throttle_ch: int) -> None:
        """Read AIRSPEED_MIN/MAX/STALL and the throttle channel's RCn_MIN/MAX/DZ/REVERSED."""
        self.min_mps, self.max_mps = param("AIRSPEED_MIN"), param("AIRSPEED_MAX")
        self.stall_mps = param("AIRSPEED_STALL")
        ch = f"RC{throttle_ch}_"
        self.rc_min_us, self.rc_max_us = int(param(ch + "MIN")), int(param(ch + "MAX"))
        self.dead_zone_us = int(param(ch + "DZ"))
        self.reversed = bool(param(ch + "REVERSED"))

    def demand_mps(self, stick_us: int) -> float:
        """The airspeed demand (m/s) of the throttle stick at ``stick_us`` (module doc)."""
        lo, hi = self.rc_min_us, self.rc_max_us
        r = min(hi, max(lo, stick_us))
        if self.reversed:
            r = hi - (r - lo)
        edge = lo + self.dead_zone_us
        c = STICK_STEPS * (r - edge) // (hi - edge) if r > edge and hi > edge else 0
        v = self.min_mps + (self.max_mps - self.min_mps) * c / STICK_STEPS
        floor = self.stall_mps if self.stall_mps > 0.0 else self.min_mps
        return min(self.max_mps, max(floor, v))

    def stick_us_for(self, airspeed_mps: float) -> int:
        """The lowest stick (µs) that asks for ``airspeed_mps`` or more (the top if none):
        the fake pilot's throttle, so that FBWB flies the profile's cruise speed."""
        for us in range(self.rc_min_us, self.rc_max_us + 1):
            if self.demand_mps(us) >= airspeed_mps - 1e-9:
                return us
        return self.rc_max_us
