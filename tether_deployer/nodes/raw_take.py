"""The recorder's bulk take: the messages waiting in a raw subscription, without an executor.

nodes.recorder subscribes in a node that no executor spins and takes each subscription's
messages (CDR bytes, with their receive time) in bulk on a timer (docs/bags.md).
"""

from __future__ import annotations


class RawQueue:
    """Takes the messages waiting in a raw subscription's reader queue in bulk, without an
    executor. The one place that calls rclpy's subscription handle (Subscription.handle's
    take_message, what rclpy's own executors and wait_for_message call: not a documented API);
    a callback per message through the executor (rclpy's public raw subscription) cost the
    lockstep mission more (docs/bags.md). test/test_bag_topics.py pins it to the rclpy
    versions it was checked with."""

    __slots__ = ("sub",)

    def __init__(self, sub):
        self.sub = sub

    def take_all(self, append, conn, now) -> None:
        """append((conn, receive time [ns], CDR bytes)) for each waiting message, oldest
        first; now() stamps them if the middleware gives no receive time."""
        handle = self.sub.handle
        take = handle.take_message
        msg_type = self.sub.msg_type
        with handle:
            while (got := take(msg_type, True)) is not None:
                append((conn, got[1]["received_timestamp"] or now(), got[0]))
