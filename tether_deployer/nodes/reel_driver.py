"""Reel driver node (`reel_driver`): an emulated reel motor in the place of a real one, on ROS 2
topics (onboard.reel_driver.ReelDriverCore, whose docstring says what it does: the commands,
its watchdog, its clock on the plant's time and its side of the lockstep protocol).

It obeys the reel command contract of docs/interfaces.md like a real driver, runs the motor and
spool model core.reel_motor.ReelMotor and publishes the reel joint on /joint_states
(sensor_msgs/JointState, nodes.joint_states: position in rad of the spool or m of a prismatic
joint, velocity, effort = the tether's pull on the spool [N m] or [N]) and its /diagnostics.
The plant with reel_source 'joint_states' takes the reel's motion from it (docs/hil.md).

Commands (`command_source`):
- 'reel_command': tether_deployer_msgs/ReelCommand on reel/command, through
  mission.commands.CommandGate.
- 'ros2_control': std_msgs/Float64MultiArray data = [rate] on /<ros2_control_controller_name>/
  commands (the forward_command_controller convention, no stamp and no sequence: no gate).
Time: tether/state (the plant's time, the tension) and, realtime, /clock; the timer at
publish_rate_hz (wall) publishes the sample (realtime) or repeats the newest one while the
driver waits (lockstep). Latency (state received -> first sample showing its command) in the
diagnostics (p50, p99, max).
"""

from __future__ import annotations

import math
import time

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from tether_deployer_msgs.msg import ReelCommand, TetherState

from ..core.percentiles import percentile
from ..core.reel import LIMIT_KEYS, ReelLimits
from ..core.reel_motor import MotorParams, ReelMotor
from ..onboard.actions import PUBLISH, REPORT
from ..onboard.reel_driver import ReelDriverCore
from .diagnostics import Diagnostics, Throttle
from .joint_states import (
    JOINT_STATE_PUB_QOS,
    JOINT_STATES_TOPIC,
    JointMap,
)
from .onboard_io import log, state_in, statuses
from .params import declare_parameters, mission_keys
from .runtime import run_node, stamp_to_ns
from .topics import (
    CLOCK_QOS,
    CLOCK_TOPIC,
    COMMAND_QOS,
    COMMAND_TOPIC,
    LOCKSTEP,
    STATE_QOS,
    STATE_TOPIC,
    subscribe_command,
    subscribe_state,
)

DRIVER_KEYS = mission_keys("reel_driver")  # what it takes of a MissionConfig (parameters.yaml)

COMMANDERS_REFRESH_S = 0.05


def percentiles_ms(values: list[float]) -> dict:
    """n, p50, p99 and max of wall-time values [s], in ms (None when empty); the percentiles
    core.percentiles.percentile's."""
    if not len(values):
        return {"n": 0, "p50_ms": None, "p99_ms": None, "max_ms": None}
    p50, p99, top = (1e3 * v for v in percentile(values, [50.0, 99.0, 100.0]).tolist())
    return {"n": len(values), "p50_ms": p50, "p99_ms": p99, "max_ms": top}


class ReelDriverNode(Node):
    NODE_NAME = "reel_driver"
    # the behaviour's state, read as the node's (driver.counts, driver.motor, ...)
    CORE_ATTRIBUTES = frozenset(("motor", "gate", "watchdog", "counts", "last_refusal",
                                 "latencies"))

    def __init__(self, *, node_name: str = NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = declare_parameters(self, self.NODE_NAME)  # parameters.yaml
        self.params.on_change(self._on_params)
        p = self.params
        cfg = p.mission_config()
        self.time_mode = p["time_mode"]
        self.lockstep = self.time_mode == LOCKSTEP
        torque = p["motor_torque_max_n_m"]
        motor = ReelMotor(
            ReelLimits.from_config(cfg),
            MotorParams(spool_radius_m=p["spool_radius_m"], time_constant_s=p["time_constant_s"],
                        latency_s=p["latency_s"], deadband_mps=p["deadband_mps"],
                        counts_per_rev=p["counts_per_rev"],
                        torque_max_n_m=torque if torque > 0.0 else math.inf,
                        inertia_kg_m2=p["spool_inertia_kg_m2"], max_step_s=p["model_step_s"]),
            length_m=(cfg.initial_length_m if cfg.deployment == "none"
                      else cfg.deploy_start_length_m))
        self.core = ReelDriverCore(motor, 1.0 / cfg.control_rate_hz, p, lockstep=self.lockstep,
                                   wall_s=time.monotonic(),
                                   commander_count=lambda: self._command_sub.get_publisher_count())
        self.joint = JointMap(p["reel_joint_type"], p["spool_radius_m"],
                              p["joint_position_offset_m"])
        self._throttle = Throttle(self.get_logger())
        self._commanders_wall = 0.0

        self._msg = JointState()
        self._msg.name = [p["reel_joint_name"]]
        self._msg.position = [0.0]
        self._msg.velocity = [0.0]
        self._msg.effort = [0.0]
        self._pub = self.create_publisher(JointState, JOINT_STATES_TOPIC, JOINT_STATE_PUB_QOS)
        subscribe_state(self, STATE_TOPIC, self._on_state, STATE_QOS[self.time_mode])
        self._command_topic = COMMAND_TOPIC
        if p["command_source"] == "ros2_control":
            name = p["ros2_control_controller_name"].strip("/")
            self._command_topic = f"/{name}/commands"
            self._command_sub = self.create_subscription(
                Float64MultiArray, self._command_topic, self._on_array, COMMAND_QOS)
        else:
            self._command_sub = subscribe_command(self, COMMAND_TOPIC, self._on_command,
                                                  COMMAND_QOS)
        if not self.lockstep:
            self.create_subscription(Clock, CLOCK_TOPIC, self._on_clock, CLOCK_QOS)
        self._timer = self.create_timer(1.0 / p["publish_rate_hz"], self._tick)
        self.diagnostics_pub = Diagnostics(self, p["diagnostics_period_s"])
        self.get_logger().info(
            f"reel driver: {self.time_mode}, commands from {self._command_topic}, joint "
            f"{p['reel_joint_name']!r} ({p['reel_joint_type']}), tau {p['time_constant_s']:g} "
            f"s, latency {p['latency_s']:g} s, {p['counts_per_rev']} counts/rev")

    def __getattr__(self, name: str):
        if name in ReelDriverNode.CORE_ATTRIBUTES and "core" in self.__dict__:
            return getattr(self.__dict__["core"], name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def diagnostics(self) -> list:
        return statuses(self.core.diagnostics(self.get_name(), percentiles_ms(self.latencies)))

    def _on_params(self, changed: set[str]) -> None:
        p, core = self.params, self.core
        if changed & LIMIT_KEYS:
            core.motor.limits = ReelLimits.from_config(p.mission_config())
        core.watchdog.timeout_periods = p["command_timeout_periods"]
        core.watchdog.timeout_s = p["command_timeout_s"]
        core.gate.stale_periods = p["command_stale_periods"]
        if "diagnostics_period_s" in changed:
            self.diagnostics_pub.set_period(p["diagnostics_period_s"])

    # -- what the behaviour asks -------------------------------------------------------------
    def _run(self, actions: list) -> None:
        for a in actions:
            if a == PUBLISH:
                self._publish()
            elif a == REPORT:
                self.diagnostics_pub.publish()
            else:
                log(self, self._throttle, a)

    def _publish(self) -> None:
        c = self.core
        msg = self._msg
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(c.t_ns, 1_000_000_000)
        position, velocity = self.joint.to_joint(c.motor.measured_length_m(), c.motor.rate_mps)
        msg.position[0], msg.velocity[0] = position, velocity
        msg.effort[0] = c.tension_n * self.joint.scale
        self._pub.publish(msg)
        c.published(time.monotonic())

    # -- subscriptions and the timer -------------------------------------------------------------
    def _count_commanders(self) -> float:
        now = time.monotonic()
        if now >= self._commanders_wall:
            self._commanders_wall = now + COMMANDERS_REFRESH_S
            self.core.gate.commanders = self.count_publishers(self._command_topic)
        return now

    def _on_command(self, msg: ReelCommand) -> None:
        now = self._count_commanders()
        self._run(self.core.on_command(stamp_to_ns(msg.header.stamp), msg.sequence, msg.mode,
                                       msg.reel_rate_mps, now))

    def _on_array(self, msg: Float64MultiArray) -> None:
        now = self._count_commanders()
        self._run(self.core.on_rate(list(msg.data), self._command_topic, now))

    def _on_state(self, msg: TetherState) -> None:
        self._run(self.core.on_state(state_in(msg), time.monotonic()))

    def _on_clock(self, msg: Clock) -> None:
        self.core.on_clock(stamp_to_ns(msg.clock), time.monotonic())

    def _tick(self) -> None:
        self._run(self.core.tick(time.monotonic()))


def main(args=None) -> int:
    return run_node(ReelDriverNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
