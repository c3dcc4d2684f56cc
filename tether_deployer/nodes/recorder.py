"""Recorder node: every topic of the suite into a rosbag2 bag that survives a crash (bag.writer).

Subscribes (raw: the CDR bytes as they arrived, written to the bag without decoding) every topic
of nodes.topics.SUITE_TOPICS (docs/bags.md has the table): the plant's state stream and viewer
topics, its sensors, the estimate and its covariance, the reel commands (and
/<ros2_control_controller_name>/commands if the name is set), the separation, /joint_states,
/clock and /diagnostics; each with the reliability and durability its publisher offers and a
deep history (RECORD_DEPTH) so that a burst is queued, not dropped. `topics` (comma-separated
names: only these) and `exclude` choose fewer (nodes.topics.select_topics); a topic nobody
publishes is in the bag with no messages. Bag timestamps are the receive times (wall clock, ns
since the epoch), as `ros2 bag record` stamps them; the messages' header stamps keep the
simulated time.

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
order. run_recorded_mission waits (WAIT_PUBLISHERS_S at most) until the recorder's subscriptions
have matched every publisher of the mission's nodes before the mission starts, so that the first
samples are not lost to discovery (wait_for_publishers).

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
from collections import Counter
from pathlib import Path

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rclpy.utilities import get_rmw_implementation_identifier
from std_msgs.msg import String

from ..bag import record
from ..bag.sink import WriterProcess
from ..bag.writer import BagWriteError, CrashSafeWriter, TimeOrder, qos_profile
from ..core import schema
from .params import declare_parameters
from .runtime import run_node
from .topics import (
    CONFIG_QOS,
    CONFIG_TOPIC,
    LOCKSTEP,
    STATE_TOPIC,
    Topic,
    message_class,
    select_topics,
)
from .topics import suite_topics as table_topics

RECORD_DEPTH = 10000  # per topic: 1.25 s of a fast lockstep mission between drains
DRAIN_PERIOD_S = 0.02  # wall
ORDER_MARGIN_NS = 10_000_000  # a message stamped this long before a drain is in its queue
WAIT_PUBLISHERS_S = 10.0  # run_recorded_mission: the longest wait for the mission's publishers


def _unused(_msg) -> None:
    """The subscriptions' callback, never called: no executor spins their node."""


def topic_names(text) -> list[str]:
    """The names of a `topics` / `exclude` parameter (comma- or space-separated text)."""
    if not isinstance(text, str):
        return [str(n) for n in text]
    return [n for n in text.replace(",", " ").split() if n]


def _topics_check(values: dict) -> None:
    recorded_topics(values["ros2_control_controller_name"], topic_names(values["topics"]),
                    topic_names(values["exclude"]))


def recorded_topics(ros2_control_controller_name: str = "", only=(), exclude=()) -> list[Topic]:
    """The suite's topics the recorder records (nodes.topics.select_topics: a ValueError
    naming a name that is not one)."""
    return select_topics(table_topics(ros2_control_controller_name), only, exclude)


def _offered(profile: QoSProfile) -> dict:
    """A publisher's profile as qos_profile() kwargs (what the bag stores)."""
    return {"reliability": ("best_effort" if profile.reliability == ReliabilityPolicy.BEST_EFFORT
                            else "reliable"),
            "durability": ("transient_local"
                           if profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                           else "volatile"),
            "depth": int(profile.depth)}


def suite_topics(time_mode: str, ros2_control_controller_name: str = "", only=(),
                 exclude=()) -> list[tuple]:
    """(topic, message class, type name, publisher's offered QoS as qos_profile kwargs) of
    what the recorder records."""
    return [(t.name, message_class(t.type), t.type, _offered(t.profile(time_mode)))
            for t in recorded_topics(ros2_control_controller_name, only, exclude)]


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


def _subscription_qos(offered: dict) -> QoSProfile:
    best_effort = offered.get("reliability") == "best_effort"
    transient = offered.get("durability") == "transient_local"
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=RECORD_DEPTH,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE)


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
                                                      _subscription_qos(offered), raw=True)),
             conn)
            for (name, cls, _type, offered), conn in subscribed]
        self.writer.flush()
        self._next_flush = time.monotonic() + self.writer.flush_interval_s
        self._drain_timer = self.create_timer(DRAIN_PERIOD_S, self._drain)
        self.get_logger().info(f"recording {len(topics)} topics to {self.path} "
                               f"({self.writer.storage}, {time_mode}, flush every "
                               f"{self.writer.flush_interval_s:g} s)")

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


def run_recorded_mission(cfg, bag, storage: str = "mcap", *, time_mode: str = LOCKSTEP,
                         ros2_control_controller_name: str = "", flush_interval_s: float = 0.5,
                         writer_process: bool = True, topics=(), exclude=(), **kwargs) -> dict:
    """nodes.runner.run_mission with a RecorderNode beside the three nodes (its on_nodes hook).

    topics: record only these topics of the suite (names; empty: all); exclude: not these (a
    name that is not one of the suite's is a ValueError, before any node starts).
    Returns the mission's summary plus 'bag' (the folder) and 'recorded' (messages per topic).
    kwargs go to run_mission (record_callback, model, speedup, ...).
    """
    from rclpy.parameter import Parameter

    from .params import mission_keys, mission_overrides
    from .runner import run_mission

    path = Path(bag)
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        raise ValueError(f"bag {path}: exists already (not overwriting)")  # before any node
    schema.NODE_BY_NAME["storage"].check(storage)  # the parameter table's row
    topics, exclude = topic_names(topics), topic_names(exclude)
    recorded_topics(ros2_control_controller_name, topics, exclude)  # a bad name: before nodes
    holder = {}
    model = kwargs.get("model")
    mission_cfg = cfg.replace(model=model) if model else cfg

    def on_nodes(plant, controller, release, context):
        recorder = RecorderNode(context=context, parameter_overrides=(
            mission_overrides(mission_cfg, mission_keys(RecorderNode.NODE_NAME)) + [
                Parameter("bag", value=str(bag)), Parameter("storage", value=storage),
                Parameter("time_mode", value=time_mode),
                Parameter("flush_interval_s", value=float(flush_interval_s)),
                Parameter("writer_process", value=writer_process),
                Parameter("ros2_control_controller_name", value=ros2_control_controller_name),
                Parameter("topics", value=",".join(topics)),
                Parameter("exclude", value=",".join(exclude))]))
        recorder.print_errors = False  # raised below instead
        holder["recorder"] = recorder
        # The nodes do not spin yet: the first samples wait until the recorder has matched
        # every publisher of the mission (discovery, even in one process, takes a moment):
        # those of the three nodes, and those the graph knows of in this process already (the
        # estimator's).
        expected = Counter(pub.topic_name for node in (plant, controller, release)
                           for pub in node.publishers)
        for queue, _conn in recorder._queues:
            name = queue.sub.topic_name
            expected[name] = max(expected[name], recorder.count_publishers(name))
        short = recorder.wait_for_publishers(expected, WAIT_PUBLISHERS_S)
        if short:
            recorder.get_logger().warning(
                "not all publishers matched: " + ", ".join(
                    f"{t} {n} of {expected[t]}" for t, n in sorted(short.items())))
        return [recorder]

    summary = run_mission(cfg, time_mode=time_mode, on_nodes=on_nodes,
                          ros2_control_controller_name=ros2_control_controller_name, **kwargs)
    recorder = holder.get("recorder")
    if recorder is not None:
        recorder.close()  # destroy_node did already; a no-op then
        if recorder.error:
            raise BagWriteError(recorder.error)
        summary["bag"] = str(recorder.path)
        summary["recorded"] = {k: v for k, v in recorder.counts.items() if v}
    return summary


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
