"""Release-logic node: fires the capsule separation once, at the vertical (core ReleaseTrigger).

Subscribes tether/state. The trigger arms when the amplitude estimate reaches
target_amplitude_deg (or after release_after_librations complete librations, if > 0) and fires at
the next crossing of the local vertical with alpha_rate > 0 (alpha goes from < 0 to >= 0 between
two states). It then publishes one Separation on `separation` (RELIABLE, TRANSIENT_LOCAL), stamped
with the stamp of the state it was decided on, its fields computed from that state with
core.perigee.release_outcome (R, dR/dt from the mother's Keplerian orbit).

Interlocks (each one keeps the release from firing; the sample still counts for arming):
- never before the trigger is armed, and only while the operator permits it: `auto_arm` (default
  true) permits it from the start; the services `~/arm`, `~/disarm` (std_srvs/Trigger) give and
  withdraw the permission, `~/abort` latches no-release for the rest of the node's life;
- never twice: once fired, and also when the capsule is already gone at start (a restarted node
  learns it from the transient-local `separation` or from a state with capsule_attached false);
- never on invalid data (common.check_state), on a repeated or older step, across a gap of more
  than release_max_gap_steps steps since the previous valid state, or (realtime) on a state
  older than state_timeout_periods control periods behind /clock;
- never with alpha_rate <= 0 (the crossing that raises the capsule's speed).

A lifecycle node: it decides only while active (autostart, default true, activates it at start).
"""

from __future__ import annotations

import math

from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from tether_deployer_msgs.msg import Separation, TetherState

from ..core.control import ReleaseTrigger
from ..core.perigee import release_outcome
from .common import (
    AUTOSTART_SPEC,
    CLOCK_QOS,
    CLOCK_TOPIC,
    DIAGNOSTICS_PERIOD_SPEC,
    ERROR,
    LOCKSTEP,
    OK,
    ORBITAL_FRAME,
    SEPARATION_QOS,
    SEPARATION_TOPIC,
    STATE_QOS,
    STATE_TIMEOUT_PERIODS_SPEC,
    STATE_TOPIC,
    TIME_MODE_SPEC,
    WARN,
    Diagnostics,
    ParameterSet,
    Throttle,
    autostart,
    check_state,
    diagnostic_status,
    mission_specs,
    run_node,
    stamp_to_ns,
)

RELEASE_KEYS = ("target_amplitude_deg", "release_after_librations", "orbit_radius_m",
                "eccentricity", "control_rate_hz")


def release_specs() -> dict:
    specs = mission_specs(RELEASE_KEYS)
    specs.update({
        "time_mode": (LOCKSTEP, *TIME_MODE_SPEC),
        "autostart": (True, *AUTOSTART_SPEC),
        "auto_arm": (True, "permit the release from the start (false: an operator must call "
                           "~/arm first)", None, True),
        "release_max_gap_steps": (3, "fire only if the previous valid state is at most this "
                                     "many plant steps back [1]", (1, 1000), False),
        "state_timeout_periods": (3.0, *STATE_TIMEOUT_PERIODS_SPEC),
        "diagnostics_period_s": (1.0, *DIAGNOSTICS_PERIOD_SPEC),
    })
    return specs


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


class ReleaseLogicNode(LifecycleNode):
    NODE_NAME = "release_logic"

    def __init__(self, *, node_name: str = NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = ParameterSet(self, release_specs())
        self.params.on_change(self._on_params)
        cfg = self.params.mission_config()
        self.orbit = cfg.orbit
        self.trigger = ReleaseTrigger(cfg.target_amplitude_rad, cfg.release_after_librations)
        self.time_mode = self.params["time_mode"]
        self.lockstep = self.time_mode == LOCKSTEP
        self.published = {"separation": 0}
        self.separation: Separation | None = None
        self.active = False
        self.permitted = self.params["auto_arm"]
        self.aborted = False
        self.recovered = ""  # why a restarted node knows the capsule is gone
        self.rejected = {"invalid": 0, "old": 0, "stale": 0}
        self.interlocked_crossings = 0  # release crossings an interlock kept from firing
        self.last_reject_reason = ""
        self._last_step: int | None = None
        self._clock_ns: int | None = None
        self._throttle = Throttle(self.get_logger())
        self._pub = self.create_publisher(Separation, SEPARATION_TOPIC, SEPARATION_QOS)
        self.create_subscription(TetherState, STATE_TOPIC, self._on_state,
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
        return self.trigger.fired or bool(self.recovered)

    # -- lifecycle -------------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._last_step = None
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = True
        self.get_logger().info("release logic active"
                               + ("" if self.permitted else " (not permitted: call ~/arm)"))
        self.diagnostics_pub.publish()
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self._last_step = None  # no crossing across the inactive time
        self.get_logger().info("release logic inactive: no release")
        self.diagnostics_pub.publish()
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self.on_configure(state)

    # -- operator services ---------------------------------------------------------------------
    def _srv_arm(self, _request, response):
        if self.aborted or self.fired:
            response.success = False
            response.message = "aborted: release latched off" if self.aborted else "already fired"
        else:
            self.permitted = True
            response.success = True
            response.message = ("release permitted (fires at the vertical once the amplitude "
                                "target is reached)")
        self._service_log("arm", response)
        return response

    def _srv_disarm(self, _request, response):
        self.permitted = False
        response.success = not self.fired
        response.message = "already fired" if self.fired else "release not permitted"
        self._service_log("disarm", response)
        return response

    def _srv_abort(self, _request, response):
        self.aborted = True
        self.permitted = False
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
        if self.fired:
            level, text = OK, ("fired" if self.trigger.fired
                               else f"capsule already released ({self.recovered})")
        elif self.aborted:
            level, text = ERROR, "aborted: no release"
        elif not self.active:
            level, text = WARN, "inactive: no release"
        elif not self.permitted:
            level, text = WARN, "disarmed by the operator"
        else:
            level, text = OK, "armed" if self.trigger.armed else "waiting for the target"
        return [diagnostic_status(f"{self.get_name()}: release", level, text, {
            "active": self.active, "armed": self.trigger.armed, "permitted": self.permitted,
            "aborted": self.aborted, "fired": self.fired,
            "turning_points": self.trigger.turning_points,
            "interlocked_crossings": self.interlocked_crossings,
            "rejected_invalid": self.rejected["invalid"], "rejected_old": self.rejected["old"],
            "rejected_stale": self.rejected["stale"],
            "last_reject_reason": self.last_reject_reason,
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
        if not self.fired:
            self.recovered = "separation event"
            self.get_logger().warning("a separation was already published: the capsule is "
                                      "released, this node will not fire")
            self.diagnostics_pub.publish()

    def _reject(self, kind: str, msg: TetherState, reason: str) -> None:
        self.rejected[kind] += 1
        self.last_reject_reason = f"step {msg.step}: {reason}"
        self._throttle.warning(kind, f"tether/state refused, {self.last_reject_reason}")

    def _on_state(self, msg: TetherState) -> None:
        if self.fired or not self.active:
            return
        if not msg.capsule_attached:
            self.recovered = "plant state capsule_attached = false"
            self.get_logger().warning("the plant reports the capsule released: this node will "
                                      "not fire")
            self.diagnostics_pub.publish()
            return
        reason = check_state(msg)
        if reason is not None:
            self._reject("invalid", msg, reason)
            return
        step, last_step = msg.step, self._last_step  # fields read once: every state
        if last_step is not None and step <= last_step:
            if step < last_step:
                self._reject("old", msg, f"older than step {last_step}")
            return  # a repeated (resent) state: already seen
        allow = True
        why = ""
        if last_step is None or step - last_step > self.params["release_max_gap_steps"]:
            allow, why = False, "gap in the states"
        if self._clock_ns is not None:
            periods = (self._clock_ns - stamp_to_ns(msg.header.stamp)) * 1e-9 * self.params[
                "control_rate_hz"]
            if periods > self.params["state_timeout_periods"]:
                self._reject("stale", msg, f"{periods:.1f} control periods old")
                allow, why = False, "stale state"
        if not self.permitted or self.aborted:
            allow, why = False, "aborted" if self.aborted else "not permitted by the operator"
        self._last_step = step
        trigger = self.trigger
        was_armed = trigger.armed
        last = trigger._last
        alpha, alpha_rate = msg.alpha_rad, msg.alpha_rate_rad_s
        fire = trigger.update(alpha, alpha_rate, msg.amplitude_estimate_rad, allow_fire=allow)
        if trigger.armed and not was_armed:
            self.get_logger().info(
                f"release armed at step {step} (amplitude "
                f"{math.degrees(msg.amplitude_estimate_rad):.2f} deg, "
                f"{trigger.turning_points} turning points)")
        if (not allow and was_armed and last is not None and alpha_rate > 0.0
                and last[0] < 0.0 <= alpha):
            self.interlocked_crossings += 1
            self.get_logger().warning(f"release crossing at step {step} not taken: {why}")
        if fire:
            self.separation = separation_from_state(msg, self.orbit)
            self._pub.publish(self.separation)
            self.published["separation"] += 1
            self.get_logger().info(
                f"separation at step {msg.step}: alpha {msg.alpha_rad:.2e} rad, alpha_rate "
                f"{msg.alpha_rate_rad_s:.3e} rad/s, perigee altitude "
                f"{self.separation.perigee_altitude_m / 1e3:.1f} km")
            self.diagnostics_pub.publish()


def main(args=None) -> int:
    return run_node(ReleaseLogicNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
