"""What a behaviour class (onboard/) asks its node to do: plain values in a list, in order.

The node runs them in the order given (nodes.onboard_io.run_logs for the log lines); a test
reads them. Strings for the actions without data, NamedTuples for the others.
"""

from __future__ import annotations

from typing import NamedTuple

PUBLISH = "publish"  # a new sample (the node fills the message from the behaviour's state)
RESEND = "resend"  # the last published message again
CLOCK = "clock"  # /clock only (the plant, while its reel feedback is lost)
REPORT = "report"  # /diagnostics now

INFO, WARNING, ERROR = "info", "warning", "error"


class Log(NamedTuple):
    """One log line; with key, a warning throttled under that key (nodes.diagnostics.Throttle)."""

    level: str
    text: str
    key: str | None = None


class Event(NamedTuple):
    """An event for the in-process runner's listeners ('released', 'finished')."""

    name: str


def logs(actions: list) -> list[Log]:
    """The log lines among actions."""
    return [a for a in actions if type(a) is Log]


# /diagnostics levels (diagnostic_msgs/DiagnosticStatus OK, WARN, ERROR)
DIAG_OK, DIAG_WARN, DIAG_ERROR = 0, 1, 2


class Status(NamedTuple):
    """One diagnostic status as plain data (the node builds the DiagnosticStatus)."""

    name: str
    level: int
    message: str
    values: dict
