"""Writes docs/reference/command-line.md from gpsnav's own argparse parser and from the
``tunable(...)`` metadata of ``gpsnav.config.Config`` (and the tables nested in it), so the
reference says what ``gpsnav … --help`` says and cannot drift from it.

``python tools/docs_reference.py`` rewrites the page; ``--check`` exits 1 when the checked-in
page differs (tests/test_docs.py runs the same check, and mkdocs.yml runs it as a hook, so
``mkdocs build --strict`` fails on a stale page too).
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import sys
import textwrap
import typing
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "reference" / "command-line.md"
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from gpsnav.cli import GROUP_ORDER, build_parser  # noqa: E402
from gpsnav.config import Config  # noqa: E402
from gpsnav.tunable import spec_of  # noqa: E402


def _cell(text: str) -> str:
    """``text`` fit for one Markdown table cell."""
    return " ".join(text.split()).replace("|", "\\|")


def _attribute_docs(cls: type) -> dict[str, str]:
    """The docstrings written under each field of dataclass ``cls`` (PEP 257 attribute
    docstrings: Python keeps none at run time, so they are read from the source)."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    body = tree.body[0].body  # type: ignore[attr-defined]
    out: dict[str, str] = {}
    for node, after in zip(body, body[1:], strict=False):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and isinstance(after, ast.Expr)
            and isinstance(after.value, ast.Constant)
            and isinstance(after.value.value, str)
        ):
            out[node.target.id] = inspect.cleandoc(after.value.value)
    return out


def _default(f: dataclasses.Field[Any]) -> Any:
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return f.default


def _config_rows(
    cls: type, table: str, rows: dict[str, list[str]], flagless: list[str], tables: list[str]
) -> None:
    """One row per field of ``cls`` (and of the tables nested in it), by --help group."""
    hints = typing.get_type_hints(cls)
    docs = _attribute_docs(cls)
    for f in dataclasses.fields(cls):
        spec = spec_of(f)
        assert spec is not None, f"{cls.__name__}.{f.name} is not declared with tunable()"
        key = f"{table}.{f.name}" if table else f.name
        nested = hints[f.name]
        if dataclasses.is_dataclass(nested) and isinstance(nested, type):
            tables.append(f"`[{key}]` ({nested.__module__}.{nested.__name__}): {spec.no_flag}")
            _config_rows(nested, key, rows, flagless, tables)
            continue
        default = _default(f)
        shown = spec.default_shown(default)
        units = f" {spec.units}" if spec.units and spec.default_text is None else ""
        allowed = spec.range_text() or ""
        what = spec.help + (f". {docs[f.name]}" if f.name in docs else "")
        if spec.flag is None:
            flagless.append(
                f"| `{key}` | {_cell(shown + units)} | {_cell(allowed)} | "
                f"{_cell(what)} | {_cell(spec.no_flag or '')} |"
            )
            continue
        flag = f"`{spec.flag}`" + ("" if spec.metavar is None else f" {_cell(spec.metavar)}")
        rows.setdefault(spec.group, []).append(
            f"| {flag} | `{key}` | {_cell(shown + units)} | {_cell(allowed)} | "
            f"{', '.join(spec.commands)} | {_cell(what)} |"
        )


def _flag_help(parser: argparse.ArgumentParser, action: argparse.Action) -> str:
    """The action's help with ``%(default)s`` and friends expanded, as --help prints it."""
    if not action.help:
        return ""
    params = dict(vars(action), prog=parser.prog)
    if params.get("choices") is not None:
        params["choices"] = ", ".join(map(str, params["choices"]))
    return action.help % params


def _subcommand_rows(parser: argparse.ArgumentParser) -> list[str]:
    """The flags of one subcommand that are not Config fields (those are in the table)."""
    rows = []
    for action in parser._actions:
        if action.dest.startswith("config:") or isinstance(action, argparse._HelpAction):
            continue
        if action.option_strings:
            name = ", ".join(f"`{s}`" for s in action.option_strings)
        else:
            name = f"{_cell(str(action.metavar or action.dest))} (positional)"
        value = ""
        if action.nargs != 0:
            if action.choices is not None:
                value = "one of " + ", ".join(map(str, action.choices))
            else:
                value = str(action.metavar or action.dest.upper())
        rows.append(f"| {name} | {_cell(value)} | {_cell(_flag_help(parser, action))} |")
    return rows


def render() -> str:
    """The whole page, as written to docs/reference/command-line.md."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    rows: dict[str, list[str]] = {}
    flagless: list[str] = []
    tables: list[str] = []
    _config_rows(Config, "", rows, flagless, tables)
    out = [
        "# Command line and configuration",
        "",
        "<!-- generated by tools/docs_reference.py from gpsnav.config.Config and gpsnav.cli;"
        " do not edit: run `python tools/docs_reference.py` -->",
        "",
        "Generated from gpsnav's own parser (`gpsnav.cli.build_parser`) and from the",
        "`tunable(...)` metadata of every field of `gpsnav.config.Config` (`gpsnav.tunable`),",
        "the same metadata the flags and their `--help` are built from: a test fails when this",
        "page and the code disagree. `--config FILE.toml` sets any field by its key (a dotted",
        "key is a field of a table: `guidance.gain` is `gain` in `[guidance]`); a flag",
        "overrides the file, the file the default.",
        "",
        "## Subcommands",
        "",
    ]
    for name in sub.choices:
        help_line = next(a.help for a in sub._choices_actions if a.dest == name)
        out += [f"- `gpsnav {name}`: {help_line}"]
    for name, p in sub.choices.items():
        out += [
            "",
            f"### `gpsnav {name}`",
            "",
        ]
        own = _subcommand_rows(p)
        if any(a.dest.startswith("config:") for a in p._actions):
            out += [
                f"Besides every Config flag marked `{name}` in the tables below:",
                "",
            ]
        out += ["| flag | value | what |", "|---|---|---|", *own]
    out += ["", "## Config fields with a flag", ""]
    order = {g: i for i, g in enumerate(GROUP_ORDER)}
    for group in sorted(rows, key=lambda g: (order.get(g, len(order)), g)):
        out += [
            f"### {group}",
            "",
            "| flag | `--config` key | default | allowed | commands | what |",
            "|---|---|---|---|---|---|",
            *rows[group],
            "",
        ]
    out += [
        "## Config fields set only in the `--config` file",
        "",
        "| `--config` key | default | allowed | what | why no flag |",
        "|---|---|---|---|---|",
        *flagless,
        "",
        "## Tables",
        "",
        *[f"- {t}" for t in tables],
        "",
    ]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    """Write the page, or with ``--check`` say whether the checked-in one is current."""
    ap = argparse.ArgumentParser(description="Write docs/reference/command-line.md.")
    ap.add_argument("--check", action="store_true", help="exit 1 if the page is stale")
    check = ap.parse_args(argv).check
    text = render()
    if check:
        if PAGE.read_text(encoding="utf-8") != text:
            print(f"{PAGE.relative_to(ROOT)} is stale: run python tools/docs_reference.py")
            return 1
        return 0
    PAGE.write_text(text, encoding="utf-8")
    return 0


def on_pre_build(config: Any) -> None:
    """mkdocs hook: a stale reference page fails the build."""
    if PAGE.read_text(encoding="utf-8") != render():
        raise SystemExit(f"{PAGE} is stale: run python tools/docs_reference.py")


if __name__ == "__main__":
    sys.exit(main())
