"""The topics of the node suite: their names, types, the frame and the QoS profile of each.

One place for what publisher and subscriber must agree on: a name spelled twice can drift, and
a RELIABLE subscription does not match a BEST_EFFORT publisher, so every node, the recorder, the
replay, the tests and the benchmarks take the names and profiles from here. The profile of
tether/state depends on the time mode (LOCKSTEP or REALTIME), which every node takes as its
time_mode parameter. The contracts behind them are in docs/interfaces.md.

SUITE_TOPICS is the table of every topic a node of the suite publishes (name, type, the
publisher's QoS, who publishes it): the recorder records what it lists (suite_topics), and
test/test_bag_topics.py checks that every publisher of every node (in the ROS graph) is in it,
so a new topic cannot be left out of the bags.
"""

from __future__ import annotations

import importlib
import struct
from dataclasses import dataclass

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..bag.record import CONFIG_TOPIC

LOCKSTEP = "lockstep"
REALTIME = "realtime"
TIME_MODES = (LOCKSTEP, REALTIME)

# -- topics -------------------------------------------------------------------------------------
STATE_TOPIC = "tether/state"
CAPSULE_POSITION_TOPIC = "tether/capsule_position"
TENSION_TOPIC = "tether/tension"
TETHER_SHAPE_TOPIC = "tether/shape"  # visualization_msgs/Marker, a line strip, for viewers
COMMAND_TOPIC = "reel/command"
SEPARATION_TOPIC = "separation"
CLOCK_TOPIC = "/clock"
DIAGNOSTICS_TOPIC = "/diagnostics"
# the plant's sensors (nodes.sensors), the estimator's output (nodes.estimator), the reel joint
ENCODER_TOPIC = "sensors/reel_encoder"
TENSION_SENSOR_TOPIC = "sensors/tension"
EXIT_ANGLE_TOPIC = "sensors/tether_exit_angle"
GNSS_TOPIC = "sensors/capsule_gnss"
ESTIMATE_TOPIC = "tether/state_estimate"  # what the controller and release logic read instead
COVARIANCE_TOPIC = f"{ESTIMATE_TOPIC}/covariance"
JOINT_STATES_TOPIC = "/joint_states"
# /<ros2_control_controller_name>/commands (the controller's forward_command_controller output)
ROS2_CONTROL_COMMANDS_TOPIC = "/{name}/commands"
ORBITAL_FRAME = "orbital"
REPLAY_FRAME = f"{ORBITAL_FRAME}/replay"  # states published again by `replay`, marked

# -- QoS ------------------------------------------------------------------------------------------
# tether/state (and the capsule position / tension samples that go with it):
#   realtime: sensor-like, BEST_EFFORT, KEEP_LAST 5, VOLATILE. A late sample is worth less than
#             the next one; a reel controller must act on the newest state, never on a backlog.
#   lockstep: RELIABLE, KEEP_LAST 1000, VOLATILE. Each state is answered by exactly one command; a
#             lost sample would stall the protocol until the plant's resend, so none is lost.
#             The release logic is not paced by the protocol: in separate processes on a busy
#             machine it can fall behind by more than 10 states, and a state it never sees is a
#             gap its evidence gate will not fire across; 1000 states (~0.3 MB) is margin.
#             LOCKSTEP_REACH_STEPS: how far behind the plant the release logic may be in
#             lockstep and its Separation still act (the plant keeps that many states).
# Publisher and subscriber must use the same profile: a RELIABLE subscription does not match a
# BEST_EFFORT publisher, so every node takes time_mode and picks the profile from it.
LOCKSTEP_REACH_STEPS = 1000
STATE_QOS = {
    REALTIME: QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5,
                         reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE),
    LOCKSTEP: QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=LOCKSTEP_REACH_STEPS,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE),
}
# reel/command and /<controller>/commands: RELIABLE, KEEP_LAST 10, VOLATILE (a command must arrive;
# a stale one is rejected by its sequence number, so no history is kept for late joiners).
COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
# separation: RELIABLE + TRANSIENT_LOCAL, KEEP_LAST 1: the one event of the mission, also delivered
# to a subscriber that joins after it was published.
SEPARATION_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                            reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL)
# tether/shape: RELIABLE, KEEP_LAST 1, VOLATILE: a viewer topic that matches both RViz's
# (reliable) and a best-effort subscriber; only the newest shape is worth drawing.
SHAPE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
# /clock: BEST_EFFORT, KEEP_LAST 1, as rclpy's and rclcpp's time sources subscribe to it.
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                       reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.VOLATILE)

# /diagnostics: RELIABLE, KEEP_LAST 10, VOLATILE (diagnostic_updater's default; a status is
# superseded by the next one, published every diagnostics_period_s of wall time).
DIAGNOSTICS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)

# /joint_states: RELIABLE, KEEP_LAST 10, VOLATILE from the reel driver (as ros2_control's
# joint_state_broadcaster publishes it; nodes.joint_states has the subscribers' profiles).
JOINT_STATES_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                              reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.VOLATILE)
# /tether_deployer/config: the mission's configuration and versions, RELIABLE + TRANSIENT_LOCAL,
# KEEP_LAST 1 (latched: a late subscriber, a bag, still gets it).
CONFIG_QOS = SEPARATION_QOS


def input_topic(state_source: str) -> str:
    """What the controller and the release logic read (MissionConfig.state_source): the
    plant's state, or the estimator's (nodes.estimator)."""
    return STATE_TOPIC if state_source == "truth" else ESTIMATE_TOPIC


# -- the table of every topic the suite publishes -------------------------------------------------
@dataclass(frozen=True)
class Topic:
    """A topic of the suite: name (relative names resolve in the node's namespace), type
    ('pkg/msg/Type'), the publisher's QoS (one profile, or {time mode: profile}), who
    publishes it, and `when` (a condition; '' = always)."""

    name: str
    type: str
    qos: QoSProfile | dict
    publisher: str
    when: str = ""

    def profile(self, time_mode: str) -> QoSProfile:
        return self.qos[time_mode] if isinstance(self.qos, dict) else self.qos


SUITE_TOPICS = (
    Topic(STATE_TOPIC, "tether_deployer_msgs/msg/TetherState", STATE_QOS, "plant"),
    Topic(CAPSULE_POSITION_TOPIC, "geometry_msgs/msg/PointStamped", STATE_QOS, "plant"),
    Topic(TENSION_TOPIC, "geometry_msgs/msg/Vector3Stamped", STATE_QOS, "plant"),
    Topic(TETHER_SHAPE_TOPIC, "visualization_msgs/msg/Marker", SHAPE_QOS, "plant"),
    Topic(CLOCK_TOPIC, "rosgraph_msgs/msg/Clock", CLOCK_QOS, "plant"),
    Topic(ENCODER_TOPIC, "sensor_msgs/msg/JointState", STATE_QOS, "plant",
          "state_source not truth"),
    Topic(TENSION_SENSOR_TOPIC, "geometry_msgs/msg/WrenchStamped", STATE_QOS, "plant",
          "state_source not truth"),
    Topic(EXIT_ANGLE_TOPIC, "sensor_msgs/msg/JointState", STATE_QOS, "plant",
          "state_source not truth"),
    Topic(GNSS_TOPIC, "geometry_msgs/msg/PoseWithCovarianceStamped", STATE_QOS, "plant",
          "state_source not truth"),
    Topic(ESTIMATE_TOPIC, "tether_deployer_msgs/msg/TetherState", STATE_QOS, "estimator",
          "state_source not truth"),
    Topic(COVARIANCE_TOPIC, "std_msgs/msg/Float64MultiArray", STATE_QOS, "estimator",
          "state_source not truth"),
    Topic(COMMAND_TOPIC, "tether_deployer_msgs/msg/ReelCommand", COMMAND_QOS, "controller"),
    Topic(ROS2_CONTROL_COMMANDS_TOPIC, "std_msgs/msg/Float64MultiArray", COMMAND_QOS,
          "controller", "ros2_control_controller_name set"),
    Topic(SEPARATION_TOPIC, "tether_deployer_msgs/msg/Separation", SEPARATION_QOS,
          "release_logic"),
    Topic(JOINT_STATES_TOPIC, "sensor_msgs/msg/JointState", JOINT_STATES_QOS, "reel_driver",
          "hil"),
    Topic(DIAGNOSTICS_TOPIC, "diagnostic_msgs/msg/DiagnosticArray", DIAGNOSTICS_QOS,
          "every node"),
    Topic(CONFIG_TOPIC, "std_msgs/msg/String", CONFIG_QOS, "recorder"),
)


def suite_topics(ros2_control_controller_name: str = "") -> list[Topic]:
    """SUITE_TOPICS with /<name>/commands named (left out when the name is empty)."""
    name = ros2_control_controller_name.strip("/")
    out = []
    for t in SUITE_TOPICS:
        if t.name == ROS2_CONTROL_COMMANDS_TOPIC:
            if not name:
                continue
            t = Topic(t.name.format(name=name), t.type, t.qos, t.publisher, t.when)
        out.append(t)
    return out


def absolute(name: str) -> str:
    """A topic name as the nodes of the root namespace resolve it: '/tether/state'."""
    return "/" + name.strip().strip("/")


def select_topics(topics: list[Topic], only=(), exclude=(), *, keep=(CONFIG_TOPIC,)
                  ) -> list[Topic]:
    """The topics to record: `only` (names; empty = all) less `exclude`; the names in `keep`
    are always kept. A name that is not one of topics' (or excludes a kept one) is a
    ValueError naming it."""
    known = {absolute(t.name): t for t in topics}
    for what, names in (("topics", only), ("exclude", exclude)):
        for name in names:
            if absolute(name) not in known:
                raise ValueError(f"{what}: {name!r} is not a topic of the suite (one of "
                                 f"{', '.join(known)})")
            if what == "exclude" and absolute(name) in map(absolute, keep):
                raise ValueError(f"exclude: {name!r} is always recorded (the bag's record of "
                                 f"its mission: `report` reads it)")
    wanted = {absolute(n) for n in only} | {absolute(n) for n in keep} if only else set(known)
    wanted -= {absolute(n) for n in exclude}
    return [t for name, t in known.items() if name in wanted]


def message_class(type_name: str):
    """The rclpy message class of 'pkg/msg/Type'."""
    pkg, _msg, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


# -- the hot subscriptions' messages, read from their bytes --------------------------------------
# Every lockstep step, each reader of tether/state and the plant's reel/command subscription
# took a message that rclpy builds as Python objects (the message, its Header, two to three
# Time objects, each with its generated __init__): about a tenth of the one-process loop. These
# subscriptions take the serialized bytes instead (rclpy's own `raw=True`) and read the fields
# with one struct call into a plain object of the same attribute names (`msg.header.stamp.sec`,
# `msg.alpha_rad`, ...): what the nodes read of a message and nothing more. Bytes in any other
# encoding than plain little-endian CDR go through rclpy.serialization.deserialize_message.
# test_topics_cdr.py binds the layout to the message definitions (every field, any frame_id).

_CDR_LE = b"\x00\x01"  # the encapsulation of plain CDR, little endian (XCDR1: 8-byte alignment)
_HEADER = struct.Struct("<iII")  # stamp.sec, stamp.nanosec, frame_id's length (with its NUL)
# The struct codes of the primitive types the two messages use after their Header. The layout
# is derived from the generated class's own field list (get_fields_and_field_types), so a field
# added to msg_defs/ is read without touching this file; a type not listed here is refused at
# import of the first subscription, by name.
_CODES = {"boolean": "?", "octet": "B", "uint8": "B", "int8": "b", "uint16": "H", "int16": "h",
          "uint32": "I", "int32": "i", "uint64": "Q", "int64": "q", "float": "f", "double": "d"}


class _Layout:
    """A message's fields after its Header, in order, and the struct that reads them for each
    alignment of the Header's end (the frame_id's length moves it; CDR aligns each primitive
    to its size, counted from the payload's start after the 4-byte encapsulation)."""

    def __init__(self, name: str):
        fields = getattr(importlib.import_module("tether_deployer_msgs.msg"),
                         name).get_fields_and_field_types()
        kinds = list(fields.items())
        if kinds[0] != ("header", "std_msgs/Header"):
            raise TypeError(f"{name}: the raw reader needs the Header first")
        unknown = [f"{n} ({k})" for n, k in kinds[1:] if k not in _CODES]
        if unknown:
            raise TypeError(f"{name}: the raw reader has no code for {', '.join(unknown)}")
        self.names = tuple(n for n, _k in kinds[1:])
        self._codes = tuple(_CODES[k] for _n, k in kinds[1:])
        self._structs: dict[int, struct.Struct] = {}

    def read(self, data: bytes, view) -> None:
        view.header, end = _header(data)
        phase = (end - 4) % 8
        body = self._structs.get(phase)
        if body is None:
            fmt, offset = "<", phase
            for code in self._codes:
                size = struct.calcsize(code)
                pad = -offset % size
                fmt, offset = fmt + "x" * pad + code, offset + pad + size
            body = self._structs[phase] = struct.Struct(fmt)
        for name, value in zip(self.names, body.unpack_from(data, end), strict=True):
            setattr(view, name, value)


_LAYOUTS: dict[str, _Layout] = {}


def fields_of(name: str) -> tuple[str, ...]:
    """The fields after the Header of tether_deployer_msgs/msg/<name>, as the raw reader reads
    them."""
    return _layout(name).names


def _layout(name: str) -> _Layout:
    if name not in _LAYOUTS:
        _LAYOUTS[name] = _Layout(name)
    return _LAYOUTS[name]


class StampView:
    __slots__ = ("sec", "nanosec")

    def __init__(self, sec: int, nanosec: int):
        self.sec, self.nanosec = sec, nanosec

    def __eq__(self, other) -> bool:
        return (self.sec, self.nanosec) == (other.sec, other.nanosec)


class HeaderView:
    __slots__ = ("stamp", "frame_id")

    def __init__(self, stamp: StampView, frame_id: str):
        self.stamp, self.frame_id = stamp, frame_id


class StateView:
    """A TetherState's fields as read from its bytes (state_from_cdr)."""


class CommandView:
    """A ReelCommand's fields as read from its bytes (command_from_cdr)."""


def _header(data: bytes) -> tuple[HeaderView, int]:
    """The Header at the payload's start and the offset after it."""
    sec, nanosec, n = _HEADER.unpack_from(data, 4)
    end = 16 + n
    frame_id = data[16:end - 1].decode() if n else ""
    return HeaderView(StampView(sec, nanosec), frame_id), end


def state_from_cdr(data: bytes):
    """The TetherState in these serialized bytes (a StateView; a TetherState when the bytes
    are not plain little-endian CDR)."""
    if data[:2] != _CDR_LE:
        return _deserialize(data, "TetherState")
    view = StateView()
    _layout("TetherState").read(data, view)
    return view


def command_from_cdr(data: bytes):
    """The ReelCommand in these serialized bytes (a CommandView; a ReelCommand when the bytes
    are not plain little-endian CDR)."""
    if data[:2] != _CDR_LE:
        return _deserialize(data, "ReelCommand")
    view = CommandView()
    _layout("ReelCommand").read(data, view)
    return view


def _deserialize(data: bytes, name: str):
    from rclpy.serialization import deserialize_message

    return deserialize_message(data, getattr(importlib.import_module(
        "tether_deployer_msgs.msg"), name))


def subscribe_state(node, topic: str, callback, qos):
    """A TetherState subscription whose callback gets the message read from its bytes
    (state_from_cdr): the readers of tether/state and tether/state_estimate."""
    from tether_deployer_msgs.msg import TetherState

    return node.create_subscription(TetherState, topic,
                                    lambda data: callback(state_from_cdr(data)), qos, raw=True)


def subscribe_command(node, topic: str, callback, qos):
    """A ReelCommand subscription whose callback gets the message read from its bytes
    (command_from_cdr): the plant and the reel driver."""
    from tether_deployer_msgs.msg import ReelCommand

    return node.create_subscription(ReelCommand, topic,
                                    lambda data: callback(command_from_cdr(data)), qos, raw=True)
