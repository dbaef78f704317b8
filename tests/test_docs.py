"""The documentation (README.md, docs/, mkdocs.yml) says what the code does.

- ``mkdocs build --strict`` passes: no broken link or anchor, no page missing from the
  navigation, no docstring mkdocstrings cannot render (skipped when mkdocs is not installed);
- docs/reference/command-line.md is what tools/docs_reference.py makes of the code now;
- every ``gpsnav …`` and ``fake-vehicle …`` command in a ``sh`` or ``console`` block parses with
  the program's own parser (and gpsnav's into a valid Config); the quick ones are run: the
  README's quick start ``gpsnav sim``, every ``gpsnav sim`` of the getting-started page whose
  inputs are in the repository, and every ``$ gpsnav mission …`` of a ``console`` block, whose
  output must be what the page shows;
- every dotted name ``gpsnav.…`` in backticks names a module or an attribute that exists.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import io
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from fake_vehicle.__main__ import build_parser as vehicle_parser
from gpsnav.cli import build_parser, config_from_args, glue_dash_values
from gpsnav.cli import main as gpsnav_main

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs"
PAGES = sorted(DOCS.rglob("*.md"))
TEXTS = [REPO / "README.md", *PAGES]
sys.path.insert(0, str(REPO / "tools"))
import docs_reference  # noqa: E402

BLOCK = re.compile(r"^( *)```(sh|console)\n(.*?)^\1```", re.S | re.M)
SEPARATORS = {"&&", "||", ";", "&", "|", "(", ")"}


def blocks(path: Path, lang: str) -> list[str]:
    """The bodies of the ``lang`` fenced blocks of ``path``, dedented, continuations joined."""
    out = []
    for m in BLOCK.finditer(path.read_text(encoding="utf-8")):
        if m.group(2) == lang:
            lines = [line[len(m.group(1)) :] for line in m.group(3).splitlines()]
            out.append("\n".join(lines).replace("\\\n", " "))
    return out


def commands(line: str) -> list[list[str]]:
    """The simple commands of one shell line: words, comments and operators dropped."""
    lexer = shlex.shlex(line, posix=True, punctuation_chars=True)
    lexer.whitespace_split = True
    lexer.commenters = "#"
    out: list[list[str]] = [[]]
    for word in lexer:
        if word in SEPARATORS:
            out.append([])
        else:
            out[-1].append(word)
    return [c for c in out if c]


def program(words: list[str]) -> tuple[str, list[str]] | None:
    """(program, its arguments) when the command runs gpsnav or fake-vehicle, else None."""
    while words and re.fullmatch(r"[A-Z_][A-Z0-9_]*=.*", words[0]):  # VAR=value cmd
        words = words[1:]
    if words[:1] == ["sudo"]:
        words = words[3:] if words[1:2] == ["-u"] else words[1:]
    if not words:
        return None
    name = Path(words[0]).name
    return (name, words[1:]) if name in ("gpsnav", "fake-vehicle") else None


def shown_commands() -> list[tuple[str, str, list[str]]]:
    """Every (page, program, arguments) of the docs' sh blocks and console ``$`` lines."""
    out = []
    for path in TEXTS:
        where = str(path.relative_to(REPO))
        for body in blocks(path, "sh"):
            for line in body.splitlines():
                out += [(where, *p) for c in commands(line) if (p := program(c))]
        for body in blocks(path, "console"):
            for line in body.splitlines():
                if line.startswith("$ "):
                    out += [(where, *p) for c in commands(line[2:]) if (p := program(c))]
    return out


SHOWN = shown_commands()


def test_the_pages_show_commands_at_all() -> None:
    pages = {page for page, _, _ in SHOWN}
    assert {"README.md", "docs/getting-started.md", "docs/ardupilot.md", "docs/px4.md"} <= pages
    assert len(SHOWN) >= 25


@pytest.mark.parametrize(
    ("page", "prog", "args"), SHOWN, ids=[f"{p}:{' '.join(a)[:60]}" for p, _, a in SHOWN]
)
def test_every_command_shown_parses(page: str, prog: str, args: list[str]) -> None:
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr):
        try:
            if prog == "fake-vehicle":
                vehicle_parser().parse_args(args)
                return
            parser = build_parser()
            parsed = parser.parse_args(glue_dash_values(parser, args))
        except SystemExit as exc:
            if exc.code == 0:  # --version, --help
                return
            pytest.fail(f"{page}: {prog} {' '.join(args)}: {stderr.getvalue()}")
    if parsed.command != "mission" and parsed.config is None:
        config_from_args(parsed)  # ranges and choices, as gpsnav checks them at start


def runnable_sims() -> list[list[str]]:
    """The README's and the getting-started page's ``gpsnav sim`` commands whose input files
    are in the repository (outputs go to a temporary directory)."""
    out = []
    for page, _, args in SHOWN:
        if page not in ("README.md", "docs/getting-started.md") or args[:1] != ["sim"]:
            continue
        if "--mission" in args and not (REPO / args[args.index("--mission") + 1]).exists():
            continue
        if args not in out:
            out.append(args)
    return out


@pytest.mark.timeout(300)
@pytest.mark.parametrize("args", runnable_sims(), ids=" ".join)
def test_the_getting_started_sims_run(args: list[str], tmp_path: Path) -> None:
    (tmp_path / "gpsnav").symlink_to(REPO / "gpsnav")
    (tmp_path / "tests").symlink_to(REPO / "tests")
    done = subprocess.run(
        [sys.executable, "-c", "import sys; from gpsnav.cli import main; sys.exit(main())", *args],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert done.returncode == 0, done.stderr[-2000:]  # 0: every waypoint reached


def console_examples() -> list[tuple[str, list[str], str]]:
    """(page, arguments, the output the page shows) of every ``$ gpsnav mission`` line."""
    out = []
    for path in TEXTS:
        for body in blocks(path, "console"):
            lines = body.splitlines()
            starts = [i for i, line in enumerate(lines) if line.startswith("$ ")]
            for k, i in enumerate(starts):
                end = starts[k + 1] if k + 1 < len(starts) else len(lines)
                p = program(commands(lines[i][2:])[0])
                if p is not None and p[0] == "gpsnav" and p[1][:1] == ["mission"]:
                    shown = "\n".join(lines[i + 1 : end]).strip() + "\n"
                    out.append((str(path.relative_to(REPO)), p[1], shown))
    return out


@pytest.mark.parametrize(("page", "args", "shown"), console_examples())
def test_gpsnav_mission_prints_what_the_page_shows(
    page: str, args: list[str], shown: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(REPO)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert gpsnav_main(args) == 0
    assert out.getvalue() == shown, page


def test_the_command_line_reference_is_current() -> None:
    page = docs_reference.PAGE.read_text(encoding="utf-8")
    assert page == docs_reference.render(), "stale: run python tools/docs_reference.py"


DOTTED = re.compile(r"`(gpsnav(?:\.[A-Za-z_][A-Za-z0-9_]*)+)(?:\(\))?`")


FILE_SUFFIXES = {"toml", "service", "py", "md", "json", "csv", "waypoints"}


def dotted_names() -> list[tuple[str, str]]:
    found = {
        (str(path.relative_to(REPO)), m.group(1))
        for path in TEXTS
        for m in DOTTED.finditer(path.read_text(encoding="utf-8"))
    }
    return sorted(found)


@pytest.mark.parametrize(("page", "name"), dotted_names())
def test_every_dotted_name_exists(page: str, name: str) -> None:
    parts = name.split(".")
    if parts[-1] in FILE_SUFFIXES:  # a file name, deploy/gpsnav.toml
        return
    obj: object = importlib.import_module(parts[0])
    for i, attr in enumerate(parts[1:], start=1):
        if not hasattr(obj, attr):
            with contextlib.suppress(ModuleNotFoundError):
                obj = importlib.import_module(".".join(parts[: i + 1]))
                continue
        assert hasattr(obj, attr), f"{page}: `{name}`: {'.'.join(parts[:i])} has no {attr}"
        obj = getattr(obj, attr)


@pytest.mark.timeout(300)
def test_mkdocs_build_strict(tmp_path: Path) -> None:
    missing = [m for m in ("mkdocs", "material", "mkdocstrings") if not importlib.util.find_spec(m)]
    if missing:
        pytest.skip(f"{', '.join(missing)} not installed: pip install -e '.[docs]'")
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(tmp_path / "site")],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=240,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert (tmp_path / "site" / "reference" / "api" / "index.html").is_file()


def test_the_rover_sitl_example_is_what_the_sitl_tests_fly() -> None:
    """docs/ardupilot.md's Rover SITL ``gpsnav run`` is tests/sitl.py's README_ROVER (which
    test_sitl_rover and the other SITL tests fly), --connect and the records aside."""
    from sitl import MISSION, README_ROVER

    shown = [
        args
        for page, prog, args in SHOWN
        if page == "docs/ardupilot.md" and prog == "gpsnav" and "--arm" in args
    ]
    assert len(shown) == 1, shown
    args, kept = shown[0][1:], []
    while args:
        if args[0] in ("--connect", "--telemetry", "--json"):
            args = args[2:]
            continue
        kept, args = [*kept, args[0]], args[1:]
    assert kept[0] == "--mission" and (REPO / kept[1]).resolve() == MISSION.resolve()
    assert kept[2:] == list(README_ROVER[2:])


def test_the_readme_is_short_and_its_links_resolve() -> None:
    """The README is outside the site (mkdocs checks docs/ only): ≤ 200 lines, and every
    relative link and picture in it names a file of the repository."""
    text = (REPO / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 200
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    assert "docs/img/track.png" in targets
    assert [t for t in targets if "://" not in t and not (REPO / t).exists()] == []
