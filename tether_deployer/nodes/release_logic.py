"""Release-logic node: fires the capsule separation once, at the vertical (core ReleaseTrigger).

Subscribes tether/state. The trigger arms when the amplitude estimate reaches
target_amplitude_deg (or after release_after_librations complete librations, if > 0) and fires at
the next crossing of the local vertical with alpha_rate > 0 (alpha goes from < 0 to >= 0 between
two states). It then publishes one Separation on `separation` (RELIABLE, TRANSIENT_LOCAL), stamped
with the stamp of the state it was decided on, its fields computed from that state with
core.perigee.release_outcome (R, dR/dt from the mother's Keplerian orbit). Repeated or older
states (step not increasing) are ignored, so a resent state cannot fire twice.
"""

from __future__ import annotations

import math

from rclpy.node import Node

from tether_deployer_msgs.msg import Separation, TetherState

from ..core.control import ReleaseTrigger
from ..core.perigee import release_outcome
from .common import (
    LOCKSTEP,
    ORBITAL_FRAME,
    SEPARATION_QOS,
    SEPARATION_TOPIC,
    STATE_QOS,
    STATE_TOPIC,
    TIME_MODE_SPEC,
    ParameterSet,
    mission_specs,
    run_node,
)

RELEASE_KEYS = ("target_amplitude_deg", "release_after_librations", "orbit_radius_m",
                "eccentricity")


def release_specs() -> dict:
    specs = mission_specs(RELEASE_KEYS)
    specs["time_mode"] = (LOCKSTEP, *TIME_MODE_SPEC)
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


class ReleaseLogicNode(Node):
    NODE_NAME = "release_logic"

    def __init__(self, *, node_name: str = NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = ParameterSet(self, release_specs())
        self.params.on_change(self._on_params)
        cfg = self.params.mission_config()
        self.orbit = cfg.orbit
        self.trigger = ReleaseTrigger(cfg.target_amplitude_rad, cfg.release_after_librations)
        self.time_mode = self.params["time_mode"]
        self.published = {"separation": 0}
        self.separation: Separation | None = None
        self._last_step: int | None = None
        self._pub = self.create_publisher(Separation, SEPARATION_TOPIC, SEPARATION_QOS)
        self.create_subscription(TetherState, STATE_TOPIC, self._on_state,
                                 STATE_QOS[self.time_mode])

    def _on_params(self, _changed: set[str]) -> None:
        cfg = self.params.mission_config()
        self.trigger.target_amplitude_rad = cfg.target_amplitude_rad
        self.trigger.arm_after_librations = cfg.release_after_librations

    def _on_state(self, msg: TetherState) -> None:
        if self.trigger.fired or not msg.capsule_attached:
            return
        if self._last_step is not None and msg.step <= self._last_step:
            return
        self._last_step = msg.step
        was_armed = self.trigger.armed
        fire = self.trigger.update(msg.alpha_rad, msg.alpha_rate_rad_s,
                                   msg.amplitude_estimate_rad)
        if self.trigger.armed and not was_armed:
            self.get_logger().info(
                f"release armed at step {msg.step} (amplitude "
                f"{math.degrees(msg.amplitude_estimate_rad):.2f} deg, "
                f"{self.trigger.turning_points} turning points)")
        if fire:
            self.separation = separation_from_state(msg, self.orbit)
            self._pub.publish(self.separation)
            self.published["separation"] += 1
            self.get_logger().info(
                f"separation at step {msg.step}: alpha {msg.alpha_rad:.2e} rad, alpha_rate "
                f"{msg.alpha_rate_rad_s:.3e} rad/s, perigee altitude "
                f"{self.separation.perigee_altitude_m / 1e3:.1f} km")


def main(args=None) -> int:
    return run_node(ReleaseLogicNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
