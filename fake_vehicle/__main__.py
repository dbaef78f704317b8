"""fake-vehicle command line (the endpoint is being built in its own issue)."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    """Say that the fake vehicle is not built yet."""
    print("fake-vehicle: not built yet", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
