"""One Markdown table writer (core/tables.py) for the repository: what it writes, and that no
other module writes its own."""

import ast
import re
from pathlib import Path

import pytest

from tether_deployer.core.tables import markdown_table

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ("tether_deployer", "faultlab", "bench", "tools")
WRITER = ROOT / "tether_deployer" / "core" / "tables.py"


def _cells(line: str) -> list[str]:
    """A row's cells as a Markdown reader splits them: on the pipes not escaped."""
    assert line.startswith("| ") and line.endswith(" |"), line
    return [c.strip() for c in re.split(r"(?<!\\)\|", line[1:-1])]


def test_a_pipe_or_a_line_break_in_a_cell_stays_in_its_cell():
    text = markdown_table(["case", "p99 |dt - period| [ms]"],
                          [["a|b", "first\nsecond"], ["c\r\nd", 1.5]])
    lines = text.split("\n")
    assert text.endswith("\n") and lines[-1] == "" and len(lines) == 5, text
    assert lines[0] == "| case | p99 \\|dt - period\\| [ms] |"
    assert lines[1] == "|---|---|"
    assert lines[2] == "| a\\|b | first second |"
    assert lines[3] == "| c d | 1.5 |"
    assert all(len(_cells(line)) == 2 for line in lines[:1] + lines[2:4])


def test_alignment_and_a_wrong_one():
    assert markdown_table(["a", "b", "c", "d"], [],
                          align=["", "left", "right", "center"]).split("\n")[1] == \
        "|---|:---|---:|:---:|"
    with pytest.raises(ValueError, match="align"):
        markdown_table(["a", "b"], [], align=["right"])
    with pytest.raises(ValueError, match="align"):
        markdown_table(["a"], [], align=["middle"])


def _strings(path: Path):
    """(line, text) of every string constant in the module but its docstrings (prose may show a
    table; code may not write one)."""
    tree = ast.parse(path.read_text(), str(path))
    docstrings = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                docstrings.add(id(body[0].value))
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                and id(node) not in docstrings:
            yield node.lineno, node.value


def _modules():
    for top in SOURCES:
        yield from sorted((ROOT / top).rglob("*.py"))


def test_no_module_but_the_writer_writes_a_table_separator():
    """A separator row (`|---|`, `|:---|`, or its `---|` piece) in a string is a table written
    by hand: it goes through core.tables.markdown_table."""
    separator = re.compile(r"\|\s*:?-{3,}|:?-{3,}:?\s*\|")
    found = [f"{path.relative_to(ROOT)}:{line}: {text!r}" for path in _modules()
             if path != WRITER for line, text in _strings(path) if separator.search(text)]
    assert not found, "\n".join(found)
