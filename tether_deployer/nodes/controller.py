"""Controller node: the deployment phases, the hand-over and the swing law with its hold latch
on ROS 2 topics (onboard.controller.ControllerCore, whose docstring says what it decides: the
evidence it takes, the stale-state hold, the command for a state).

Subscribes tether/state (or the estimate, state_source), publishes reel/command (ReelCommand):
with deployment 'static' or 'dynamic' first the deployment (MODE_RATE; dynamic: then MODE_BRAKE
with brake_force_n), a hand-over without a jump in the rate, then reel_rate = -lambda_m *
alpha_rate clamped to reel_rate_max_mps; MODE_HOLD from the first state whose amplitude
estimate reaches target_amplitude_deg on (the latch), while `enabled` is false, and once the
capsule is released. Phase changes go by the measured reel length, so a restarted controller
picks up the phase the tether is in. lambda_m, target_amplitude_deg, reel_rate_max_mps and
enabled can be changed at run time; a bad value is refused with its reason.

A lifecycle (managed) node: it commands only while active (autostart, default true, activates
it at start). Deactivating it publishes one MODE_HOLD (the plant's watchdog holds anyway).
time_mode 'lockstep': every state is answered by one command with state_step = the state's step
(a repeated state again, with a new sequence number). 'realtime': each new valid state is
answered on arrival (`answer_on_state`), and a timer at control_rate_hz * speedup (wall clock)
fills the periods in which none came and holds the reel when the states go stale.

Optional ros2_control output: with ros2_control_controller_name set (e.g.
"reel_velocity_controller"), the same reel rate [m/s] (0 in hold) also goes out as
std_msgs/Float64MultiArray on /<name>/commands, the input of a forward_command_controller
(velocity interface of the reel joint).
"""

from __future__ import annotations

import time

from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray

from tether_deployer_msgs.msg import ReelCommand, TetherState

from ..core.reel import MODE_BRAKE
from ..mission.phases import PHASE_BRAKE, PHASE_HANDOVER, MissionSequencer
from ..onboard.controller import PHASE_CHANGED, CommandOut, ControllerCore
from .diagnostics import Diagnostics, Throttle
from .lifecycle import GuardedLifecycleNode
from .onboard_io import log, state_in, statuses, write_summary_file
from .params import declare_parameters, mission_keys
from .runtime import autostart, run_node, stamp_to_ns
from .topics import (
    CLOCK_QOS,
    CLOCK_TOPIC,
    COMMAND_QOS,
    COMMAND_TOPIC,
    LOCKSTEP,
    ORBITAL_FRAME,
    REPLAY_FRAME,
    STATE_QOS,
    input_topic,
    subscribe_state,
)
from .validation import state_evidence

# what the controller takes of a MissionConfig (parameters.yaml): the swing law, the deployment
# phases, its evidence gate (mission.evidence) and its input (nodes.sensors.STATE_INPUT_KEYS)
CONTROLLER_KEYS = mission_keys("controller")


def _check_name(values: dict) -> None:
    name = values["ros2_control_controller_name"]
    if name and not all(c.isalnum() or c in "_/" for c in name):
        raise ValueError("ros2_control_controller_name: letters, digits, '_' and '/' only, "
                         f"got {name!r}")


def phase_records(sequencer: MissionSequencer) -> dict:
    """The mission summary's stage1 and deployed, as the controller's sequencer recorded them."""
    return {"stage1": sequencer.record(PHASE_BRAKE), "deployed": sequencer.record(PHASE_HANDOVER)}


class ControllerNode(GuardedLifecycleNode):
    NODE_NAME = "controller"
    # the behaviour's state, read as the node's (controller.law, controller.hold_reason, ...)
    CORE_ATTRIBUTES = frozenset(("law", "sequencer", "gate", "rule", "rejected", "stale_holds",
                                 "hold_reason", "last_reject_reason"))

    def __init__(self, *, node_name: str = NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = declare_parameters(self, self.NODE_NAME, extra_check=_check_name)
        self.params.on_change(self._on_params)
        cfg = self.params.mission_config()
        self.time_mode = self.params["time_mode"]
        self.lockstep = self.time_mode == LOCKSTEP
        self.core = ControllerCore(cfg, self.params, lockstep=self.lockstep)
        self.published = {"command": 0, "ros2_control": 0}
        self.active = False
        self._sequence = 0
        self.orbit = cfg.orbit
        self.j2 = cfg.gravity == "exact_j2"  # validation.state_evidence: the radius off the conic
        self._frames = ((ORBITAL_FRAME, REPLAY_FRAME) if self.params["accept_replayed_states"]
                        else (ORBITAL_FRAME,))
        self._throttle = Throttle(self.get_logger())
        self._command = ReelCommand()
        self._command_pub = self.create_publisher(ReelCommand, COMMAND_TOPIC, COMMAND_QOS)
        name = self.params["ros2_control_controller_name"].strip("/")
        self._array_pub = None
        if name:
            self._array = Float64MultiArray()
            self._array.data = [0.0]
            self._array_pub = self.create_publisher(Float64MultiArray, f"/{name}/commands",
                                                    COMMAND_QOS)
        subscribe_state(self, input_topic(cfg.state_source), self._on_state,
                        STATE_QOS[self.time_mode])
        self._timer = None
        if not self.lockstep:
            self.create_subscription(Clock, CLOCK_TOPIC, self._on_clock, CLOCK_QOS)
            self._timer = self.create_timer(self._period_wall(), self._tick)
        self.diagnostics_pub = Diagnostics(self, self.params["diagnostics_period_s"])
        autostart(self)

    def __getattr__(self, name: str):
        if name in ControllerNode.CORE_ATTRIBUTES and "core" in self.__dict__:
            return getattr(self.__dict__["core"], name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    # -- lifecycle -------------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.core.reset()
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = True
        self.get_logger().info("controller active")
        self.diagnostics_pub.publish()
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._deactivate("deactivated")
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.active:
            self._deactivate("shut down")
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self.on_configure(state)

    def _deactivate(self, why: str) -> None:
        self.active = False
        self._publish(self.core.hold_now(time.monotonic()))  # the plant's watchdog holds anyway
        self.get_logger().info(f"controller {why}: reel held")
        self.diagnostics_pub.publish()

    def diagnostics(self) -> list:
        return statuses(self.core.diagnostics(self.get_name(), self.active,
                                              self.published["command"]))

    # -- parameters ------------------------------------------------------------------------------
    def _period_wall(self) -> float:
        return 1.0 / (self.params["control_rate_hz"] * self.params["speedup"])

    def _on_params(self, changed: set[str]) -> None:
        self.core.set_config(self.params.mission_config(), self.params["enabled"])
        if "speedup" in changed and self._timer is not None:
            self._timer.cancel()
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(self._period_wall(), self._tick)
        if "diagnostics_period_s" in changed:
            self.diagnostics_pub.set_period(self.params["diagnostics_period_s"])

    # -- input and output ------------------------------------------------------------------------
    def _on_clock(self, msg: Clock) -> None:
        self.core.on_clock(stamp_to_ns(msg.clock))

    def _on_state(self, msg: TetherState) -> None:
        if self.active:
            sample, reason = state_evidence(msg, self.orbit, self._frames, self.j2)
            self._run(self.core.on_state(state_in(msg), sample, reason, time.monotonic()))

    def _tick(self) -> None:
        if self.active:
            self._run(self.core.tick(time.monotonic(), self._period_wall()))

    def _run(self, actions: list) -> None:
        for a in actions:
            if type(a) is CommandOut:
                self._publish(a)
            elif a == PHASE_CHANGED:
                self._write_summary()
            else:
                log(self, self._throttle, a)

    def _write_summary(self) -> None:
        """summary_file: the phase records so far (written whole, then renamed: a reader
        never sees half a file, a killed controller leaves the last one)."""
        path = self.params["summary_file"]
        if path:
            write_summary_file(self._throttle, path, phase_records(self.core.sequencer))

    def _publish(self, out: CommandOut) -> None:
        """One ReelCommand: stamped with the answered state's stamp (None: keep the last)."""
        c = self._command
        if out.stamp_ns is not None:
            c.header.stamp.sec, c.header.stamp.nanosec = divmod(out.stamp_ns, 1_000_000_000)
        self._sequence += 1
        c.sequence = self._sequence
        c.state_step = out.state_step
        c.mode, c.reel_rate_mps, c.brake_force_n = out.mode, out.reel_rate_mps, out.brake_force_n
        self._command_pub.publish(c)
        self.published["command"] += 1
        # A velocity command cannot be a friction brake, and 0 would stop the joint mid-payout:
        # nodes.params.check_ros2_control refuses the ros2_control output with deployment
        # 'dynamic' (the only source of MODE_BRAKE) at start, so MODE_BRAKE never goes out here.
        if self._array_pub is not None and c.mode != MODE_BRAKE:
            self._array.data[0] = c.reel_rate_mps
            self._array_pub.publish(self._array)
            self.published["ros2_control"] += 1


def main(args=None) -> int:
    return run_node(ControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
