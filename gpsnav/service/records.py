"""What a run leaves behind: the telemetry CSV and the run's numbers for the summary."""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import IO, TYPE_CHECKING, Any

from gpsnav.guidance.geodesy import distance_m
from gpsnav.guidance.law import Reached, Step
from gpsnav.guidance.reach import cross_track_m
from gpsnav.link.fix import Fix
from gpsnav.pwm.duty import NEUTRAL_BYTE

if TYPE_CHECKING:
    from gpsnav.service.navigator import NavState

TELEMETRY_FIELDS = (
    "time_s", "lat_deg", "lon_deg", "course_deg", "speed_mps", "target_deg", "error_deg",
    "duty", "pwm_us", "waypoint", "dist_m", "state",
)  # fmt: skip


class TelemetryCsv:
    """One row per fix: what the navigator saw and what it commanded."""

    def __init__(self, stream: IO[str], seq: Callable[[int], int] | None = None) -> None:
        """``seq`` numbers the ``waypoint`` column as the file does (Mission.seq)."""
        self._writer = csv.writer(stream)
        self._writer.writerow(TELEMETRY_FIELDS)
        self._seq = seq or (lambda index: index)

    def row(self, time_s: float, fix: Fix, step: Step | None, pwm_us: int, state: NavState) -> None:
        """Write a row; fields the step does not have are left empty."""

        def num(x: float | None, digits: int) -> str:
            return "" if x is None else f"{x:.{digits}f}"

        self._writer.writerow((
            f"{time_s:.3f}", f"{fix.lat_deg:.7f}", f"{fix.lon_deg:.7f}",
            num(fix.course_deg, 2), f"{fix.speed_mps:.2f}",
            num(step.target_deg if step else None, 2), num(step.error_deg if step else None, 2),
            step.duty if step else NEUTRAL_BYTE, pwm_us,
            "" if step is None or step.wp_index is None else self._seq(step.wp_index),
            num(step.dist_m if step else None, 1), state,
        ))  # fmt: skip


LATENCY_BIN_S = 5e-6
"""Width (s) of one bin of the latency histogram: p50 and p99 are good to 5 µs."""
LATENCY_BINS = 4000
"""Bins up to 20 ms; slower answers go in the last bin (the max is kept exactly)."""


class LatencyHistogram:
    """Fix-to-override latencies (s) in fixed memory: quantiles to LATENCY_BIN_S, exact max."""

    def __init__(self) -> None:
        self.counts = [0] * LATENCY_BINS
        self.n = 0
        self.max_s = 0.0

    def add(self, latency_s: float) -> None:
        """Count one latency (s)."""
        self.counts[min(LATENCY_BINS - 1, max(0, int(latency_s / LATENCY_BIN_S)))] += 1
        self.n += 1
        if latency_s > self.max_s:
            self.max_s = latency_s

    def quantile_s(self, q: float) -> float:
        """Upper edge (s) of the bin holding the q-quantile (0..1), nearest rank; NaN if empty."""
        if self.n == 0:
            return math.nan
        rank = max(1, math.ceil(q * self.n))
        seen = 0
        for i, c in enumerate(self.counts):
            seen += c
            if seen >= rank:
                if i == LATENCY_BINS - 1:
                    return self.max_s  # the overflow bin: all we know is the max
                return min(self.max_s, (i + 1) * LATENCY_BIN_S)
        return self.max_s


@dataclass
class RunRecord:
    """Numbers accumulated over a run, in fixed memory unless ``keep_track`` (for plots)."""

    keep_track: bool = False
    """Keep every true position and rudder command (``gpsnav sim --plot/--gpx``)."""
    track: list[tuple[float, float, float]] = field(default_factory=list)
    """True positions (time_s, lat_deg, lon_deg), e.g. GLOBAL_POSITION_INT (keep_track)."""
    commands: list[tuple[float, int]] = field(default_factory=list)
    """Rudder commands (time_s, duty byte) while steering (keep_track)."""
    latency: LatencyHistogram = field(default_factory=LatencyHistogram)
    fixes: int = 0
    overrides_sent: int = 0
    steering_reversals: int = 0
    path_length_m: float = 0.0
    """Length of the true track so far (m)."""
    _last_pos: tuple[float, float] | None = None
    _xtrack_n: int = 0
    _xtrack_sq_m2: float = 0.0
    _xtrack_max_m: float = 0.0
    _last_side: int = 0

    def position(
        self, time_s: float, lat: float, lon: float, leg: tuple[float, float, float, float] | None
    ) -> None:
        """A true position; ``leg`` = (from_lat, from_lon, to_lat, to_lon) active then.
        Exactly 0, 0 is no position (ArduPilot's GLOBAL_POSITION_INT before its EKF has an
        origin: SITL's Rover sent one, and the path read 3967 km)."""
        if lat == 0.0 and lon == 0.0:
            return
        if self._last_pos is not None:
            self.path_length_m += distance_m(self._last_pos[0], self._last_pos[1], lat, lon)
        self._last_pos = (lat, lon)
        if self.keep_track:
            self.track.append((time_s, lat, lon))
        if leg is not None:
            x = abs(cross_track_m(leg[0], leg[1], leg[2], leg[3], lat, lon))
            self._xtrack_n += 1
            self._xtrack_sq_m2 += x * x
            if x > self._xtrack_max_m:
                self._xtrack_max_m = x

    def command(self, time_s: float, duty: int) -> None:
        """A rudder command: sign changes of the deflection counted (reversals)."""
        if self.keep_track:
            self.commands.append((time_s, duty))
        side = (duty > NEUTRAL_BYTE) - (duty < NEUTRAL_BYTE)
        if side != 0:
            if self._last_side != 0 and side != self._last_side:
                self.steering_reversals += 1
            self._last_side = side

    def summary(
        self, reached: list[Reached], waypoints: int, ideal_length_m: float
    ) -> dict[str, Any]:
        """The run's numbers as the ``--json`` summary has them."""
        path = self.path_length_m
        n = self._xtrack_n
        lat = self.latency

        def ms(x_s: float) -> float | None:
            return round(x_s * 1e3, 4) if lat.n else None

        return {
            "waypoints": waypoints,
            "reached": [
                {
                    "index": r.index,
                    "how": r.how,
                    "time_s": round(r.time_s, 3),
                    "lat_deg": round(r.lat_deg, 7),
                    "lon_deg": round(r.lon_deg, 7),
                    # a corner cut (--cut-corners): by how much the waypoint was missed
                    **({} if r.miss_m is None else {"miss_m": round(r.miss_m, 2)}),
                }
                for r in reached
            ],
            "all_reached": len(reached) == waypoints,
            "path_length_m": round(path, 2),
            "ideal_length_m": round(ideal_length_m, 2),
            "path_ratio": round(path / ideal_length_m, 4) if ideal_length_m > 0 else None,
            "xtrack_rms_m": round(math.sqrt(self._xtrack_sq_m2 / n), 3) if n else None,
            "xtrack_max_m": round(self._xtrack_max_m, 3) if n else None,
            "steering_reversals": self.steering_reversals,
            "overrides_sent": self.overrides_sent,
            "fixes": self.fixes,
            "latency_ms": {
                "p50": ms(lat.quantile_s(0.5)),
                "p99": ms(lat.quantile_s(0.99)),
                "max": ms(lat.max_s),
            },
        }
