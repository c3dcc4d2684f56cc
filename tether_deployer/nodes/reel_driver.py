"""Reel driver node (`reel_driver`): an emulated reel motor in the place of a real one.

It obeys the reel command contract of docs/interfaces.md like a real driver, runs the motor and
spool model core.reel_motor.ReelMotor and publishes the reel joint on /joint_states
(sensor_msgs/JointState, nodes.joint_states: position in rad of the spool or m of a prismatic
joint, velocity, effort = the tether's pull on the spool [N m] or [N]) and its /diagnostics.
The plant with reel_source 'joint_states' takes the reel's motion from it (docs/hil.md).

Commands (`command_source`):
- 'reel_command': tether_deployer_msgs/ReelCommand on reel/command, through
  mission.commands.CommandGate (fresh against the driver's clock, ordered by (stamp, sequence),
  one commander; a refused hold is still applied). MODE_RATE follows the rate (clamped to the
  rate limit, counted), MODE_HOLD brakes to rest at the deceleration limit; a non-finite rate, an
  unknown mode and MODE_BRAKE (the friction-brake payout needs the tether's dynamics, which the
  emulator does not have) are held and counted.
- 'ros2_control': std_msgs/Float64MultiArray data = [rate] on /<ros2_control_controller_name>/
  commands (the forward_command_controller convention, no stamp and no sequence: no gate).
Its own watchdog (mission.commands.ReelWatchdog): no valid command for command_timeout_periods
control periods of the plant's time (lockstep: steps without a command; realtime: of the model's
time, and at least command_timeout_s of wall time) engages the brake (ReelMotor.engage_brake:
decelerate at the limit, then hold); the next valid command releases it.

Time: the model runs on the plant's time, never on its own.
- lockstep: the driver waits at the time t_k of the plant's newest state. When it has both
  state k (tether/state: the tension for the torque limit) and the command answering it (stamp
  t_k), it advances the model by one control period and publishes the sample stamped
  t_{k+1} = t_k + dt: the sample stamped t_k + dt answers the command stamped t_k (docs/hil.md).
  No command after the plant's lockstep_resends resends of state k: it steps without one (the
  last command held, a period for the watchdog). A state resent after the driver stepped is
  answered with the same sample again; the newest sample also goes out every
  1 / publish_rate_hz of wall time while the driver waits (a late-joining plant gets it).
  It joins the loop once its command subscription has matched a commander: before, it publishes
  no sample (the plant does not start) and steps no state unanswered (a command published
  before the match never reaches it: the reel stayed braked through the first steps).
- realtime: a wall timer at publish_rate_hz advances the model to the plant's time estimated
  from /clock (the newest /clock plus the wall time since, times speedup, at most one control
  period ahead) and publishes the sample; commands act on arrival (after latency_s), and with
  publish_on_command (and latency_s 0) a sample goes out at once, so the answer does not wait
  for the timer (up to one publish period: 10 ms at 100 Hz).
sync_from_state: a driver that starts behind the plant (restarted) takes the reel length, rate
and time from the first state it sees. Its watchdog counts from the plant's time it first
learns (a state or /clock): a command that came before is no start-up trip.

Latency: for the first command answering each state, the wall time from the driver's receipt
of that state to the first sample published after the command acted (after latency_s), in its
diagnostics (p50, p99, max). Later commands for the same state (a resend's answer, the
controller's timer in realtime) are not counted: their state is older than their arrival.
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
from ..core.reel import MODE_HOLD, MODE_RATE, ReelLimits
from ..core.reel_motor import MotorParams, ReelMotor
from ..mission.commands import CommandGate, ReelWatchdog
from .diagnostics import OK, WARN, Diagnostics, Throttle, diagnostic_status
from .joint_states import (
    JOINT_STATE_PUB_QOS,
    JOINT_STATES_TOPIC,
    JointMap,
)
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
)

DRIVER_KEYS = mission_keys("reel_driver")  # what it takes of a MissionConfig (parameters.yaml)

REEL_KEYS = {"reel_rate_max_mps", "reel_accel_max_mps2", "reel_length_min_m",
             "reel_length_max_m"}
COMMANDERS_REFRESH_S = 0.05
LATENCY_KEEP = 1_000_000  # latencies kept for the percentiles


def percentiles_ms(values: list[float]) -> dict:
    """n, p50, p99 and max of wall-time values [s], in ms (None when empty); the percentiles
    core.percentiles.percentile's."""
    if not len(values):
        return {"n": 0, "p50_ms": None, "p99_ms": None, "max_ms": None}
    p50, p99, top = (1e3 * v for v in percentile(values, [50.0, 99.0, 100.0]).tolist())
    return {"n": len(values), "p50_ms": p50, "p99_ms": p99, "max_ms": top}


class ReelDriverNode(Node):
    NODE_NAME = "reel_driver"

    def __init__(self, *, node_name: str = NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = declare_parameters(self, self.NODE_NAME)  # parameters.yaml
        self.params.on_change(self._on_params)
        p = self.params
        cfg = p.mission_config()
        self.time_mode = p["time_mode"]
        self.lockstep = self.time_mode == LOCKSTEP
        self.dt = 1.0 / cfg.control_rate_hz
        self._dt_ns = round(self.dt * 1e9)
        torque = p["motor_torque_max_n_m"]
        self.motor = ReelMotor(
            ReelLimits.from_config(cfg),
            MotorParams(spool_radius_m=p["spool_radius_m"], time_constant_s=p["time_constant_s"],
                        latency_s=p["latency_s"], deadband_mps=p["deadband_mps"],
                        counts_per_rev=p["counts_per_rev"],
                        torque_max_n_m=torque if torque > 0.0 else math.inf,
                        inertia_kg_m2=p["spool_inertia_kg_m2"], max_step_s=p["model_step_s"]),
            length_m=(cfg.initial_length_m if cfg.deployment == "none"
                      else cfg.deploy_start_length_m))
        self.joint = JointMap(p["reel_joint_type"], p["spool_radius_m"],
                              p["joint_position_offset_m"])
        self.gate = CommandGate(self.dt, p["command_stale_periods"])
        # Powered up with the brake on, released by the first valid command (not a trip).
        self.watchdog = ReelWatchdog(p["command_timeout_periods"], p["command_timeout_s"],
                                     time.monotonic(), start_holding=True)
        self.motor.engage_brake()
        self._throttle = Throttle(self.get_logger())
        self.counts = {"accepted": 0, "refused": 0, "late": 0, "invalid": 0, "clamped": 0,
                       "unanswered_steps": 0, "samples": 0, "syncs": 0}
        self.last_refusal = ""
        self.latencies: list[float] = []
        self._t_ns = 0  # the model's time (lockstep: where the driver waits)
        self._tension_n = 0.0
        self._synced = False
        # lockstep
        self._state_ns: int | None = None  # stamp of the newest state seen
        self._receipts = 0  # receipts of that state
        self._answer = None  # the command answering the state at _t_ns: (mode, rate) or None
        self._last_step_wall = time.monotonic()
        # realtime
        self._clock_anchor: tuple[int, float] | None = None  # (newest /clock [ns], wall at arrival)
        self._period_ns = 0  # realtime: model time up to which the watchdog counted periods
        # latency: the wall time each state stamp was first received, and commands waiting for
        # the first sample that shows them: (model time it acts [ns], state receipt wall)
        self._state_rx: dict[int, float] = {}
        self._rx_newest_ns = -1
        self._waiting: list[tuple[int, float]] = []
        self._commanders_wall = 0.0

        self._msg = JointState()
        self._msg.name = [p["reel_joint_name"]]
        self._msg.position = [0.0]
        self._msg.velocity = [0.0]
        self._msg.effort = [0.0]
        self._pub = self.create_publisher(JointState, JOINT_STATES_TOPIC, JOINT_STATE_PUB_QOS)
        self.create_subscription(TetherState, STATE_TOPIC, self._on_state,
                                 STATE_QOS[self.time_mode])
        self._command_topic = COMMAND_TOPIC
        if p["command_source"] == "ros2_control":
            name = p["ros2_control_controller_name"].strip("/")
            self._command_topic = f"/{name}/commands"
            self._command_sub = self.create_subscription(
                Float64MultiArray, self._command_topic, self._on_array, COMMAND_QOS)
        else:
            self._command_sub = self.create_subscription(ReelCommand, COMMAND_TOPIC,
                                                         self._on_command, COMMAND_QOS)
        self._hears_commander = not self.lockstep  # lockstep: once a commander is matched
        if not self.lockstep:
            self.create_subscription(Clock, CLOCK_TOPIC, self._on_clock, CLOCK_QOS)
        self._timer = self.create_timer(1.0 / p["publish_rate_hz"], self._tick)
        self.diagnostics_pub = Diagnostics(self, p["diagnostics_period_s"])
        self.get_logger().info(
            f"reel driver: {self.time_mode}, commands from {self._command_topic}, joint "
            f"{p['reel_joint_name']!r} ({p['reel_joint_type']}), tau {p['time_constant_s']:g} "
            f"s, latency {p['latency_s']:g} s, {p['counts_per_rev']} counts/rev")

    # -- diagnostics -----------------------------------------------------------------------------
    def diagnostics(self) -> list:
        m, w = self.motor, self.watchdog
        if w.holding:
            level, text = WARN, "watchdog: no valid command, brake engaged"
        else:
            level, text = OK, "following commands"
        name = self.get_name()
        reel = diagnostic_status(f"{name}: reel", level, text, {
            "time_s": self._t_ns * 1e-9, "length_m": m.length_m, "rate_mps": m.rate_mps,
            "setpoint_rate_mps": m.setpoint.rate_mps, "brake_engaged": m.brake_engaged,
            "watchdog_trips": w.trips, "watchdog_holding": w.holding,
            "commands_accepted": self.counts["accepted"],
            "commands_refused": self.counts["refused"],
            **{f"commands_refused_{kind}": n for kind, n in self.gate.refused.items()},
            "commands_late": self.counts["late"],
            "invalid_commands": self.counts["invalid"],
            "clamped_commands": self.counts["clamped"],
            "unanswered_steps": self.counts["unanswered_steps"],
            "samples_published": self.counts["samples"], "syncs": self.counts["syncs"],
            "torque_limited_s": m.torque_limited_s, "last_refusal": self.last_refusal})
        lat = percentiles_ms(self.latencies)
        latency = diagnostic_status(f"{name}: latency", OK, (
            f"state -> sample p50 {lat['p50_ms']:.3f} ms" if lat["n"] else "no commands yet"),
            {k: ("" if v is None else v) for k, v in lat.items()})
        return [reel, latency]

    def _on_params(self, changed: set[str]) -> None:
        p = self.params
        if changed & REEL_KEYS:
            self.motor.limits = ReelLimits.from_config(p.mission_config())
        self.watchdog.timeout_periods = p["command_timeout_periods"]
        self.watchdog.timeout_s = p["command_timeout_s"]
        self.gate.stale_periods = p["command_stale_periods"]
        if "diagnostics_period_s" in changed:
            self.diagnostics_pub.set_period(p["diagnostics_period_s"])

    # -- publishing --------------------------------------------------------------------------
    def _publish(self) -> None:
        m = self.motor
        msg = self._msg
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(self._t_ns, 1_000_000_000)
        position, velocity = self.joint.to_joint(m.measured_length_m(), m.rate_mps)
        msg.position[0], msg.velocity[0] = position, velocity
        msg.effort[0] = self._tension_n * self.joint.scale
        self._pub.publish(msg)
        self.counts["samples"] += 1
        if self._waiting:
            now = time.monotonic()
            keep = []
            for due_ns, rx_wall in self._waiting:
                if due_ns <= self._t_ns:
                    if len(self.latencies) < LATENCY_KEEP:
                        self.latencies.append(now - rx_wall)
                else:
                    keep.append((due_ns, rx_wall))
            self._waiting = keep

    # -- commands ------------------------------------------------------------------------------
    def _count_commanders(self) -> None:
        now = time.monotonic()
        if now >= self._commanders_wall:
            self._commanders_wall = now + COMMANDERS_REFRESH_S
            self.gate.commanders = self.count_publishers(self._command_topic)

    def _on_command(self, msg: ReelCommand) -> None:
        self._count_commanders()
        stamp_ns = stamp_to_ns(msg.header.stamp)
        mode, rate = msg.mode, msg.reel_rate_mps
        if self.lockstep:
            refused = self.gate.check(stamp_ns, msg.sequence, self._t_ns)
        else:  # the estimate of the plant's time may be up to one period behind
            refused = self.gate.check(stamp_ns, msg.sequence, self._estimated_ns(), self._dt_ns)
        if not refused and self.lockstep and (stamp_ns != self._t_ns or self._answer is not None):
            self.counts["late"] += 1  # a resend's second answer, or one for a state gone by
            return
        if refused:
            self.counts["refused"] += 1
            self.last_refusal = refused
            self._throttle.warning("refused", f"reel command {msg.sequence} refused: {refused}")
            if mode == MODE_HOLD:
                self.motor.command_hold(self._t_ns * 1e-9)  # a hold is always safe
            return
        self._accept(mode, rate, stamp_ns)

    def _on_array(self, msg: Float64MultiArray) -> None:
        self._count_commanders()
        data = list(msg.data)
        rate = data[0] if len(data) == 1 else math.nan
        if self.gate.commanders > 1:
            self.counts["refused"] += 1
            self.last_refusal = f"{self.gate.commanders} publishers on {self._command_topic}"
            self.motor.command_hold(self._t_ns * 1e-9)
            return
        if self.lockstep:
            # No stamp: the answer to the newest state, if the driver waits at it.
            if self._state_ns != self._t_ns or self._answer is not None:
                self.counts["late"] += 1
                return
            self._accept(MODE_RATE, rate, self._t_ns)
        else:
            self._accept(MODE_RATE, rate, self._estimated_ns())

    def _accept(self, mode: int, rate: float, stamp_ns: int) -> None:
        """A command that passed the gate: lockstep: the answer (applied at the step);
        realtime: applied now."""
        self.counts["accepted"] += 1
        if not self.lockstep:
            self._period_ns = self._estimated_ns()
            if self.counts["accepted"] == 1:
                self._state_rx.clear()  # the loop closes now: the start-up wait is no latency
        if self.watchdog.valid_command(time.monotonic()):
            self.motor.release_brake()
            what = "reel commands resumed" if self.watchdog.trips else "first reel command"
            self.get_logger().info(f"{what} at t = {self._t_ns * 1e-9:.3f} s: brake released")
            self.diagnostics_pub.publish()
        if self.lockstep:
            self._answer = (mode, rate, stamp_ns)
            self._try_step()
        else:
            self._sync_realtime_time()
            self._apply(mode, rate, stamp_ns)
            if self.params["publish_on_command"] and self.motor.params.latency_s == 0.0:
                self._publish()

    def _apply(self, mode: int, rate: float, stamp_ns: int) -> None:
        at_s = self._t_ns * 1e-9
        if mode == MODE_RATE and math.isfinite(rate):
            if self.motor.command_rate(rate, at_s):
                self.counts["clamped"] += 1
                self._throttle.warning("clamp", f"reel command {rate:g} m/s beyond the limit: "
                                                "clamped")
        else:
            if mode != MODE_HOLD:
                self.counts["invalid"] += 1
                self._throttle.warning("invalid", f"reel command mode {mode}, rate {rate}: "
                                                  "not followed, holding the reel")
            self.motor.command_hold(at_s)
        rx = self._state_rx.pop(stamp_ns, None)  # the first command answering the state
        if rx is not None:
            due = self._t_ns + round(self.motor.params.latency_s * 1e9)
            self._waiting.append((due, rx))

    # -- the plant's time ------------------------------------------------------------------------
    def _on_state(self, msg: TetherState) -> None:
        stamp_ns = stamp_to_ns(msg.header.stamp)
        if math.isfinite(msg.tension_n):
            self._tension_n = max(0.0, msg.tension_n)
        if stamp_ns > self._rx_newest_ns:  # a new state (not a resend)
            self._rx_newest_ns = stamp_ns
            if len(self._state_rx) > 256:
                self._state_rx.clear()
            self._state_rx[stamp_ns] = time.monotonic()
        if not self._synced:
            self._synced = True
            self._sync(msg, stamp_ns)
        if not self.lockstep:
            self._anchor(stamp_ns)
            return
        if stamp_ns == self._t_ns - self._dt_ns:  # the plant did not get the answer: again
            self._publish()
            return
        if stamp_ns != self._state_ns:
            self._state_ns, self._receipts = stamp_ns, 0
        self._receipts += 1
        if stamp_ns == self._t_ns:
            if (self._answer is None and self._receipts > self.params["lockstep_resends"]
                    and self._commander_matched()):
                self._step(unanswered=True)
            else:
                self._try_step()

    def _sync(self, msg: TetherState, stamp_ns: int) -> None:
        """A driver behind the plant (a restart) takes the plant's reel and time."""
        if not self.params["sync_from_state"] or stamp_ns <= self._t_ns:
            return
        length, rate = msg.reel_length_m, msg.reel_rate_mps
        if not (math.isfinite(length) and math.isfinite(rate)):
            return
        m = self.motor
        m.length_m, m.rate_mps, m.setpoint.rate_mps = float(length), float(rate), float(rate)
        m.t_s = stamp_ns * 1e-9
        self._t_ns = stamp_ns
        if self._answer is not None and self._answer[2] != stamp_ns:
            # lockstep: a command taken before the driver knew the plant's time answers a
            # state gone by (the gate had only the driver's own time to judge it by)
            self._answer = None
            self.counts["late"] += 1
        self.counts["syncs"] += 1
        self.get_logger().warning(f"synced to the plant: t = {stamp_ns * 1e-9:.3f} s, reel "
                                  f"length {length:.3f} m, rate {rate:.4f} m/s")

    def _try_step(self) -> None:
        if self._answer is not None and self._state_ns == self._t_ns:
            self._step(unanswered=False)

    def _step(self, unanswered: bool) -> None:
        """Lockstep: one control period from _t_ns, then the sample stamped t + dt."""
        if unanswered:
            self.counts["unanswered_steps"] += 1
            self.watchdog.period_without_command()
            if self.watchdog.tripped(None):
                self._trip()
        else:
            mode, rate, stamp_ns = self._answer
            self._apply(mode, rate, stamp_ns)
        self._answer = None
        self.motor.advance(self.dt, self._tension_n)
        self._t_ns += self._dt_ns
        self.motor.t_s = self._t_ns * 1e-9
        self._last_step_wall = time.monotonic()
        self._publish()

    def _trip(self) -> None:
        self.motor.engage_brake()
        self.get_logger().warning(f"watchdog: no valid reel command for "
                                  f"{self.watchdog.unanswered} control periods at t = "
                                  f"{self._t_ns * 1e-9:.3f} s: brake engaged")
        self.diagnostics_pub.publish()

    def _on_clock(self, msg: Clock) -> None:
        self._anchor(stamp_to_ns(msg.clock))

    def _anchor(self, stamp_ns: int) -> None:
        """Realtime: the plant's time is stamp_ns now (from /clock or a newer tether/state: the
        state a command answers may come before its /clock). The first one is where the
        driver learns the plant's time: its watchdog counts control periods from there (the
        time before it is not time without commands; a command taken before it tripped the
        watchdog at start-up for every period from 0 to the plant's time)."""
        if self._clock_anchor is None:
            self._period_ns = max(self._period_ns, stamp_ns)
        if self._clock_anchor is None or stamp_ns > self._clock_anchor[0]:
            self._clock_anchor = (stamp_ns, time.monotonic())

    def _estimated_ns(self) -> int:
        """Realtime: the plant's time now, from /clock (at most one period ahead of it)."""
        if self._clock_anchor is None:
            return self._t_ns
        clock_ns, wall = self._clock_anchor
        ahead = (time.monotonic() - wall) * self.params["speedup"] * 1e9
        return max(self._t_ns, clock_ns + min(round(ahead), self._dt_ns))

    def _sync_realtime_time(self) -> None:
        t_ns = self._estimated_ns()
        if t_ns > self._t_ns:
            self.motor.advance_to(t_ns * 1e-9, self._tension_n)
            self._t_ns = t_ns

    def _commander_matched(self) -> bool:
        """Lockstep: the driver takes part in the loop only once its command subscription has
        matched a commander (then for good: a commander that goes away later is a silent one).
        Before, a command could not reach it (a volatile topic: one published before the match
        is lost for this driver, though the plant got it), so it publishes no sample (the plant
        does not start without one) and steps no state without its answer: else, on a loaded
        machine, the mission started with commands the driver never heard and the reel stayed
        braked for the first steps while the plant's resends counted them unanswered (the
        hand-over came those steps late)."""
        if not self._hears_commander and self._command_sub.get_publisher_count() > 0:
            self._hears_commander = True
        return self._hears_commander

    def _tick(self) -> None:
        if self.lockstep:
            if (time.monotonic() - self._last_step_wall >= 1.0 / self.params["publish_rate_hz"]
                    and self._commander_matched()):
                self._publish()  # waiting: the newest sample again
            return
        # The watchdog counts control periods of the plant's time (as the plant's own does): a
        # driver starved of CPU together with the plant does not trip on commands it has not
        # had the time to read.
        t_ns = self._estimated_ns()
        while t_ns - self._period_ns >= self._dt_ns:
            self._period_ns += self._dt_ns
            self.watchdog.period_without_command()
        if self.watchdog.tripped(time.monotonic()):
            self._trip()
        self._sync_realtime_time()
        self._publish()


def main(args=None) -> int:
    return run_node(ReelDriverNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
