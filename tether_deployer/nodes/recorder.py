"""Recorder node: every topic of the suite into a rosbag2 bag that survives a crash (bag.writer).

Subscribes (raw: the CDR bytes as they arrived, written to the bag without decoding) every topic
of nodes.topics.SUITE_TOPICS (docs/bags.md has the table): the plant's state stream and viewer
topics, its sensors, the estimate and its covariance, the reel commands (and
/<ros2_control_controller_name>/commands if the name is set), the separation, /joint_states,
/clock and /diagnostics; each with the reliability and durability its publisher offers and a
deep history (record_topics.RECORD_DEPTH) so that a burst is queued, not dropped. `topics`
(comma-separated names: only these) and `exclude` choose fewer (nodes.record_topics); a topic
nobody publishes is in the bag with no messages. Bag timestamps are the receive times (wall
clock, ns since the epoch), as `ros2 bag record` stamps them; the messages' header stamps keep
the simulated time.

The mission's record (bag.record): the configuration (the node's mission parameters, from the
same parameter file as the other nodes), the time mode and the software versions go into the
bag's custom_data, into an MCAP Metadata record, and as one std_msgs/String message on
/tether_deployer/config, which the recorder also publishes latched (TRANSIENT_LOCAL) for live
tools; so `tether-deployer report BAG` needs nothing else, also after a converter dropped the
metadata.

Parameters: bag (folder; default tether_bag_<UTC date_time>), storage ('mcap' | 'sqlite3'),
flush_interval_s (0.5: at most this much is lost when the process is killed), time_mode,
ros2_control_controller_name, topics, exclude, writer_process, and the mission keys of
core.config.MissionConfig (read-only).

Each drain's messages go to the bag in receive-time order (bag.writer.TimeOrder: a message is
written once every message stamped before it has been taken), so the MCAP file is in log-time
order. The topics and their offered QoS: nodes.record_topics; the bulk take: nodes.raw_take
(RawQueue); a mission with a recorder beside its nodes: nodes.recorded_mission
(run_recorded_mission, which waits for the publishers: wait_for_publishers).

A write that fails (a full disk) stops the recording: the bag is left as it was last flushed
(`tether-deployer bag recover` completes it) and bag.writer.BagWriteError (one line naming the
disk and the bag) ends the spin: the standalone recorder prints it and exits with status 1,
`mission --bag` stops the mission and exits with status 2 (docs/bags.md).

`python -m tether_deployer.nodes.recorder --ros-args -p bag:=/tmp/run1` or
`ros2 run tether_deployer recorder --ros-args --params-file config/aslanov2015.yaml -p bag:=run1`.
Stops on Ctrl-C / SIGTERM and closes the bag; after SIGKILL run `tether-deployer bag recover`.
"""

from __future__ import annotations

import sys
import time

from rclpy.node import Node
from rclpy.serialization import serialize_message
from rclpy.utilities import get_rmw_implementation_identifier
from std_msgs.msg import String

from ..bag import record
from ..bag.sink import WriterProcess
from ..bag.writer import BagWriteError, CrashSafeWriter, TimeOrder, qos_profile
from .params import declare_parameters
from .raw_take import RawQueue
from .record_topics import recorded_topics, subscription_qos, suite_topics, topic_names
from .runtime import run_node
from .topics import CONFIG_QOS, CONFIG_TOPIC, STATE_TOPIC

DRAIN_PERIOD_S = 0.02  # wall
ORDER_MARGIN_NS = 10_000_000  # a message stamped this long before a drain is in its queue


def _unused(_msg) -> None:
    """The subscriptions' callback, never called: no executor spins their node."""


def _topics_check(values: dict) -> None:
    recorded_topics(values["ros2_control_controller_name"], topic_names(values["topics"]),
                    topic_names(values["exclude"]))


class RecorderNode(Node):
    """See the module docstring. counts: messages written per topic."""

    NODE_NAME = "recorder"

    def __init__(self, *, node_name: str = NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = declare_parameters(self, self.NODE_NAME, extra_check=_topics_check)
        time_mode = self.params["time_mode"]
        bag = self.params["bag"] or time.strftime("tether_bag_%Y%m%d_%H%M%S", time.gmtime())
        config = self.params.mission_config().as_dict()
        versions = record.software_versions(rmw=get_rmw_implementation_identifier())
        custom = record.custom_data(config, time_mode, versions)
        chosen = suite_topics(time_mode, self.params["ros2_control_controller_name"],
                              topic_names(self.params["topics"]),
                              topic_names(self.params["exclude"]))
        topics = [(self.resolve_topic_name(topic), cls, type_name, offered)
                  for topic, cls, type_name, offered in chosen]
        mcap_metadata = {record.MCAP_METADATA_NAME: custom}
        if self.params["writer_process"]:
            self.writer = WriterProcess(
                bag, self.params["storage"], flush_interval_s=self.params["flush_interval_s"],
                custom_data=custom, topics=[(n, t, o) for n, _c, t, o in topics],
                mcap_metadata=mcap_metadata)
            conns = [self.writer.connection(n) for n, _c, _t, _o in topics]
        else:
            self.writer = CrashSafeWriter(
                bag, self.params["storage"], flush_interval_s=self.params["flush_interval_s"],
                custom_data=custom, mcap_metadata=mcap_metadata)
            conns = [self.writer.add_topic(n, t, qos_profile(**o)) for n, _c, t, o in topics]
        self.path = self.writer.path
        self.counts = self.writer.counts
        self.error: str | None = None  # the one-line error once writing failed
        self.print_errors = True  # log a failure (one line); run_recorded_mission raises it
        self.shutdown_on_error = False  # the standalone recorder (main) ends when it fails
        self._order = TimeOrder()
        self._closed = False
        # The mission's record: published latched for live tools, and written into the bag
        # by the recorder itself (its first message), not through a subscription.
        config_msg = String(data=record.config_text(config, time_mode, versions))
        self._config_pub = self.create_publisher(String, CONFIG_TOPIC, CONFIG_QOS)
        self._config_pub.publish(config_msg)
        own = {self.resolve_topic_name(CONFIG_TOPIC)}
        state_topic = self.resolve_topic_name(STATE_TOPIC)
        self._order.add([(conn, time.time_ns(), serialize_message(config_msg))
                         for (name, _c, _t, _o), conn in zip(topics, conns, strict=True)
                         if name in own])
        # The subscriptions live in a node that no executor spins: their messages wait in the
        # DDS reader queues (RECORD_DEPTH) and _drain takes them in bulk on a timer (RawQueue).
        # Dispatching each message to a callback costs the executor several microseconds,
        # which slowed a lockstep mission by 20 to 30 percent; bulk takes cost about 15
        # (docs/bags.md).
        self._inner = Node(f"{self.get_name()}_subscriptions", namespace=self.get_namespace(),
                           context=self.context)
        # tether/state last: a lockstep plant in another process starts once it sees this
        # subscription, and the others, made before it, have then been announced before it.
        subscribed = sorted(((t, c) for t, c in zip(topics, conns, strict=True)
                             if t[0] not in own), key=lambda tc: tc[0][0] == state_topic)
        self._queues = [
            (RawQueue(self._inner.create_subscription(cls, name, _unused,
                                                      subscription_qos(offered), raw=True)),
             conn)
            for (name, cls, _type, offered), conn in subscribed]
        self.writer.flush()
        self._next_flush = time.monotonic() + self.writer.flush_interval_s
        self._drain_timer = self.create_timer(DRAIN_PERIOD_S, self._drain)
        self.get_logger().info(f"recording {len(topics)} topics to {self.path} "
                               f"({self.writer.storage}, {time_mode}, flush every "
                               f"{self.writer.flush_interval_s:g} s)")

    def subscribed_topics(self) -> list[str]:
        """The topics the recorder subscribes to (resolved names; not its own config topic)."""
        return [queue.sub.topic_name for queue, _conn in self._queues]

    def wait_for_publishers(self, expected: dict[str, int], timeout_s: float) -> dict[str, int]:
        """Wait until each recorded topic in expected {topic: publishers} has matched at least
        that many publishers (discovery runs in the middleware's threads: no spin needed), or
        timeout_s passed. Returns {topic: publishers matched} of those still short."""
        subs = {queue.sub.topic_name: queue.sub for queue, _conn in self._queues}
        wanted = {t: n for t, n in expected.items() if t in subs and n > 0}
        deadline = time.monotonic() + timeout_s
        while True:
            short = {t: subs[t].get_publisher_count() for t in wanted}
            short = {t: n for t, n in short.items() if n < wanted[t]}
            if not short or time.monotonic() >= deadline:
                return short
            time.sleep(0.01)

    def _drain(self) -> int:
        """Write every message waiting in the subscriptions (in receive-time order, up to the
        drain's start less ORDER_MARGIN_NS; the rest with the next drain); returns how many
        were taken. Raises BagWriteError (once) when writing failed."""
        if self._closed or self.error:
            return 0
        now = time.time_ns  # a middleware that does not give the receive time: stamp it here
        watermark = now() - ORDER_MARGIN_NS
        taken = []
        append = taken.append
        for queue, conn in self._queues:
            queue.take_all(append, conn, now)
        self._order.add(taken)
        try:
            self.writer.write_many(self._order.release(watermark))
            if time.monotonic() >= self._next_flush:
                self.writer.flush()
                self._next_flush = time.monotonic() + self.writer.flush_interval_s
        except BagWriteError as exc:
            self._stop(str(exc))
        return len(taken)

    def _stop(self, error: str) -> None:
        """Recording failed: no more takes, the bag stays as flushed (for `bag recover`). The
        error is logged once (print_errors); the standalone recorder then shuts down (its
        main() exits with status 1); in a mission the nodes go on and run_recorded_mission
        raises it at the end. An exception out of the timer would have rclpy log a traceback."""
        self.error = error
        self._drain_timer.cancel()
        if self.print_errors:
            self._report(error)
        if self.shutdown_on_error:
            self.context.try_shutdown()

    def _report(self, text: str, error: bool = True) -> None:
        if self.context.ok():
            log = self.get_logger()
            (log.error if error else log.info)(text)
        else:  # after Ctrl-C / SIGTERM: rosout is gone
            print(f"[recorder] {text}", file=sys.stderr)

    def close(self) -> None:
        """Finish the bag (metadata.yaml). Called by destroy_node too; never raises: a failure
        is kept in `error` (and logged, once, if print_errors)."""
        if self._closed:
            return
        if not self.error:
            try:
                self._drain()
            except Exception:  # noqa: BLE001 - the context may be gone; keep what was taken
                pass
        self._closed = True
        self._inner.destroy_node()
        if self.error:
            return  # reported by _stop
        try:
            self.writer.write_many(self._order.release())
            self.writer.close()
        except ValueError as exc:  # BagWriteError, or the writer process failed
            self.error = str(exc)
            if self.print_errors:
                self._report(self.error)
            return
        self._report(f"bag {self.path} closed: {sum(self.counts.values())} messages",
                     error=False)

    def destroy_node(self):
        self.close()
        return super().destroy_node()


def main(args=None) -> int:
    """The standalone recorder: exit status 1 (after one line) when writing the bag failed."""
    made = []

    class StandaloneRecorder(RecorderNode):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.shutdown_on_error = True
            made.append(self)

    code = run_node(StandaloneRecorder, args)
    return 1 if code == 0 and made and made[0].error else code


if __name__ == "__main__":
    raise SystemExit(main())
