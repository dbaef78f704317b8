"""A tunable: a dataclass field that carries its unit, allowed range or choices, help text and
command-line flag beside its default (as ArduPilot's @Param / @Units / @Range tables).

``gpsnav.config.Config`` and the dataclasses nested in it declare every field with
``tunable(...)``; ``check_ranges`` refuses a value outside its range, and ``gpsnav.cli`` builds
the ``run`` and ``sim`` flags and their ``--help`` (with every default) from the same metadata.
Pure: no imports beyond the standard library, no I/O.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

COMMANDS = ("run", "sim")
"""The subcommands whose flags come from Config."""


@dataclass(frozen=True)
class Tunable:
    """What the field's number means, what it may be, and how the command line sets it."""

    help: str
    """One line: what the value does (shown in ``--help``)."""
    units: str | None = None
    """Unit shown after the default, e.g. "s", "µs", "byte/deg"."""
    min: float | None = None
    """Lowest allowed value (inclusive unless ``min_open``)."""
    max: float | None = None
    """Highest allowed value (inclusive unless ``max_open``)."""
    min_open: bool = False
    max_open: bool = False
    choices: tuple[str, ...] | None = None
    """The allowed values of a string field."""
    flag: str | None = None
    """Command-line flag ("--gain"); None needs ``no_flag``."""
    no_flag: str | None = None
    """Why the field has no flag (it is set in the ``--config`` TOML file only)."""
    metavar: str | None = None
    group: str = "navigator"
    """``--help`` section of the flag."""
    commands: tuple[str, ...] = COMMANDS
    """Subcommands that have the flag."""
    default_text: str | None = None
    """How ``--help`` states the default when the value alone does not say it (None, a bool)."""

    def __post_init__(self) -> None:
        if (self.flag is None) == (self.no_flag is None):
            raise ValueError(f"{self.help!r}: give exactly one of flag and no_flag")

    def range_text(self) -> str | None:
        """The allowed values as text: "1..18", "> 0", "(0, 180]", "one of a, b"."""
        if self.choices is not None:
            return "one of " + ", ".join(self.choices)
        lo, hi = self.min, self.max
        if lo is None and hi is None:
            return None
        if hi is None:
            return f"{'>' if self.min_open else '>='} {lo:g}"
        if lo is None:
            return f"{'<' if self.max_open else '<='} {hi:g}"
        if not (self.min_open or self.max_open):
            return f"{lo:g}..{hi:g}"
        return f"{'(' if self.min_open else '['}{lo:g}, {hi:g}{')' if self.max_open else ']'}"

    def allows(self, value: Any) -> bool:
        """True when ``value`` is within the range / choices (None always is)."""
        if value is None:
            return True
        if self.choices is not None:
            return value in self.choices
        if self.min is not None and (value <= self.min if self.min_open else value < self.min):
            return False
        above = self.max is not None and (value >= self.max if self.max_open else value > self.max)
        return not above

    def default_shown(self, default: Any) -> str:
        """The default as ``--help`` shows it: the value with its unit, or ``default_text``."""
        if self.default_text is not None:
            return self.default_text
        if isinstance(default, bool):
            return "on" if default else "off"
        return f"{default:g}" if isinstance(default, float) else str(default)

    def help_text(self, default: Any) -> str:
        """The flag's ``--help`` line: what it does, its default (with unit) and range."""
        shown = self.default_shown(default)
        units = f" {self.units}" if self.units and self.default_text is None else ""
        extra = f"; {r}" if (r := self.range_text()) and self.choices is None else ""
        return f"{self.help} (default: {shown}{units}{extra})"


def tunable(
    default: Any = dataclasses.MISSING,
    *,
    default_factory: Callable[[], Any] | Any = dataclasses.MISSING,
    **spec: Any,
) -> Any:
    """A dataclass field with a default and its ``Tunable`` metadata (keywords of Tunable)."""
    meta = {"tunable": Tunable(**spec)}
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def spec_of(f: dataclasses.Field[Any]) -> Tunable | None:
    """The field's Tunable, or None when it was declared without one."""
    spec = f.metadata.get("tunable")
    return spec if isinstance(spec, Tunable) else None


def check_ranges(obj: Any, error: type[ValueError] = ValueError) -> None:
    """Raise ``error`` naming the first field of dataclass ``obj`` outside its range."""
    for f in dataclasses.fields(obj):
        spec = spec_of(f)
        value = getattr(obj, f.name)
        if spec is None or spec.allows(value):
            continue
        if spec.choices is not None:
            raise error(f"{f.name} must be one of {spec.choices}, got {value!r}")
        units = f" {spec.units}" if spec.units else ""
        raise error(f"{f.name} = {value!r}: not {spec.range_text()}{units}")
