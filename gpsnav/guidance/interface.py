"""One interface for the guidance laws: what the navigator may ask of any law.

As ArduPilot's ``AP_L1_Control`` implements ``AP_Navigation`` so that a vehicle swaps
controllers without asking which it holds, the navigator, the summary and ``gpsnav sim`` talk
to a ``Law`` and never ask which one it is. The paper's law (gpsnav.guidance.law) and the
track law (gpsnav.guidance.track) both implement it; where the paper's law has nothing to
say (no turn radius, no wind, no plans, no use for the vehicle's steering facts) it answers
None, 0 or an empty list, and takes the facts as no-ops.

Pure: no I/O, no clock. A ``Law`` keeps its own state between fixes (each law's module doc
names it); the interface only says how it is read and told.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

from gpsnav.guidance.law import GuidanceParams, Reached, Step
from gpsnav.guidance.mission import Waypoint
from gpsnav.guidance.wind import WindFit

if TYPE_CHECKING:
    from gpsnav.guidance.track_roll import RollResponse


@dataclass(frozen=True)
class LawStatus:
    """What a law that models the vehicle knows now, for the logs and the run's summary:
    its turn radius at the deflection limit (m) and how it was found (``samples`` turns
    measured over ``turned_deg`` of turning; 0 samples: the prior), the waypoints missed and
    flown back to (``loop_backs``), and the wind (current) it plans and steers with."""

    turn_radius_m: float
    samples: int
    turned_deg: float
    loop_backs: int
    wind: WindFit | None
    wind_fitted: WindFit | None = None
    """The last wind fitted, before the dead band that takes a small one as calm."""
    corner_passes_m: tuple[float, ...] = ()
    """Each corner turned at the bank limit (track_turn): its pass (m from the waypoint, the
    fixes' closest chord), in order."""


class Law(Protocol):
    """A guidance law over a list of targets: one fix in, one Step out (see module doc).

    The vehicle's facts (``set_*``) may come before or after the first fix; a law that has no
    use for one ignores it."""

    index: int
    """The active target's index (== len(waypoints) once the mission is complete)."""

    @property
    def params(self) -> GuidanceParams:
        """The paper's knobs the law steers with (gain, reach radius, deflection limit, ...)."""
        ...

    @property
    def waypoints(self) -> tuple[Waypoint, ...]:
        """The targets, in order."""
        ...

    @property
    def reached(self) -> list[Reached]:
        """The targets reached so far, in order."""
        ...

    @property
    def origin(self) -> tuple[float, float] | None:
        """Where the first fix was (lat_deg, lon_deg); None before it."""
        ...

    @property
    def leg_start(self) -> tuple[float, float] | None:
        """Start of the active leg (lat_deg, lon_deg); None before the first fix."""
        ...

    @property
    def done(self) -> bool:
        """True once every target has been reached (or given up)."""
        ...

    def update(
        self,
        lat_deg: float,
        lon_deg: float,
        course_deg: float | None,
        speed_mps: float,
        time_s: float,
    ) -> Step:
        """One fix (deg, deg, deg or None, m/s, s on the law's clock) → the step."""
        ...

    def position(self, pose: tuple[float, float, float, float]) -> int | None:
        """The autopilot's own position estimate between fixes (lat, lon deg; its velocity
        north, east m/s): a new duty byte to send now, or None (the fix's stands)."""
        ...

    def skip_target(self, lat_deg: float, lon_deg: float) -> int:
        """Give up the active target unreached; the next leg starts at the vehicle (deg).
        Returns the index given up."""
        ...

    def go_to(self, index: int, lat_deg: float, lon_deg: float) -> None:
        """Make target ``index`` the active one now, unreached, the leg from the vehicle (deg)."""
        ...

    # --- the vehicle's facts ------------------------------------------------------------

    @property
    def steering_facts(self) -> bool:
        """True: the law models the vehicle's steering, so the service reads the steering
        channel's dead zone and the full-lock turn radius for it (``set_dead_zone``,
        ``set_vehicle_radius``); False: reading them would be wasted."""
        ...

    def set_vehicle_type(self, mav_type: int, stick: str | None = None) -> None:
        """The vehicle's MAV_TYPE (and a plane's stick, "roll" or "rudder") is known."""
        ...

    def set_bank_limit(
        self,
        steps: int,
        bank_deg: float,
        roll: RollResponse | None = None,
        min_period_s: float | None = None,
    ) -> None:
        """The stick commands a bank: the deflection limit is ``steps`` byte steps, which
        bank the vehicle ``bank_deg`` (deg); it rolls as ``roll`` (None: not known); the
        autopilot's own tracking period is ``min_period_s`` (s; None: not known)."""
        ...

    def set_dead_zone(self, steps: float) -> None:
        """The steering's dead zone (byte steps either side of 127)."""
        ...

    def set_air_speed(self, air_speed_mps: float, time_s: float) -> None:
        """The vehicle measured its air speed (m/s, a sensor's) at ``time_s`` (s, law clock)."""
        ...

    def set_vehicle_radius(self, radius_m: float) -> None:
        """A prior turn radius (m) at the deflection limit from the vehicle's parameters
        (its full-lock radius, scaled to the limit)."""
        ...

    # --- what it knows, for logs, plots and the summary ----------------------------------

    @property
    def turn_radius_m(self) -> float | None:
        """The turn radius (m) at the deflection limit the law uses now; None: it uses none."""
        ...

    @property
    def wind(self) -> WindFit | None:
        """The wind (current) the law steers with now; None: it measures none."""
        ...

    @property
    def loop_backs(self) -> int:
        """Waypoints missed and flown back to (0: a law that never loops back)."""
        ...

    @property
    def plans(self) -> list[list[tuple[float, float]]]:
        """Every path planned, as (lat_deg, lon_deg) points (for plots; [] when none)."""
        ...

    def status(self) -> LawStatus | None:
        """What the law knows of the vehicle now (LawStatus); None: it models nothing."""
        ...
