"""The biggest classes and functions (source lines, decorators included) in gpsnav/ and
fake_vehicle/: the structure figure of issue 11's closing note, not a speed benchmark.

``python -m benchmarks.code_size [--top N]`` prints one JSON object: for each package the
``top`` classes and functions, biggest first, as ``{"name": "path:Qualified.name", "lines": n}``.
Nested functions and methods count on their own (a method is also inside its class).
"""

from __future__ import annotations

import argparse
import ast
from pathlib import Path
from typing import Any

from benchmarks._stats import REPO, emit

PACKAGES = ("gpsnav", "fake_vehicle")


def _walk(node: ast.AST, where: str, out: list[tuple[str, str, int]]) -> None:
    """Append every class and function under ``node``; ``where`` is "path:Outer." so far."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            start = min([child.lineno] + [d.lineno for d in child.decorator_list])
            lines = (child.end_lineno or child.lineno) - start + 1
            kind = "class" if isinstance(child, ast.ClassDef) else "function"
            out.append((kind, f"{where}{child.name}", lines))
            _walk(child, f"{where}{child.name}.", out)
        else:
            _walk(child, where, out)


def definitions(root: Path) -> list[tuple[str, str, int]]:
    """(kind "class" | "function", "path:Qualified.name", lines) of every definition under root."""
    out: list[tuple[str, str, int]] = []
    for path in sorted(root.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        _walk(tree, f"{path.relative_to(REPO).as_posix()}:", out)
    return out


def biggest(top: int) -> dict[str, Any]:
    """Per package, the ``top`` biggest classes and functions."""
    result: dict[str, Any] = {"benchmark": "code_size"}
    for package in PACKAGES:
        defs = definitions(REPO / package)
        result[package] = {
            kind: [
                {"name": name, "lines": n}
                for k, name, n in sorted(defs, key=lambda d: (-d[2], d[1]))
                if k == kind
            ][:top]
            for kind in ("class", "function")
        }
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--top", type=int, default=3, help="how many of each (default 3)")
    emit(biggest(parser.parse_args().top))


if __name__ == "__main__":
    main()
