"""The one Markdown table writer of the repository (package, faultlab, bench, tools).

In core, the lowest layer, because core itself writes a table (core.schema's parameter table in
docs/interfaces.md) and every layer above (reports, nodes, faultlab, bench) may import core; it is
pure formatting (no numpy, no ROS). test_tables checks that no other module writes a
header-separator row by hand.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

#: A column's alignment: "" (none, `---`), "left", "right" or "center".
_SEPARATORS = {"": "---", "left": ":---", "right": "---:", "center": ":---:"}


def cell(value) -> str:
    """A value as the text of one cell: `|` escaped, line breaks as spaces (a cell is one line)."""
    text = str(value).replace("\r\n", " ").replace("\r", " ").replace("\n", " ")
    return text.replace("|", "\\|")


def markdown_table(head: Sequence, rows: Iterable[Sequence],
                   align: Sequence[str] | None = None) -> str:
    """A Markdown table, newline-terminated: `| a | b |` lines under `|---|---|`; every cell
    (head included) through cell(). align: one of "", "left", "right", "center" per column."""
    align = list(align) if align is not None else [""] * len(head)
    if len(align) != len(head) or not set(align) <= set(_SEPARATORS):
        raise ValueError(f"align: {len(head)} of {', '.join(map(repr, _SEPARATORS))}, got {align}")
    lines = ["| " + " | ".join(cell(h) for h in head) + " |",
             "|" + "".join(_SEPARATORS[a] + "|" for a in align)]
    lines += ["| " + " | ".join(cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"
