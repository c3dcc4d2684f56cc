"""One Markdown table writer (core/tables.py) and one percentile rule (core/percentiles.py) for
the repository: what they write, and that no other module writes its own."""

import ast
import re
from pathlib import Path

import numpy as np
import pytest

from tether_deployer.core.percentiles import METHOD, percentile
from tether_deployer.core.tables import markdown_table
from tether_deployer.montecarlo import summary
from tether_deployer.nodes.reel_driver import percentiles_ms

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ("tether_deployer", "faultlab", "bench", "tools")
WRITER = ROOT / "tether_deployer" / "core" / "tables.py"
RULE = ROOT / "tether_deployer" / "core" / "percentiles.py"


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


def test_no_module_but_the_rule_computes_a_percentile():
    """numpy's percentile / quantile (nan- forms too) only in core/percentiles.py."""
    call = re.compile(r"\b(np|numpy)\.(nan)?(percentile|quantile|median)\(")
    found = [f"{path.relative_to(ROOT)}: {m.group(0)}" for path in _modules() if path != RULE
             for m in call.finditer(path.read_text())]
    assert not found, "\n".join(found)


def test_the_driver_and_the_monte_carlo_summary_give_the_same_percentiles():
    """The driver's latencies are interpolated like the summary's (numpy's linear method): the
    median of four values is the mean of the middle two, p99 lies between the top two."""
    values = [0.004, 0.001, 0.003, 0.002]
    lat = percentiles_ms(values)
    assert lat["n"] == 4 and lat["p50_ms"] == pytest.approx(2.5)
    assert lat["p99_ms"] == pytest.approx(3.97) and lat["max_ms"] == pytest.approx(4.0)
    stats = summary.percentiles(values)
    assert stats["p50"] == pytest.approx(lat["p50_ms"] / 1e3)
    assert stats["p99"] == pytest.approx(lat["p99_ms"] / 1e3)
    assert METHOD == "linear"
    assert percentile(values, 50.0) == np.percentile(values, 50.0, method="linear")
    assert percentiles_ms([]) == {"n": 0, "p50_ms": None, "p99_ms": None, "max_ms": None}
