"""Plant node: the tethered system (core.plant.PlantSimulator) and its reel, on ROS 2 topics.

Publishes tether/state (TetherState), tether/capsule_position (PointStamped, capsule relative to
the mother satellite, orbital frame, m), tether/tension (Vector3Stamped, tether force on the
capsule, N) and /clock (simulated time). Subscribes reel/command (ReelCommand) and separation
(Separation). All stamps are simulated time. See docs/interfaces.md for the contracts and the
lockstep protocol.

time_mode 'lockstep': state k is published, the plant waits for the ReelCommand with
state_step == k, holds it over one control period, steps and publishes state k + 1. A Separation
is applied at the state it was decided on (its stamp), whenever it arrives, so the mission is
deterministic. time_mode 'realtime': the plant steps on a wall timer of period dt / speedup and
applies commands on arrival (zero-order hold); no valid command for command_timeout_s (wall
clock) holds the reel.
"""

from __future__ import annotations

import math
import time

from geometry_msgs.msg import PointStamped, Vector3Stamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from tether_deployer_msgs.msg import ReelCommand, Separation, TetherState

from ..core.plant import STATUS_OVER_THE_TOP, PlantSimulator
from ..core.reel import ReelLimits
from .common import (
    CAPSULE_POSITION_TOPIC,
    CLOCK_QOS,
    CLOCK_TOPIC,
    COMMAND_QOS,
    COMMAND_TOPIC,
    LOCKSTEP,
    ORBITAL_FRAME,
    SEPARATION_QOS,
    SEPARATION_TOPIC,
    SPEEDUP_SPEC,
    STATE_QOS,
    STATE_TOPIC,
    TENSION_TOPIC,
    TIME_MODE_SPEC,
    ParameterSet,
    mission_specs,
    run_node,
    stamp_from_ns,
    stamp_to_ns,
)

PLANT_KEYS = ("model", "initial_amplitude_deg", "initial_length_m", "capsule_mass_kg",
              "orbit_radius_m", "eccentricity", "initial_true_anomaly_deg", "tether_stiffness_n",
              "tether_damping_n_s", "reel_rate_max_mps", "reel_accel_max_mps2",
              "reel_length_min_m", "reel_length_max_m", "control_rate_hz", "time_limit_orbits")
REEL_KEYS = {"reel_rate_max_mps", "reel_accel_max_mps2", "reel_length_min_m", "reel_length_max_m"}
LOCKSTEP_POLL_S = 0.02  # wall period of the lockstep start / resend check


def plant_specs() -> dict:
    specs = mission_specs(PLANT_KEYS)
    specs.update({
        "time_mode": (LOCKSTEP, *TIME_MODE_SPEC),
        "speedup": (1.0, *SPEEDUP_SPEC),
        "command_timeout_s": (0.5, "realtime: hold the reel when no valid reel/command arrived "
                                   "for this long [s, wall clock]", (1.0e-3, 3600.0), False),
        "lockstep_resend_s": (0.5, "lockstep: publish the current state again when no command "
                                   "answered it for this long [s, wall clock]",
                              (1.0e-3, 3600.0), False),
        "lockstep_wait_subscribers": (1, "lockstep: publish the first state once tether/state "
                                         "has this many subscribers [1]", (0, 1000), True),
        "publish_clock": (True, "publish /clock with the simulated time", None, True),
    })
    return specs


class PlantNode(Node):
    """See the module docstring. record=True keeps every sample for sim.result()."""

    NODE_NAME = "plant"

    def __init__(self, *, record: bool = False, node_name: str = NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = ParameterSet(self, plant_specs())
        self.params.on_change(self._on_params)
        self.time_mode = self.params["time_mode"]
        self.lockstep = self.time_mode == LOCKSTEP
        self.sim = PlantSimulator(self.params.mission_config(), record=record)
        self._t_end = self.sim.time_limit_s
        self.published = {"state": 0, "capsule_position": 0, "tension": 0, "clock": 0}
        self.rejected_commands = 0
        self.resends = 0
        self.finished = False
        self._state_listeners = []
        self._event_listeners = []
        self._last_sequence = 0
        self._awaiting = False  # lockstep: state published, waiting for its command
        self._started = False
        self._published_wall = 0.0
        self._last_command_wall = time.monotonic()
        self._timed_out = False

        state_qos = STATE_QOS[self.time_mode]
        self._state_pub = self.create_publisher(TetherState, STATE_TOPIC, state_qos)
        self._position_pub = self.create_publisher(PointStamped, CAPSULE_POSITION_TOPIC,
                                                   state_qos)
        self._tension_pub = self.create_publisher(Vector3Stamped, TENSION_TOPIC, state_qos)
        self._clock_pub = (self.create_publisher(Clock, CLOCK_TOPIC, CLOCK_QOS)
                           if self.params["publish_clock"] else None)
        self.create_subscription(ReelCommand, COMMAND_TOPIC, self._on_command, COMMAND_QOS)
        self.create_subscription(Separation, SEPARATION_TOPIC, self._on_separation,
                                 SEPARATION_QOS)

        self._state_msg = TetherState()
        self._state_msg.header.frame_id = ORBITAL_FRAME
        self._position_msg = PointStamped()
        self._position_msg.header.frame_id = ORBITAL_FRAME
        self._tension_msg = Vector3Stamped()
        self._tension_msg.header.frame_id = ORBITAL_FRAME
        self._clock_msg = Clock()

        if self.lockstep:
            self._timer = self.create_timer(LOCKSTEP_POLL_S, self._lockstep_tick)
        else:
            self._timer = self.create_timer(self.sim.dt / self.params["speedup"],
                                            self._realtime_tick)
        self.get_logger().info(
            f"plant: model {self.sim.model}, dt {self.sim.dt:g} s, {self.time_mode}"
            + ("" if self.lockstep else f", speedup {self.params['speedup']:g}"))

    # -- hooks for the in-process runner -------------------------------------------------------
    def add_state_listener(self, callback) -> None:
        """callback(TetherState) after every published state."""
        self._state_listeners.append(callback)

    def halt(self) -> None:
        """Stop stepping (the plant still answers nothing more; used at the end of a run)."""
        self.finished = True

    def add_event_listener(self, callback) -> None:
        """callback(event) on 'released' and 'finished' (time limit or over the top)."""
        self._event_listeners.append(callback)

    # -- parameters ------------------------------------------------------------------------------
    def _on_params(self, changed: set[str]) -> None:
        if changed & REEL_KEYS:
            self.sim.reel.limits = ReelLimits.from_config(self.params.mission_config())
        if "speedup" in changed and not self.lockstep:
            self._timer.cancel()
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(self.sim.dt / self.params["speedup"],
                                            self._realtime_tick)

    # -- publishing ------------------------------------------------------------------------------
    def _publish(self) -> None:
        s = self.sim
        ns = int(s.t * 1e9 + 0.5)
        m = self._state_msg
        stamp_from_ns(m.header.stamp, ns)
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
        self._state_pub.publish(m)

        p = self._position_msg
        p.header.stamp = m.header.stamp
        p.point.x, p.point.y, p.point.z = s.capsule_position_m()
        self._position_pub.publish(p)
        f = self._tension_msg
        f.header.stamp = m.header.stamp
        f.vector.x, f.vector.y, f.vector.z = s.tension_vector_n()
        self._tension_pub.publish(f)
        if self._clock_pub is not None:
            self._clock_msg.clock = m.header.stamp
            self._clock_pub.publish(self._clock_msg)
            self.published["clock"] += 1
        self.published["state"] += 1
        self.published["capsule_position"] += 1
        self.published["tension"] += 1
        self._published_wall = time.monotonic()
        for callback in self._state_listeners:
            callback(m)

    def _done(self) -> bool:
        """True once the time limit or over-the-top ends the mission (logged once)."""
        if not self.finished and (self.sim.t >= self._t_end
                                  or self.sim.status == STATUS_OVER_THE_TOP):
            self.finished = True
            reason = ("over the top" if self.sim.status == STATUS_OVER_THE_TOP
                      else "time limit")
            self.get_logger().warning(f"mission ends ({reason}) at t = {self.sim.t:.1f} s")
            self._notify("finished")
        return self.finished

    def _notify(self, event: str) -> None:
        for callback in self._event_listeners:
            callback(event)

    # -- lockstep --------------------------------------------------------------------------------
    def _lockstep_tick(self) -> None:
        if not self._started:
            if (self._state_pub.get_subscription_count()
                    >= self.params["lockstep_wait_subscribers"]
                    and self.count_publishers(COMMAND_TOPIC) >= 1):
                self._started = True
                self._publish()
                self._awaiting = not self._done()
            return
        if (self._awaiting
                and time.monotonic() - self._published_wall > self.params["lockstep_resend_s"]):
            self.resends += 1
            self._state_pub.publish(self._state_msg)
            self._published_wall = time.monotonic()

    def _step_and_publish(self) -> None:
        self._awaiting = False
        if self._done():
            return
        self.sim.step()
        self._publish()
        self._awaiting = not self._done()

    # -- real time -------------------------------------------------------------------------------
    def _realtime_tick(self) -> None:
        if self.finished:
            return
        if (not self._timed_out and time.monotonic() - self._last_command_wall
                > self.params["command_timeout_s"]):
            self._timed_out = True
            self._last_sequence = 0  # a restarted controller may start its sequence again
            self.sim.command_hold(record=False)
            self.get_logger().warning("no valid reel command for "
                                      f"{self.params['command_timeout_s']:g} s: holding the reel")
        if self._done():
            return
        self.sim.step()
        self._publish()

    # -- subscriptions -----------------------------------------------------------------------------
    def _on_command(self, msg: ReelCommand) -> None:
        if msg.sequence <= self._last_sequence:
            self.rejected_commands += 1
            self.get_logger().debug(f"reel command {msg.sequence} rejected: stale or repeated "
                                    f"(last {self._last_sequence})")
            return
        if self.lockstep and not (self._awaiting and msg.state_step == self.sim.step_index):
            self.rejected_commands += 1  # answers a state already stepped past (or a resend)
            return
        self._last_sequence = msg.sequence
        if msg.mode == ReelCommand.MODE_HOLD:
            self.sim.command_hold()
        elif msg.mode == ReelCommand.MODE_RATE and math.isfinite(msg.reel_rate_mps):
            self.sim.command_rate(msg.reel_rate_mps)
        else:
            self.get_logger().warning(f"invalid reel command (mode {msg.mode}, rate "
                                      f"{msg.reel_rate_mps}): holding the reel")
            self.sim.command_hold(record=False)
        if self.lockstep:
            self._step_and_publish()
        else:
            self._last_command_wall = time.monotonic()
            if self._timed_out:
                self._timed_out = False
                self.get_logger().info("reel commands resumed")

    def _on_separation(self, msg: Separation) -> None:
        if not self.sim.attached:
            return
        at_step = None
        if self.lockstep:
            ns = stamp_to_ns(msg.header.stamp)
            k = round(ns * 1e-9 / self.sim.dt)
            if abs(round(k * self.sim.dt * 1e9) - ns) <= 1000:
                at_step = k
        record = self.sim.release(at_step=at_step)
        self.get_logger().info(
            f"capsule released at step {record['step']}, t = {record['time_s']:.1f} s, "
            f"true anomaly {record['theta_rad']:.4f} rad, alpha {record['alpha_rad']:.2e} rad, "
            f"amplitude {record['amplitude_deg']:.2f} deg, perigee altitude "
            f"{record['perigee_altitude_m'] / 1e3:.1f} km")
        self._notify("released")


def main(args=None) -> int:
    return run_node(PlantNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
