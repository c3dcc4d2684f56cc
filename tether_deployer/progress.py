"""A progress bar on stderr for long commands, drawn only when stderr is a terminal.

    with Progress(total=t_end, label="mission") as bar:
        ...
        bar.update(t)          # cheap: redraws at most every min_interval_s

When stderr is not a terminal (a pipe, a file, a test) nothing is written at all, so JSON on
stdout and captured logs stay clean. No dependency beyond the standard library.
"""

from __future__ import annotations

import sys
import time


class Progress:
    """total: the value that means done (simulated seconds, runs, ...). enabled: force on/off
    (default: stderr is a terminal)."""

    def __init__(self, total: float, label: str = "", *, stream=None, enabled: bool | None = None,
                 width: int = 30, min_interval_s: float = 0.1, unit: str = ""):
        self.stream = stream if stream is not None else sys.stderr
        if enabled is None:
            isatty = getattr(self.stream, "isatty", None)
            enabled = bool(isatty and isatty())
        self.enabled = enabled
        self.total = float(total) if total and total > 0 else 1.0
        self.label = label
        self.width = width
        self.unit = unit
        self.min_interval_s = min_interval_s
        self.value = 0.0
        self._start = time.monotonic()
        self._next_draw = 0.0
        self._drawn = False

    def update(self, value: float) -> None:
        self.value = value
        if not self.enabled:
            return
        now = time.monotonic()
        if now < self._next_draw:
            return
        self._next_draw = now + self.min_interval_s
        self._draw(now)

    def advance(self, amount: float = 1.0) -> None:
        self.update(self.value + amount)

    def _draw(self, now: float) -> None:
        frac = min(max(self.value / self.total, 0.0), 1.0)
        filled = int(round(frac * self.width))
        bar = "#" * filled + "-" * (self.width - filled)
        elapsed = now - self._start
        eta = f", {elapsed * (1 - frac) / frac:.0f} s left" if 0.0 < frac < 1.0 else ""
        self.stream.write(f"\r{self.label} [{bar}] {100 * frac:5.1f}% ({elapsed:.0f} s{eta})")
        self.stream.flush()
        self._drawn = True

    def close(self) -> None:
        if self.enabled and self._drawn:
            self._draw(time.monotonic())
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False

    def __enter__(self):
        return self

    def __exit__(self, exc_type, *exc):
        if exc_type is None:
            self.value = self.total  # done (a mission may end well before its time limit)
        self.close()
        return False
