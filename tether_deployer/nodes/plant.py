"""Plant node: the tethered system and its reel (onboard.plant.PlantCore, whose docstring says
what it does) on ROS 2 topics.

Publishes tether/state (TetherState), tether/capsule_position (PointStamped, capsule relative to
the mother satellite, orbital frame, m), tether/tension (Vector3Stamped, tether force on the
capsule, N), tether/shape (visualization_msgs/Marker: the tether as a line strip, m; nodes.shape)
and /clock (simulated time). Subscribes reel/command (ReelCommand), separation (Separation) and,
with reel_source 'joint_states', /joint_states (the reel's joint, each sample with its
publisher's sequence number from the rmw message info: a second publisher is refused as another
source). All stamps are simulated time. See docs/interfaces.md for the contracts and the
lockstep protocol, docs/hil.md for the reel feedback. Every received message is checked and
never stops the node. Diagnostics on /diagnostics every diagnostics_period_s.

summary_file (any mode): at exit the plant writes its mission summary (flight.plant
PlantSimulator.summary) and its counters there as JSON; halt_on_release stops stepping after
the first state published without the capsule (as the one-process runner does).
"""

from __future__ import annotations

import time

from rclpy.node import Node
from sensor_msgs.msg import JointState

from tether_deployer_msgs.msg import ReelCommand, Separation

from ..mission.separation import SeparationRequest
from ..onboard.actions import CLOCK, PUBLISH, REPORT, RESEND, Event
from ..onboard.plant import LOCKSTEP_POLL_S, PlantCore
from .diagnostics import Diagnostics, Throttle
from .joint_states import (
    JOINT_STATE_SUB_QOS,
    JOINT_STATES_TOPIC,
    JointMap,
    WithMessageInfo,
    read_joint,
)
from .onboard_io import command_in, log, statuses
from .params import declare_parameters, mission_keys
from .plant_topics import AUX_MATCH_REFRESH_S, PlantTopics, fill_state  # noqa: F401 - re-exported
from .runtime import run_node, stamp_to_ns
from .topics import (
    COMMAND_QOS,
    COMMAND_TOPIC,
    LOCKSTEP,
    LOCKSTEP_REACH_STEPS,
    SEPARATION_QOS,
    SEPARATION_TOPIC,
    subscribe_command,
)
from .validation import check_finite

PLANT_KEYS = mission_keys("plant")  # what the plant takes of a MissionConfig (parameters.yaml)


class PlantNode(Node):
    """See the module docstring. record: flight.plant.PlantSimulator's (True: every sample for
    sim.result(); "summary": bounded memory, for sim.summary())."""

    NODE_NAME = "plant"
    # the behaviour's state and figures, read as the node's (plant.sim, plant.slack_steps, ...)
    CORE_ATTRIBUTES = frozenset((
        "sim", "protocol", "watchdog", "command_gate", "interlock", "feedback", "finished",
        "rejected_commands", "invalid_commands", "clamped_commands", "rejected_separations",
        "saturated_steps", "slack_steps", "slack_episodes", "watchdog_holding", "watchdog_trips",
        "feedback_mode", "feedback_started", "feedback_lost", "feedback_gaps", "feedback_waits",
        "feedback_resends", "samples_received", "samples_used", "joint_publishers",
        "joint_publishers_max", "feedback_figures"))

    def __init__(self, *, record: bool | str = False, node_name: str = NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = declare_parameters(self, self.NODE_NAME)  # parameters.yaml
        self.params.on_change(self._on_params)
        self.time_mode = self.params["time_mode"]
        self.lockstep = self.time_mode == LOCKSTEP
        self.summary_file = self.params["summary_file"]
        if self.summary_file and not record:
            record = "summary"
        # Lockstep releases at the named state, however late its Separation comes: keep as many
        # states as the release logic may be behind (its age is wall-clock lag, not staleness).
        self.core = PlantCore(
            self.params.mission_config(), self.params, lockstep=self.lockstep,
            wall_s=time.monotonic(), record=record,
            history_steps=LOCKSTEP_REACH_STEPS if self.lockstep else 256,
            separation_max_age_steps=(LOCKSTEP_REACH_STEPS if self.lockstep
                                      else self.params["separation_max_age_steps"]))
        self._state_listeners = []
        self._event_listeners = []
        self._commanders_wall = 0.0  # next time the command topic's publishers are counted
        self._throttle = Throttle(self.get_logger())
        self.topics = PlantTopics(self, self.params.mission_config(), self.time_mode,
                                  self.params["aux_every_steps"], self.params["publish_clock"])
        self.published = self.topics.published
        subscribe_command(self, COMMAND_TOPIC, self._on_command, COMMAND_QOS)
        self.create_subscription(Separation, SEPARATION_TOPIC, self._on_separation,
                                 SEPARATION_QOS)
        if self.lockstep:
            self._timer = self.create_timer(LOCKSTEP_POLL_S, self._lockstep_tick)
        else:
            self._timer = self.create_timer(self.sim.dt / self.params["speedup"],
                                            self._realtime_tick)
        self._joint_publishers_wall = 0.0  # next time /joint_states' publishers are counted
        if self.feedback_mode:
            p = self.params
            self.joint = JointMap(p["reel_joint_type"], p["spool_radius_m"],
                                  p["joint_position_offset_m"])
            self.create_subscription(JointState, JOINT_STATES_TOPIC,
                                     WithMessageInfo(self._on_joint_state),
                                     JOINT_STATE_SUB_QOS[self.time_mode])
        self.diagnostics_pub = Diagnostics(self, self.params["diagnostics_period_s"])
        self.get_logger().info(
            f"plant: model {self.sim.model}, dt {self.sim.dt:g} s, {self.time_mode}"
            + ("" if self.lockstep else f", speedup {self.params['speedup']:g}")
            + (f", reel from {JOINT_STATES_TOPIC} (joint "
               f"{self.params['reel_joint_name']!r})" if self.feedback_mode else ""))

    def __getattr__(self, name: str):
        if name in PlantNode.CORE_ATTRIBUTES and "core" in self.__dict__:
            return getattr(self.__dict__["core"], name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @property
    def sensors(self):
        """The sensor topics' publisher (nodes.sensors), None with state_source truth."""
        return self.topics.sensors

    def _run(self, actions: list) -> None:
        """Do what the behaviour asked, in its order."""
        for a in actions:
            if a == PUBLISH:
                self._publish()
            elif a == RESEND:
                self.topics.resend()
            elif a == CLOCK:
                self.topics.publish_clock(self.core.sim)
            elif a == REPORT:
                self.diagnostics_pub.publish()
            elif type(a) is Event:
                for callback in self._event_listeners:
                    callback(a.name)
            else:
                log(self, self._throttle, a)

    # -- hooks for the in-process runner -------------------------------------------------------
    def add_state_listener(self, callback) -> None:
        """callback(TetherState) after every published state."""
        self._state_listeners.append(callback)

    def add_event_listener(self, callback) -> None:
        """callback(event) on 'released' and 'finished' (time limit or over the top)."""
        self._event_listeners.append(callback)

    def halt(self) -> None:
        """Stop stepping (the plant still answers nothing more; used at the end of a run)."""
        self.core.halt()

    def diagnostics(self) -> list:
        if self.feedback_mode:
            self._count_joint_publishers(report=False)
        return statuses(self.core.diagnostics(self.get_name(), time.monotonic()))

    def mission_record(self) -> dict:
        """The mission summary (PlantSimulator.summary) and this plant's counters."""
        return self.core.mission_record(self.published)

    def destroy_node(self):
        error = self.summary_file and self.core.write_summary(self.summary_file, self.published)
        if error:
            self.get_logger().error(error)
        return super().destroy_node()

    # -- parameters ------------------------------------------------------------------------------
    def _on_params(self, changed: set[str]) -> None:
        if "diagnostics_period_s" in changed:
            self.diagnostics_pub.set_period(self.params["diagnostics_period_s"])
        if self.core.set_params(changed, self.params.mission_config):
            self._timer.cancel()
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(self.sim.dt / self.params["speedup"],
                                            self._realtime_tick)

    def _publish(self) -> None:
        m = self.topics.publish(self.core.sim)
        self.core.sent(time.monotonic())
        for callback in self._state_listeners:
            callback(m)

    # -- timers and subscriptions -----------------------------------------------------------------
    def _lockstep_tick(self) -> None:
        peers = (not self.core.protocol.started
                 and self.topics.state_pub.get_subscription_count()
                 >= self.params["lockstep_wait_subscribers"]
                 and self.count_publishers(COMMAND_TOPIC) >= 1)
        self._run(self.core.lockstep_tick(time.monotonic(), peers))

    def _realtime_tick(self) -> None:
        self._run(self.core.realtime_tick(time.monotonic()))

    def _on_command(self, msg: ReelCommand) -> None:
        now = time.monotonic()
        if now >= self._commanders_wall:
            self._commanders_wall = now + AUX_MATCH_REFRESH_S
            self.core.command_gate.commanders = self.count_publishers(COMMAND_TOPIC)
            now = time.monotonic()  # the count may take a while: the wait starts after it
        self._run(self.core.on_command(command_in(msg), now))

    def _on_separation(self, msg: Separation) -> None:
        request = SeparationRequest(stamp_to_ns(msg.header.stamp), msg.true_anomaly_rad,
                                    msg.alpha_rad, msg.alpha_rate_rad_s, msg.length_m)
        self._run(self.core.on_separation(request, check_finite(msg, SEPARATION_FLOATS)))

    def _count_joint_publishers(self, report: bool = True) -> None:
        """The publishers on /joint_states, counted again every AUX_MATCH_REFRESH_S of wall."""
        now = time.monotonic()
        if now >= self._joint_publishers_wall:
            self._joint_publishers_wall = now + AUX_MATCH_REFRESH_S
            self._run(self.core.count_joint_publishers(
                self.count_publishers(JOINT_STATES_TOPIC), report))

    def _on_joint_state(self, msg: JointState, info: dict) -> None:
        joint = read_joint(msg, self.params["reel_joint_name"])
        if joint is None:
            self._run(self.core.joint_missing_sample(self.params["reel_joint_name"]))
            return
        length, rate = self.joint.to_reel(*joint)  # rate NaN without a velocity
        self._count_joint_publishers()
        self._run(self.core.on_joint_sample(
            stamp_to_ns(msg.header.stamp), length, rate,
            info.get("publication_sequence_number"), time.monotonic()))


SEPARATION_FLOATS = ("true_anomaly_rad", "alpha_rad", "alpha_rate_rad_s", "length_m",
                     "amplitude_rad", "delta_h_m", "perigee_radius_m", "perigee_altitude_m")


def main(args=None) -> int:
    return run_node(PlantNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
