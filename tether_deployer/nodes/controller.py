"""Controller node: the swing law with its hold latch (core.control.SwingController).

Subscribes tether/state, publishes reel/command (ReelCommand): reel_rate = -lambda_m * alpha_rate,
clamped to reel_rate_max_mps; MODE_HOLD from the first state whose amplitude estimate reaches
target_amplitude_deg on (the latch), while `enabled` is false, and once the capsule is released.
lambda_m, target_amplitude_deg, reel_rate_max_mps and enabled can be changed at run time; a bad
value is refused with its reason and the node goes on with the old one.

time_mode 'lockstep': every state is answered by one command with state_step = the state's step
(a repeated state is answered again, with a new sequence number). time_mode 'realtime': a timer
at control_rate_hz * speedup (wall clock) commands from the newest state; a state older than
state_timeout_s (wall clock) gives MODE_HOLD.

Optional ros2_control output: with ros2_control_controller_name set (e.g.
"reel_velocity_controller"), the same reel rate [m/s] (0 in hold) also goes out as
std_msgs/Float64MultiArray on /<name>/commands, the input of a forward_command_controller
(velocity interface of the reel joint).
"""

from __future__ import annotations

import math
import time

from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from tether_deployer_msgs.msg import ReelCommand, TetherState

from ..core.control import SwingController
from .common import (
    COMMAND_QOS,
    COMMAND_TOPIC,
    LOCKSTEP,
    SPEEDUP_SPEC,
    STATE_QOS,
    STATE_TOPIC,
    TIME_MODE_SPEC,
    ParameterSet,
    mission_specs,
    run_node,
)

CONTROLLER_KEYS = ("lambda_m", "target_amplitude_deg", "reel_rate_max_mps", "control_rate_hz")


def _check_name(values: dict) -> None:
    name = values.get("ros2_control_controller_name", "")
    if name and not all(c.isalnum() or c in "_/" for c in name):
        raise ValueError("ros2_control_controller_name: letters, digits, '_' and '/' only, "
                         f"got {name!r}")


def controller_specs() -> dict:
    specs = mission_specs(CONTROLLER_KEYS)
    specs.update({
        "time_mode": (LOCKSTEP, *TIME_MODE_SPEC),
        "speedup": (1.0, *SPEEDUP_SPEC),
        "enabled": (True, "pump with the swing law; false holds the reel", None, False),
        "state_timeout_s": (1.0, "realtime: command MODE_HOLD when the newest tether/state is "
                                 "older than this [s, wall clock]", (1.0e-3, 3600.0), False),
        "ros2_control_controller_name": ("", "also publish the reel rate [m/s] as "
                                             "std_msgs/Float64MultiArray on /<name>/commands "
                                             "(ros2_control forward_command_controller); "
                                             "empty = off", None, True),
    })
    return specs


class ControllerNode(Node):
    NODE_NAME = "controller"

    def __init__(self, *, node_name: str = NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = ParameterSet(self, controller_specs(), extra_check=_check_name)
        self.params.on_change(self._on_params)
        cfg = self.params.mission_config()
        self.law = SwingController(cfg.lambda_m, cfg.target_amplitude_rad, cfg.reel_rate_max_mps,
                                   enabled=self.params["enabled"])
        self.time_mode = self.params["time_mode"]
        self.lockstep = self.time_mode == LOCKSTEP
        self.published = {"command": 0, "ros2_control": 0}
        self._sequence = 0
        self._latest: TetherState | None = None
        self._latest_wall = 0.0
        self._announced_hold = False
        self._command = ReelCommand()
        self._command_pub = self.create_publisher(ReelCommand, COMMAND_TOPIC, COMMAND_QOS)
        name = self.params["ros2_control_controller_name"].strip("/")
        self._array_pub = None
        if name:
            self._array = Float64MultiArray()
            self._array.data = [0.0]
            self._array_pub = self.create_publisher(Float64MultiArray, f"/{name}/commands",
                                                    COMMAND_QOS)
        self.create_subscription(TetherState, STATE_TOPIC, self._on_state,
                                 STATE_QOS[self.time_mode])
        self._timer = None
        if not self.lockstep:
            self._timer = self.create_timer(self._period_wall(), self._tick)

    def _period_wall(self) -> float:
        return 1.0 / (self.params["control_rate_hz"] * self.params["speedup"])

    def _on_params(self, changed: set[str]) -> None:
        cfg = self.params.mission_config()
        self.law.lambda_m = cfg.lambda_m
        self.law.target_amplitude_rad = cfg.target_amplitude_rad
        self.law.rate_limit_mps = cfg.reel_rate_max_mps
        self.law.enabled = self.params["enabled"]
        if "speedup" in changed and self._timer is not None:
            self._timer.cancel()
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(self._period_wall(), self._tick)

    def _on_state(self, msg: TetherState) -> None:
        if self.lockstep:
            self._answer(msg, msg.step)
        else:
            self._latest = msg
            self._latest_wall = time.monotonic()

    def _tick(self) -> None:
        state = self._latest
        if state is None:
            return  # nothing measured yet: the reel driver holds on its own timeout
        if time.monotonic() - self._latest_wall > self.params["state_timeout_s"]:
            self._publish(state, 0, True, 0.0)
            return
        self._answer(state, 0)

    def _answer(self, state: TetherState, state_step: int) -> None:
        if state.capsule_attached:
            hold, rate = self.law.command(state.alpha_rate_rad_s, state.amplitude_estimate_rad)
        else:
            hold, rate = True, 0.0
        if self.law.holding and not self._announced_hold:
            self._announced_hold = True
            self.get_logger().info(
                f"amplitude {math.degrees(state.amplitude_estimate_rad):.2f} deg reached the "
                "target: holding the reel")
        self._publish(state, state_step, hold, rate)

    def _publish(self, state: TetherState, state_step: int, hold: bool, rate: float) -> None:
        c = self._command
        c.header.stamp = state.header.stamp
        self._sequence += 1
        c.sequence = self._sequence
        c.state_step = state_step
        c.mode = ReelCommand.MODE_HOLD if hold else ReelCommand.MODE_RATE
        c.reel_rate_mps = 0.0 if hold else rate
        self._command_pub.publish(c)
        self.published["command"] += 1
        if self._array_pub is not None:
            self._array.data[0] = c.reel_rate_mps
            self._array_pub.publish(self._array)
            self.published["ros2_control"] += 1


def main(args=None) -> int:
    return run_node(ControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
