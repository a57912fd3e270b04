"""The house as docs/architecture.md draws it: layers whose imports only go down, small modules.

The layer table is read from the document itself, so the document and the code cannot drift apart.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "lbcx"
DOC = ROOT / "docs" / "architecture.md"
MAX_MODULE_LINES, MAX_FUNCTION_LINES = 400, 60


def layers() -> dict[str, int]:
    """Each top-level entry of ``lbcx/`` (``building``, ``app``) to its row in the doc's layer table."""
    text = DOC.read_text()
    section = text[text.index("## Who owns what"):]
    rank: dict[str, int] = {}
    rows = [line for line in section.splitlines() if line.startswith("| ") and not line.startswith("| layer")]
    for i, row in enumerate(rows):
        for name in re.findall(r"`([a-z_]+)(?:/|\.py)`", row.split("|")[2]):
            assert name not in rank, f"docs/architecture.md: {name} is in two layers"
            rank[name] = i
    return rank


def imports(path: Path, src: str | None = None) -> list[tuple[str, int]]:
    """The top-level ``lbcx`` entries a module imports, anywhere in it (functions included), with line."""
    module = path.relative_to(ROOT).with_suffix("").parts
    out = []
    for node in ast.walk(ast.parse(path.read_text() if src is None else src)):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolved against the module's package
                base = list(module[: len(module) - node.level])
                names = [".".join([*base, *([node.module] if node.module else [])])]
            else:
                names = [node.module or ""]
        else:
            continue
        out += [(n.split(".")[1], node.lineno) for n in names if n.startswith("lbcx.")]
    return out


def top(path: Path) -> str:
    return path.relative_to(PACKAGE).parts[0].removesuffix(".py")


SOURCES = sorted(PACKAGE.rglob("*.py"))


def test_the_layer_table_names_every_entry_of_the_package_and_nothing_else():
    entries = {p.name.removesuffix(".py") for p in PACKAGE.iterdir()
               if (p.suffix == ".py" or (p / "__init__.py").exists()) and p.name != "__init__.py"}
    assert set(layers()) == entries


def test_imports_only_go_down_the_layer_table():
    rank = layers()
    upward = [f"{p.relative_to(ROOT)}:{line} imports lbcx.{dst} ({top(p)} is below {dst})"
              for p in SOURCES if top(p) in rank
              for dst, line in imports(p) if dst in rank and rank[dst] > rank[top(p)]]
    assert upward == []


def test_the_top_level_holds_the_pipeline_and_packages_only():
    files = sorted(p.name for p in PACKAGE.glob("*.py"))
    assert files == ["__init__.py", "app.py", "config.py"]


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_modules_and_functions_are_short(path):
    src = path.read_text()
    lines = len(src.splitlines())
    assert lines <= MAX_MODULE_LINES, f"{path.relative_to(ROOT)} has {lines} lines"
    long = [f"{node.name} ({node.end_lineno - node.lineno + 1} lines)" for node in ast.walk(ast.parse(src))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES]
    assert long == []


def test_the_scan_sees_imports_inside_functions_and_relative_ones():
    probe = PACKAGE / "inputs" / "probe.py"  # never written: the source is given
    src = "import numpy\ndef f():\n    from lbcx.app import run\n    from ..plants import rom\n"
    assert imports(probe, src) == [("app", 3), ("plants", 4)]
    assert layers()["app"] > layers()["plants"] > layers()["inputs"]
