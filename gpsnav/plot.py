"""Track and rudder plots of a run (matplotlib, no screen needed)."""

from __future__ import annotations

import math
from collections.abc import Sequence

from gpsnav.guidance.geodesy import enu_offset_m
from gpsnav.guidance.mission import Mission, Waypoint
from gpsnav.pwm.duty import NEUTRAL_BYTE
from gpsnav.service.records import RunRecord


def plot_run(
    path: str,
    mission: Mission,
    start: Waypoint,
    record: RunRecord,
    radius_m: float,
    title: str | None = None,
    planned: Sequence[Sequence[tuple[float, float]]] = (),
) -> None:
    """Write a PNG: the track over the mission (metres east/north of the start), waypoints
    with their reach circles (radius_m, m), the paths the law planned (``planned``: lists of
    (lat_deg, lon_deg), dashed; the track law's), and the rudder command over time below."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    def en(lat: float, lon: float) -> tuple[float, float]:
        return enu_offset_m(start.lat_deg, start.lon_deg, lat, lon)

    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(8, 10), height_ratios=(3, 1))
    route = [en(start.lat_deg, start.lon_deg)] + [
        en(w.lat_deg, w.lon_deg) for w in mission.waypoints
    ]
    ax.plot([p[0] for p in route], [p[1] for p in route], ":", color="0.6", label="legs")
    for i, plan in enumerate(planned):
        pts = [en(lat, lon) for lat, lon in plan]
        ax.plot(
            [p[0] for p in pts], [p[1] for p in pts], "--", color="tab:orange", lw=1.0,
            label="planned path" if i == 0 else None, zorder=3,
        )  # fmt: skip
    track = [en(lat, lon) for _, lat, lon in record.track]
    if track:
        ax.plot(
            [p[0] for p in track],
            [p[1] for p in track],
            color="tab:blue",
            lw=2.2 if planned else 1.2,
            alpha=0.6 if planned else 1.0,
            label="track",
        )
    for i, (e, n) in enumerate(route[1:]):
        ax.add_patch(Circle((e, n), radius_m, color="tab:red", alpha=0.3))
        ax.plot(e, n, "x", color="tab:red")
        ax.annotate(f"WP{mission.seq(i)}", (e, n), textcoords="offset points", xytext=(5, 5))
    ax.plot(0, 0, "o", color="k", label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_title(title or mission.name or "gpsnav run")
    ax.legend(loc="best")
    ax.grid(True, alpha=0.3)
    if record.commands:
        t = [c[0] for c in record.commands]
        ax2.step(t, [NEUTRAL_BYTE - c[1] for c in record.commands], where="post", color="tab:green")
    ax2.axhline(0, color="0.5", lw=0.8)
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel("rudder (127 − byte, + = right)")
    ax2.grid(True, alpha=0.3)
    if not math.isfinite(ax2.get_ylim()[0]):
        ax2.set_ylim(-25, 25)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
