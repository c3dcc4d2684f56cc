"""Release-logic node: requests the capsule separation once, at the vertical.

Subscribes tether/state and runs onboard.release_logic.ReleaseCore (over
mission.release.ReleaseLogic) on it: the evidence gate (a state
counts only if valid, in the plant's frame, self-consistent, and a continuation of the last one
that the dynamics allow), the trigger (armed at target_amplitude_deg on arm_confirm_samples
consecutive states, or after release_after_librations librations; fires at the next crossing of
the local vertical with alpha_rate > 0 between two consecutive accepted states), the operator's
permission and the plant's confirmation. On firing it publishes one Separation on `separation`
(RELIABLE, TRANSIENT_LOCAL), stamped with the stamp of the state it was decided on, its fields
computed from that state with core.perigee.release_outcome (R the state's; dR/dt the mother's
orbit's at linear gravity, else fitted on the radii the plant published: the mother's own).
An aiming release_rule arms the trigger on its prediction (onboard.release_logic); its guidance
goes to summary_file (hil's summary) and to the mission summary (nodes.runner).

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

from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from tether_deployer_msgs.msg import Separation, TetherState

from ..mission.release import FIRE
from ..onboard.actions import REPORT
from ..onboard.release_logic import ReleaseCore, SeparationOut
from .diagnostics import Diagnostics, Throttle
from .lifecycle import GuardedLifecycleNode
from .onboard_io import log, state_in, statuses, write_summary_file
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
    subscribe_state,
)
from .validation import state_evidence

# what the release logic takes of a MissionConfig (parameters.yaml): the arming, its evidence
# gate (mission.evidence) and its input (nodes.sensors.STATE_INPUT_KEYS)
RELEASE_KEYS = mission_keys("release_logic")


def separation_message(out: SeparationOut) -> Separation:
    """The Separation message of its plain contents (onboard.release_logic.separation_for)."""
    msg = Separation()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(out.stamp_ns, 1_000_000_000)
    msg.header.frame_id = ORBITAL_FRAME
    msg.true_anomaly_rad = out.true_anomaly_rad
    msg.alpha_rad = out.alpha_rad
    msg.alpha_rate_rad_s = out.alpha_rate_rad_s
    msg.length_m = out.length_m
    msg.amplitude_rad = out.amplitude_rad
    msg.delta_h_m = out.delta_h_m
    msg.perigee_radius_m = out.perigee_radius_m
    msg.perigee_altitude_m = out.perigee_altitude_m
    p, v = msg.capsule_position_m, msg.capsule_velocity_mps
    p.x, p.y, p.z = out.capsule_position_m
    v.x, v.y, v.z = out.capsule_velocity_mps
    return msg


class ReleaseLogicNode(GuardedLifecycleNode):
    NODE_NAME = "release_logic"

    def __init__(self, *, node_name: str = NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = declare_parameters(self, self.NODE_NAME)  # parameters.yaml
        self.params.on_change(self._on_params)
        cfg = self.params.mission_config()
        self.time_mode = self.params["time_mode"]
        self.lockstep = self.time_mode == LOCKSTEP
        # Lockstep: the plant may act on the request as long as it keeps the named state.
        self.core = ReleaseCore(cfg, self.params,
                                confirm_window_steps=LOCKSTEP_REACH_STEPS if self.lockstep else 0)
        self.orbit = cfg.orbit
        self.j2 = cfg.gravity == "exact_j2"  # validation.state_evidence: the radius off the conic
        self.logic = self.core.logic
        self.trigger = self.logic.trigger
        self.published = {"separation": 0}
        self.separation: Separation | None = None
        self.foreign_separations = 0  # separations on the topic this node did not send
        self.active = False
        self._throttle = Throttle(self.get_logger())
        self._pub = self.create_publisher(Separation, SEPARATION_TOPIC, SEPARATION_QOS)
        subscribe_state(self, input_topic(cfg.state_source), self._on_state,
                        STATE_QOS[self.time_mode])
        if self.core.estimated:
            subscribe_state(self, STATE_TOPIC, lambda msg: self.core.on_plant_state(state_in(msg)),
                            STATE_QOS[self.time_mode])
        self.create_subscription(Separation, SEPARATION_TOPIC, self._on_separation,
                                 SEPARATION_QOS)
        if not self.lockstep:
            self.create_subscription(Clock, CLOCK_TOPIC,
                                     lambda msg: self.core.on_clock(stamp_to_ns(msg.clock)),
                                     CLOCK_QOS)
        self.create_service(Trigger, "~/arm", self._srv_arm)
        self.create_service(Trigger, "~/disarm", self._srv_disarm)
        self.create_service(Trigger, "~/abort", self._srv_abort)
        self.diagnostics_pub = Diagnostics(self, self.params["diagnostics_period_s"])
        # summary_file: the aiming rule's guidance, written when it changes (hil reads it)
        self.summary_file = self.params["summary_file"] if self.core.rule is not None else ""
        self._guidance_mark = None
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
        return self._answer("arm", response, self.core.arm())

    def _srv_disarm(self, _request, response):
        return self._answer("disarm", response, self.core.disarm())

    def _srv_abort(self, _request, response):
        return self._answer("abort", response, self.core.abort())

    def _answer(self, name: str, response, result: tuple[bool, str]):
        response.success, response.message = result
        self.get_logger().warning(f"operator {name}: {response.message}")
        self.diagnostics_pub.publish()
        return response

    def diagnostics(self) -> list:
        stamp = self.separation.header.stamp if self.separation is not None else None
        return statuses(self.core.diagnostics(
            self.get_name(), self.active, self.foreign_separations,
            "" if stamp is None else stamp_to_ns(stamp) * 1e-9))

    # -- input ---------------------------------------------------------------------------------
    def _on_params(self, changed: set[str]) -> None:
        self.core.set_config(self.params.mission_config())
        if "diagnostics_period_s" in changed:
            self.diagnostics_pub.set_period(self.params["diagnostics_period_s"])

    def _on_separation(self, msg: Separation) -> None:
        # Not evidence of a release (the plant's states are): counted and reported only.
        if self.separation is None or msg.header.stamp != self.separation.header.stamp:
            self.foreign_separations += 1
            self._throttle.warning("foreign", "a separation this node did not send is on the "
                                              "topic: ignored (the plant's states decide)")

    def _on_state(self, msg: TetherState) -> None:
        if not self.active:
            return
        sample, invalid = state_evidence(msg, self.orbit, j2=self.j2)
        state = state_in(msg)
        self._run(self.core.on_state(sample, invalid, state), state)
        if self.summary_file:
            mark = self.core.guidance_mark()
            if mark != self._guidance_mark:  # the first prediction, the arming, the release
                self._guidance_mark = mark
                write_summary_file(self._throttle, self.summary_file,
                                   {"guidance": self.core.guidance()})

    def _run(self, actions: list, state) -> None:
        for a in actions:
            if a == FIRE:  # the whole state, for the Separation
                self._run(self.core.fire(state), state)
            elif type(a) is SeparationOut:
                self.separation = separation_message(a)
                self._pub.publish(self.separation)
                self.published["separation"] += 1
            elif a == REPORT:
                self.diagnostics_pub.publish()
            else:
                log(self, self._throttle, a)

def main(args=None) -> int:
    return run_node(ReleaseLogicNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
