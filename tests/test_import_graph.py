"""The import graph of gpsnav/ and fake_vehicle/, read from the source with ``ast``: it has no
cycle, and the layers of ARCHITECTURE.md hold (guidance/ and pwm/ are pure; the fake vehicle
never imports the navigator's service).

Every ``import`` counts wherever it stands — at the top, inside a function, under
``if TYPE_CHECKING:`` — since each is a dependency a reader must follow. ``from pkg import
name`` is an edge to ``pkg.name`` when that is a module, else to ``pkg``; relative imports are
resolved against the importing module's package. Only modules of the two packages are nodes;
the other names a module imports are kept for the layer rules.

The runtime check of the fake vehicle's independence (what importing it loads) is in
tests/test_vehicle_independence.py; this one also sees the imports no start-up executes.
"""

from __future__ import annotations

import ast
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("gpsnav", "fake_vehicle")

PURE_PACKAGES = ("gpsnav.guidance", "gpsnav.pwm")
"""Pure maths (ARCHITECTURE.md): numbers in, numbers out."""
PURE_FORBIDDEN = ("gpsnav.link", "gpsnav.service", "asyncio", "pymavlink")
VEHICLE_FORBIDDEN = ("gpsnav.service",)
"""What fake_vehicle/ must never import (the rest of its rule: test_vehicle_independence)."""


@dataclass
class Graph:
    """Modules by dotted name → the modules of the packages they import, and every name."""

    edges: dict[str, set[str]] = field(default_factory=dict)
    imports: dict[str, set[str]] = field(default_factory=dict)
    """Every absolute module name each module imports, inside the packages or not."""


def module_name(path: Path, root: Path) -> str:
    """``gpsnav/link/missions.py`` → ``gpsnav.link.missions``; a package's __init__ → it."""
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imported(node: ast.Import | ast.ImportFrom, module: str, is_package: bool) -> Iterator[str]:
    """The absolute names an import statement names: ``a.b`` and, for ``from a import c``,
    both ``a`` and ``a.c`` (which of them is a module the caller decides)."""
    if isinstance(node, ast.Import):
        for alias in node.names:
            yield alias.name
        return
    if node.level:
        package = module.split(".") if is_package else module.split(".")[:-1]
        base_parts = package[: len(package) - (node.level - 1)]
        base = ".".join(base_parts + ([node.module] if node.module else []))
    else:
        base = node.module or ""
    yield base
    for alias in node.names:
        if alias.name != "*":
            yield f"{base}.{alias.name}"


def build_graph(root: Path, packages: Iterable[str] = PACKAGES) -> Graph:
    """Parse every module of ``packages`` under ``root`` and build its import graph."""
    sources: dict[str, tuple[Path, bool]] = {}
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            sources[module_name(path, root)] = (path, path.name == "__init__.py")
    graph = Graph()
    for module, (path, is_package) in sources.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        edges = graph.edges.setdefault(module, set())
        names = graph.imports.setdefault(module, set())
        for node in ast.walk(tree):
            if not isinstance(node, ast.Import | ast.ImportFrom):
                continue
            named = list(_imported(node, module, is_package))
            names.update(named)
            if isinstance(node, ast.ImportFrom):
                base, members = named[0], named[1:]
                modules = [m for m in members if m in sources]
                # from pkg import mod → pkg.mod; from mod import name → mod
                targets = modules if modules and len(modules) == len(members) else [base, *modules]
            else:
                targets = named
            edges.update(t for t in targets if t in sources and t != module)
    return graph


def find_cycle(edges: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the graph as ``[a, b, …, a]`` (the first in sorted order), or None."""
    state: dict[str, int] = {}  # 1 = on the current path, 2 = done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt) :], nxt]
            if nxt not in state:
                found = visit(nxt)
                if found is not None:
                    return found
        path.pop()
        state[node] = 2
        return None

    for start in sorted(edges):
        if start not in state:
            found = visit(start)
            if found is not None:
                return found
    return None


def _within(name: str, prefixes: Iterable[str]) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def layer_violations(graph: Graph) -> list[str]:
    """``module imports name`` for each import against ARCHITECTURE.md's layers."""
    found = []
    for module, names in sorted(graph.imports.items()):
        if _within(module, PURE_PACKAGES):
            forbidden: tuple[str, ...] = PURE_FORBIDDEN
        elif _within(module, ("fake_vehicle",)):
            forbidden = VEHICLE_FORBIDDEN
        else:
            continue
        found += [f"{module} imports {n}" for n in sorted(names) if _within(n, forbidden)]
    return found


# -- the rules on the project ----------------------------------------------------------------


def test_the_import_graph_has_no_cycle() -> None:
    graph = build_graph(ROOT)
    assert {"gpsnav.service.runner", "fake_vehicle.vehicle"} <= graph.edges.keys()
    cycle = find_cycle(graph.edges)
    assert cycle is None, "import cycle: " + " → ".join(cycle or [])


def test_the_layers_hold() -> None:
    assert layer_violations(build_graph(ROOT)) == []


MAX_CLASS_LINES = 500
"""A class longer than this is two jobs (STYLE.md; issue 25)."""


def long_classes(root: Path, packages: Iterable[str] = PACKAGES) -> list[str]:
    """``path:Class (n lines)`` for every class of the packages over MAX_CLASS_LINES."""
    found = []
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if not isinstance(node, ast.ClassDef):
                    continue
                n = (node.end_lineno or node.lineno) - node.lineno + 1
                if n > MAX_CLASS_LINES:
                    found.append(f"{path.relative_to(root)}:{node.name} ({n} lines)")
    return found


def test_no_class_is_over_500_lines() -> None:
    assert long_classes(ROOT) == []


# -- the checks themselves can fail -----------------------------------------------------------


def _write(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")


def test_a_cycle_through_a_type_checking_or_a_late_import_is_named(tmp_path: Path) -> None:
    _write(
        tmp_path,
        {
            "pkg/__init__.py": "",
            "pkg/a.py": "from pkg import b\n",
            "pkg/b.py": "import typing\nif typing.TYPE_CHECKING:\n    from .c import C\n",
            "pkg/c.py": "def f():\n    from . import a\n",
            "pkg/d.py": "import pkg.a\n",
        },
    )
    graph = build_graph(tmp_path, ["pkg"])
    assert graph.edges["pkg.a"] == {"pkg.b"}  # from pkg import mod: the module, not pkg
    assert graph.edges["pkg.b"] == {"pkg.c"}  # relative, under TYPE_CHECKING
    assert graph.edges["pkg.c"] == {"pkg.a"}  # relative, inside a function
    assert find_cycle(graph.edges) == ["pkg.a", "pkg.b", "pkg.c", "pkg.a"]
    del graph.edges["pkg.c"]
    assert find_cycle(graph.edges) is None


def test_from_a_module_import_a_name_is_an_edge_to_the_module(tmp_path: Path) -> None:
    _write(
        tmp_path,
        {
            "pkg/__init__.py": "from pkg.sub.mod import NAME\n",
            "pkg/sub/__init__.py": "from .mod import NAME\nfrom .. import other\n",
            "pkg/sub/mod.py": "NAME = 1\n",
            "pkg/other.py": "",
        },
    )
    graph = build_graph(tmp_path, ["pkg"])
    assert graph.edges["pkg"] == {"pkg.sub.mod"}
    assert graph.edges["pkg.sub"] == {"pkg.sub.mod", "pkg.other"}
    assert find_cycle(graph.edges) is None


def test_a_layer_break_is_named(tmp_path: Path) -> None:
    _write(
        tmp_path,
        {
            "gpsnav/__init__.py": "",
            "gpsnav/guidance/__init__.py": "",
            "gpsnav/guidance/law.py": "def f():\n    import asyncio\n",
            "gpsnav/pwm/__init__.py": "",
            "gpsnav/pwm/servo.py": "from ..link.mavlink import X\nfrom pymavlink import mavutil\n",
            "gpsnav/link/__init__.py": "",
            "gpsnav/link/mavlink.py": "import asyncio\n",  # allowed here
            "gpsnav/service/__init__.py": "",
            "fake_vehicle/__init__.py": "",
            "fake_vehicle/vehicle.py": "from gpsnav.service import runner\n",
        },
    )
    assert layer_violations(build_graph(tmp_path)) == [
        "fake_vehicle.vehicle imports gpsnav.service",
        "fake_vehicle.vehicle imports gpsnav.service.runner",
        "gpsnav.guidance.law imports asyncio",
        "gpsnav.pwm.servo imports gpsnav.link.mavlink",
        "gpsnav.pwm.servo imports gpsnav.link.mavlink.X",
        "gpsnav.pwm.servo imports pymavlink",
        "gpsnav.pwm.servo imports pymavlink.mavutil",
    ]


def test_a_long_class_is_named(tmp_path: Path) -> None:
    body = "".join(f"    x{i} = {i}\n" for i in range(MAX_CLASS_LINES))
    _write(tmp_path, {"gpsnav/__init__.py": "", "gpsnav/big.py": "class Big:\n" + body})
    assert long_classes(tmp_path, ("gpsnav",)) == ["gpsnav/big.py:Big (501 lines)"]
