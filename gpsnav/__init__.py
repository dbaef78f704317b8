"""gpsnav: a MAVLink companion-computer GPS navigator (the SUST JECS 2015 guidance law)."""

__version__ = "0.1.0"
