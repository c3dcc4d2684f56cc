"""Release-logic node: requests the capsule separation once, at the vertical.

Subscribes tether/state and runs mission.release.ReleaseLogic on it: the evidence gate (a state
counts only if valid, in the plant's frame, self-consistent, and a continuation of the last one
that the dynamics allow), the trigger (armed at target_amplitude_deg on arm_confirm_samples
consecutive states, or after release_after_librations librations; fires at the next crossing of
the local vertical with alpha_rate > 0 between two consecutive accepted states), the operator's
permission and the plant's confirmation. On firing it publishes one Separation on `separation`
(RELIABLE, TRANSIENT_LOCAL), stamped with the stamp of the state it was decided on, its fields
computed from that state with core.perigee.release_outcome (R, dR/dt from the mother's orbit).

The release is done only when the plant's own states say so (capsule_attached false on two
consecutive accepted states); a request the plant does not carry out within
release_confirm_steps is counted and the release fires again at the next crossing. Interlocks
(each keeps a crossing from firing; the state still counts for arming): `auto_arm` (default
true) permits from the start, `~/arm` / `~/disarm` (std_srvs/Trigger) give and withdraw the
permission, `~/abort` latches no-release for the rest of the node's life; realtime: a state more
than state_timeout_periods control periods behind /clock. docs/interfaces.md has the whole list.

A lifecycle node (nodes.lifecycle): it decides only while active (autostart, default true,
activates it at start); every transition request is answered.
"""

from __future__ import annotations

import math

from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from tether_deployer_msgs.msg import Separation, TetherState

from ..core.observer import evidence_tolerances
from ..core.perigee import release_outcome
from ..mission.outcome import PerigeeRule
from ..mission.release import FIRE, RELEASED, ReleaseLogic
from .diagnostics import ERROR, OK, WARN, Diagnostics, Throttle, diagnostic_status
from .lifecycle import GuardedLifecycleNode
from .params import declare_parameters, mission_keys
from .runtime import autostart, run_node, stamp_to_ns
from .topics import (
    CLOCK_QOS,
    CLOCK_TOPIC,
    LOCKSTEP,
    LOCKSTEP_REACH_STEPS,
    ORBITAL_FRAME,
    SEPARATION_QOS,
    SEPARATION_TOPIC,
    STATE_QOS,
    STATE_TOPIC,
    input_topic,
)
from .validation import state_evidence

# what the release logic takes of a MissionConfig (parameters.yaml): the arming, its evidence
# gate (mission.evidence) and its input (nodes.sensors.STATE_INPUT_KEYS)
RELEASE_KEYS = mission_keys("release_logic")

PLANT_STATES_KEPT = 50  # steps of the plant's states kept for the Separation

def separation_from_state(state: TetherState, orbit) -> Separation:
    """The Separation for a release from this state (orbit: core KeplerOrbit of the mother)."""
    _r, r_dot, _theta_dot, _ = orbit.kinematics(state.true_anomaly_rad)
    out = release_outcome(state.orbit_radius_m, r_dot, state.true_anomaly_rate_rad_s,
                          state.alpha_rad, state.alpha_rate_rad_s, state.length_m,
                          state.length_rate_mps, orbit.mu_m3_s2)
    msg = Separation()
    msg.header.stamp = state.header.stamp
    msg.header.frame_id = ORBITAL_FRAME
    msg.true_anomaly_rad = state.true_anomaly_rad
    msg.alpha_rad = state.alpha_rad
    msg.alpha_rate_rad_s = state.alpha_rate_rad_s
    msg.length_m = state.length_m
    msg.amplitude_rad = state.amplitude_estimate_rad
    msg.delta_h_m = out.delta_h_m
    msg.perigee_radius_m = out.perigee_radius_m
    msg.perigee_altitude_m = out.perigee_altitude_m
    p, v = out.position_m, out.velocity_mps
    msg.capsule_position_m.x, msg.capsule_position_m.y, msg.capsule_position_m.z = map(float, p)
    msg.capsule_velocity_mps.x, msg.capsule_velocity_mps.y, msg.capsule_velocity_mps.z = map(
        float, v)
    return msg


class ReleaseLogicNode(GuardedLifecycleNode):
    NODE_NAME = "release_logic"

    def __init__(self, *, node_name: str = NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = declare_parameters(self, self.NODE_NAME)  # parameters.yaml
        self.params.on_change(self._on_params)
        cfg = self.params.mission_config()
        self.orbit = cfg.orbit
        p = self.params
        jitter = evidence_tolerances(cfg)  # none on the plant's own states
        # Lockstep: the plant may act on the request as long as it keeps the named state.
        confirm_window = p["release_confirm_steps"]
        if p["time_mode"] == LOCKSTEP:
            confirm_window = max(confirm_window, LOCKSTEP_REACH_STEPS)
        self.rule = PerigeeRule.from_config(cfg)
        self.estimated = cfg.state_source != "truth"
        # With the estimate as input the Separation still names a state the plant published
        # (its interlock compares the fields): the plant's states of the last steps, by step.
        self._plant_states: dict[int, TetherState] = {}
        self.logic = ReleaseLogic.from_config(
            cfg, arm_confirm_samples=p["arm_confirm_samples"],
            max_gap_steps=p["release_max_gap_steps"],
            alpha_tolerance_rad=max(p["evidence_alpha_tolerance_rad"], jitter[0]),
            rate_tolerance_rad_s=max(p["evidence_rate_tolerance_rad_s"], jitter[1]),
            permitted=p["auto_arm"], confirm_window_steps=confirm_window)
        self.trigger = self.logic.trigger
        self.time_mode = self.params["time_mode"]
        self.lockstep = self.time_mode == LOCKSTEP
        self.published = {"separation": 0}
        self.separation: Separation | None = None
        self.foreign_separations = 0  # separations on the topic this node did not send
        self.active = False
        self._clock_ns: int | None = None
        self._throttle = Throttle(self.get_logger())
        self._pub = self.create_publisher(Separation, SEPARATION_TOPIC, SEPARATION_QOS)
        self.create_subscription(TetherState, input_topic(cfg.state_source), self._on_state,
                                 STATE_QOS[self.time_mode])
        if self.estimated:
            self.create_subscription(TetherState, STATE_TOPIC, self._on_plant_state,
                                     STATE_QOS[self.time_mode])
        self.create_subscription(Separation, SEPARATION_TOPIC, self._on_separation,
                                 SEPARATION_QOS)
        if not self.lockstep:
            self.create_subscription(Clock, CLOCK_TOPIC, self._on_clock, CLOCK_QOS)
        self.create_service(Trigger, "~/arm", self._srv_arm)
        self.create_service(Trigger, "~/disarm", self._srv_disarm)
        self.create_service(Trigger, "~/abort", self._srv_abort)
        self.diagnostics_pub = Diagnostics(self, self.params["diagnostics_period_s"])
        autostart(self)

    @property
    def fired(self) -> bool:
        """A separation is requested or the plant confirmed the release."""
        return self.logic.fired

    @property
    def last_step(self) -> int | None:
        """The step of the last accepted state."""
        last = self.logic.gate.last
        return None if last is None else last.step

    # -- lifecycle -------------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.logic.gate.reset()
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = True
        self.get_logger().info("release logic active"
                               + ("" if self.logic.permitted else " (not permitted: call ~/arm)"))
        self.diagnostics_pub.publish()
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self.logic.gate.reset()  # no crossing across the inactive time
        self.get_logger().info("release logic inactive: no release")
        self.diagnostics_pub.publish()
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self.on_configure(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        # shut down while active: stop deciding (a finalized node must not release)
        return self.on_deactivate(state) if self.active else TransitionCallbackReturn.SUCCESS

    # -- operator services ---------------------------------------------------------------------
    def _srv_arm(self, _request, response):
        aborted = self.logic.aborted
        if aborted or self.fired:
            response.success = False
            response.message = "aborted: release latched off" if aborted else "already fired"
        else:
            self.logic.permitted = True
            response.success = True
            response.message = ("release permitted (fires at the vertical once the amplitude "
                                "target is reached)")
        self._service_log("arm", response)
        return response

    def _srv_disarm(self, _request, response):
        self.logic.permitted = False
        response.success = not self.fired
        response.message = "already fired" if self.fired else "release not permitted"
        self._service_log("disarm", response)
        return response

    def _srv_abort(self, _request, response):
        self.logic.aborted = True
        self.logic.permitted = False
        response.success = not self.fired
        response.message = ("already fired" if self.fired
                            else "aborted: no release for the rest of the mission")
        self._service_log("abort", response)
        return response

    def _service_log(self, name: str, response) -> None:
        self.get_logger().warning(f"operator {name}: {response.message}")
        self.diagnostics_pub.publish()

    # -- diagnostics -----------------------------------------------------------------------------
    def diagnostics(self) -> list:
        logic = self.logic
        if logic.released:
            level, text = OK, "released (confirmed by the plant)"
        elif logic.request_step is not None:
            level, text = OK, "fired: waiting for the plant"
        elif logic.aborted:
            level, text = ERROR, "aborted: no release"
        elif not self.active:
            level, text = WARN, "inactive: no release"
        elif not logic.permitted:
            level, text = WARN, "disarmed by the operator"
        else:
            level, text = OK, "armed" if self.trigger.armed else "waiting for the target"
        return [diagnostic_status(f"{self.get_name()}: release", level, text, {
            "active": self.active, "armed": self.trigger.armed, "permitted": logic.permitted,
            "aborted": logic.aborted, "fired": self.fired, "released": logic.released,
            "turning_points": self.trigger.turning_points,
            "interlocked_crossings": logic.interlocked_crossings,
            "refused_requests": logic.refused_requests,
            "rejected_invalid": logic.rejected["invalid"],
            "rejected_sequence": logic.rejected["sequence"],
            "rejected_stale": logic.rejected["stale"], "reanchors": logic.gate.reanchors,
            "foreign_separations": self.foreign_separations,
            "last_reject_reason": logic.last_reason,
            "separation_step_stamp_s": (stamp_to_ns(self.separation.header.stamp) * 1e-9
                                        if self.separation is not None else "")})]

    # -- input ---------------------------------------------------------------------------------
    def _on_params(self, changed: set[str]) -> None:
        cfg = self.params.mission_config()
        self.trigger.target_amplitude_rad = cfg.target_amplitude_rad
        self.trigger.arm_after_librations = cfg.release_after_librations
        if "diagnostics_period_s" in changed:
            self.diagnostics_pub.set_period(self.params["diagnostics_period_s"])

    def _on_clock(self, msg: Clock) -> None:
        self._clock_ns = stamp_to_ns(msg.clock)

    def _on_separation(self, msg: Separation) -> None:
        # Not evidence of a release (the plant's states are): counted and reported only.
        if self.separation is None or msg.header.stamp != self.separation.header.stamp:
            self.foreign_separations += 1
            self._throttle.warning("foreign", "a separation this node did not send is on the "
                                              "topic: ignored (the plant's states decide)")

    def _on_plant_state(self, msg: TetherState) -> None:
        states = self._plant_states
        states[msg.step] = msg
        for step in [k for k in states if k < msg.step - PLANT_STATES_KEPT]:
            del states[step]

    def _on_state(self, msg: TetherState) -> None:
        logic = self.logic
        if not self.active or logic.released:
            return
        sample, invalid = state_evidence(msg, self.orbit)
        if invalid is not None and self.estimated and self.trigger.armed:
            self.trigger.armed = False  # no estimate (diverged): disarm until it rearms
            self.trigger.above_target = 0
            self._throttle.warning("disarmed", f"step {msg.step}: no estimate: disarmed")
        reached = None
        if self.rule is not None and invalid is None:
            reached = self.rule.update(sample.time_s, msg.true_anomaly_rad, msg.alpha_rad,
                                       msg.alpha_rate_rad_s, msg.reel_length_m)
        stale = ""
        if self._clock_ns is not None:
            periods = (self._clock_ns * 1e-9 - sample.time_s) * self.params["control_rate_hz"]
            if periods > self.params["state_timeout_periods"]:
                stale = f"stale state, {periods:.1f} control periods old"
        step, amplitude = sample.step, sample.amplitude_rad
        was_armed, reason = self.trigger.armed, logic.last_reason
        event = logic.on_sample(sample, invalid, stale, reached)
        if logic.last_reason != reason:
            self._throttle.warning("refused", f"tether/state: {logic.last_reason}")
        if self.trigger.armed and not was_armed:
            self.get_logger().info(
                f"release armed at step {step} (amplitude {math.degrees(amplitude):.2f} deg, "
                f"{self.trigger.turning_points} turning points)")
        if event == FIRE:
            source = self._plant_states.get(msg.step, msg) if self.estimated else msg
            self.separation = separation_from_state(source, self.orbit)
            self._pub.publish(self.separation)
            self.published["separation"] += 1
            self.get_logger().info(
                f"separation at step {step}: alpha {msg.alpha_rad:.2e} rad, alpha_rate "
                f"{msg.alpha_rate_rad_s:.3e} rad/s, perigee altitude "
                f"{self.separation.perigee_altitude_m / 1e3:.1f} km")
            self.diagnostics_pub.publish()
        elif event == RELEASED:
            self.get_logger().info(f"the plant's states confirm the capsule is released (step "
                                   f"{step}): this node will not fire")
            self.diagnostics_pub.publish()


def main(args=None) -> int:
    return run_node(ReleaseLogicNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
