"""The plant node's output topics: tether/state, the viewer topics, /clock and its sensors.

tether/state (TetherState) every step; tether/capsule_position (PointStamped, capsule relative
to the mother satellite, orbital frame, m), tether/tension (Vector3Stamped, tether force on the
capsule, N), tether/shape (visualization_msgs/Marker: the tether as a line strip, m;
nodes.shape) and /clock (simulated time) on every aux_every_steps-th step (and once detached),
each only while it has a subscriber; the sensor topics (nodes.sensors) unless state_source is
truth. All stamps are simulated time.
"""

from __future__ import annotations

import time

from geometry_msgs.msg import PointStamped, Vector3Stamped
from rosgraph_msgs.msg import Clock
from visualization_msgs.msg import Marker

from tether_deployer_msgs.msg import TetherState

from ..flight.plant import PlantSimulator
from .sensors import SensorPublisher
from .shape import set_tether_marker, tether_marker
from .topics import (
    CAPSULE_POSITION_TOPIC,
    CLOCK_QOS,
    CLOCK_TOPIC,
    ORBITAL_FRAME,
    SHAPE_QOS,
    STATE_QOS,
    STATE_TOPIC,
    TENSION_TOPIC,
    TETHER_SHAPE_TOPIC,
)

AUX_MATCH_REFRESH_S = 0.05  # wall period of asking the viewer topics for subscribers


class PlantTopics:
    """The publishers and their messages (one of each, filled in place: the lockstep loop's
    hot path); `published` counts what went out, by topic."""

    def __init__(self, node, cfg, time_mode: str, aux_every_steps: int, publish_clock: bool):
        state_qos = STATE_QOS[time_mode]
        self.published = {"state": 0, "capsule_position": 0, "tension": 0, "clock": 0,
                          "shape": 0}
        self.state_pub = node.create_publisher(TetherState, STATE_TOPIC, state_qos)
        self._aux_every = aux_every_steps
        self._position_pub = node.create_publisher(PointStamped, CAPSULE_POSITION_TOPIC,
                                                   state_qos)
        self._tension_pub = node.create_publisher(Vector3Stamped, TENSION_TOPIC, state_qos)
        self._shape_pub = node.create_publisher(Marker, TETHER_SHAPE_TOPIC, SHAPE_QOS)
        self.sensors = (SensorPublisher(node, cfg, state_qos)
                        if cfg.state_source != "truth" else None)
        self._clock_pub = (node.create_publisher(Clock, CLOCK_TOPIC, CLOCK_QOS)
                           if publish_clock else None)
        self.state_msg = TetherState()
        self.state_msg.header.frame_id = ORBITAL_FRAME
        self._position_msg = PointStamped()
        self._position_msg.header.frame_id = ORBITAL_FRAME
        self._tension_msg = Vector3Stamped()
        self._tension_msg.header.frame_id = ORBITAL_FRAME
        self._shape_msg = tether_marker()
        self._clock_msg = Clock()
        self._aux_match_wall = 0.0  # next time the viewer topics' subscribers are counted
        self._aux_matched = [False, False, False, False]

    def publish(self, s: PlantSimulator) -> TetherState:
        """The plant's current state (after its sensor readings due by now), and the viewer
        topics when due; the state message."""
        m = self.state_msg
        fill_state(m, s)
        if self.sensors is not None:  # the readings due by now, before the state
            self.sensors.publish(s)
        self.state_pub.publish(m)
        self.published["state"] += 1
        if s.step_index % self._aux_every == 0 or not s.attached:
            self._publish_aux(s, m)
        return m

    def resend(self) -> None:
        """The last state again (not counted: the same sample)."""
        self.state_pub.publish(self.state_msg)

    def _publish_aux(self, s, m: TetherState) -> None:
        """The viewer topics and /clock, which the control loop itself does not need.

        Each goes out only while it has a subscriber: a volatile topic nobody is matched to
        would drop the sample anyway, and building and serializing it for nobody cost a few per
        cent of the lockstep loop (counted in `published` only when sent). The subscriber
        counts are asked again every AUX_MATCH_REFRESH_S of wall time (a count is about a
        microsecond, a lockstep step about 70)."""
        now = time.monotonic()
        if now >= self._aux_match_wall:
            self._aux_match_wall = now + AUX_MATCH_REFRESH_S
            self._aux_matched = [pub is not None and pub.get_subscription_count() > 0
                                 for pub in (self._position_pub, self._tension_pub,
                                             self._clock_pub, self._shape_pub)]
        position, tension, clock, shape = self._aux_matched
        for matched, pub, msg, vector, values, key in (
                (position, self._position_pub, self._position_msg, "point",
                 s.capsule_position_m, "capsule_position"),
                (tension, self._tension_pub, self._tension_msg, "vector", s.tension_vector_n,
                 "tension")):
            if matched:
                msg.header.stamp = m.header.stamp
                xyz = getattr(msg, vector)
                xyz.x, xyz.y, xyz.z = values()
                pub.publish(msg)
                self.published[key] += 1
        if clock:
            self._clock_msg.clock = m.header.stamp
            self._clock_pub.publish(self._clock_msg)
            self.published["clock"] += 1
        if shape and (s.attached or self._shape_msg.action == Marker.ADD):
            # After the release the model has no tether left to draw: the strip is deleted.
            set_tether_marker(self._shape_msg, m.header.stamp,
                              s.tether_shape_m() if s.attached else None)
            self._shape_pub.publish(self._shape_msg)
            self.published["shape"] += 1

    def publish_clock(self, s: PlantSimulator) -> None:
        """/clock alone (while the reel feedback is lost: no tether/state)."""
        if self._clock_pub is not None:
            stamp = self._clock_msg.clock
            stamp.sec, stamp.nanosec = divmod(int(s.t * 1e9 + 0.5), 1_000_000_000)
            self._clock_pub.publish(self._clock_msg)
            self.published["clock"] += 1


def fill_state(m: TetherState, s: PlantSimulator) -> None:
    """The plant's current sample into m (frame_id is left as it is: set it once)."""
    stamp = m.header.stamp  # simulated time, to the nanosecond
    stamp.sec, stamp.nanosec = divmod(int(s.t * 1e9 + 0.5), 1_000_000_000)
    m.step = s.step_index
    m.alpha_rad = s.alpha_rad
    m.alpha_rate_rad_s = s.alpha_rate_rad_s
    m.length_m = s.length_m
    m.length_rate_mps = s.length_rate_mps
    m.reel_length_m = s.reel_length_m
    m.reel_rate_mps = s.reel_rate_mps
    m.tension_n = s.tension_n
    m.true_anomaly_rad = s.true_anomaly_rad
    m.true_anomaly_rate_rad_s = s.true_anomaly_rate_rad_s
    m.orbit_radius_m = s.orbit_radius_m
    m.amplitude_estimate_rad = s.amplitude_estimate_rad
    m.capsule_attached = s.attached
    m.out_of_plane_rad, m.out_of_plane_rate_rad_s = s.out_of_plane() or (0.0, 0.0)
