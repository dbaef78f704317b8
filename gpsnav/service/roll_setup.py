"""A bank stick's roll response and tracking period, from the autopilot's parameters read at start.

The track law leads its fix on a stick that commands a bank by the course's delay of the
autopilot's roll (gpsnav.guidance.track_roll): ArduPlane's roll controller asks for the roll
rate (bank error) / RLL2SRV_TCONST, at most RLL2SRV_RMAX (``AP_RollController``), PX4's
(bank error) / FW_R_TC, at most FW_R_RMAX. The ``[track]`` keys ``roll_tau_s`` and
``roll_rate_max_dps`` override them; a parameter the autopilot does not answer is its
firmware's default.

The autopilot's own tracking period on the airframe (ArduPlane NAVL1_PERIOD, PX4
NPFG_PERIOD), tuned to that roll, is the track law's shortest L1 period there when none is
set (``l1_period``): the law's default, the period whose L1 distance is the turn radius, is
~7 s at a 60° bank, and the fake plane rolling as SITL does weaved into a loop-back on it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from gpsnav.guidance.track_params import TrackParams
from gpsnav.guidance.track_roll import RollResponse, course_delay_s


@dataclass(frozen=True)
class RollParams:
    """An autopilot's names for a bank stick's roll time constant (s), roll rate limit
    (deg/s, 0 = none) and tracking period (s), and its firmware's roll defaults."""

    tau: str
    rate: str
    period: str
    default: RollResponse

    @property
    def names(self) -> tuple[str, str, str]:
        """The three parameters to read at start."""
        return self.tau, self.rate, self.period


ARDUPLANE = RollParams("RLL2SRV_TCONST", "RLL2SRV_RMAX", "NAVL1_PERIOD", RollResponse(0.5, None))
"""ArduPlane's (defaults RLL2SRV_TCONST 0.5 s, RLL2SRV_RMAX 0; its L1 period NAVL1_PERIOD)."""
PX4 = RollParams("FW_R_TC", "FW_R_RMAX", "NPFG_PERIOD", RollResponse(0.4, 70.0))
"""PX4's fixed wing's (defaults FW_R_TC 0.4 s, FW_R_RMAX 70 °/s; its NPFG period)."""


def bank_response(
    track: TrackParams, params: Mapping[str, float | None], names: RollParams, bank_deg: float
) -> tuple[RollResponse, float | None, list[str]]:
    """A stick whose limit banks ``bank_deg`` (deg): its roll response (``roll_response``),
    the autopilot's tracking period (s, ``l1_period``; None: not answered, or one is set),
    and the notes that log them."""
    roll, note = roll_response(track, params, names, bank_deg)
    period, period_note = l1_period(track, params, names.period)
    return roll, period, [note] if period_note is None else [note, period_note]


def roll_response(
    track: TrackParams, params: Mapping[str, float | None], names: RollParams, bank_deg: float
) -> tuple[RollResponse, str]:
    """The roll response of a stick whose limit banks ``bank_deg`` (deg), from ``params``'
    time constant (s) and rate limit (deg/s) unless ``track`` gives them, the firmware's
    default for one not answered; and the note that logs it with the lead it gives (s)."""
    tau_name, rate_name, default = names.tau, names.rate, names.default
    tau, rate = params.get(tau_name), params.get(rate_name)
    tau_src = tau_name if tau is not None and tau > 0.0 else f"{tau_name} default"
    if tau is None or tau <= 0.0:
        tau = default.tau_s
    if rate is None:
        rate, rate_src = default.rate_max_dps, f"{rate_name} default"
    else:
        rate_src = rate_name
    if track.roll_tau_s > 0.0:
        tau, tau_src = track.roll_tau_s, "[track] roll_tau_s"
    if track.roll_rate_max_dps > 0.0:
        rate, rate_src = track.roll_rate_max_dps, "[track] roll_rate_max_dps"
    response = RollResponse(tau, rate if rate is not None and rate > 0.0 else None)
    delay = course_delay_s(response, bank_deg)
    rate_text = f"{rate:g} °/s" if response.rate_max_dps is not None else "no limit"
    return response, (
        f"roll response τ {tau:g} s ({tau_src}), roll rate {rate_text} ({rate_src}): the "
        f"course lags a step to {bank_deg:.1f}° by {delay:.2f} s; the fix is led "
        f"{track.lead_s:g} + {delay:.2f} s"
    )


def l1_period(
    track: TrackParams, params: Mapping[str, float | None], name: str
) -> tuple[float | None, str | None]:
    """The autopilot's tracking period (s) from ``params``' ``name``, the law's shortest
    default L1 period on a bank stick; None when one is set (``track.period_s``) or it is not
    answered. And the note that logs it (None: nothing to say)."""
    value = params.get(name)
    if track.period_s is not None or value is None or not value > 0.0:
        return None, None
    return value, f"L1 period at least {value:g} s ({name}: the autopilot's own on this airframe)"
