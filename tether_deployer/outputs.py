"""The output folders of the commands (cli.py and montecarlo/cli.py), checked before any work,
and the failure both raise."""

from __future__ import annotations

import os
from pathlib import Path


class RunFailed(Exception):
    """A run that failed on valid input (exit status 1, cli.EXIT_RUN_FAILED); the message is one
    line. Here, not in cli.py, so montecarlo/cli.py raises it without importing cli.py."""


def check_output_dir(path: str, option: str, *, empty: bool = False) -> Path:
    """The output folder of a command, checked before any work: raise ValueError naming option
    and path if it is empty, an existing file, under a file, or cannot be created or written.
    empty: it must not exist or be an empty folder (a bag). Leaves nothing behind: a missing
    folder is created and removed again (the command creates it when it writes)."""
    if not path or not path.strip():
        raise ValueError(f"{option}: empty path")
    p = Path(path)
    try:
        if p.exists():
            if not p.is_dir():
                raise ValueError(f"{option} {path}: exists and is not a folder")
            if empty and any(p.iterdir()):
                raise ValueError(f"{option} {path}: exists and is not empty (not overwriting)")
            import tempfile

            fd, probe = tempfile.mkstemp(prefix=".tether-deployer-", dir=p)
            os.close(fd)
            os.unlink(probe)
            return p
        missing = []
        parent = p
        while not parent.exists():
            if parent.is_symlink():
                raise ValueError(f"{option} {path}: {parent} is a broken symbolic link")
            missing.append(parent)
            parent = parent.parent
        if not parent.is_dir():
            raise ValueError(f"{option} {path}: {parent} is a file, not a folder")
        made = []
        try:
            for folder in reversed(missing):
                folder.mkdir()
                made.append(folder)
        finally:
            for folder in reversed(made):
                folder.rmdir()
    except OSError as exc:
        raise ValueError(f"{option} {path}: cannot be written ({exc.strerror or exc})") from None
    return p
