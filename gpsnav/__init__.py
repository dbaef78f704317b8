"""gpsnav: a MAVLink companion-computer GPS navigator (the SUST JECS 2015 guidance law).

"SPEC §n" in the docstrings is section n of docs/SPEC.md; "eq. n" is the paper's equation n.
"""

__version__ = "0.1.0"
