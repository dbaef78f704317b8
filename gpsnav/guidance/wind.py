"""Wind (plane) or current (boat) from GPS ground velocities alone, and what it does to turns.

Model (the fake vehicle's eq. M4, and any vehicle holding its air or water speed): the
ground velocity is u = V_a (sin ψ, cos ψ) + w [m/s], with V_a the air (water) speed, ψ the
heading and w = (w_e, w_n) the wind (current). While V_a holds, every u lies on a circle of
radius V_a centred on w, whatever the heading does, so a circle fitted to the fixes' ground
velocities u_i = V_i (sin χ_i, cos χ_i) (course χ_i, speed V_i) gives w and V_a once the
headings in the window span enough of the circle (a turn or two); a straight leg only
adds points where the circle already is. The fit (Kåsa, in coordinates p_i = u_i − ū):

    [Σ p_e²  Σ p_e p_n] c'   1 [Σ p_e |p|²]
    [Σ p_e p_n  Σ p_n²]    = ─ [Σ p_n |p|²],   w = ū + c',   V_a² = |c'|² + mean |p_i|²,
                             2

accepted when the air headings (of u_i − w) cover ``min_span_deg``, the RMS of
|u_i − w| − V_a is at most ``max_residual`` (m/s; a changing speed or a gust fails it) and
|w| < V_a; a wind below ``dead_fraction`` · V_a is taken as calm (the fit's own bias, so
that a calm run plans and steers exactly as without this), and a wind out of calm is taken
once CONFIRM_FITS fits in a row find it.

Measured air speed. A plane's air speed does not hold in a steep turn (ArduPlane SITL:
20.7–23.6 m/s in a 60° bank at 22 m/s cruise), and a circle of one radius fitted to such a
turn takes the swing for wind. Where the vehicle measures its air speed a_i (an airspeed
sensor: MAVLink VFR_HUD.airspeed) each point keeps its own radius, s · a_i:

    |u_i − w| = s · a_i,      min over (w_e, w_n, s) of Σ (|u_i − w| − s a_i)²,

by the same Gauss-Newton steps (the constant-speed fit is the case a_i = 1, s = V_a). The
scale s (≈ 1) takes the sensor's indicated air speed to the true one (ArduPlane reports an
equivalent air speed; the true one is 1–3 % above it at the heights flown) and the pitot's
own scale error; V_a is then s · mean a_i. On a short arc s and the wind along the arc's
bisector trade, so s is learnt where the headings span SCALE_SPAN_DEG and held on shorter
arcs; before it is learnt a wind below SCALE_DEAD_FRACTION · V_a is calm, and an s outside
SCALE_RANGE is refused always. A window holds points of one kind only (all with a measured
air speed or none): a change of kind starts it again. State: s once learnt.

What wind does to a turn. The vehicle turns its *heading* at ω = V_a / r at the deflection
limit (r = the air / water turn radius, gpsnav.guidance.turn_radius). On a ground course χ,
with s = √(V_a² − w_c²) the air speed along χ (w_c = the wind across χ) and |u| = s + w·χ̂,
the ground track's curvature is κ_g = ω (a · u) / |u|³ = V_a s / (r |u|²) [1/m], so the
ground radius at the limit is

    r_g(χ) = f(χ) · r,   f(χ) = |u|² / (V_a s)   [-],

(1 + W/V_a)² downwind, (1 − W/V_a)² upwind, √(1 − (W/V_a)²) across: a path's arcs are
flyable where their ground radius is at least r_g of every course they sweep.

Pure: numbers in, numbers out. State: the window of ground velocities and the last fit.
"""

from __future__ import annotations

import math
import statistics
from collections import deque
from dataclasses import dataclass

from gpsnav.guidance.geodesy import wrap360

ARC_STEP_DEG = 2.0
"""Courses of an arc tried (deg apart) for its largest ground radius."""


@dataclass(frozen=True)
class WindFit:
    """A fitted wind: blowing towards (east, north) (m/s) and the air (water) speed (m/s)."""

    east_mps: float
    north_mps: float
    air_speed_mps: float
    sigma_mps: float = 0.0
    """Standard error (m/s) of the wind vector (of the fit's centre)."""
    measured_air: bool = False
    """Fitted against the measured air speed (module doc), not a constant one."""

    @property
    def fraction(self) -> float:
        """|w| / V_a (-): 0.3 is a 30 % crosswind."""
        return math.hypot(self.east_mps, self.north_mps) / self.air_speed_mps

    @property
    def speed_mps(self) -> float:
        """|w| (m/s)."""
        return math.hypot(self.east_mps, self.north_mps)

    @property
    def from_deg(self) -> float:
        """Where it blows from (deg true, meteorological, [0, 360))."""
        return wrap360(math.degrees(math.atan2(-self.east_mps, -self.north_mps)))

    def radius_factor(self, course_deg: float) -> float:
        """f(χ) = r_g / r (-) on the ground course χ (deg): see the module doc."""
        c = math.radians(course_deg)
        ue, un = math.sin(c), math.cos(c)
        across = self.east_mps * un - self.north_mps * ue  # w · (right normal of χ)
        va = self.air_speed_mps
        s = math.sqrt(max(va * va - across * across, 1e-9 * va * va))
        ground = s + self.east_mps * ue + self.north_mps * un
        if ground <= 0.0:  # cannot make good this course at all: no arc is flyable on it
            return math.inf
        return ground * ground / (va * s)

    def arc_factor(self, from_deg: float, sweep_deg: float) -> float:
        """The largest f (-) over the courses an arc sweeps from ``from_deg`` (deg, + = right)."""
        if self.east_mps == 0.0 and self.north_mps == 0.0:
            return 1.0
        n = max(1, math.ceil(abs(sweep_deg) / ARC_STEP_DEG))
        return max(self.radius_factor(from_deg + sweep_deg * i / n) for i in range(n + 1))

    def max_radius_factor(self) -> float:
        """The largest f over all courses, (1 + |w| / V_a)² (downwind) (-)."""
        return (1.0 + self.fraction) ** 2

    def air(self, course_deg: float, speed_mps: float) -> tuple[float, float]:
        """(heading deg, air speed m/s) of the ground velocity (course deg, speed m/s): u − w."""
        c = math.radians(course_deg)
        ae = speed_mps * math.sin(c) - self.east_mps
        an = speed_mps * math.cos(c) - self.north_mps
        return wrap360(math.degrees(math.atan2(ae, an))), math.hypot(ae, an)


CALM = WindFit(0.0, 0.0, 1.0)
"""No wind: f = 1 on every course, air = ground."""


class WindEstimate:
    """Wind and air speed from (time, course, speed) fixes by the circle fit (module doc)."""

    def __init__(
        self,
        *,
        window_s: float = 90.0,
        min_span_deg: float = 60.0,
        max_residual_mps: float = 0.15,
        max_error: float = 0.02,
        dead_fraction: float = 0.03,
        min_speed_mps: float = 1.0,
        settle_s: float = 15.0,
        bin_s: float = 1.0,
        max_points: int = 600,
        air_speed_age_s: float = 0.5,
    ) -> None:
        self.window_s = window_s
        self.min_span_deg = min_span_deg
        self.max_residual_mps = max_residual_mps
        self.max_error = max_error
        self.dead_fraction = dead_fraction
        self.min_speed_mps = min_speed_mps
        self.settle_s = settle_s
        self.bin_s = bin_s
        self.air_speed_age_s = air_speed_age_s
        """A fix is fitted with the air speed measured at most this long (s) before it (0:
        never); ``update``'s own air speed argument goes first."""
        self._air: tuple[float, float] | None = None  # (air speed m/s, time s) last measured
        self._bin: tuple[float, float, float, int, float] | None = None
        # (t0 s, Σu_e, Σu_n, n, Σa; 0 when no air speed is measured)
        self._moving_since: float | None = None  # time (s) the vehicle last started moving
        self._points: deque[tuple[float, float, float, float]] = deque(maxlen=max_points)
        # (time_s, u_e, u_n, a) m/s: a the measured air speed, 1.0 where none is (module doc)
        self._measured: bool | None = None  # the window's points have a measured air speed
        self._scale: float | None = None  # s (module doc), once a wide enough arc told it
        self._reported: WindFit = CALM  # the fit last reported as a change
        self._found = 0  # fits in a row past the dead band (CONFIRM_FITS)
        self.fit: WindFit = CALM
        """The last accepted fit (CALM until one is, and while the wind is below the dead band)."""
        self.fits = 0
        """Fits accepted so far (0: the wind is not known yet)."""
        self.raw: WindFit | None = None
        """The last accepted fit before the dead band (None before the first)."""

    def update(
        self,
        time_s: float,
        course_deg: float | None,
        speed_mps: float,
        air_speed_mps: float | None = None,
    ) -> bool:
        """One fix (s, deg or None, m/s) and the air speed measured with it (m/s; None: the
        last one given to ``air_speed`` while it is fresh, else the constant-speed fit); True
        when the accepted fit changed: from or to calm, or by CHANGE_FRACTION · V_a since the
        last change reported."""
        air = self._air
        if air_speed_mps is None and air is not None and self.air_speed_age_s > 0.0:
            air_speed_mps = air[0] if 0.0 <= time_s - air[1] <= self.air_speed_age_s else None
        if course_deg is None or speed_mps < self.min_speed_mps:
            self._moving_since = self._bin = None
            return False
        if self._moving_since is None:
            self._moving_since = time_s
        if time_s - self._moving_since < self.settle_s:
            return False  # still speeding up from a start: not at its air speed yet
        c = math.radians(course_deg)
        ue, un = speed_mps * math.sin(c), speed_mps * math.cos(c)
        a = air_speed_mps if air_speed_mps is not None and air_speed_mps > 0.0 else 0.0
        measured = a > 0.0
        b = self._bin
        if b is None or time_s < b[0] or (b[4] > 0) != measured:
            self._bin = (time_s, ue, un, 1, a)
            return False
        self._bin = (b[0], b[1] + ue, b[2] + un, b[3] + 1, b[4] + a)
        if time_s - b[0] < self.bin_s:
            return False
        # the bin's mean is one point (its noise averaged; its chord's sag on a 15 °/s turn
        # is 0.3 % of V_a): the fit runs once a bin, on window_s / bin_s points
        t0, se, sn, k, sa = self._bin
        self._bin = None
        pts = self._points
        if self._measured is not None and self._measured != measured:
            pts.clear()  # the air speed came or went: one kind of point in a window
        self._measured = measured
        pts.append((0.5 * (t0 + time_s), se / k, sn / k, sa / k if measured else 1.0))
        while pts and pts[0][0] < time_s - self.window_s:
            pts.popleft()
        fit = self._fit()
        if fit is None:
            return False
        self.raw = fit
        self.fits += 1
        dead = self.dead_fraction
        if self._measured and self._scale is None:
            dead = max(dead, SCALE_DEAD_FRACTION)
        if fit.fraction < dead or fit.fraction * fit.air_speed_mps < (
            SIGNIFICANT_SIGMAS * fit.sigma_mps
        ):
            fit = CALM
        self._found = 0 if fit is CALM else self._found + 1
        last = self._reported
        if last is CALM and 0 < self._found < CONFIRM_FITS:
            fit = CALM  # a wind out of calm: not yet confirmed
        moved = math.hypot(fit.east_mps - last.east_mps, fit.north_mps - last.north_mps)
        self.fit = fit
        if (fit is CALM) == (last is CALM) and moved < CHANGE_FRACTION * fit.air_speed_mps:
            return False  # the same wind, a little better known: not worth a new plan
        self._reported = fit
        return True

    def air_speed(self, air_speed_mps: float, time_s: float) -> None:
        """The vehicle measured its air speed (m/s) at ``time_s`` (s): the next fixes, while
        ``air_speed_age_s`` allows, are fitted with it."""
        self._air = (air_speed_mps, time_s)

    def _fit(self) -> WindFit | None:
        pts = self._points
        n = len(pts)
        if n < MIN_POINTS:
            return None
        start = _kasa([(e, nn) for _, e, nn, _ in pts])
        if start is None:
            return None  # all on a line (a straight leg): the circle is not seen yet
        mean_a = sum(p[3] for p in pts) / n
        # a measured air speed's scale s: learnt on half a circle or more, held on a shorter
        # arc once learnt (until then fitted, and a small wind taken as calm: update)
        learn = bool(self._measured) and _span_deg(_headings(pts, *start[:2])) >= SCALE_SPAN_DEG
        held = None if learn or not self._measured else self._scale  # s held: learnt before
        free = held is None
        s0 = start[2] / mean_a if held is None else held
        fit = _geometric(pts, start[0], start[1], s0, free)
        if fit is None:
            return None
        # points off the circle by far more than the noise (a start's acceleration, a
        # throttle change) leave the window; many of them: the older half flew at another speed
        we, wn, scale = fit
        res = [abs(math.hypot(e - we, nn - wn) - scale * a) for _, e, nn, a in pts]
        cut = max(OUTLIER_MADS * 1.4826 * statistics.median(res), OUTLIER_FLOOR * scale * mean_a)
        keep = [p for p, x in zip(pts, res, strict=True) if x <= cut]
        if len(keep) < n:
            if len(keep) < 2 * n // 3:
                for _ in range(n // 2):
                    pts.popleft()
                return None
            pts.clear()
            pts.extend(keep)
            if len(pts) < MIN_POINTS:
                return None
            fit = _geometric(pts, we, wn, scale, free)
            if fit is None:
                return None
            we, wn, scale = fit
            mean_a = sum(p[3] for p in pts) / len(pts)
        step = _gauss_newton(pts, we, wn, scale, free)
        va = scale * mean_a
        if step is None or not va > 0.0 or math.hypot(we, wn) >= 0.9 * va:
            return None
        if self._measured and not SCALE_RANGE[0] <= scale <= SCALE_RANGE[1]:
            return None  # no airspeed sensor reads that far off: a short arc's trade
        _, (rms, centre_sigma) = step
        if rms > self.max_residual_mps or centre_sigma > self.max_error * va:
            return None
        if _span_deg(_headings(pts, we, wn)) < self.min_span_deg:
            return None
        if learn:
            self._scale = scale
        return WindFit(we, wn, va, centre_sigma, bool(self._measured))


SCALE_SPAN_DEG = 180.0
"""The measured air speed's scale s is learnt from a window whose air headings span this
(deg); on a shorter arc s and the wind along the arc's bisector trade (a 90° corner with the
airspeed swinging fits either), so there s is held at the value last learnt."""
SCALE_RANGE = (0.97, 1.25)
"""The scales s (-) a fit against a measured air speed may find; a fit outside is refused.
A true over an indicated air speed is 1 at sea level and 1.22 at 4 km (ISA), and a pitot's
own error a few % (ArduPlane SITL's s: 1.04); a short arc that trades s for a wind can fit
far outside (0.91, with 3.2 m/s of wind, in calm SITL)."""
SCALE_DEAD_FRACTION = 0.1
"""Until s is learnt, a wind below this × V_a is taken as calm: a short arc's trade of s for
a wind fits up to 7 % of V_a in calm SITL (cut square, 60° bank). A stronger wind is planned
with from the first corner, a weaker one once half a circle is flown."""
CONFIRM_FITS = 2
"""A wind out of calm is taken at the CONFIRM_FITS-th fit in a row that finds it (one a bin):
a wind holds for minutes, and a single bin's fit past the dead band that the next does not
repeat is the fit's noise (calm ArduPlane SITL, cut square: 0.9–1.3 m/s for one fit, in 2 of
7 flights, once the straights had spanned half a circle and s was learnt)."""
CHANGE_FRACTION = 0.03
"""A fit this far (× V_a) from the last one reported is a change (a reason to re-plan)."""
SIGNIFICANT_SIGMAS = 3.0
"""A wind is taken only when it is this many of its standard errors from calm."""
MIN_POINTS = 10
"""Fewest points (bins of ground velocities) a fit is made from."""
OUTLIER_MADS = 4.0
"""A ground velocity further off the fitted circle than this many (normal-scaled) median
absolute residuals is dropped from the window."""
OUTLIER_FLOOR = 0.01
"""... but never for less than this × V_a (noise-free data)."""


def _headings(pts: deque[tuple[float, float, float, float]], we: float, wn: float) -> list[float]:
    """The air headings (deg, [0, 360)) of the points in the wind (w_e, w_n) (m/s)."""
    return [math.degrees(math.atan2(e - we, nn - wn)) % 360.0 for _, e, nn, _ in pts]


def _geometric(
    pts: deque[tuple[float, float, float, float]],
    we: float,
    wn: float,
    scale: float,
    free: bool = True,
) -> tuple[float, float, float] | None:
    """The geometric circle fit from a start (w_e, w_n, s), by Gauss-Newton steps (s held
    unless ``free``)."""
    for _ in range(GAUSS_NEWTON_STEPS):
        step = _gauss_newton(pts, we, wn, scale, free)
        if step is None:
            return None
        (we, wn, scale), _ = step
    return we, wn, scale


GAUSS_NEWTON_STEPS = 3
"""Gauss-Newton steps of the geometric circle fit after Kåsa's algebraic start."""


def _kasa(points: list[tuple[float, float]]) -> tuple[float, float, float] | None:
    """Kåsa's algebraic circle fit (centre e, n and radius), None when the points are on a
    line (module doc)."""
    n = len(points)
    me = sum(p[0] for p in points) / n
    mn = sum(p[1] for p in points) / n
    see = sen = snn = re = rn = sq = 0.0
    for e, nn in points:
        pe, pn = e - me, nn - mn
        q = pe * pe + pn * pn
        see += pe * pe
        sen += pe * pn
        snn += pn * pn
        re += pe * q
        rn += pn * q
        sq += q
    det = see * snn - sen * sen
    if det <= 1e-9 * (see + snn) ** 2:
        return None
    ce = 0.5 * (re * snn - rn * sen) / det
    cn = 0.5 * (rn * see - re * sen) / det
    return me + ce, mn + cn, math.sqrt(ce * ce + cn * cn + sq / n)


def _gauss_newton(
    pts: deque[tuple[float, float, float, float]],
    we: float,
    wn: float,
    scale: float,
    free: bool = True,
) -> tuple[tuple[float, float, float], tuple[float, float]] | None:
    """One Gauss-Newton step of min Σ (|u_i − w| − s a_i)² (module doc), s held unless
    ``free``: ((w_e, w_n, s) after it, (RMS residual m/s, σ of the centre m/s before it));
    None when singular."""
    a = [[0.0] * 3 for _ in range(3)]
    g = [0.0] * 3
    ss = 0.0
    for _, e, nn, air in pts:
        de, dn = e - we, nn - wn
        d = math.hypot(de, dn)
        if d <= 0.0:
            continue
        j = (-de / d, -dn / d, -air if free else 0.0)
        res = d - scale * air
        ss += res * res
        for i in range(3):
            g[i] += j[i] * res
            for k in range(3):
                a[i][k] += j[i] * j[k]
    if not free:
        a[2][2] = 1.0  # s held: its row solves to no step
    inv = _inverse3(a)
    if inv is None:
        return None
    delta = [-sum(inv[i][k] * g[k] for k in range(3)) for i in range(3)]
    n = len(pts)
    var = ss / max(1, n - 3)
    sigma = math.sqrt(max(0.0, var * (inv[0][0] + inv[1][1])))
    return (we + delta[0], wn + delta[1], scale + delta[2]), (math.sqrt(ss / n), sigma)


def _inverse3(m: list[list[float]]) -> list[list[float]] | None:
    """The inverse of a 3 × 3 matrix, None when (nearly) singular."""
    (a, b, c), (d, e, f), (g, h, i) = m
    co = [
        [e * i - f * h, c * h - b * i, b * f - c * e],
        [f * g - d * i, a * i - c * g, c * d - a * f],
        [d * h - e * g, b * g - a * h, a * e - b * d],
    ]
    det = a * co[0][0] + b * co[1][0] + c * co[2][0]
    scale = max(abs(x) for row in m for x in row)
    if scale == 0.0 or abs(det) <= 1e-12 * scale**3:
        return None
    return [[x / det for x in row] for row in co]


def _span_deg(angles_deg: list[float]) -> float:
    """The smallest arc (deg) that holds every angle: 360 less the largest gap between them."""
    a = sorted(angles_deg)
    gaps = [b - x for x, b in zip(a, a[1:], strict=False)] + [a[0] + 360.0 - a[-1]]
    return 360.0 - max(gaps)
