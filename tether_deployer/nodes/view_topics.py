"""The live view's table of served topics (nodes.live_view): the recorder's topics
(nodes.record_topics.suite_topics: the one table of the suite's topics and their types) plus any
extra ones (hil adds the reel joint: joint_state_topics), each with its foxglove Channel (the
ROS 2 message definition as its schema, as the bag writer stores it) and the QoS of its
subscription: BEST_EFFORT with VIEW_DEPTH, except a TRANSIENT_LOCAL topic (the Separation), kept
RELIABLE + TRANSIENT_LOCAL so that a view started late still gets it. Importing this module does
not import rclpy or foxglove; calling view_topics does."""

from __future__ import annotations

from .cdr_stamp import starts_with_stamp

VIEW_DEPTH = 1000  # per topic: what may wait between two drains (a fast lockstep mission)
# Topics stamped by the publishing node's clock (nodes.diagnostics: wall time), not with the
# simulated time of a sample: logged at the newest simulated time instead.
NODE_CLOCK_TOPICS = ("/diagnostics",)


class ViewTopic:
    """One served topic: its channel, and its subscription while a client watches it (always
    for /clock, the time)."""

    __slots__ = ("name", "cls", "qos", "channel", "stamped", "always", "sub")

    def __init__(self, name, cls, qos, channel, *, stamped: bool, always: bool):
        self.name, self.cls, self.qos, self.channel = name, cls, qos, channel
        self.stamped, self.always = stamped, always
        self.sub = None


def view_topics(node, fox, controller_name: str, extra_topics) -> list[ViewTopic]:
    """The topics a live view serves, names resolved by node, channels on the foxglove
    Context fox; controller_name: also /<name>/commands; extra_topics: more (topic, message
    class, type name)."""
    import foxglove
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from ..bag.types import definition
    from ..bag.writer import MESSAGE_ENCODING, SCHEMA_ENCODING
    from .record_topics import suite_topics
    from .topics import CLOCK_TOPIC, LOCKSTEP

    topics = [(name, cls, type_name, offered.get("durability") == "transient_local")
              for name, cls, type_name, offered in suite_topics(LOCKSTEP, controller_name)]
    topics += [(name, cls, type_name, False) for name, cls, type_name in extra_topics]
    served = []
    schemas = {}
    for name, cls, type_name, transient in topics:
        name = node.resolve_topic_name(name)
        if type_name not in schemas:
            schemas[type_name] = foxglove.Schema(
                name=type_name, encoding=SCHEMA_ENCODING,
                data=definition(type_name)[0].encode())
        channel = foxglove.Channel(name, schema=schemas[type_name],
                                   message_encoding=MESSAGE_ENCODING, context=fox)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=1 if transient else VIEW_DEPTH,
            reliability=(ReliabilityPolicy.RELIABLE if transient
                         else ReliabilityPolicy.BEST_EFFORT),
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if transient
                        else DurabilityPolicy.VOLATILE))
        served.append(ViewTopic(
            name, cls, qos, channel,
            stamped=starts_with_stamp(cls) and name not in NODE_CLOCK_TOPICS,
            always=name == CLOCK_TOPIC))
    return served


def joint_state_topics() -> list[tuple]:
    """The reel joint (/joint_states, sensor_msgs/JointState: the reel driver's, or a real
    reel's joint_state_broadcaster), as extra_topics: hil serves it beside the suite's."""
    from sensor_msgs.msg import JointState

    from .joint_states import JOINT_STATES_TOPIC

    return [(JOINT_STATES_TOPIC, JointState, "sensor_msgs/msg/JointState")]

