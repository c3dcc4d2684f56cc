"""`tether-deployer replay BAG [--rate X]`: publish a recorded plant stream again, on its timing.

Publishes the bag's tether/state and the geometry topics (tether/capsule_position,
tether/tension; with --clock also /clock) as recorded (the CDR bytes, unchanged), message i at
(t_i - t_0) / rate wall seconds after the start, t_i being the bag timestamps (receive times:
the mission's own wall timing). So a reel driver, a controller (`python -m
tether_deployer.nodes.controller`, either time_mode: the state publisher is RELIABLE, which
matches a RELIABLE and a BEST_EFFORT subscription) or a logger can be exercised against a
recorded mission. When it falls behind (a lockstep bag is dense), it publishes as fast as it
can, never dropping a message.

Replayed states are marked: their header.frame_id becomes REPLAY_FRAME ("orbital/replay"), so a
release logic in a live graph refuses them (and the plant's interlock would refuse a separation
computed from them anyway: they are not states it published). Everything else is unchanged.
"""

from __future__ import annotations

import time

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..bag.reader import Bag
from ..core.schema import format_number
from .topics import CLOCK_QOS, REPLAY_FRAME

STATE_TYPES = {"tether_deployer_msgs/msg/TetherState", "geometry_msgs/msg/PointStamped",
               "geometry_msgs/msg/Vector3Stamped"}
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"
STATE_TYPE = "tether_deployer_msgs/msg/TetherState"
REPLAY_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)


RATE_RANGE = (1.0e-3, 1.0e6)  # the speed-up factor's, as the nodes' speedup parameter's


def check_rate(rate: float) -> None:
    """Raise ValueError unless rate (the speed-up factor) is a finite number in RATE_RANGE: a
    slower replay takes a thousand times the mission's own time (and 1e-300 overflows the wall
    times), a faster one is only 'as fast as it can'."""
    low, high = RATE_RANGE
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not (
            low <= rate <= high):
        raise ValueError(f"--rate: must be a number in [{format_number(low)}, "
                         f"{format_number(high)}], got {rate!r}")


def _message_class(msgtype: str):
    import importlib

    pkg, _msg, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def mark_replayed(data: bytes, state_class) -> bytes:
    """A recorded TetherState's CDR bytes with header.frame_id set to REPLAY_FRAME."""
    from rclpy.serialization import deserialize_message, serialize_message

    msg = deserialize_message(data, state_class)
    msg.header.frame_id = REPLAY_FRAME
    return serialize_message(msg)


def replay(bag_path, rate: float = 1.0, *, clock: bool = False, wait_subscribers: int = 0,
           wait_timeout_s: float = 10.0, context=None, progress=None) -> dict:
    """Publish the bag's plant stream (see the module docstring). Returns {topic: count}.

    wait_subscribers: first wait (up to wait_timeout_s) until tether/state has this many
    subscribers. context: an initialised rclpy Context (default: rclpy's global one, initialised
    here if needed, on ROS_DOMAIN_ID). progress: called with the seconds of the bag replayed so
    far (the `to` of cli.progress_bar), or None.
    """
    import rclpy
    from rclpy.node import Node

    check_rate(rate)
    bag = Bag(bag_path)
    types = STATE_TYPES | ({CLOCK_TYPE} if clock else set())
    topics = {name: t for name, (t, _n) in bag.topics.items() if t in types}
    if not any(t == "tether_deployer_msgs/msg/TetherState" for t in topics.values()):
        bag.close()
        raise ValueError(f"bag {bag.path}: no tether_deployer_msgs/msg/TetherState topic")
    own = context is None
    if own:
        if not rclpy.ok():
            rclpy.init()
        context = rclpy.get_default_context()
    node = Node("replay", context=context)
    counts = dict.fromkeys(topics, 0)
    try:
        pubs = {name: node.create_publisher(_message_class(t), name,
                                            CLOCK_QOS if t == CLOCK_TYPE else REPLAY_QOS)
                for name, t in topics.items()}
        state_topic = next(n for n, t in topics.items()
                           if t == "tether_deployer_msgs/msg/TetherState")
        state_class = _message_class(STATE_TYPE)
        deadline = time.monotonic() + wait_timeout_s
        while (pubs[state_topic].get_subscription_count() < wait_subscribers
               and time.monotonic() < deadline):
            time.sleep(0.02)
        start_wall = None
        t0 = bag.start_ns
        for topic, _type, stamp, data in bag.raw(list(topics)):
            due = (stamp - t0) * 1e-9 / rate
            if start_wall is None:
                start_wall = time.monotonic() - due
            wait = start_wall + due - time.monotonic()
            if wait > 0.0005:
                time.sleep(wait)
            if topics[topic] == STATE_TYPE:
                data = mark_replayed(data, state_class)
            pubs[topic].publish(data)
            counts[topic] += 1
            if progress is not None:
                progress((stamp - t0) * 1e-9)
        time.sleep(0.2)  # let the last messages reach RELIABLE subscribers
    finally:
        bag.close()
        node.destroy_node()
        if own:
            rclpy.try_shutdown()
    return counts
