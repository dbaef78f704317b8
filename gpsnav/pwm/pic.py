"""The controlling microcontroller's timer arithmetic (PIC, 8-bit timer, SPEC §1.9–1.10)."""

from __future__ import annotations

TIMER_COUNTS = 256
"""An 8-bit timer counts 256 ticks before it overflows."""


def pic_timer_reload(period_s: float, prescaler: int, fosc_hz: float) -> int:
    """Reload value T for an 8-bit PIC timer to overflow every ``period_s`` (s).

    T = 256 − period / (4 · prescaler / F_osc): one instruction cycle is 4 oscillator
    periods and the prescaler divides it again. 20 ms, prescaler 256, 10 MHz → 61
    (60.69 rounded). The paper prints prescaler 8, whose count (6250) cannot fit 8 bits:
    that and any count outside 1..256 raises ValueError.
    """
    if period_s <= 0 or prescaler <= 0 or fosc_hz <= 0:
        raise ValueError("period, prescaler and oscillator frequency must be positive")
    tick_s = 4.0 * prescaler / fosc_hz
    counts = period_s / tick_s
    reload = round(TIMER_COUNTS - counts)
    if not 0 <= reload < TIMER_COUNTS:
        raise ValueError(
            f"{period_s * 1e3:g} ms at prescaler {prescaler} and {fosc_hz / 1e6:g} MHz needs "
            f"{counts:.1f} timer counts: does not fit an 8-bit timer (1..256)"
        )
    return reload


def pulse_width_counts(width_s: float, fosc_hz: float) -> int:
    """Pulse width (s) in instruction-cycle counts: width · F_osc / 4 (eq. 6).

    1.5 ms at 10 MHz → 3750, the paper's manual-override threshold.
    """
    if width_s < 0 or fosc_hz <= 0:
        raise ValueError("width must be >= 0 and oscillator frequency positive")
    return round(width_s * fosc_hz / 4.0)
