"""The plant's sensors on ROS 2 topics (core.sensors' models), and what reads them back.

Published by the plant node (state_source other than truth), each reading at its arrival time
(its sample time plus latency) and stamped with its sample time, in the orbital frame:

  sensors/reel_encoder      sensor_msgs/JointState, name ["reel"]: position [m] = the deployed
                            length reading, or velocity [m/s] = the rate reading (one per msg)
  sensors/tension           geometry_msgs/WrenchStamped: force.x [N] = the load cell (the
                            tether's pull on the deployer, along the tether)
  sensors/tether_exit_angle sensor_msgs/JointState, name ["tether_exit"]: position [rad] = the
                            tether's in-plane angle to the local vertical at the deployer
  sensors/capsule_gnss      geometry_msgs/PoseWithCovarianceStamped: position x (radial), y
                            (along-track) [m] of the capsule relative to the mother, covariance
                            [m^2] (row-major 6 x 6; orientation unused, its variance -1)

measurement_from() turns a message back into a core.sensors.Measurement (the estimator node).
"""

from __future__ import annotations

import math

from geometry_msgs.msg import PoseWithCovarianceStamped, WrenchStamped
from sensor_msgs.msg import JointState

from ..core.schema import SENSOR_CHANNELS, SENSOR_FIELDS, sensor_key
from ..core.sensors import Measurement, SensorSuite, plant_truth, specs_from_config
from .runtime import stamp_to_ns
from .topics import (  # the names: nodes.topics' table (SUITE_TOPICS)
    ENCODER_TOPIC,
    EXIT_ANGLE_TOPIC,
    GNSS_TOPIC,
    ORBITAL_FRAME,
    TENSION_SENSOR_TOPIC,
)

TOPICS = {"reel_length": ENCODER_TOPIC, "reel_rate": ENCODER_TOPIC,
          "tension": TENSION_SENSOR_TOPIC, "exit_angle": EXIT_ANGLE_TOPIC, "gnss": GNSS_TOPIC}
TYPES = {ENCODER_TOPIC: JointState, TENSION_SENSOR_TOPIC: WrenchStamped,
         EXIT_ANGLE_TOPIC: JointState, GNSS_TOPIC: PoseWithCovarianceStamped}
# The MissionConfig keys the sensors read (the plant and the estimator declare them).
SENSOR_KEYS = tuple(sensor_key(c, f) for c in SENSOR_CHANNELS for f in SENSOR_FIELDS) + (
    "sensor_seed", "state_source")
# What the controller and the release logic need to read the chosen input (its topic, the
# evidence gates' jitter allowance, core.observer.evidence_tolerances) and the release rule.
STATE_INPUT_KEYS = ("state_source", "sensor_exit_angle_noise_rad",
                    "sensor_exit_angle_quantum_rad", "release_rule", "target_perigee_altitude_m",
                    "perigee_prediction_period_s")


def _stamp(header, stamp_s: float) -> None:
    header.frame_id = ORBITAL_FRAME
    header.stamp.sec, header.stamp.nanosec = divmod(int(stamp_s * 1e9 + 0.5), 1_000_000_000)


def to_message(m: Measurement, msg=None):
    """The ROS message of one reading; msg: one made by to_message for the same channel before,
    filled again (a publisher's own, reused: rclpy serializes it on publish)."""
    if msg is not None and m.channel != "gnss":
        if m.channel == "reel_rate":
            msg.velocity = [m.value]
        elif m.channel == "tension":
            msg.wrench.force.x = m.value
        else:
            msg.position = [m.value]
        _stamp(msg.header, m.stamp_s)
        return msg
    if m.channel in ("reel_length", "reel_rate", "exit_angle"):
        msg = JointState()
        msg.name = ["tether_exit" if m.channel == "exit_angle" else "reel"]
        if m.channel == "reel_rate":
            msg.velocity = [m.value]
        else:
            msg.position = [m.value]
    elif m.channel == "tension":
        msg = WrenchStamped()
        msg.wrench.force.x = m.value
    else:
        msg = PoseWithCovarianceStamped()
        msg.pose.pose.position.x, msg.pose.pose.position.y = m.value
        cov = [0.0] * 36
        cov[0] = cov[7] = m.sigma**2
        cov[14] = 0.0
        cov[21] = cov[28] = cov[35] = -1.0
        msg.pose.covariance = cov
    _stamp(msg.header, m.stamp_s)
    return msg


def measurement_from(topic: str, msg, arrival_s: float, specs) -> Measurement | None:
    """A Measurement of a sensor message (None: not one of ours). A reading at its channel's
    saturation (|value| >= max) is marked saturated."""
    stamp = stamp_to_ns(msg.header.stamp) * 1e-9
    if topic == ENCODER_TOPIC:
        if len(msg.position) == 1 and not msg.velocity:
            channel, value = "reel_length", float(msg.position[0])
        elif len(msg.velocity) == 1 and not msg.position:
            channel, value = "reel_rate", float(msg.velocity[0])
        else:
            return None
    elif topic == EXIT_ANGLE_TOPIC:
        if len(msg.position) != 1:
            return None
        channel, value = "exit_angle", float(msg.position[0])
    elif topic == TENSION_SENSOR_TOPIC:
        channel, value = "tension", float(msg.wrench.force.x)
    else:
        channel = "gnss"
        p = msg.pose.pose.position
        value = (float(p.x), float(p.y))
    spec = specs[channel]
    sigma = spec.sigma
    if channel == "gnss" and math.isfinite(msg.pose.covariance[0]) and \
            msg.pose.covariance[0] > 0.0:
        sigma = math.sqrt(msg.pose.covariance[0])
    values = value if isinstance(value, tuple) else (value,)
    saturated = spec.max > 0.0 and any(abs(v) >= spec.max for v in values)
    return Measurement(channel, stamp, arrival_s, value, sigma, saturated)


class SensorPublisher:
    """The plant node's sensors: publish(sim) after each step samples every channel on the
    plant's truth and publishes the readings due (core.sensors.SensorSuite)."""

    def __init__(self, node, cfg, qos):
        self.specs = specs_from_config(cfg)
        self.suite = SensorSuite(self.specs, cfg.sensor_seed)
        self.published = 0
        self._msgs: dict = {}  # each channel's message, filled again for every reading
        self._pubs = {topic: node.create_publisher(TYPES[topic], topic, qos)
                      for topic in dict.fromkeys(TOPICS.values())}

    def publish(self, sim) -> None:
        if not sim.attached:
            return
        for m in self.suite.sample(sim.t, plant_truth(sim)):
            msg = self._msgs[m.channel] = to_message(m, self._msgs.get(m.channel))
            self._pubs[TOPICS[m.channel]].publish(msg)
            self.published += 1
