"""Plant node: the tethered system (flight.plant.PlantSimulator) and its reel, on ROS 2 topics.

Publishes tether/state (TetherState), tether/capsule_position (PointStamped, capsule relative to
the mother satellite, orbital frame, m), tether/tension (Vector3Stamped, tether force on the
capsule, N), tether/shape (visualization_msgs/Marker: the tether as a line strip, m; nodes.shape)
and /clock (simulated time). Subscribes reel/command (ReelCommand) and separation
(Separation). All stamps are simulated time. See docs/interfaces.md for the contracts and the
lockstep protocol.

time_mode 'lockstep': state k is published, the plant waits for the ReelCommand with
state_step == k, holds it over one control period, steps and publishes state k + 1. A Separation
is applied at the state it was decided on (its stamp), whenever it arrives, so the mission is
deterministic. time_mode 'realtime': the plant steps on a wall timer of period dt / speedup and
applies commands on arrival (zero-order hold).

Reel watchdog (both modes): no valid reel command for command_timeout_periods control periods
holds the reel (brake, as MODE_HOLD) until valid commands return. realtime: counted in plant
steps since the last valid command (simulated time), and at least command_timeout_s of wall time.
lockstep: a state not answered within lockstep_resend_s (wall) is published again, up to
lockstep_resends times; then the plant steps without an answer (the last command held) and counts
a missed step; command_timeout_periods missed steps in a row hold the reel. So a given fault
pattern gives the same simulated mission however slow the answers are.

Every received message is checked and never stops the node: a ReelCommand the gate refuses is
rejected (a refused hold is still applied); one with a non-finite rate, a brake force that is
not finite and >= 0 (or MODE_BRAKE with the reduced model, which has no tension to slip
against) or an unknown mode holds the reel; a rate beyond the reel's limit is clamped (counted,
reported). MODE_BRAKE idles the motor and lets the tether slip off against the commanded brake
force (core.reel).
With a deployment (cfg.deployment) the tether starts at deploy_start_length_m on the vertical.
A Separation is carried out only if mission.separation.SeparationInterlock agrees: computed from
a state this plant published (stamp and fields), fresh, and at the plant's own vertical with
alpha_rate > 0; anything else is refused, counted and reported, and spends nothing. Commands
pass mission.commands.CommandGate (fresh stamps against the plant's clock, (stamp, sequence)
order, one commander at a time).
Diagnostics on /diagnostics (reel saturation, watchdog trips, slack tether, rejected messages,
release) every diagnostics_period_s.

Reel feedback (reel_source 'joint_states', docs/hil.md): the reel length l0 and its rate come
from the reel's joint on /joint_states (a reel driver: nodes.reel_driver, or a real reel's
ros2_control joint_state_broadcaster) instead of the reel model; commands still pass the gate
and the watchdog above (they are counted, and the mission's hold is recorded) but move nothing
here. Each sample is checked by mission.reel_feedback.ReelFeedback (finite, newer stamps, within
the reel's limits, a motion the reel can make) and reported in `plant: reel feedback`. The plant
starts once a sample agrees with its initial reel length (reel_feedback_start_tolerance_m).
lockstep: the plant steps from t_k once it has the command answering state k (or has given up on
it, as above) and the sample stamped t_k + dt, the one that answers that command; it steps with
that sample's length and rate. While it waits for the sample it publishes state k again every
lockstep_resend_s; no sample for reel_feedback_timeout_s (wall) is reported as lost, and the
mission goes on, unchanged, when it comes. realtime: each step uses the newest sample,
extrapolated with its rate for at most reel_feedback_extrapolation_periods control periods and
held from there. No sample for reel_feedback_timeout_s (wall): feedback lost: the plant says so
(log, diagnostics), goes on stepping with the reel held where it was last estimated, publishes
/clock but no tether/state (so the controller holds on absent states and the release logic's
evidence gate takes no crossing across the gap) until samples return; the first one re-anchors
the reel length (the difference is reported as the gap's resync_m), if the reel could have
reached it in the gap. A sample the reel could not have reached from the last accepted one is
refused however many follow it. Each sample carries its publisher's sequence number (rmw
message info): a second publisher on /joint_states is counted (count_publishers), logged and
reported (`plant: reel feedback` WARN) and its samples are refused as another source
(mission.reel_feedback).

Invariants (core.invariants, checked by PlantSimulator after every step): a state not finite,
a tether length <= 0 or a reel length outside the reel's limits (and a margin) stops the plant:
it publishes nothing more (that state neither), holds the reel, logs and reports it (`plant:
reel` ERROR, invalid_state) and the mission ends (status invalid_state).

summary_file (any mode): at exit the plant writes its mission summary (flight.plant
PlantSimulator.summary) and its counters there as JSON; halt_on_release stops stepping after
the first state published without the capsule (as the one-process runner does).
"""

from __future__ import annotations

import json
import math
import time

from geometry_msgs.msg import PointStamped, Vector3Stamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker

from tether_deployer_msgs.msg import ReelCommand, Separation, TetherState

from ..core.reel import MODE_BRAKE, MODE_HOLD, MODE_RATE, ReelLimits
from ..flight.plant import STATUS_OVER_THE_TOP, PlantSimulator
from ..jsonable import to_json
from ..mission.commands import CommandGate, ReelWatchdog
from ..mission.lockstep import RESEND, STEP_UNANSWERED, LockstepProtocol
from ..mission.reel_feedback import ACCEPTED, ANCHORED, REFUSED, ReelFeedback, ReelSample
from ..mission.separation import PublishedState, SeparationInterlock, SeparationRequest
from .diagnostics import ERROR, OK, WARN, Diagnostics, Throttle, diagnostic_status
from .joint_states import (
    JOINT_STATE_SUB_QOS,
    JOINT_STATES_TOPIC,
    JointMap,
    WithMessageInfo,
    read_joint,
)
from .params import declare_parameters, mission_keys
from .runtime import run_node, stamp_to_ns
from .sensors import SensorPublisher
from .shape import set_tether_marker, tether_marker
from .topics import (
    CAPSULE_POSITION_TOPIC,
    CLOCK_QOS,
    CLOCK_TOPIC,
    COMMAND_QOS,
    COMMAND_TOPIC,
    LOCKSTEP,
    LOCKSTEP_REACH_STEPS,
    ORBITAL_FRAME,
    SEPARATION_QOS,
    SEPARATION_TOPIC,
    SHAPE_QOS,
    STATE_QOS,
    STATE_TOPIC,
    TENSION_TOPIC,
    TETHER_SHAPE_TOPIC,
)
from .validation import check_finite

PLANT_KEYS = mission_keys("plant")  # what the plant takes of a MissionConfig (parameters.yaml)


SEQUENCE_UNSUPPORTED = 2**64 - 1  # rmw: RMW_MESSAGE_INFO_SEQUENCE_NUMBER_UNSUPPORTED
REEL_KEYS = {"reel_rate_max_mps", "reel_accel_max_mps2", "reel_length_min_m", "reel_length_max_m"}
REEL_MODEL, REEL_JOINT_STATES = "model", "joint_states"
REEL_SOURCES = (REEL_MODEL, REEL_JOINT_STATES)
LOCKSTEP_POLL_S = 0.02  # wall period of the lockstep start / resend check
AUX_MATCH_REFRESH_S = 0.05  # wall period of asking the viewer topics for subscribers


class PlantNode(Node):
    """See the module docstring. record: flight.plant.PlantSimulator's (True: every sample for
    sim.result(); "summary": bounded memory, for sim.summary())."""

    NODE_NAME = "plant"

    def __init__(self, *, record: bool | str = False, node_name: str = NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = declare_parameters(self, self.NODE_NAME)  # parameters.yaml
        self.params.on_change(self._on_params)
        self.time_mode = self.params["time_mode"]
        self.lockstep = self.time_mode == LOCKSTEP
        self.summary_file = self.params["summary_file"]
        if self.summary_file and not record:
            record = "summary"
        # Lockstep releases at the named state, however late its Separation comes: keep as many
        # states as the release logic may be behind (its age is wall-clock lag, not staleness).
        self.sim = PlantSimulator(self.params.mission_config(), record=record,
                                  history=LOCKSTEP_REACH_STEPS if self.lockstep else 256)
        self._t_end = self.sim.time_limit_s
        self.published = {"state": 0, "capsule_position": 0, "tension": 0, "clock": 0,
                          "shape": 0}
        self.rejected_commands = 0  # stale / repeated sequence, or not answering the awaited state
        self.invalid_commands = 0  # non-finite rate or unknown mode: held
        self.clamped_commands = 0  # beyond the reel's rate limit: clamped
        self.rejected_separations = 0
        self.saturated_steps = 0
        self.slack_steps = 0
        self.slack_episodes: list[dict] = []  # start of each slack episode (alpha, rate, t)
        self._slack = False
        self.finished = False
        self._state_listeners = []
        self._event_listeners = []
        dt = self.sim.dt
        self.command_gate = CommandGate(dt, self.params["command_stale_periods"])
        self.interlock = SeparationInterlock(
            dt, self.params["separation_alpha_tolerance_rad"],
            LOCKSTEP_REACH_STEPS if self.lockstep else self.params["separation_max_age_steps"])
        self._commanders_wall = 0.0  # next time the command topic's publishers are counted
        self.protocol = LockstepProtocol(self.params["lockstep_resends"],
                                         self.params["lockstep_resend_s"])
        self.watchdog = ReelWatchdog(self.params["command_timeout_periods"],
                                     self.params["command_timeout_s"], time.monotonic())
        self._throttle = Throttle(self.get_logger())

        state_qos = STATE_QOS[self.time_mode]
        self._state_pub = self.create_publisher(TetherState, STATE_TOPIC, state_qos)
        self._aux_every = self.params["aux_every_steps"]
        self._position_pub = self.create_publisher(PointStamped, CAPSULE_POSITION_TOPIC,
                                                   state_qos)
        self._tension_pub = self.create_publisher(Vector3Stamped, TENSION_TOPIC, state_qos)
        self._shape_pub = self.create_publisher(Marker, TETHER_SHAPE_TOPIC, SHAPE_QOS)
        sensor_cfg = self.params.mission_config()
        self.sensors = (SensorPublisher(self, sensor_cfg, state_qos)
                        if sensor_cfg.state_source != "truth" else None)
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
        self._shape_msg = tether_marker()
        self._clock_msg = Clock()
        self._aux_match_wall = 0.0  # next time the viewer topics' subscribers are counted
        self._aux_matched = [False, False, False, False]
        self._realtime_started = not self.params["realtime_wait_for_command"]

        if self.lockstep:
            self._timer = self.create_timer(LOCKSTEP_POLL_S, self._lockstep_tick)
        else:
            self._timer = self.create_timer(self.sim.dt / self.params["speedup"],
                                            self._realtime_tick)
        self.feedback_mode = self.params["reel_source"] == REEL_JOINT_STATES
        self._init_feedback()
        self.diagnostics_pub = Diagnostics(self, self.params["diagnostics_period_s"])
        self.get_logger().info(
            f"plant: model {self.sim.model}, dt {self.sim.dt:g} s, {self.time_mode}"
            + ("" if self.lockstep else f", speedup {self.params['speedup']:g}")
            + (f", reel from {JOINT_STATES_TOPIC} (joint "
               f"{self.params['reel_joint_name']!r})" if self.feedback_mode else ""))

    def _init_feedback(self) -> None:
        """Reel feedback (reel_source 'joint_states'): the checks and the bookkeeping."""
        p = self.params
        self.feedback = ReelFeedback(self.sim.reel.limits,
                                     p["reel_feedback_position_tolerance_m"], self.sim.dt)
        # a measured length may lie the position tolerance beyond a limit (core.invariants)
        self.sim.invariant_margin_m = max(self.sim.invariant_margin_m,
                                          p["reel_feedback_position_tolerance_m"])
        self.feedback_started = False
        self.feedback_lost = False
        self.feedback_gaps: list[dict] = []  # each loss: step, wall and simulated s, resync_m
        self.feedback_waits = 0  # lockstep: steps that waited for their sample
        self.feedback_resends = 0  # lockstep: states sent again while waiting for a sample
        self.samples_received = 0
        self.samples_used = 0  # distinct samples the steps were taken with
        self._joint_missing = 0  # JointStates without the reel joint
        self._feedback_wall = time.monotonic()  # wall time of the newest accepted sample
        self._answered = False  # lockstep: the awaited command came (or was given up on)
        self._wait_wall = 0.0  # lockstep: when the wait for the sample began
        self._resend_wall = 0.0  # lockstep: the last resend while waiting
        self._used_stamp: int | None = None
        self._lost_at: dict | None = None
        self._start_refusal = ""
        self.joint_publishers = 0  # publishers counted on /joint_states (every 50 ms of wall)
        self.joint_publishers_max = 0
        self._joint_publishers_wall = 0.0
        if not self.feedback_mode:
            return
        self.joint = JointMap(p["reel_joint_type"], p["spool_radius_m"],
                              p["joint_position_offset_m"])
        self.create_subscription(JointState, JOINT_STATES_TOPIC,
                                 WithMessageInfo(self._on_joint_state),
                                 JOINT_STATE_SUB_QOS[self.time_mode])

    @property
    def watchdog_holding(self) -> bool:
        return self.watchdog.holding

    @property
    def watchdog_trips(self) -> int:
        return self.watchdog.trips

    # -- hooks for the in-process runner -------------------------------------------------------
    def add_state_listener(self, callback) -> None:
        """callback(TetherState) after every published state."""
        self._state_listeners.append(callback)

    def halt(self) -> None:
        """Stop stepping (the plant still answers nothing more; used at the end of a run)."""
        self.finished = True

    # -- diagnostics -----------------------------------------------------------------------------
    def diagnostics(self) -> list:
        s = self.sim
        name = self.get_name()
        if s.violation is not None:
            level, text = ERROR, f"impossible state: stepping stopped, reel held: {s.violation}"
        elif self.watchdog_holding:
            level, text = WARN, "watchdog: no valid reel command, reel held"
        elif s.saturated:
            level, text = WARN, "reel saturated (rate, acceleration or length limit)"
        else:
            level, text = OK, "reel holding" if s.reel.holding else "reel following commands"
        reel = diagnostic_status(f"{name}: reel", level, text, {
            "step": s.step_index, "reel_rate_mps": s.reel_rate_mps,
            "reel_length_m": s.reel_length_m, "holding": s.reel.holding,
            "saturated_now": s.saturated, "saturated_steps": self.saturated_steps,
            "clamped_commands": self.clamped_commands, "watchdog_trips": self.watchdog_trips,
            "watchdog_holding": self.watchdog_holding,
            "missed_steps": self.protocol.missed_steps,
            "command_timeout_periods": self.params["command_timeout_periods"],
            "invalid_state": s.violation or ""})
        first = self.slack_episodes[0] if self.slack_episodes else None
        tether = diagnostic_status(
            f"{name}: tether", WARN if self._slack else OK,
            "tether slack" if self._slack else ("taut" if s.attached else "capsule released"), {
                "tension_n": s.tension_n, "slack_now": self._slack,
                "slack_steps": self.slack_steps, "slack_episodes": len(self.slack_episodes),
                "first_slack_alpha_deg": (first["alpha_deg"] if first else ""),
                "capsule_attached": s.attached, "status": s.status})
        bad = self.rejected_commands + self.invalid_commands + self.rejected_separations
        inputs = diagnostic_status(
            f"{name}: inputs", WARN if self.invalid_commands or self.rejected_separations else OK,
            f"{bad} messages refused" if bad else "all messages valid", {
                "rejected_commands": self.rejected_commands,
                "invalid_commands": self.invalid_commands,
                "rejected_separations": self.rejected_separations,
                "state_resends": self.protocol.resends,
                "last_separation_refusal": self.interlock.last_reason})
        release = diagnostic_status(
            f"{name}: release", OK, "attached" if s.attached else "capsule released", {
                "released": not s.attached,
                "release_step": s.release_info["step"] if s.release_info else "",
                "finished": self.finished})
        out = [reel, tether, inputs, release]
        if self.feedback_mode:
            out.append(self._feedback_status(name))
        return out

    def feedback_figures(self) -> dict:
        """The reel feedback's counters (reel_source 'joint_states')."""
        f = self.feedback
        gaps = self.feedback_gaps
        return {
            "samples_received": self.samples_received, "samples_accepted": f.accepted,
            "samples_used": self.samples_used, "duplicates": f.duplicates,
            "refused": dict(f.refused), "reanchors": f.reanchors,
            "publishers": self.joint_publishers, "publishers_max": self.joint_publishers_max,
            "joint_missing": self._joint_missing, "lost_now": self.feedback_lost,
            "gaps": len(gaps), "gap_total_s": sum(g["wall_s"] for g in gaps),
            "gap_max_s": max((g["wall_s"] for g in gaps), default=0.0),
            "gap_episodes": list(gaps), "waits": self.feedback_waits,
            "resends_waiting": self.feedback_resends, "last_refusal": f.last_reason}

    def _feedback_status(self, name: str):
        f = self.feedback
        if self.feedback_lost:
            age = time.monotonic() - self._feedback_wall
            level, text = ERROR, (f"reel feedback lost for {age:.2f} s: "
                                  + ("waiting for the sample" if self.lockstep
                                     else "tether/state withheld, reel held"))
        elif not self.feedback_started:
            level, text = WARN, "waiting for reel feedback" + (
                f": {self._start_refusal}" if self._start_refusal else "")
        elif self._count_joint_publishers(report=False) > 1 or f.refused["source"]:
            level, text = WARN, (f"{self.joint_publishers} publishers on {JOINT_STATES_TOPIC} "
                                 f"({f.refused['source']} samples of another source refused): "
                                 "following the reel's own stream")
        else:
            level, text = OK, "reel feedback valid"
        newest = f.newest
        fig = self.feedback_figures()
        fig.pop("gap_episodes")
        fig["refused"] = sum(f.refused.values())
        return diagnostic_status(f"{name}: reel feedback", level, text, {
            **fig, **{f"refused_{k}": v for k, v in f.refused.items()},
            "started": self.feedback_started,
            "newest_stamp_s": newest.stamp_ns * 1e-9 if newest else "",
            "newest_length_m": newest.length_m if newest else "",
            "newest_rate_mps": newest.rate_mps if newest else "",
            "last_resync_m": self.feedback_gaps[-1]["resync_m"] if self.feedback_gaps else ""})

    def add_event_listener(self, callback) -> None:
        """callback(event) on 'released' and 'finished' (time limit or over the top)."""
        self._event_listeners.append(callback)

    # -- parameters ------------------------------------------------------------------------------
    def _on_params(self, changed: set[str]) -> None:
        if "diagnostics_period_s" in changed:
            self.diagnostics_pub.set_period(self.params["diagnostics_period_s"])
        if changed & REEL_KEYS:
            self.sim.reel.limits = ReelLimits.from_config(self.params.mission_config())
            self.feedback.limits = self.sim.reel.limits  # the samples' checks follow them
        self.protocol.resends_allowed = self.params["lockstep_resends"]
        self.protocol.resend_s = self.params["lockstep_resend_s"]
        self.watchdog.timeout_periods = self.params["command_timeout_periods"]
        self.watchdog.timeout_s = self.params["command_timeout_s"]
        if "command_stale_periods" in changed:
            self.command_gate.stale_periods = self.params["command_stale_periods"]
        if "speedup" in changed and not self.lockstep:
            self._timer.cancel()
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(self.sim.dt / self.params["speedup"],
                                            self._realtime_tick)

    # -- publishing ------------------------------------------------------------------------------
    def _publish(self) -> None:
        s = self.sim
        m = self._state_msg
        fill_state(m, s)
        if self.sensors is not None:  # the readings due by now, before the state
            self.sensors.publish(s)
        self._state_pub.publish(m)
        self.published["state"] += 1
        if s.step_index % self._aux_every == 0 or not s.attached:
            self._publish_aux(s, m)
        if s.saturated or s.tension_n <= 0.0 or self._slack:  # else _watch has nothing to do
            self._watch(s)
        for callback in self._state_listeners:
            callback(m)
        if not s.attached and self.params["halt_on_release"] and not self.finished:
            self.finished = True
            self.get_logger().info(f"capsule released: stepping stops at step {s.step_index}")
            self._notify("finished")

    def _publish_aux(self, s, m: TetherState) -> None:
        """The viewer topics and /clock, which the control loop itself does not need.

        Each goes out only while it has a subscriber: a volatile topic nobody is matched to
        would drop the sample anyway, and building and serializing it for nobody cost a few per
        cent of the lockstep loop (counted in `published` only when sent). The subscriber
        counts are asked again every AUX_MATCH_REFRESH_S of wall time (a count is about a
        microsecond, a lockstep step about 70)."""
        now = time.monotonic()
        if now >= self._aux_match_wall:
            self._aux_match_wall = now + AUX_MATCH_REFRESH_S
            self._aux_matched = [pub is not None and pub.get_subscription_count() > 0
                                 for pub in (self._position_pub, self._tension_pub,
                                             self._clock_pub, self._shape_pub)]
        position, tension, clock, shape = self._aux_matched
        for matched, pub, msg, vector, values, key in (
                (position, self._position_pub, self._position_msg, "point",
                 s.capsule_position_m, "capsule_position"),
                (tension, self._tension_pub, self._tension_msg, "vector", s.tension_vector_n,
                 "tension")):
            if matched:
                msg.header.stamp = m.header.stamp
                xyz = getattr(msg, vector)
                xyz.x, xyz.y, xyz.z = values()
                pub.publish(msg)
                self.published[key] += 1
        if clock:
            self._clock_msg.clock = m.header.stamp
            self._clock_pub.publish(self._clock_msg)
            self.published["clock"] += 1
        if shape and (s.attached or self._shape_msg.action == Marker.ADD):
            # After the release the model has no tether left to draw: the strip is deleted.
            set_tether_marker(self._shape_msg, m.header.stamp,
                              s.tether_shape_m() if s.attached else None)
            self._shape_pub.publish(self._shape_msg)
            self.published["shape"] += 1

    def _watch(self, s) -> None:
        """Saturation and slack bookkeeping, for the diagnostics."""
        if s.saturated:
            self.saturated_steps += 1
        if s.attached and s.tension_n <= 0.0:
            self.slack_steps += 1
            if not self._slack:
                self._slack = True
                episode = {"step": s.step_index, "time_s": s.t,
                           "alpha_deg": math.degrees(s.alpha_rad),
                           "alpha_rate_rad_s": s.alpha_rate_rad_s}
                self.slack_episodes.append(episode)
                self._throttle.warning("slack", (
                    f"tether slack at step {s.step_index}: alpha {episode['alpha_deg']:.1f} "
                    f"deg, alpha_rate {s.alpha_rate_rad_s:.2e} rad/s"))
        elif self._slack:
            self._slack = False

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
        protocol = self.protocol
        if not protocol.started:
            if (self._state_pub.get_subscription_count()
                    >= self.params["lockstep_wait_subscribers"]
                    and self.count_publishers(COMMAND_TOPIC) >= 1
                    and (not self.feedback_mode or self._feedback_ready())):
                self._publish()
                protocol.published(time.monotonic(), self._done())
            return
        if self.feedback_mode and self._answered:
            self._wait_for_sample()
            return
        action = protocol.tick(time.monotonic())
        if action == RESEND:
            self._state_pub.publish(self._state_msg)
        elif action == STEP_UNANSWERED:  # the last command held over the step
            self.watchdog.period_without_command()
            self._watchdog_check()
            self._step_and_publish()

    def _watchdog_check(self) -> None:
        if self.watchdog.tripped(None if self.lockstep else time.monotonic()):
            self.sim.command_hold(record=False)
            self.get_logger().warning(
                f"watchdog: no valid reel command for {self.watchdog.unanswered} control "
                f"periods at step {self.sim.step_index}: holding the reel")
            self.diagnostics_pub.publish()

    def _step_and_publish(self) -> None:
        self.protocol.stepped()
        if self.finished:  # _done() was asked after the last publish; nothing changed since
            return
        if self.feedback_mode:  # the step waits for the sample answering the command
            self._answered = True
            self._wait_wall = self._resend_wall = time.monotonic()
            self._try_feedback_step()
            return
        if self._step():
            self._publish()
            self.protocol.published(time.monotonic(), self._done())

    def _step(self, reel_motion: tuple[float, float] | None = None) -> bool:
        """One plant step; False if it left the plant in an impossible state (core.invariants):
        then the plant stops stepping, holds the reel, reports (log, /diagnostics ERROR) and
        publishes nothing more (the impossible state neither)."""
        sim = self.sim
        sim.step(reel_motion=reel_motion)
        if sim.violation is None:
            return True
        self.finished = True
        sim.command_hold(record=False)
        self.protocol.published(time.monotonic(), True)  # nothing more to wait for
        self.get_logger().error(f"impossible plant state: stepping stops, reel held: "
                                f"{sim.violation}")
        self.diagnostics_pub.publish()
        self._notify("finished")
        return False

    # -- reel feedback -------------------------------------------------------------------------
    def _next_stamp_ns(self) -> int:
        return round((self.sim.step_index + 1) * self.sim.dt * 1e9)

    def _try_feedback_step(self) -> None:
        """Lockstep: step once the sample stamped t_k + dt (the answer to command k) is in."""
        if not self._answered or self.finished:
            return
        sample = self.feedback.at(self._next_stamp_ns())
        if sample is None:
            return
        if self._wait_wall and time.monotonic() - self._wait_wall > LOCKSTEP_POLL_S:
            self.feedback_waits += 1
        self._answered = False
        self._used(sample)
        if self._step((sample.length_m, sample.rate_mps)):
            self._publish()
            self.protocol.published(time.monotonic(), self._done())

    def _wait_for_sample(self) -> None:
        """Lockstep, waiting for the sample: resend the state (a restarted driver learns where
        the plant is), report the loss after reel_feedback_timeout_s."""
        now = time.monotonic()
        if not self.feedback_lost and now - max(self._feedback_wall, self._wait_wall) > \
                self.params["reel_feedback_timeout_s"]:
            self._lose_feedback()
        if now - self._resend_wall > self.params["lockstep_resend_s"]:
            self._resend_wall = now
            self.feedback_resends += 1
            self._state_pub.publish(self._state_msg)

    def _used(self, sample: ReelSample) -> None:
        if sample.stamp_ns != self._used_stamp:
            self._used_stamp = sample.stamp_ns
            self.samples_used += 1

    def _feedback_ready(self) -> bool:
        """A sample that agrees with the reel length the mission starts from."""
        if self.feedback_started:
            return True
        newest = self.feedback.newest
        if newest is None:
            return False
        if self.lockstep and abs(newest.stamp_ns - round(self.sim.t * 1e9)) > 1000:
            self._start_refusal = (f"newest sample stamped {newest.stamp_ns * 1e-9:.6f} s, the "
                                   f"mission starts at {self.sim.t:.6f} s")
            return False
        off = newest.length_m - self.sim.reel_length_m
        if abs(off) > self.params["reel_feedback_start_tolerance_m"]:
            self._start_refusal = (f"reel at {newest.length_m:.3f} m, the mission starts at "
                                   f"{self.sim.reel_length_m:.3f} m (joint_position_offset_m?)")
            self._throttle.warning("start", f"reel feedback: {self._start_refusal}")
            return False
        self.feedback_started = True
        self._start_refusal = ""
        self.get_logger().info(f"reel feedback: reel at {newest.length_m:.3f} m, starting")
        return True

    def _lose_feedback(self) -> None:
        self.feedback_lost = True
        self.feedback.lose()  # the next reachable sample re-anchors (a restarted driver too)
        self._lost_at = {"step": self.sim.step_index, "time_s": self.sim.t,
                         "wall": self._feedback_wall}
        self.get_logger().error(
            f"reel feedback lost: no valid {JOINT_STATES_TOPIC} sample for "
            f"{time.monotonic() - self._feedback_wall:.2f} s at step {self.sim.step_index}: "
            + ("waiting for it" if self.lockstep else "tether/state withheld, reel held"))
        self.diagnostics_pub.publish()

    def _regain_feedback(self, sample: ReelSample) -> None:
        self.feedback_lost = False
        lost = self._lost_at or {"step": self.sim.step_index, "time_s": self.sim.t,
                                 "wall": self._feedback_wall}
        resync = 0.0 if self.lockstep else sample.length_m - self.sim.reel_length_m
        gap = {"from_step": lost["step"], "to_step": self.sim.step_index,
               "wall_s": time.monotonic() - lost["wall"],
               "simulated_s": self.sim.t - lost["time_s"], "resync_m": resync}
        self.feedback_gaps.append(gap)
        self.get_logger().warning(
            f"reel feedback back at step {self.sim.step_index} after {gap['wall_s']:.2f} s"
            + ("" if self.lockstep else f" (reel length resynced by {resync:+.3f} m)"))
        self.diagnostics_pub.publish()

    def _count_joint_publishers(self, report: bool = True) -> int:
        """The publishers on /joint_states, counted again every AUX_MATCH_REFRESH_S of wall
        time; a second one is reported when it appears (log; report: /diagnostics at once)."""
        now = time.monotonic()
        if now >= self._joint_publishers_wall:
            self._joint_publishers_wall = now + AUX_MATCH_REFRESH_S
            count, before = self.count_publishers(JOINT_STATES_TOPIC), self.joint_publishers
            self.joint_publishers = count
            self.joint_publishers_max = max(self.joint_publishers_max, count)
            if count > 1 and count > before:
                self.get_logger().warning(
                    f"{count} publishers on {JOINT_STATES_TOPIC}: only the reel's own stream "
                    "(its publication sequence numbers) is taken, the others' samples refused")
                if report:
                    self.diagnostics_pub.publish()
        return self.joint_publishers

    def _on_joint_state(self, msg: JointState, info: dict) -> None:
        self.samples_received += 1
        joint = read_joint(msg, self.params["reel_joint_name"])
        if joint is None:
            self._joint_missing += 1
            self._throttle.warning("joint", f"{JOINT_STATES_TOPIC}: no joint "
                                            f"{self.params['reel_joint_name']!r}")
            return
        position, velocity = joint
        stamp_ns = stamp_to_ns(msg.header.stamp)
        newest = self.feedback.newest
        if not math.isfinite(velocity) and newest is not None and stamp_ns > newest.stamp_ns:
            # no velocity given: the difference of the positions
            length = self.joint.to_reel(position, 0.0)[0]
            rate = (length - newest.length_m) / ((stamp_ns - newest.stamp_ns) * 1e-9)
        else:
            length, rate = self.joint.to_reel(position, velocity)
        sequence = info.get("publication_sequence_number")  # the publisher's own count
        if sequence is not None and not 0 < sequence < SEQUENCE_UNSUPPORTED:
            sequence = None  # the rmw gives none
        kind, reason = self.feedback.offer(ReelSample(stamp_ns, length, rate),
                                           round(self.sim.t * 1e9), sequence,
                                           self._count_joint_publishers())
        if kind == REFUSED:
            self._throttle.warning("feedback", f"reel feedback sample refused: {reason}")
            return
        if kind not in (ACCEPTED, ANCHORED):
            return  # a duplicate
        self._feedback_wall = time.monotonic()
        if self.feedback_lost:
            self._regain_feedback(self.feedback.newest)
        if self.lockstep:
            self._try_feedback_step()

    def _realtime_feedback_step(self) -> None:
        """Realtime: step with the newest sample, extrapolated within its bound; while the
        feedback is lost, with the reel held where it was, and no tether/state."""
        if not self._feedback_ready():
            return
        lost = time.monotonic() - self._feedback_wall > self.params["reel_feedback_timeout_s"]
        if lost and not self.feedback_lost:
            self._lose_feedback()
        sim = self.sim
        if self.feedback_lost:
            motion = (sim.reel_length_m, 0.0)
        else:
            horizon = self.params["reel_feedback_extrapolation_periods"] * sim.dt
            motion = self.feedback.estimate(self._next_stamp_ns(), horizon)
            self._used(self.feedback.newest)
        if not self._step(motion):
            return
        if self.feedback_lost:
            self._publish_clock()
        else:
            self._publish()

    def _publish_clock(self) -> None:
        if self._clock_pub is not None:
            stamp = self._clock_msg.clock
            stamp.sec, stamp.nanosec = divmod(int(self.sim.t * 1e9 + 0.5), 1_000_000_000)
            self._clock_pub.publish(self._clock_msg)
            self.published["clock"] += 1

    # -- the mission record ----------------------------------------------------------------------
    def mission_record(self) -> dict:
        """The mission summary (PlantSimulator.summary) and this plant's counters."""
        s = self.sim
        out = s.summary()
        out.update({
            "control_steps": s.step_index, "rejected_commands": self.rejected_commands,
            "state_resends": self.protocol.resends, "messages_by_topic": dict(self.published),
            "reel_source": self.params["reel_source"], "time_mode": self.time_mode,
            "finished": self.finished,
            "faults": {
                "watchdog_trips": self.watchdog_trips,
                "missed_steps": self.protocol.missed_steps,
                "invalid_commands": self.invalid_commands,
                "clamped_commands": self.clamped_commands,
                "rejected_separations": self.rejected_separations,
                "saturated_steps": self.saturated_steps, "slack_steps": self.slack_steps,
                "slack_episodes": list(self.slack_episodes),
                "invalid_state": s.violation},
        })
        if self.feedback_mode:
            out["reel_feedback"] = self.feedback_figures()
        return out

    def destroy_node(self):
        if self.summary_file:
            try:
                with open(self.summary_file, "w") as f:
                    json.dump(to_json(self.mission_record()), f, indent=1)
            except OSError as exc:
                self.get_logger().error(f"summary_file {self.summary_file}: {exc}")
        return super().destroy_node()

    # -- real time -------------------------------------------------------------------------------
    def _realtime_tick(self) -> None:
        if self.finished:
            return
        if not self._realtime_started:
            if self.published["state"]:
                self._state_pub.publish(self._state_msg)  # the first state, again
            else:
                self._publish()
            return
        self._watchdog_check()
        self.watchdog.period_without_command()  # reset by the next valid command
        if self._done():
            return
        if self.feedback_mode:
            self._realtime_feedback_step()
            return
        if self._step():
            self._publish()

    # -- subscriptions -----------------------------------------------------------------------------
    def _on_command(self, msg: ReelCommand) -> None:
        # Every field read once (each is a property of the generated message): this is the
        # lockstep loop's hot path.
        sequence, mode, sim = msg.sequence, msg.mode, self.sim
        now = time.monotonic()
        if now >= self._commanders_wall:
            self._commanders_wall = now + AUX_MATCH_REFRESH_S
            self.command_gate.commanders = self.count_publishers(COMMAND_TOPIC)
        refused = self.command_gate.check(stamp_to_ns(msg.header.stamp), sequence,
                                          round(sim.t * 1e9))
        if refused:
            self._throttle.warning("refused", f"reel command {sequence} refused: {refused}")
        elif self.lockstep and not self.protocol.answers(msg.state_step, sim.step_index):
            refused = "answers a state already stepped past"  # a resend's second answer: normal
        if refused:
            self.rejected_commands += 1
            if mode == MODE_HOLD and sim.attached:
                # A hold is always safe (a deactivated controller's last word): applied now, the
                # next valid command overrides it; a lockstep step still waits for its answer.
                sim.command_hold(record=False)
            return
        rate = msg.reel_rate_mps
        if mode == MODE_RATE and math.isfinite(rate):  # the swing law's: nearly every command
            if sim.command_rate(rate):
                self.clamped_commands += 1
                self._throttle.warning("clamp", (
                    f"reel command {rate:g} m/s beyond the reel's limit "
                    f"{sim.reel.limits.rate_max_mps:g} m/s: clamped"))
        elif mode == MODE_HOLD:
            sim.command_hold()
        elif (mode == MODE_BRAKE and sim.model == "full"
              and math.isfinite(force := msg.brake_force_n) and force >= 0.0):
            sim.command_brake(force)
        else:
            self.invalid_commands += 1
            self._throttle.warning("invalid", (
                f"invalid reel command (mode {mode}, reel_rate_mps {rate}, "
                f"brake_force_n {msg.brake_force_n}, model {sim.model}): holding the reel"))
            sim.command_hold(record=False)
        self._realtime_started = True
        if self.watchdog.valid_command(now):  # a valid command: the watchdog starts again
            self.get_logger().info(f"reel commands resumed at step {sim.step_index}")
            self.diagnostics_pub.publish()
        if self.lockstep:
            self._step_and_publish()

    def _published_state(self, step: int) -> PublishedState | None:
        return self.sim.published_state(step) if step <= self.sim.step_index else None

    def _on_separation(self, msg: Separation) -> None:
        sim = self.sim
        if not sim.attached:
            return
        request = SeparationRequest(stamp_to_ns(msg.header.stamp), msg.true_anomaly_rad,
                                    msg.alpha_rad, msg.alpha_rate_rad_s, msg.length_m)
        reason = check_finite(msg, SEPARATION_FLOATS)
        at_step = None
        if reason is None:
            current = PublishedState(sim.step_index, sim.true_anomaly_rad, sim.alpha_rad,
                                     sim.alpha_rate_rad_s, sim.length_m)
            at_step, reason = self.interlock.check(request, sim.attached, self._published_state,
                                                   current, release_now=not self.lockstep)
            reason = reason or None
        if reason is not None:
            self.rejected_separations += 1
            self.get_logger().error(f"separation refused: {reason}")
            self.diagnostics_pub.publish()
            return
        record = sim.release(at_step=at_step)
        self.get_logger().info(
            f"capsule released at step {record['step']}, t = {record['time_s']:.1f} s, "
            f"true anomaly {record['theta_rad']:.4f} rad, alpha {record['alpha_rad']:.2e} rad, "
            f"amplitude {record['amplitude_deg']:.2f} deg, perigee altitude "
            f"{record['perigee_altitude_m'] / 1e3:.1f} km")
        self._notify("released")
        self.diagnostics_pub.publish()


def fill_state(m: TetherState, s: PlantSimulator) -> None:
    """The plant's current sample into m (frame_id is left as it is: set it once)."""
    stamp = m.header.stamp  # simulated time, to the nanosecond
    stamp.sec, stamp.nanosec = divmod(int(s.t * 1e9 + 0.5), 1_000_000_000)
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


SEPARATION_FLOATS = ("true_anomaly_rad", "alpha_rad", "alpha_rate_rad_s", "length_m",
                     "amplitude_rad", "delta_h_m", "perigee_radius_m", "perigee_altitude_m")


def main(args=None) -> int:
    return run_node(PlantNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
