"""Controller node: the deployment phases, the hand-over and the swing law with its hold latch
(mission.phases.MissionSequencer over mission.swing.SwingController).

With deployment 'static' or 'dynamic' the controller first deploys (the static law in MODE_RATE;
dynamic: then MODE_BRAKE with brake_force_n from the brake law), hands over to the swing law
without a jump in the commanded rate, and then acts as below; phase changes go by the measured
reel length, so a restarted controller picks up the phase the tether is in. The phase is in the
diagnostics.

Subscribes tether/state, publishes reel/command (ReelCommand): reel_rate = -lambda_m * alpha_rate,
clamped to reel_rate_max_mps; MODE_HOLD from the first state whose amplitude estimate reaches
target_amplitude_deg on (the latch), while `enabled` is false, and once the capsule is released.
lambda_m, target_amplitude_deg, reel_rate_max_mps and enabled can be changed at run time; a bad
value is refused with its reason and the node goes on with the old one.

A lifecycle (managed) node: it commands only while active. With autostart (default true) it
configures and activates itself at start; with autostart false an operator brings it up
(configure, activate). Deactivating it publishes one MODE_HOLD (and the plant's watchdog holds
the reel anyway when the commands stop).

time_mode 'lockstep': every state is answered by one command with state_step = the state's step
(a repeated state is answered again, with a new sequence number). time_mode 'realtime': each
new valid state is answered on arrival (`answer_on_state`, default true: the lowest latency for
hardware in the loop), and a timer at control_rate_hz * speedup (wall clock) fills the periods
in which no state came (from the newest valid one) and holds the reel when the states go stale;
with answer_on_state false the timer alone commands, from the newest valid state.

Every state is checked (validation.state_evidence: finite, physically possible, in the plant's
frame, self-consistent) and passes the same evidence gate as the release logic's
(mission.evidence: it continues the last accepted state as the dynamics allow). Only accepted
states move the phases and the hold latch, so no single forged state can latch the hold. The
controller holds (MODE_HOLD), logs why and reports it in its diagnostics when: a state is
refused (lockstep: that state is answered with a hold, for its period only; realtime: it does
not refresh the data; hold until a valid one arrives if it was invalid); realtime: no valid
state for state_timeout_s (wall), or the newest is older than state_timeout_periods control
periods behind /clock (simulated time). In lockstep a resent state (same step) is answered
again, as the protocol asks. A restarted plant's stream is accepted from its second state
(the gate re-anchors on two consecutive states).

Optional ros2_control output: with ros2_control_controller_name set (e.g.
"reel_velocity_controller"), the same reel rate [m/s] (0 in hold) also goes out as
std_msgs/Float64MultiArray on /<name>/commands, the input of a forward_command_controller
(velocity interface of the reel joint).
"""

from __future__ import annotations

import json
import math
import os
import time

from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray

from tether_deployer_msgs.msg import ReelCommand, TetherState

from ..core.observer import evidence_tolerances
from ..core.reel import MODE_BRAKE, MODE_HOLD, MODE_RATE
from ..jsonable import to_json
from ..mission.evidence import EVIDENCE_KEYS, REFUSED, REPEATED, EvidenceGate, EvidenceLimits
from ..mission.outcome import PerigeeRule
from ..mission.phases import PHASE_BRAKE, PHASE_HANDOVER, Command, MissionSequencer
from ..mission.taut import TAUT_KEYS, swing_law_for
from .diagnostics import OK, WARN, Diagnostics, Throttle, diagnostic_status
from .lifecycle import GuardedLifecycleNode
from .params import (
    AUTOSTART_SPEC,
    DEPLOYMENT_KEYS,
    DIAGNOSTICS_PERIOD_SPEC,
    SPEEDUP_SPEC,
    STATE_TIMEOUT_PERIODS_SPEC,
    TIME_MODE_SPEC,
    ParameterSet,
    mission_specs,
)
from .runtime import autostart, run_node, stamp_to_ns
from .sensors import STATE_INPUT_KEYS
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
)
from .validation import state_evidence

CONTROLLER_KEYS = ("lambda_m", "target_amplitude_deg", "reel_rate_max_mps", "control_rate_hz",
                   # what the deployment phases need: the orbit (omega, n2), the capsule's mass
                   # (the brake's feed-forward), the final length
                   "model", "capsule_mass_kg", "orbit_radius_m", "eccentricity",
                   "initial_length_m", "tether_damping_n_s") + DEPLOYMENT_KEYS
# and what its evidence gate needs (mission.evidence)
CONTROLLER_KEYS += tuple(k for k in EVIDENCE_KEYS if k not in CONTROLLER_KEYS)
CONTROLLER_KEYS += tuple(k for k in STATE_INPUT_KEYS if k not in CONTROLLER_KEYS)
CONTROLLER_KEYS += tuple(k for k in TAUT_KEYS if k not in CONTROLLER_KEYS)  # mission.taut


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
        "state_timeout_s": (1.0, "realtime: command MODE_HOLD when no valid tether/state "
                                 "arrived for this long [s, wall clock]", (1.0e-3, 3600.0),
                            False),
        "state_timeout_periods": (3.0, *STATE_TIMEOUT_PERIODS_SPEC),
        "answer_on_state": (True, "realtime: answer each new valid state at once (lowest "
                                  "latency for hardware in the loop); false: command from the "
                                  "newest state on the timer only", None, True),
        "ros2_control_controller_name": ("", "also publish the reel rate [m/s] as "
                                             "std_msgs/Float64MultiArray on /<name>/commands "
                                             "(ros2_control forward_command_controller); "
                                             "empty = off", None, True),
        "accept_replayed_states": (False, "also take states marked as replayed (frame "
                                          "'orbital/replay', `tether-deployer replay`): to "
                                          "exercise a controller or a reel driver against a "
                                          "recorded mission, never in flight", None, True),
        "summary_file": ("", "write the deployment's phase records (stage1: into the brake "
                             "stage, deployed: into the hand-over) to this JSON file at each "
                             "phase change; empty = none", None, True),
        "autostart": (True, *AUTOSTART_SPEC),
        "diagnostics_period_s": (1.0, *DIAGNOSTICS_PERIOD_SPEC),
    })
    return specs


def phase_records(sequencer: MissionSequencer) -> dict:
    """The mission summary's stage1 and deployed, as the controller's sequencer recorded them."""
    return {"stage1": sequencer.record(PHASE_BRAKE), "deployed": sequencer.record(PHASE_HANDOVER)}


class ControllerNode(GuardedLifecycleNode):
    NODE_NAME = "controller"

    def __init__(self, *, node_name: str = NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = ParameterSet(self, controller_specs(), extra_check=_check_name)
        self.params.on_change(self._on_params)
        cfg = self.params.mission_config()
        self.law = swing_law_for(cfg)  # cfg.control_law: mission.swing or mission.taut
        self.law.enabled = self.params["enabled"]
        self.sequencer = MissionSequencer(cfg, swing=self.law)
        self.time_mode = self.params["time_mode"]
        self.lockstep = self.time_mode == LOCKSTEP
        self.published = {"command": 0, "ros2_control": 0}
        self.active = False
        self.rejected = {"invalid": 0, "out_of_order": 0, "repeated": 0}
        self.stale_holds = 0  # realtime: ticks answered with a hold for stale / invalid data
        self.hold_reason = ""  # why the controller holds for safety now ("" = it does not)
        self.last_reject_reason = ""
        self._sequence = 0
        self._latest: TetherState | None = None
        self._latest_wall = 0.0
        self._last_command_wall = 0.0
        self._latest_invalid = ""
        self.orbit = cfg.orbit
        # state_source: the plant's states or the estimator's (jitter allowed on those);
        # release_rule perigee: the hold's condition (mission.outcome)
        self.gate = EvidenceGate(EvidenceLimits.from_config(cfg, 3, *evidence_tolerances(cfg)))
        self.rule = PerigeeRule.from_config(cfg)
        self._frames = ((ORBITAL_FRAME, REPLAY_FRAME) if self.params["accept_replayed_states"]
                        else (ORBITAL_FRAME,))
        self._clock_ns: int | None = None
        self._announced_hold = False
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
        self.create_subscription(TetherState, input_topic(cfg.state_source), self._on_state,
                                 STATE_QOS[self.time_mode])
        self._timer = None
        if not self.lockstep:
            self.create_subscription(Clock, CLOCK_TOPIC, self._on_clock, CLOCK_QOS)
            self._timer = self.create_timer(self._period_wall(), self._tick)
        self.diagnostics_pub = Diagnostics(self, self.params["diagnostics_period_s"])
        autostart(self)

    # -- lifecycle -------------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._latest = None
        self._latest_invalid = ""
        self.gate.reset()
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
        # one hold; the plant's watchdog holds anyway
        self._publish(None if self._latest is None else self._latest.header.stamp, 0, True, 0.0)
        self.get_logger().info(f"controller {why}: reel held")
        self.diagnostics_pub.publish()

    # -- diagnostics -----------------------------------------------------------------------------
    def diagnostics(self) -> list:
        if not self.active:
            level, text = WARN, "inactive: not commanding"
        elif self.hold_reason:
            level, text = WARN, f"holding: {self.hold_reason}"
        elif self.law.holding:
            level, text = OK, "target amplitude reached: holding the reel"
        else:
            level, text = OK, "pumping" if self.law.enabled else "disabled: holding the reel"
        return [diagnostic_status(f"{self.get_name()}: control", level, text, {
            "active": self.active, "latched_hold": self.law.holding,
            "enabled": self.law.enabled, "commands": self.published["command"],
            "rejected_invalid": self.rejected["invalid"],
            "rejected_out_of_order": self.rejected["out_of_order"],
            "rejected_repeated": self.rejected["repeated"],
            "stale_holds": self.stale_holds, "last_reject_reason": self.last_reject_reason,
            "phase": self.sequencer.phase,
            "last_step": self.gate.last.step if self.gate.last is not None else ""})]

    # -- parameters ------------------------------------------------------------------------------
    def _period_wall(self) -> float:
        return 1.0 / (self.params["control_rate_hz"] * self.params["speedup"])

    def _on_params(self, changed: set[str]) -> None:
        cfg = self.params.mission_config()
        self.sequencer.cfg = cfg  # the deployment laws' rate limit (the rest is read-only)
        self.law.lambda_m = cfg.lambda_m
        self.law.target_amplitude_rad = cfg.target_amplitude_rad
        self.law.rate_limit_mps = cfg.reel_rate_max_mps
        self.law.enabled = self.params["enabled"]
        if "speedup" in changed and self._timer is not None:
            self._timer.cancel()
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(self._period_wall(), self._tick)
        if "diagnostics_period_s" in changed:
            self.diagnostics_pub.set_period(self.params["diagnostics_period_s"])

    # -- input ---------------------------------------------------------------------------------
    def _reject(self, kind: str, msg: TetherState, reason: str) -> None:
        self.rejected[kind] += 1
        self.last_reject_reason = f"step {msg.step}: {reason}"
        self._throttle.warning(kind, f"tether/state refused, {self.last_reject_reason}")

    def _on_clock(self, msg: Clock) -> None:
        self._clock_ns = stamp_to_ns(msg.clock)

    def _on_state(self, msg: TetherState) -> None:
        """A state takes effect (the phases, the hold latch) only as evidence the gate accepts
        (mission.evidence: in sequence, possible for the dynamics, self-consistent); anything
        else is refused and, in lockstep, answered with a hold for its period only."""
        if not self.active:
            return
        sample, reason = state_evidence(msg, self.orbit, self._frames)
        kind = "invalid"
        if reason is None:
            verdict = self.gate.offer(sample)
            if verdict.kind == REFUSED:
                kind, reason = "out_of_order", verdict.reason
            elif verdict.kind == REPEATED and not self.lockstep:
                self._reject("repeated", msg, "not newer than the last state")
                return
        if self.lockstep:
            if reason is not None:
                self._reject(kind, msg, reason)
                self._hold(msg, sample.step, f"{kind.replace('_', ' ')} state: {reason}")
            else:
                self.hold_reason = ""
                self._answer(msg, sample.step)
            return
        if reason is not None:
            self._reject(kind, msg, reason)
            if kind == "invalid":
                self._latest_invalid = reason
            return
        self._latest = msg
        self._latest_wall = time.monotonic()
        self._latest_invalid = ""
        if self.params["answer_on_state"]:
            self._command_from(msg)

    def _stale_reason(self, state: TetherState) -> str:
        age_wall = time.monotonic() - self._latest_wall
        if age_wall > self.params["state_timeout_s"]:
            return f"no valid state for {age_wall:.2f} s (wall)"
        if self._clock_ns is not None:
            periods = (self._clock_ns - stamp_to_ns(state.header.stamp)) * 1e-9 * self.params[
                "control_rate_hz"]
            if periods > self.params["state_timeout_periods"]:
                return f"state {periods:.1f} control periods old (simulated time)"
        return ""

    def _tick(self) -> None:
        if not self.active:
            return
        state = self._latest
        if state is None:
            return  # nothing measured yet: the reel driver holds on its own timeout
        if self._latest_invalid:
            self._hold(state, 0, f"invalid state: {self._latest_invalid}")
            return
        if (self.params["answer_on_state"] and not self._stale_reason(state)
                and time.monotonic() - self._last_command_wall < 0.9 * self._period_wall()):
            return  # answered on arrival within this period: the timer only fills the gaps
        self._command_from(state)

    def _command_from(self, state: TetherState) -> None:
        """Realtime: the command for the newest valid state, or a hold if it is stale."""
        stale = self._stale_reason(state)
        if stale:
            self._hold(state, 0, f"stale state: {stale}")
            return
        if self.hold_reason:
            self.get_logger().info(f"valid states again at step {state.step}: commanding")
            self.hold_reason = ""
        self._answer(state, 0)

    # -- output --------------------------------------------------------------------------------
    def _hold(self, state: TetherState, state_step: int, reason: str) -> None:
        if reason.split(":")[0] != self.hold_reason.split(":")[0]:
            self.get_logger().warning(f"holding the reel: {reason}")
        self.hold_reason = reason
        self.stale_holds += 1
        self._publish(state.header.stamp, state_step, True, 0.0)

    def _write_summary(self) -> None:
        """summary_file: the phase records so far (written whole, then renamed: a reader
        never sees half a file, a killed controller leaves the last one)."""
        path = self.params["summary_file"]
        if not path:
            return
        try:
            tmp = f"{path}.tmp"
            with open(tmp, "w") as f:
                json.dump(to_json(phase_records(self.sequencer)), f, indent=1)
            os.replace(tmp, path)
        except OSError as exc:
            self._throttle.warning("summary", f"summary_file {path}: {exc}")

    def _answer(self, state: TetherState, state_step: int) -> None:
        stamp = state.header.stamp
        if state.capsule_attached:
            phase = self.sequencer.phase
            hold = None
            if self.rule is not None:
                self.rule.update(stamp_to_ns(stamp) * 1e-9, state.true_anomaly_rad,
                                 state.alpha_rad, state.alpha_rate_rad_s, state.reel_length_m)
                hold = self.rule.hold(state.amplitude_estimate_rad)
            command = self.sequencer.command(
                stamp_to_ns(stamp) * 1e-9, state.reel_length_m, state.reel_rate_mps,
                state.alpha_rad, state.alpha_rate_rad_s, state.length_m, state.length_rate_mps,
                state.true_anomaly_rate_rad_s, state.orbit_radius_m,
                state.amplitude_estimate_rad, hold, state.tension_n)
            if self.sequencer.phase != phase:
                self.get_logger().info(f"step {state.step}: {phase} -> {self.sequencer.phase} "
                                       f"at reel length {state.reel_length_m:.1f} m")
                self._write_summary()
        else:
            command = Command(MODE_HOLD)
        if self.law.holding and not self._announced_hold:
            self._announced_hold = True
            self.get_logger().info(
                f"amplitude {math.degrees(state.amplitude_estimate_rad):.2f} deg reached the "
                "target: holding the reel")
        self._publish(stamp, state_step, command.mode == MODE_HOLD, command.reel_rate_mps,
                      command.brake_force_n if command.mode == MODE_BRAKE else None)

    def _publish(self, stamp, state_step: int, hold: bool, rate: float,
                 brake_force_n: float | None = None) -> None:
        """One ReelCommand stamped with the answered state's stamp (None: keep the last): hold,
        or the rate (MODE_RATE), or with brake_force_n MODE_BRAKE."""
        c = self._command
        if stamp is not None:
            c.header.stamp = stamp
        self._sequence += 1
        c.sequence = self._sequence
        c.state_step = state_step
        if hold:
            c.mode, c.reel_rate_mps, c.brake_force_n = MODE_HOLD, 0.0, 0.0
        elif brake_force_n is not None:
            c.mode, c.reel_rate_mps, c.brake_force_n = MODE_BRAKE, 0.0, brake_force_n
        else:
            c.mode, c.reel_rate_mps, c.brake_force_n = MODE_RATE, rate, 0.0
        self._command_pub.publish(c)
        self._last_command_wall = time.monotonic()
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
