"""gpsnav command line."""

from __future__ import annotations

import argparse
import sys

from gpsnav import __version__


def main(argv: list[str] | None = None) -> int:
    """Parse arguments and run the chosen command; returns the exit status."""
    parser = argparse.ArgumentParser(prog="gpsnav", description=__doc__)
    parser.add_argument("--version", action="version", version=f"gpsnav {__version__}")
    parser.parse_args(argv)
    return 0


if __name__ == "__main__":
    sys.exit(main())
