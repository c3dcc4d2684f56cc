"""What a node reports about itself: /diagnostics and throttled warnings.

Every node publishes a diagnostic_msgs/DiagnosticArray of its own statuses (node.diagnostics())
on /diagnostics every diagnostics_period_s of wall time and at once on an event (Diagnostics),
built with diagnostic_status; a fault repeated every step is logged at most once per period
with the count of the ones suppressed (Throttle), so the log stays readable at thousands of
steps a second.
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from .topics import DIAGNOSTICS_QOS, DIAGNOSTICS_TOPIC

OK, WARN, ERROR = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR)


def diagnostic_status(name: str, level: int, message: str, values: dict,
                      hardware_id: str = "tether_deployer") -> DiagnosticStatus:
    s = DiagnosticStatus()
    s.level = bytes([level]) if isinstance(level, int) else level
    s.name = name
    s.message = message
    s.hardware_id = hardware_id
    s.values = [KeyValue(key=str(k), value=_text(v)) for k, v in values.items()]
    return s


def _text(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v).lower() if isinstance(v, bool) else str(v)


class Diagnostics:
    """Publishes node.diagnostics() (a list of DiagnosticStatus) on /diagnostics every
    diagnostics_period_s of wall time, and at once on publish(). Costs nothing per step."""

    def __init__(self, node, period_s: float):
        self.node = node
        self.published = 0
        self._pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DIAGNOSTICS_QOS)
        self._timer = node.create_timer(period_s, self.publish)

    def publish(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.status = list(self.node.diagnostics())
        self._pub.publish(msg)
        self.published += 1

    def set_period(self, period_s: float) -> None:
        self._timer.cancel()
        self.node.destroy_timer(self._timer)
        self._timer = self.node.create_timer(period_s, self.publish)


class Throttle:
    """Log at most once per period_s of wall time per key (a fault repeated every step does not
    flood the log); the count of suppressed messages goes with the next one."""

    def __init__(self, logger, period_s: float = 2.0):
        self.logger = logger
        self.period_s = period_s
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}

    def warning(self, key: str, text: str) -> None:
        import time

        now = time.monotonic()
        if now - self._last.get(key, -1.0e9) < self.period_s:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return
        n = self._suppressed.pop(key, 0)
        self._last[key] = now
        self.logger.warning(text + (f" (and {n} more since the last report)" if n else ""))
