"""One interface for the laws (gpsnav.guidance.interface): both laws implement it, and
nothing outside gpsnav/guidance/ asks which law it holds."""

from __future__ import annotations

import ast
from pathlib import Path

from gpsnav.guidance.geodesy import destination
from gpsnav.guidance.interface import Law, LawStatus
from gpsnav.guidance.law import GuidanceLaw
from gpsnav.guidance.mission import Waypoint
from gpsnav.guidance.track import TrackLaw

ROOT = Path(__file__).resolve().parents[1] / "gpsnav"
HOME = (15.5, 32.53)
LAW_CLASSES = {"GuidanceLaw", "TrackLaw", "Law"}


def _members(cls: type) -> set[str]:
    return {n for n in vars(cls) if not n.startswith("_")} | set(cls.__annotations__)


def _waypoints() -> list[Waypoint]:
    return [Waypoint(*destination(*HOME, 0.0, 100.0)), Waypoint(*destination(*HOME, 90.0, 100.0))]


def test_both_laws_have_every_member_of_the_protocol() -> None:
    wanted = _members(Law)
    for law in (GuidanceLaw(_waypoints()), TrackLaw(_waypoints())):
        missing = {n for n in wanted if not hasattr(law, n)}
        assert not missing, f"{type(law).__name__} lacks {sorted(missing)}"
    # (statically: Navigator.law is typed Law and mypy --strict checks both laws against it)


def test_the_papers_law_answers_with_no_ops() -> None:
    law = GuidanceLaw(_waypoints())
    law.set_vehicle_type(10, "rudder")
    law.set_bank_limit(7, 10.0)
    law.set_dead_zone(6.0)
    law.set_vehicle_radius(4.0)
    assert law.params.limit == GuidanceLaw(_waypoints()).params.limit
    assert (law.turn_radius_m, law.wind, law.loop_backs, law.plans) == (None, None, 0, [])
    assert law.status() is None and law.steering_facts is False


def test_the_track_law_reports_its_status() -> None:
    law = TrackLaw(_waypoints())
    law.set_vehicle_radius(9.0)
    st = law.status()
    assert isinstance(st, LawStatus)
    assert st.turn_radius_m == law.turn_radius_m == 9.0
    assert (st.samples, st.loop_backs) == (0, 0) and law.steering_facts is True


def _law_names_in(tree: ast.AST) -> set[str]:
    """Names under which a law class can be reached in a module (imports and aliases)."""
    names = set(LAW_CLASSES)
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            for a in node.names:
                if a.name in LAW_CLASSES:
                    names.add(a.asname or a.name)
    return names


def _isinstance_on_law(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    names = _law_names_in(tree)
    found = []
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)):
            continue
        if node.func.id not in ("isinstance", "issubclass") or len(node.args) != 2:
            continue
        classes = node.args[1]
        for sub in ast.walk(classes):
            name = sub.attr if isinstance(sub, ast.Attribute) else getattr(sub, "id", None)
            if name in names:
                found.append(f"{path}:{node.lineno} {name}")
    return found


def test_nothing_outside_guidance_asks_which_law_it_holds() -> None:
    guidance = ROOT / "guidance"
    files = [p for p in ROOT.rglob("*.py") if guidance not in p.parents]
    assert len(files) > 20
    found = [hit for p in sorted(files) for hit in _isinstance_on_law(p)]
    assert not found, "isinstance on a law outside gpsnav/guidance/ (use the Law interface):\n" + (
        "\n".join(found)
    )


def test_the_ast_check_finds_an_isinstance_on_a_law(tmp_path: Path) -> None:
    bad = tmp_path / "bad.py"
    bad.write_text(
        "from gpsnav.guidance.track import TrackLaw as T\n"
        "def f(law):\n    return isinstance(law, (int, T))\n",
        encoding="utf-8",
    )
    assert _isinstance_on_law(bad) == [f"{bad}:3 T"]
