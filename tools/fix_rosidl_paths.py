#!/usr/bin/env python3
"""Fix the hard-coded include folders in the ROS 2 wheels' rosidl Python export files.

The PyPI ROS 2 wheels ship ``$PREFIX/share/*/cmake/*__rosidl_generator_pyExport.cmake`` files whose
``INTERFACE_INCLUDE_DIRECTORIES`` name the wheel builder's folders (for example
``/opt/python/cp311-cp311/include/python3.11`` and a numpy include folder below it). CMake then
stops with "includes non-existent path". This script rewrites every such entry that does not exist
to this interpreter's Python include folder or numpy's include folder. It is idempotent: entries
that exist are left alone, so a second run changes nothing.

Run it with the venv's interpreter (so that ``sysconfig`` and ``numpy`` are the venv's):
    .venv/bin/python tools/fix_rosidl_paths.py [PREFIX]
PREFIX defaults to ``sys.prefix``.
"""

from __future__ import annotations

import re
import sys
import sysconfig
from pathlib import Path

PROPERTY_RE = re.compile(r'(INTERFACE_INCLUDE_DIRECTORIES\s+")([^"]*)(")')


def replacement_for(entry: str, python_include: str, numpy_include: str | None) -> str:
    """Return the folder to use instead of ``entry`` (``entry`` itself when it is fine)."""
    if not entry or "${" in entry or Path(entry).exists():
        return entry
    norm = entry.replace("\\", "/").rstrip("/")
    if re.search(r"/numpy/(_core|core)/include$", norm):
        return numpy_include or entry
    if re.search(r"/include/python3\.\d+[a-z]*$", norm):
        return python_include
    return entry


def fix_file(path: Path, python_include: str, numpy_include: str | None) -> bool:
    text = path.read_text()

    def repl(match: re.Match[str]) -> str:
        entries = match.group(2).split(";")
        fixed = [replacement_for(e, python_include, numpy_include) for e in entries]
        return match.group(1) + ";".join(fixed) + match.group(3)

    new_text = PROPERTY_RE.sub(repl, text)
    if new_text != text:
        path.write_text(new_text)
        return True
    return False


def main(argv: list[str]) -> int:
    prefix = Path(argv[1]) if len(argv) > 1 else Path(sys.prefix)
    python_include = sysconfig.get_path("include")
    try:
        import numpy
    except ImportError:
        numpy_include = None
    else:
        numpy_include = numpy.get_include()
    files = sorted(prefix.glob("share/*/cmake/*__rosidl_generator_pyExport.cmake"))
    changed = [f for f in files if fix_file(f, python_include, numpy_include)]
    print(f"fix_rosidl_paths: {len(files)} export file(s) checked, {len(changed)} rewritten")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
