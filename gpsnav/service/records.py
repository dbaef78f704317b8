"""What a run leaves behind: the telemetry CSV and the run's numbers for the summary."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from itertools import pairwise
from typing import IO, Any

from gpsnav.guidance.geodesy import distance_m
from gpsnav.guidance.law import Reached, Step
from gpsnav.guidance.reach import cross_track_m
from gpsnav.link.fix import Fix
from gpsnav.pwm.duty import NEUTRAL_BYTE

TELEMETRY_FIELDS = (
    "time_s", "lat_deg", "lon_deg", "course_deg", "speed_mps", "target_deg", "error_deg",
    "duty", "pwm_us", "waypoint", "dist_m", "state",
)  # fmt: skip


class TelemetryCsv:
    """One row per fix: what the navigator saw and what it commanded."""

    def __init__(self, stream: IO[str]) -> None:
        self._writer = csv.writer(stream)
        self._writer.writerow(TELEMETRY_FIELDS)

    def row(self, time_s: float, fix: Fix, step: Step | None, pwm_us: int, state: str) -> None:
        """Write a row; fields the step does not have are left empty."""

        def num(x: float | None, digits: int) -> str:
            return "" if x is None else f"{x:.{digits}f}"

        self._writer.writerow((
            f"{time_s:.3f}", f"{fix.lat_deg:.7f}", f"{fix.lon_deg:.7f}",
            num(fix.course_deg, 2), f"{fix.speed_mps:.2f}",
            num(step.target_deg if step else None, 2), num(step.error_deg if step else None, 2),
            step.duty if step else NEUTRAL_BYTE, pwm_us,
            "" if step is None or step.wp_index is None else step.wp_index,
            num(step.dist_m if step else None, 1), state,
        ))  # fmt: skip


def percentile(sorted_values: list[float], q: float) -> float:
    """The q-quantile (0..1) of already sorted values, nearest-rank; NaN when empty."""
    if not sorted_values:
        return math.nan
    rank = max(1, math.ceil(q * len(sorted_values)))
    return sorted_values[rank - 1]


@dataclass
class RunRecord:
    """Numbers accumulated over a run (track in deg, latencies in s)."""

    track: list[tuple[float, float, float]] = field(default_factory=list)
    """True positions (time_s, lat_deg, lon_deg), e.g. GLOBAL_POSITION_INT."""
    xtrack_m: list[float] = field(default_factory=list)
    latencies_s: list[float] = field(default_factory=list)
    commands: list[tuple[float, int]] = field(default_factory=list)
    """Rudder commands (time_s, duty byte) while steering."""
    fixes: int = 0
    overrides_sent: int = 0
    steering_reversals: int = 0
    _last_side: int = 0

    def position(
        self, time_s: float, lat: float, lon: float, leg: tuple[float, float, float, float] | None
    ) -> None:
        """A true position; ``leg`` = (from_lat, from_lon, to_lat, to_lon) active then."""
        self.track.append((time_s, lat, lon))
        if leg is not None:
            self.xtrack_m.append(cross_track_m(leg[0], leg[1], leg[2], leg[3], lat, lon))

    def command(self, time_s: float, duty: int) -> None:
        """A rudder command: kept, and sign changes of the deflection counted (reversals)."""
        self.commands.append((time_s, duty))
        side = (duty > NEUTRAL_BYTE) - (duty < NEUTRAL_BYTE)
        if side != 0:
            if self._last_side != 0 and side != self._last_side:
                self.steering_reversals += 1
            self._last_side = side

    def path_length_m(self) -> float:
        """Length of the true track (m)."""
        return sum(distance_m(a[1], a[2], b[1], b[2]) for a, b in pairwise(self.track))

    def summary(
        self, reached: list[Reached], waypoints: int, ideal_length_m: float
    ) -> dict[str, Any]:
        """The run's numbers as the ``--json`` summary has them."""
        lat_ms = sorted(x * 1e3 for x in self.latencies_s)
        path = self.path_length_m()
        xt = self.xtrack_m
        return {
            "waypoints": waypoints,
            "reached": [
                {"index": r.index, "how": r.how, "time_s": round(r.time_s, 3)} for r in reached
            ],
            "all_reached": len(reached) == waypoints,
            "path_length_m": round(path, 2),
            "ideal_length_m": round(ideal_length_m, 2),
            "path_ratio": round(path / ideal_length_m, 4) if ideal_length_m > 0 else None,
            "xtrack_rms_m": round(math.sqrt(sum(x * x for x in xt) / len(xt)), 3) if xt else None,
            "xtrack_max_m": round(max(abs(x) for x in xt), 3) if xt else None,
            "steering_reversals": self.steering_reversals,
            "overrides_sent": self.overrides_sent,
            "fixes": self.fixes,
            "latency_ms": {
                "p50": round(percentile(lat_ms, 0.5), 4) if lat_ms else None,
                "p99": round(percentile(lat_ms, 0.99), 4) if lat_ms else None,
                "max": round(lat_ms[-1], 4) if lat_ms else None,
            },
        }
