"""The reel's joint on /joint_states (sensor_msgs/JointState): topic, QoS, units, both ends.

The reel driver (`reel_driver`, or a real reel's ros2_control joint_state_broadcaster) publishes
the reel joint; the plant in feedback mode (reel_source 'joint_states') reads it. Both take the
same parameters (parameters.yaml): the joint's name, its type and the spool radius:
  revolute:  position = (l - offset) / r [rad] of the spool, velocity = v / r [rad/s]
  prismatic: position = l - offset [m] of tether paid out, velocity = v [m/s]
with l the deployed tether length at the reel (l0, the plant's reel length) and v its rate
(+ pays out). The header stamp is the time at which the position holds (simulated time: the
plant's /clock or state stamps; see docs/hil.md for the lockstep correlation).

QoS: RELIABLE, KEEP_LAST 10 from the driver (as joint_state_broadcaster's default publisher);
the plant subscribes RELIABLE in lockstep (no sample of the loop may be lost) and BEST_EFFORT,
KEEP_LAST 5 in realtime (the newest sample counts; matches a RELIABLE publisher too).
"""

from __future__ import annotations

import inspect
import math

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .topics import JOINT_STATES_QOS, JOINT_STATES_TOPIC, LOCKSTEP, REALTIME  # noqa: F401 - re-exported

REVOLUTE, PRISMATIC = "revolute", "prismatic"
JOINT_TYPES = (REVOLUTE, PRISMATIC)

JOINT_STATE_PUB_QOS = JOINT_STATES_QOS  # nodes.topics' table (SUITE_TOPICS)
JOINT_STATE_SUB_QOS = {
    LOCKSTEP: JOINT_STATE_PUB_QOS,
    REALTIME: QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5,
                         reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE),
}

class JointMap:
    """Reel length and rate [m, m/s] <-> the joint's position and velocity."""

    def __init__(self, joint_type: str, spool_radius_m: float, offset_m: float):
        self.scale = spool_radius_m if joint_type == REVOLUTE else 1.0  # m per joint unit
        self.offset_m = offset_m

    def to_joint(self, length_m: float, rate_mps: float) -> tuple[float, float]:
        return (length_m - self.offset_m) / self.scale, rate_mps / self.scale

    def to_reel(self, position: float, velocity: float) -> tuple[float, float]:
        return self.offset_m + position * self.scale, velocity * self.scale


class WithMessageInfo:
    """A subscription callback that gets the message and its rmw message info (a dict: the
    publisher's publication_sequence_number, source_timestamp, ...): callback(msg, info).

    rclpy asks the callable's signature whether it takes the info: this one says (msg, info).
    rclpy 7.1's EventsExecutor then calls it with the (msg, info) tuple as ONE argument (its
    SingleThreadedExecutor unpacks it; an unpacking callback gets a TypeError that surfaces as
    "SystemError: null argument to internal routine"), so this takes either form."""

    __signature__ = inspect.Signature([
        inspect.Parameter("msg", inspect.Parameter.POSITIONAL_ONLY),
        inspect.Parameter("info", inspect.Parameter.POSITIONAL_ONLY)])

    def __init__(self, callback):
        self.callback = callback

    def __call__(self, *args):
        if len(args) == 1:  # the EventsExecutor's (msg, info)
            args = tuple(args[0])
        return self.callback(*args)


def read_joint(msg, name: str) -> tuple[float, float] | None:
    """(position, velocity) of the named joint in a JointState (velocity NaN if not given), or
    None if the joint is not in it."""
    try:
        i = list(msg.name).index(name)
    except ValueError:
        return None
    position = msg.position[i] if i < len(msg.position) else math.nan
    velocity = msg.velocity[i] if i < len(msg.velocity) else math.nan
    return float(position), float(velocity)
