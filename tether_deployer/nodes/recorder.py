"""Recorder node: every topic of the suite into a rosbag2 bag that survives a crash (bag.writer).

Subscribes (raw: the CDR bytes as they arrived, written to the bag without decoding)
  /tether/state, /tether/capsule_position, /tether/tension   as the plant offers them (time_mode)
  /reel/command                                               RELIABLE, VOLATILE
  /separation                                                 RELIABLE, TRANSIENT_LOCAL
  /clock                                                      BEST_EFFORT
  /diagnostics                                                RELIABLE (recorded if published)
  /<ros2_control_controller_name>/commands                    RELIABLE (if the name is set)
each with a deep history (RECORD_DEPTH) so that a burst is queued, not dropped. Bag timestamps
are the receive times (wall clock, ns since the epoch), as `ros2 bag record` stamps them; the
messages' header stamps keep the simulated time. The mission configuration (the node's mission
parameters, from the same parameter file as the other nodes) goes into the bag's custom_data
(`tether_deployer/mission_config`, JSON), so `tether-deployer report BAG` needs nothing else.

Parameters: bag (folder; default tether_bag_<UTC date_time>), storage ('mcap' | 'sqlite3'),
flush_interval_s (0.5: at most this much is lost when the process is killed), time_mode,
ros2_control_controller_name, and the mission keys of core.config.MissionConfig (read-only).

`python -m tether_deployer.nodes.recorder --ros-args -p bag:=/tmp/run1` or
`ros2 run tether_deployer recorder --ros-args --params-file config/aslanov2015.yaml -p bag:=run1`.
Stops on Ctrl-C / SIGTERM and closes the bag; after SIGKILL run `tether-deployer bag recover`.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, Vector3Stamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray

from tether_deployer_msgs.msg import ReelCommand, Separation, TetherState

from ..bag.mission import CONFIG_KEY, TIME_MODE_KEY
from ..bag.sink import WriterProcess
from ..bag.writer import STORAGES, CrashSafeWriter, qos_profile
from ..core.config import KEYS
from .params import TIME_MODE_SPEC, ParameterSet, mission_specs
from .runtime import run_node
from .topics import (
    CAPSULE_POSITION_TOPIC,
    CLOCK_TOPIC,
    COMMAND_TOPIC,
    LOCKSTEP,
    SEPARATION_TOPIC,
    STATE_TOPIC,
    TENSION_TOPIC,
)

RECORD_DEPTH = 10000  # per topic: 1.25 s of a fast lockstep mission between drains
DRAIN_PERIOD_S = 0.02  # wall
DIAGNOSTICS_TOPIC = "/diagnostics"


def _unused(_msg) -> None:
    """The subscriptions' callback, never called: no executor spins their node."""


def _storage_check(values: dict) -> None:
    if values.get("storage", "mcap") not in STORAGES:
        raise ValueError(f"storage: must be one of {', '.join(STORAGES)}, "
                         f"got {values['storage']!r}")


def recorder_specs() -> dict:
    specs = mission_specs(KEYS, read_only=KEYS)
    specs.update({
        "bag": ("", "bag folder to create (must not exist); empty: tether_bag_<UTC time>",
                None, True),
        "storage": ("mcap", "rosbag2 storage: 'mcap' or 'sqlite3'", None, True),
        "flush_interval_s": (0.5, "make the bag durable this often [s, wall clock]: at most "
                                  "this much is lost if the recorder is killed",
                             (0.01, 60.0), True),
        "time_mode": (LOCKSTEP, *TIME_MODE_SPEC),
        "writer_process": (False, "write the bag in a child process (the recording process "
                                  "only queues the bytes; for fast lockstep missions)",
                           None, True),
        "ros2_control_controller_name": ("", "also record /<name>/commands "
                                             "(std_msgs/Float64MultiArray); empty = off",
                                         None, True),
    })
    return specs


def suite_topics(time_mode: str, ros2_control_controller_name: str = "") -> list[tuple]:
    """(topic, message class, type name, publisher's offered QoS as qos_profile kwargs)."""
    state = ({"reliability": "reliable", "depth": 10} if time_mode == LOCKSTEP
             else {"reliability": "best_effort", "depth": 5})
    topics = [
        (STATE_TOPIC, TetherState, "tether_deployer_msgs/msg/TetherState", state),
        (CAPSULE_POSITION_TOPIC, PointStamped, "geometry_msgs/msg/PointStamped", state),
        (TENSION_TOPIC, Vector3Stamped, "geometry_msgs/msg/Vector3Stamped", state),
        (COMMAND_TOPIC, ReelCommand, "tether_deployer_msgs/msg/ReelCommand", {"depth": 10}),
        (SEPARATION_TOPIC, Separation, "tether_deployer_msgs/msg/Separation",
         {"durability": "transient_local", "depth": 1}),
        (CLOCK_TOPIC, Clock, "rosgraph_msgs/msg/Clock", {"reliability": "best_effort",
                                                         "depth": 1}),
        (DIAGNOSTICS_TOPIC, DiagnosticArray, "diagnostic_msgs/msg/DiagnosticArray",
         {"depth": 10}),
    ]
    if ros2_control_controller_name:
        topics.append((f"/{ros2_control_controller_name.strip('/')}/commands", Float64MultiArray,
                       "std_msgs/msg/Float64MultiArray", {"depth": 10}))
    return topics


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
        self.params = ParameterSet(self, recorder_specs(), extra_check=_storage_check)
        time_mode = self.params["time_mode"]
        bag = self.params["bag"] or time.strftime("tether_bag_%Y%m%d_%H%M%S", time.gmtime())
        cfg = self.params.mission_config()
        custom = {CONFIG_KEY: json.dumps(cfg.as_dict()), TIME_MODE_KEY: time_mode}
        topics = [(self.resolve_topic_name(topic), cls, type_name, offered)
                  for topic, cls, type_name, offered in suite_topics(
                      time_mode, self.params["ros2_control_controller_name"])]
        if self.params["writer_process"]:
            self.writer = WriterProcess(
                bag, self.params["storage"], flush_interval_s=self.params["flush_interval_s"],
                custom_data=custom, topics=[(n, t, o) for n, _c, t, o in topics])
            conns = [self.writer.connection(n) for n, _c, _t, _o in topics]
        else:
            self.writer = CrashSafeWriter(
                bag, self.params["storage"], flush_interval_s=self.params["flush_interval_s"],
                custom_data=custom)
            conns = [self.writer.add_topic(n, t, qos_profile(**o)) for n, _c, t, o in topics]
        self.path = self.writer.path
        self.counts = self.writer.counts
        self._closed = False
        # The subscriptions live in a node that no executor spins: their messages wait in the
        # DDS reader queues (RECORD_DEPTH) and _drain takes them in bulk on a timer. Dispatching
        # each message to a callback costs the executor several microseconds, which slowed a
        # lockstep mission by 20 to 30 percent; bulk takes cost about 15 (docs/bags.md).
        self._inner = Node(f"{self.get_name()}_subscriptions", namespace=self.get_namespace(),
                           context=self.context)
        self._subs = [(self._inner.create_subscription(cls, name, _unused,
                                                       _subscription_qos(offered), raw=True),
                       conn)
                      for (name, cls, _type, offered), conn in zip(topics, conns, strict=True)]
        self.writer.flush()
        self._next_flush = time.monotonic() + self.writer.flush_interval_s
        self._drain_timer = self.create_timer(DRAIN_PERIOD_S, self._drain)
        self.get_logger().info(f"recording to {self.path} ({self.writer.storage}, "
                               f"{time_mode}, flush every {self.writer.flush_interval_s:g} s)")

    def _drain(self) -> int:
        """Write every message waiting in the subscriptions; returns how many."""
        if self._closed:
            return 0
        n = 0
        now = time.time_ns  # a middleware that does not give the receive time: stamp it here
        batch = getattr(self.writer, "batch", None)
        for sub, conn in self._subs:
            take = sub.handle.take_message
            msg_type = sub.msg_type
            with sub.handle:
                if batch is not None:  # WriterProcess: queue (conn, receive time, bytes)
                    append = batch.append
                    while (taken := take(msg_type, True)) is not None:
                        append((conn, taken[1]["received_timestamp"] or now(), taken[0]))
                        n += 1
                else:
                    write = self.writer.write
                    while (taken := take(msg_type, True)) is not None:
                        write(conn, taken[1]["received_timestamp"] or now(), taken[0])
                        n += 1
        if time.monotonic() >= self._next_flush:
            self.writer.flush()
            self._next_flush = time.monotonic() + self.writer.flush_interval_s
        return n

    def close(self) -> None:
        """Finish the bag (metadata.yaml). Called by destroy_node too."""
        if not self._closed:
            try:
                self._drain()
            except Exception:  # noqa: BLE001 - the context may be gone; keep what was taken
                pass
            self._closed = True
            self._inner.destroy_node()
            self.writer.close()
            text = f"bag {self.path} closed: {sum(self.counts.values())} messages"
            if self.context.ok():
                self.get_logger().info(text)
            else:  # after Ctrl-C / SIGTERM: rosout is gone
                print(f"[recorder] {text}", file=sys.stderr)

    def destroy_node(self):
        self.close()
        return super().destroy_node()


def run_recorded_mission(cfg, bag, storage: str = "mcap", *, time_mode: str = LOCKSTEP,
                         ros2_control_controller_name: str = "", flush_interval_s: float = 0.5,
                         writer_process: bool = True, **kwargs) -> dict:
    """nodes.runner.run_mission with a RecorderNode beside the three nodes (its on_nodes hook).

    Returns the mission's summary plus 'bag' (the folder) and 'recorded' (messages per topic).
    kwargs go to run_mission (record_callback, model, speedup, ...).
    """
    from rclpy.parameter import Parameter

    from .params import mission_overrides
    from .runner import run_mission

    path = Path(bag)
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        raise ValueError(f"bag {path}: exists already (not overwriting)")  # before any node
    if storage not in STORAGES:
        raise ValueError(f"storage must be one of {', '.join(STORAGES)}, got {storage!r}")
    holder = {}
    model = kwargs.get("model")
    mission_cfg = cfg.replace(model=model) if model else cfg

    def on_nodes(plant, controller, release, context):
        recorder = RecorderNode(context=context, parameter_overrides=(
            mission_overrides(mission_cfg, KEYS) + [
                Parameter("bag", value=str(bag)), Parameter("storage", value=storage),
                Parameter("time_mode", value=time_mode),
                Parameter("flush_interval_s", value=float(flush_interval_s)),
                Parameter("writer_process", value=writer_process),
                Parameter("ros2_control_controller_name", value=ros2_control_controller_name)]))
        holder["recorder"] = recorder
        return [recorder]

    summary = run_mission(cfg, time_mode=time_mode, on_nodes=on_nodes,
                          ros2_control_controller_name=ros2_control_controller_name, **kwargs)
    recorder = holder.get("recorder")
    if recorder is not None:
        recorder.close()  # destroy_node did already; a no-op then
        summary["bag"] = str(recorder.path)
        summary["recorded"] = {k: v for k, v in recorder.counts.items() if v}
    return summary


def main(args=None) -> int:
    return run_node(RecorderNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
