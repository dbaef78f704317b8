"""The paper's law's knobs (the ``[guidance]`` table): gpsnav.guidance.law.GuidanceParams.

Apart from the law so that gpsnav.config, and with it ``gpsnav --help``, needs only these
declarations and not the law, the mission model and the reach rules (benchmarks/startup.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from gpsnav.guidance.geodesy import BEARING_METHODS, BearingMethod
from gpsnav.pwm.duty import DEFAULT_GAIN, DEFAULT_LIMIT, NEUTRAL_BYTE
from gpsnav.tunable import check_ranges, tunable

ReachArea = Literal["circle", "box"]
GROUP = "guidance (the paper's law)"
"""--help section of the law's flags."""


@dataclass(frozen=True)
class GuidanceParams:
    """Every knob of the law, with its unit, default and range (the ``[guidance]`` table)."""

    gain: float = tunable(
        DEFAULT_GAIN, help="K, byte steps per degree of heading error (eq. 5)", units="byte/deg",
        min=0, min_open=True, flag="--gain", metavar="K", group=GROUP,
    )  # fmt: skip
    """K (byte steps per degree of heading error), eq. 5; see gpsnav.pwm.duty.DEFAULT_GAIN."""
    reach_radius_m: float = tunable(
        3.0, help="reach radius R", units="m", min=0, min_open=True, flag="--radius",
        metavar="M", group=GROUP,
    )  # fmt: skip
    """R (m): the paper's GPS error; inside it the target is reached (eq. 4)."""
    reach_area: ReachArea = tunable(
        "circle", help="reaching area: a circle of radius R, or the paper's box",
        choices=("circle", "box"), flag="--reach-area", group=GROUP,
    )  # fmt: skip
    """"circle" of radius R, or the paper's "box" |dLat| < X and |dLon| < X."""
    reach_by_passing: bool = tunable(
        True, help="also reach a target once past it",
        no_flag="the errata's fix for orbiting (docs/laws.md); off only to study the paper's law",
    )  # fmt: skip
    """Also reach a target once past the line through it perpendicular to the leg."""
    bearing: BearingMethod = tunable(
        "great-circle", help="target-heading method", choices=BEARING_METHODS,
        flag="--bearing", group=GROUP,
    )  # fmt: skip
    """Target-heading method: "great-circle", "equirect" or "paper" (SPEC §1.5, §2)."""
    dead_band_deg: float = tunable(
        5.0, help="rudder neutral below this |heading error|", units="deg", min=0, max=180,
        max_open=True, flag="--dead-band", metavar="DEG", group=GROUP,
    )  # fmt: skip
    """|error| below this (deg) keeps the rudder neutral, so the 1–2° of GPS course noise does
    not move the rudder on a straight leg. Lower it for a tighter line at the cost of rudder
    reversals; the gain × dead band block of docs/quality.md shows the trade."""
    limit: int = tunable(
        DEFAULT_LIMIT, help="deflection limit either side of 127", units="byte steps", min=0,
        max=NEUTRAL_BYTE, flag="--limit", metavar="N", group=GROUP,
    )  # fmt: skip
    """Deflection limit (byte steps either side of 127): 107 … 147 by default."""
    min_speed_mps: float = tunable(
        1.0, help="hold the rudder neutral below this ground speed", units="m/s",
        flag="--min-speed", metavar="MPS", group=GROUP,
    )  # fmt: skip
    """Below this ground speed (m/s) the GPS course is noise: hold the rudder neutral. The
    track law, moving off, steers below it once its averaged course is as sure as one fix's
    at this speed (gpsnav.guidance.track_filter ``FixFilter.start_sure``)."""
    indecision_deg: float = tunable(
        160.0, help="above this |heading error| a change of turn sign is refused", units="deg",
        min=0, max=180, min_open=True,
        no_flag="ArduPilot L1's value; a config-file knob for studies, not for a flight",
    )  # fmt: skip
    """Above this |error| (deg) a change of turn sign is refused (as ArduPilot's L1)."""

    def __post_init__(self) -> None:
        check_ranges(self)
