"""The track law's line hold and byte: a settled line held by heading trims, curvature → byte.

Line hold. Once the vehicle has settled on a line (``settle_s`` within ``settle_xt_m`` and
``settle_deg``) the rudder is neutral and the heading trimmed by pulses of one step for n
fixes, n = |Δψ| · span · r_g / (V Δt), Δψ = −atan(e / D) − mean(χ_GPS − χ_p) over up to
``trim_fixes`` fixes (deg), D the line still ahead (m): it aims at the line's end, |Δψ| less
``trim_under`` standard errors of the mean; a trim that would take the leg over
``leg_reversals`` rudder reversals waits until the drift would miss that end by
``trim_reverse_m``.

Byte. κ (1/m) is normalised by the ground curvature at the limit, x = κ · r_g (-), and
mapped past the steering dead zone z (steps): offset = sign(x) · (z + |x| · (limit − z));
on a stick that commands a bank (φ_m at the limit) a banked turn's curvature is ∝ tan φ,
so |x| is first the bank of that curvature, atan(|x| · tan φ_m) / φ_m;
duty = 127 − round(offset), clamped to 127 ± limit (gpsnav.pwm.duty_byte). A command under
``dead_band_steps`` is neutral, and one to the other side of the last byte off neutral is
neutral under ``reverse_steps`` (hysteresis against noise flips).

State: the settle timer and the trim window (``LineHold``); the last side and the leg's
reversals (``Rudder``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import pairwise

from gpsnav.guidance.track_follow import Path
from gpsnav.guidance.track_params import TrackParams
from gpsnav.pwm.duty import NEUTRAL_BYTE, duty_byte


@dataclass
class TrimWindow:
    """A held line's GPS course errors since the last trim (deg) and the trim pulse going on."""

    n: int = 0
    sum_deg: float = 0.0
    sum_sq: float = 0.0
    wait_fixes: int = 0
    """Fixes still to pass before courses are averaged (after a trim)."""
    pulse_fixes: int = 0
    """Fixes of the trim pulse still to come."""
    pulse_steps: float = 0.0
    """The trim pulse's byte offset (steps, + = right)."""

    def add(self, err_deg: float) -> None:
        """One fix's course error (deg)."""
        self.n += 1
        self.sum_deg += err_deg
        self.sum_sq += err_deg * err_deg

    def mean_deg(self) -> float:
        """The mean course error (deg)."""
        return self.sum_deg / self.n

    def sem_deg(self) -> float:
        """The standard error (deg) of the mean: the courses' scatter over √n (n ≥ 2)."""
        mean = self.mean_deg()
        var = max(0.0, self.sum_sq / self.n - mean * mean) * self.n / (self.n - 1)
        return math.sqrt(var / self.n)


class Rudder:
    """Curvature → byte (module doc), and the rudder reversals of the active leg."""

    def __init__(self, track: TrackParams, limit: int) -> None:
        self.track = track
        self.limit = limit
        self.dead_zone_steps = 0.0
        """Steering offsets (byte steps) that do not turn the vehicle."""
        self.last_side = 0.0
        """Side of the last byte off neutral: +1 right, −1 left, 0 none."""
        self.leg_index = 0
        """The leg (active index) ``leg_reversals`` counts on."""
        self.leg_reversals = 0
        self.bank_deg: float | None = None
        """The bank (deg) the limit commands on a stick that commands a bank; None: the
        stick turns the vehicle in proportion (a rudder, ground steering)."""

    @property
    def span(self) -> float:
        """The offsets (steps) beyond the dead zone, up to the limit."""
        return self.limit - self.dead_zone_steps

    def steps(self, x: float) -> float:
        """The byte offset (steps, + = right) of a normalised curvature x = κ · r_g: x · span,
        or on a stick that commands a bank φ_m at the limit (``bank_deg``) the bank of that
        curvature, φ = atan(x · tan φ_m) (a banked turn's κ ∝ tan φ), as φ / φ_m · span."""
        if self.bank_deg is not None:
            tan_m = math.tan(math.radians(self.bank_deg))
            x = math.degrees(math.atan(x * tan_m)) / self.bank_deg
        return max(-1e3, min(1e3, x * self.span))

    def linear_steps(self, duty: int) -> float:
        """The offset (steps, + = right) a byte turns as, on the linear scale of ``steps``
        (κ = offset / (span · r_g)): the byte's own offset past the dead zone, or on a bank
        stick span · tan(φ) / tan(φ_m) of the bank φ it commands."""
        offset = NEUTRAL_BYTE - duty
        turning = math.copysign(max(0.0, abs(offset) - self.dead_zone_steps), offset)
        if self.bank_deg is None:
            return turning
        phi = math.radians(turning / self.span * self.bank_deg)
        return self.span * math.tan(phi) / math.tan(math.radians(self.bank_deg))

    def estimate_duty(self, duty: int) -> int:
        """The byte the radius estimate is given for this one: on a bank stick the byte whose
        offset is the linear equivalent of its bank (``linear_steps``: κ ∝ tan φ), so a
        steady turn at any command reads the same radius; else the byte itself."""
        if self.bank_deg is None or duty == NEUTRAL_BYTE:
            return duty
        zone = math.copysign(self.dead_zone_steps, NEUTRAL_BYTE - duty)
        return NEUTRAL_BYTE - round(self.linear_steps(duty) + zone)

    def m_per_step(self, r_g: float) -> float:
        """The path (m) over which one step off neutral turns one radian, at ground radius
        r_g (m) at the limit: span · r_g, on a bank stick span · r_g · tan φ_m / φ_m."""
        if self.bank_deg is None:
            return self.span * r_g
        rad = math.radians(self.bank_deg)
        return self.span * r_g * rad / math.tan(rad)

    def byte(self, steps: float, index: int) -> int:
        """The duty byte of an offset (steps, + = right) on leg ``index``: dead band,
        hysteresis and dead zone applied, the reversal counted."""
        t, zone = self.track, self.dead_zone_steps
        # to move the rudder to the other side takes reverse_steps; to its side, rounding
        band = t.reverse_steps if steps * self.last_side < 0.0 else t.dead_band_steps
        duty = NEUTRAL_BYTE
        if abs(steps) >= band:
            duty = duty_byte(steps + math.copysign(zone, steps), 1.0, self.limit)
        if duty != NEUTRAL_BYTE:
            side = 1.0 if duty < NEUTRAL_BYTE else -1.0
            if self.leg_index != index:
                self.leg_index, self.leg_reversals = index, 0
            self.leg_reversals += self.last_side * side < 0.0
            self.last_side = side
        return duty

    def curvature(self, duty: int, r_g: float) -> float:
        """The ground curvature (1/m, + = right) a byte commands at ground radius r_g (m)."""
        return self.linear_steps(duty) / (self.span * r_g)

    def reversals_after(self, side: float, index: int, plan: Path) -> int:
        """The rudder reversals leg ``index`` makes in all if the rudder goes to ``side`` now
        and then follows the plan's arcs: made so far, this one, and the arcs' own."""
        made = self.leg_reversals if self.leg_index == index else 0
        sides = [side, *(float(g.turn) for g in plan.segments[plan.index + 1 :] if g.turn)]
        count = made + (self.last_side * side < 0.0)
        return count + sum(a != b for a, b in pairwise(sides))


class LineHold:
    """Whether a line is settled on, and the trims that hold it (module doc)."""

    def __init__(self, track: TrackParams) -> None:
        self.track = track
        self.settled_s = 0.0
        """How long (s) on a line within settle_xt_m and settle_deg."""
        self.settled = False
        """Settled on a line: it is held."""
        self.window = TrimWindow()

    def settle(
        self,
        plan: Path | None,
        xt_m: float,
        err_deg: float,
        hold_s: float,
        steady_cmd: bool,
        l1_m: float,
    ) -> None:
        """Whether the vehicle has settled on a line (``settle_s``): on a line segment with
        at least 2 L1 (``l1_m``, m) of it ahead, the rudder within 20 % of the limit
        (``steady_cmd``; a trim's pulse aside); once held, to the line's end; a long one
        from its join. ``err_deg``: |course − path course|."""
        t = self.track
        on_line = False
        trimming = t.line_hold and self.settled  # a trim pulse's byte keeps it settled
        steady = trimming or steady_cmd
        if plan is not None and plan.segments and steady:
            seg = plan.segments[plan.index]
            ahead_m = seg.length_m - plan.progress_m if not plan.over else math.inf
            near_m = 2.0 * l1_m
            stay = t.line_hold and (self.settled or plan.holds_line)
            on_line = seg.turn == 0 and (ahead_m > near_m or stay)
            if on_line and plan.joined != plan.index and plan.holds_line and t.line_hold:
                plan.joined = plan.index  # onto a line: held at once if long, and near it
                long_m = t.join_l1 * l1_m
                after_arc = plan.index > 0 and plan.segments[plan.index - 1].turn != 0
                near = abs(xt_m) < 2.0 * t.settle_xt_m and err_deg < 2.0 * t.settle_deg
                if seg.length_m >= long_m and after_arc and near:
                    self.settled_s = t.settle_s
        if on_line and abs(xt_m) < t.settle_xt_m and err_deg < t.settle_deg:
            self.settled_s += hold_s
        elif not on_line or abs(xt_m) > 2.0 * t.settle_xt_m or err_deg > 2.0 * t.settle_deg:
            self.settled_s = 0.0
        self.settled = self.settled_s >= t.settle_s

    def offset(
        self,
        plan: Path | None,
        xt_m: float,
        raw_err_deg: float | None,
        speed_mps: float,
        hold_s: float,
        m_per_step: float,
        l1_m: float,
        rudder: Rudder,
        index: int,
    ) -> float | None:
        """The byte offset (steps, + = right) holding a settled line, None off one: neutral
        while the mean GPS course error (``raw_err_deg``, GPS course − path, deg) aims near
        enough at the line's end, else a trim pulse of one step (or more) for as many fixes
        as the angle needs. ``m_per_step``: the path length (m) over which one step turns one
        radian (span · r_g)."""
        t, h = self.track, self.window
        if not t.line_hold or not self.settled or raw_err_deg is None or plan is None:
            if h.n or h.wait_fixes or h.pulse_fixes:  # (not a new one every fix off a line)
                self.window = TrimWindow()
            return None
        if h.pulse_fixes > 0:
            h.pulse_fixes -= 1
            return h.pulse_steps
        if h.wait_fixes > 0:
            h.wait_fixes -= 1
            return 0.0
        h.add(raw_err_deg)
        seg = plan.segments[plan.index]
        ahead_m = seg.length_m - plan.progress_m
        if h.n < t.trim_min_fixes or ahead_m < t.trim_stop_l1 * l1_m:
            return 0.0
        mean_deg, sem_deg = h.mean_deg(), h.sem_deg()
        aim_deg = -math.degrees(math.atan2(xt_m, max(ahead_m, t.trim_aim_l1 * l1_m)))
        delta_deg = aim_deg - mean_deg  # the heading change (deg, + = right) the trim makes
        if h.n < t.trim_fixes and sem_deg > t.trim_sem_deg:
            return 0.0
        if abs(delta_deg) < max(t.trim_min_deg, t.trim_z * sem_deg):
            return 0.0
        side = math.copysign(1.0, delta_deg)
        if rudder.reversals_after(side, index, plan) > t.leg_reversals:  # over budget: wait
            end_m = xt_m + ahead_m * math.sin(math.radians(mean_deg))
            # (into the path's end no arc takes up what is left: it is the miss)
            arc_next = plan.index + 1 < len(plan.segments)
            if abs(end_m) < (t.trim_reverse_m if arc_next else t.trim_end_m):
                return 0.0
        # one step for one fix turns V Δt / m_per_step rad
        turn_deg = abs(delta_deg) - t.trim_under * sem_deg
        step_fixes = math.radians(max(0.0, turn_deg)) * m_per_step / (speed_mps * hold_s)
        steps = max(1, math.ceil(step_fixes / t.trim_pulse_fixes))
        fixes = round(step_fixes / steps)
        if fixes == 0:
            return 0.0
        self.window = TrimWindow(
            wait_fixes=t.trim_wait_fixes, pulse_fixes=fixes - 1, pulse_steps=side * steps
        )
        return side * steps
