"""The plant node's behaviour without ROS: PlantCore (nodes.plant is its ROS side).

The tethered system (flight.plant.PlantSimulator) and its reel, stepped as the plant node steps
it; every method takes the wall time (time.monotonic() of the node, s) and a received message
as plain data and returns the actions (onboard.actions) in order.

time_mode 'lockstep': state k is published, the plant waits for the ReelCommand with
state_step == k, holds it over one control period, steps and publishes state k + 1. The first
state goes out once the node's peers are up (tether/state has lockstep_wait_subscribers
subscribers and reel/command a publisher: the node says so, peers_ready) and, with reel
feedback, a sample agrees with the initial reel length. A Separation is applied at the state it
was decided on (its stamp), whenever it arrives, so the mission is deterministic. time_mode
'realtime': the plant steps on the node's wall timer (realtime_tick) and applies commands on
arrival (zero-order hold); with realtime_wait_for_command the first state is sent again every
period until a valid command answers it.

Reel watchdog (both modes): no valid reel command for command_timeout_periods control periods
holds the reel (brake, as MODE_HOLD) until valid commands return. realtime: counted in plant
steps since the last valid command (simulated time), and at least command_timeout_s of wall
time. lockstep: a state not answered within lockstep_resend_s (wall) is published again, up to
lockstep_resends times; then the plant steps without an answer (the last command held) and
counts a missed step (mission.lockstep); command_timeout_periods missed steps in a row hold the
reel. So a given fault pattern gives the same simulated mission however slow the answers are.

The command policy after the gate (mission.commands.CommandGate: fresh, ordered, one
commander): a refused hold is still applied; a non-finite rate, a brake force that is not
finite and >= 0 (or MODE_BRAKE with the reduced model, which has no tension to slip against) or
an unknown mode holds the reel; a rate beyond the reel's limit is clamped (counted, reported).
A Separation is carried out only if mission.separation.SeparationInterlock agrees.

Reel feedback (reel_source 'joint_states', docs/hil.md): the reel length and rate come from
the reel's joint samples (on_joint_sample), checked by mission.reel_feedback.ReelFeedback. The
plant starts once a sample agrees with its initial reel length
(reel_feedback_start_tolerance_m). lockstep: the plant steps from t_k once it has the command
answering state k (or has given up on it) and the sample stamped t_k + dt; while it waits it
sends state k again every lockstep_resend_s; no sample for reel_feedback_timeout_s (wall) is
reported as lost, and the mission goes on, unchanged, when it comes. realtime: each step uses
the newest sample, extrapolated with its rate for at most reel_feedback_extrapolation_periods
control periods and held from there. Lost (realtime): the plant goes on stepping with the reel
held where it was last estimated, publishes /clock but no tether/state until samples return;
the first one re-anchors the reel length (the gap's resync_m).

Invariants (core.invariants, checked by PlantSimulator after every step): an impossible state
stops the plant: it publishes nothing more (that state neither), holds the reel, logs and
reports it and the mission ends. Slack and saturation are counted for the diagnostics (a slack
episode: its first step, time, alpha and alpha_rate).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ..core.reel import LIMIT_KEYS, MODE_BRAKE, MODE_HOLD, MODE_RATE, ReelLimits
from ..flight.plant import STATUS_OVER_THE_TOP, PlantSimulator
from ..jsonable import to_json
from ..mission.commands import CommandGate, ReelWatchdog
from ..mission.lockstep import RESEND as PROTOCOL_RESEND
from ..mission.lockstep import STEP_UNANSWERED, LockstepProtocol
from ..mission.reel_feedback import ACCEPTED, ANCHORED, REFUSED, ReelFeedback, ReelSample
from ..mission.separation import PublishedState, SeparationInterlock, SeparationRequest
from .actions import (
    CLOCK,
    DIAG_ERROR,
    DIAG_OK,
    DIAG_WARN,
    ERROR,
    INFO,
    PUBLISH,
    REPORT,
    RESEND,
    WARNING,
    Event,
    Log,
    Status,
)

LOCKSTEP_POLL_S = 0.02  # wall period of the node's lockstep tick (start, resend check)
SEQUENCE_UNSUPPORTED = 2**64 - 1  # rmw: RMW_MESSAGE_INFO_SEQUENCE_NUMBER_UNSUPPORTED


REEL_MODEL, REEL_JOINT_STATES = "model", "joint_states"  # reel_source: the reel's length from
REEL_SOURCES = (REEL_MODEL, REEL_JOINT_STATES)  # the model, or measured (/joint_states)


class CommandIn(NamedTuple):
    """A ReelCommand as plain data."""

    stamp_ns: int
    sequence: int
    state_step: int
    mode: int
    reel_rate_mps: float
    brake_force_n: float


class PlantCore:
    """See the module docstring. params: the node's parameter values by name (read when used,
    so the ones changeable at run time follow); history_steps: the published states kept for
    a Separation; separation_max_age_steps: the interlock's freshness bound."""

    def __init__(self, cfg, params, *, lockstep: bool, wall_s: float, record: bool | str = False,
                 history_steps: int = 256, separation_max_age_steps: int = 10):
        self.params = params
        self.lockstep = lockstep
        self.sim = PlantSimulator(cfg, record=record, history=history_steps)
        self._t_end = self.sim.time_limit_s
        self.rejected_commands = 0  # stale / repeated sequence, or not answering the awaited state
        self.invalid_commands = 0  # non-finite rate or unknown mode: held
        self.clamped_commands = 0  # beyond the reel's rate limit: clamped
        self.rejected_separations = 0
        self.saturated_steps = 0
        self.slack_steps = 0
        self.slack_episodes: list[dict] = []  # start of each slack episode (alpha, rate, t)
        self.slack = False
        self.finished = False
        self.states_published = 0
        dt = self.sim.dt
        self.command_gate = CommandGate(dt, params["command_stale_periods"])
        self.interlock = SeparationInterlock(dt, params["separation_alpha_tolerance_rad"],
                                             separation_max_age_steps)
        self.protocol = LockstepProtocol(params["lockstep_resends"], params["lockstep_resend_s"])
        self.watchdog = ReelWatchdog(params["command_timeout_periods"],
                                     params["command_timeout_s"], wall_s)
        self.realtime_started = not params["realtime_wait_for_command"]
        self.feedback_mode = params["reel_source"] == REEL_JOINT_STATES
        # reel feedback (reel_source 'joint_states'): the checks and the bookkeeping
        tolerance = params["reel_feedback_position_tolerance_m"]
        self.feedback = ReelFeedback(self.sim.reel.limits, tolerance, dt)
        # a measured length may lie the position tolerance beyond a limit (core.invariants)
        self.sim.invariant_margin_m = max(self.sim.invariant_margin_m, tolerance)
        self.feedback_started = False
        self.feedback_lost = False
        self.feedback_gaps: list[dict] = []  # each loss: step, wall and simulated s, resync_m
        self.feedback_waits = 0  # lockstep: steps that waited for their sample
        self.feedback_resends = 0  # lockstep: states sent again while waiting for a sample
        self.samples_received = 0
        self.samples_used = 0  # distinct samples the steps were taken with
        self.joint_missing = 0  # JointStates without the reel joint
        self.feedback_wall = wall_s  # wall time of the newest accepted sample
        self.joint_publishers = 0  # publishers counted on /joint_states
        self.joint_publishers_max = 0
        self._answered = False  # lockstep: the awaited command came (or was given up on)
        self._wait_wall = 0.0  # lockstep: when the wait for the sample began
        self._resend_wall = 0.0  # lockstep: the last resend while waiting
        self._used_stamp: int | None = None
        self._lost_at: dict | None = None
        self.start_refusal = ""
        self._sent_done: bool | None = None  # lockstep: a state to send, then awaited (False)
        self._out: list = []

    @property
    def watchdog_holding(self) -> bool:
        return self.watchdog.holding

    @property
    def watchdog_trips(self) -> int:
        return self.watchdog.trips

    def _take(self) -> list:
        out, self._out = self._out, []
        return out

    def halt(self) -> None:
        """Stop stepping (used at the end of a run)."""
        self.finished = True

    def sent(self, wall_s: float) -> None:
        """The node has sent the state PUBLISH asked for, at wall_s (after the step and the
        publishing): lockstep, the wait for its answer (and the resend clock) starts now."""
        if self._sent_done is not None:
            self.protocol.published(wall_s, self._sent_done)
            self._sent_done = None

    # -- inputs ----------------------------------------------------------------------------------
    def on_command(self, cmd: CommandIn, wall_s: float) -> list:
        """A ReelCommand (its publishers already counted into command_gate.commanders)."""
        sim, out, mode = self.sim, self._out, cmd.mode
        refused = self.command_gate.check(cmd.stamp_ns, cmd.sequence, round(sim.t * 1e9))
        if refused:
            out.append(Log(WARNING, f"reel command {cmd.sequence} refused: {refused}", "refused"))
        elif self.lockstep and not self.protocol.answers(cmd.state_step, sim.step_index):
            refused = "answers a state already stepped past"  # a resend's second answer: normal
        if refused:
            self.rejected_commands += 1
            if mode == MODE_HOLD and sim.attached:
                # A hold is always safe (a deactivated controller's last word): applied now, the
                # next valid command overrides it; a lockstep step still waits for its answer.
                sim.command_hold(record=False)
            return self._take()
        rate = cmd.reel_rate_mps
        if mode == MODE_RATE and math.isfinite(rate):  # the swing law's: nearly every command
            if sim.command_rate(rate):
                self.clamped_commands += 1
                out.append(Log(WARNING, f"reel command {rate:g} m/s beyond the reel's limit "
                                        f"{sim.reel.limits.rate_max_mps:g} m/s: clamped", "clamp"))
        elif mode == MODE_HOLD:
            sim.command_hold()
        elif (mode == MODE_BRAKE and sim.model == "full"
              and math.isfinite(force := cmd.brake_force_n) and force >= 0.0):
            sim.command_brake(force)
        else:
            self.invalid_commands += 1
            out.append(Log(WARNING, f"invalid reel command (mode {mode}, reel_rate_mps {rate}, "
                                    f"brake_force_n {cmd.brake_force_n}, model {sim.model}): "
                                    "holding the reel", "invalid"))
            sim.command_hold(record=False)
        self.realtime_started = True
        if self.watchdog.valid_command(wall_s):  # a valid command: the watchdog starts again
            out += [Log(INFO, f"reel commands resumed at step {sim.step_index}"), REPORT]
        if self.lockstep:
            self._step_and_publish(wall_s)
        return self._take()

    def _published_state(self, step: int) -> PublishedState | None:
        return self.sim.published_state(step) if step <= self.sim.step_index else None

    def on_separation(self, request: SeparationRequest, reason: str | None) -> list:
        """A Separation (reason: why its fields are unusable, None if they are finite)."""
        sim = self.sim
        if not sim.attached:
            return []
        at_step = None
        if reason is None:
            current = PublishedState(sim.step_index, sim.true_anomaly_rad, sim.alpha_rad,
                                     sim.alpha_rate_rad_s, sim.length_m)
            at_step, reason = self.interlock.check(request, sim.attached, self._published_state,
                                                   current, release_now=not self.lockstep)
            reason = reason or None
        if reason is not None:
            self.rejected_separations += 1
            return [Log(ERROR, f"separation refused: {reason}"), REPORT]
        record = sim.release(at_step=at_step)
        return [Log(INFO, f"capsule released at step {record['step']}, t = "
                          f"{record['time_s']:.1f} s, true anomaly {record['theta_rad']:.4f} rad, "
                          f"alpha {record['alpha_rad']:.2e} rad, amplitude "
                          f"{record['amplitude_deg']:.2f} deg, perigee altitude "
                          f"{record['perigee_altitude_m'] / 1e3:.1f} km"),
                Event("released"), REPORT]

    # -- stepping --------------------------------------------------------------------------------
    def _publish(self) -> None:
        """A new state goes out; then the slack bookkeeping and halt_on_release."""
        self._out.append(PUBLISH)
        self.states_published += 1
        s = self.sim
        if s.saturated or s.tension_n <= 0.0 or self.slack:  # else _watch has nothing to do
            self._watch(s)
        if not s.attached and self.params["halt_on_release"] and not self.finished:
            self.finished = True
            self._out += [Log(INFO, f"capsule released: stepping stops at step {s.step_index}"),
                          Event("finished")]

    def _watch(self, s) -> None:
        """Saturation and slack bookkeeping, for the diagnostics."""
        if s.saturated:
            self.saturated_steps += 1
        if s.attached and s.tension_n <= 0.0:
            self.slack_steps += 1
            if not self.slack:
                self.slack = True
                episode = {"step": s.step_index, "time_s": s.t,
                           "alpha_deg": math.degrees(s.alpha_rad),
                           "alpha_rate_rad_s": s.alpha_rate_rad_s}
                self.slack_episodes.append(episode)
                self._out.append(Log(WARNING, (
                    f"tether slack at step {s.step_index}: alpha {episode['alpha_deg']:.1f} "
                    f"deg, alpha_rate {s.alpha_rate_rad_s:.2e} rad/s"), "slack"))
        elif self.slack:
            self.slack = False

    def _done(self) -> bool:
        """True once the time limit or over-the-top ends the mission (logged once)."""
        if not self.finished and (self.sim.t >= self._t_end
                                  or self.sim.status == STATUS_OVER_THE_TOP):
            self.finished = True
            reason = ("over the top" if self.sim.status == STATUS_OVER_THE_TOP
                      else "time limit")
            self._out += [Log(WARNING, f"mission ends ({reason}) at t = {self.sim.t:.1f} s"),
                          Event("finished")]
        return self.finished

    def lockstep_tick(self, wall_s: float, peers_ready: bool) -> list:
        """The node's lockstep poll (every LOCKSTEP_POLL_S): the start once the peers are
        ready, a resend or a step without an answer (mission.lockstep)."""
        protocol = self.protocol
        if not protocol.started:
            if peers_ready and (not self.feedback_mode or self._feedback_ready()):
                self._publish()
                self._sent_done = self._done()
            return self._take()
        if self.feedback_mode and self._answered:
            self._wait_for_sample(wall_s)
            return self._take()
        action = protocol.tick(wall_s)
        if action == PROTOCOL_RESEND:
            self._out.append(RESEND)
        elif action == STEP_UNANSWERED:  # the last command held over the step
            self.watchdog.period_without_command()
            self._watchdog_check(wall_s)
            self._step_and_publish(wall_s)
        return self._take()

    def realtime_tick(self, wall_s: float) -> list:
        """The node's realtime timer: one step (dt / speedup of wall time)."""
        if self.finished:
            return []
        if not self.realtime_started:
            if self.states_published:
                self._out.append(RESEND)  # the first state, again
            else:
                self._publish()
            return self._take()
        self._watchdog_check(wall_s)
        self.watchdog.period_without_command()  # reset by the next valid command
        if self._done():
            return self._take()
        if self.feedback_mode:
            self._realtime_feedback_step(wall_s)
        elif self._step(None, wall_s):
            self._publish()
        return self._take()

    def _watchdog_check(self, wall_s: float) -> None:
        if self.watchdog.tripped(None if self.lockstep else wall_s):
            self.sim.command_hold(record=False)
            self._out += [Log(WARNING, f"watchdog: no valid reel command for "
                                       f"{self.watchdog.unanswered} control periods at step "
                                       f"{self.sim.step_index}: holding the reel"), REPORT]

    def _step_and_publish(self, wall_s: float) -> None:
        self.protocol.stepped()
        if self.finished:  # _done() was asked after the last publish; nothing changed since
            return
        if self.feedback_mode:  # the step waits for the sample answering the command
            self._answered = True
            self._wait_wall = self._resend_wall = wall_s
            self._try_feedback_step(wall_s)
            return
        if self._step(None, wall_s):
            self._publish()
            self._sent_done = self._done()

    def _step(self, reel_motion: tuple[float, float] | None, wall_s: float) -> bool:
        """One plant step; False if it left the plant in an impossible state (core.invariants):
        then the plant stops stepping, holds the reel, reports (log, /diagnostics ERROR) and
        publishes nothing more (the impossible state neither)."""
        sim = self.sim
        sim.step(reel_motion=reel_motion)
        if sim.violation is None:
            return True
        self.finished = True
        sim.command_hold(record=False)
        self.protocol.published(wall_s, True)  # nothing more to wait for
        self._out += [Log(ERROR, f"impossible plant state: stepping stops, reel held: "
                                 f"{sim.violation}"), REPORT, Event("finished")]
        return False

    # -- reel feedback ---------------------------------------------------------------------------
    def _next_stamp_ns(self) -> int:
        return round((self.sim.step_index + 1) * self.sim.dt * 1e9)

    def count_joint_publishers(self, count: int, report: bool = True) -> list:
        """The publishers on /joint_states, counted by the node: a second one is reported when
        it appears (log; report: /diagnostics at once)."""
        before, self.joint_publishers = self.joint_publishers, count
        self.joint_publishers_max = max(self.joint_publishers_max, count)
        if count > 1 and count > before:
            return [Log(WARNING, f"{count} publishers on /joint_states: only the reel's own "
                                 "stream (its publication sequence numbers) is taken, the "
                                 "others' samples refused")] + ([REPORT] if report else [])
        return []

    def joint_missing_sample(self, joint_name: str) -> list:
        """A JointState without the reel joint."""
        self.samples_received += 1
        self.joint_missing += 1
        return [Log(WARNING, f"/joint_states: no joint {joint_name!r}", "joint")]

    def on_joint_sample(self, stamp_ns: int, length_m: float, rate_mps: float,
                        sequence: int | None, wall_s: float) -> list:
        """A reel sample (the joint in the reel's frame; rate NaN if the joint gave no
        velocity: then the difference of the positions). sequence: the publisher's own count
        (rmw message info; None or SEQUENCE_UNSUPPORTED if the rmw gives none)."""
        self.samples_received += 1
        newest = self.feedback.newest
        if not math.isfinite(rate_mps) and newest is not None and stamp_ns > newest.stamp_ns:
            rate_mps = (length_m - newest.length_m) / ((stamp_ns - newest.stamp_ns) * 1e-9)
        if sequence is not None and not 0 < sequence < SEQUENCE_UNSUPPORTED:
            sequence = None  # the rmw gives none
        kind, reason = self.feedback.offer(ReelSample(stamp_ns, length_m, rate_mps),
                                           round(self.sim.t * 1e9), sequence,
                                           self.joint_publishers)
        if kind == REFUSED:
            self._out.append(Log(WARNING, f"reel feedback sample refused: {reason}", "feedback"))
            return self._take()
        if kind not in (ACCEPTED, ANCHORED):
            return self._take()  # a duplicate
        self.feedback_wall = wall_s
        if self.feedback_lost:
            self._regain_feedback(self.feedback.newest, wall_s)
        if self.lockstep:
            self._try_feedback_step(wall_s)
        return self._take()

    def _try_feedback_step(self, wall_s: float) -> None:
        """Lockstep: step once the sample stamped t_k + dt (the answer to command k) is in."""
        if not self._answered or self.finished:
            return
        sample = self.feedback.at(self._next_stamp_ns())
        if sample is None:
            return
        if self._wait_wall and wall_s - self._wait_wall > LOCKSTEP_POLL_S:
            self.feedback_waits += 1
        self._answered = False
        self._used(sample)
        if self._step((sample.length_m, sample.rate_mps), wall_s):
            self._publish()
            self._sent_done = self._done()

    def _wait_for_sample(self, wall_s: float) -> None:
        """Lockstep, waiting for the sample: resend the state (a restarted driver learns where
        the plant is), report the loss after reel_feedback_timeout_s."""
        if not self.feedback_lost and wall_s - max(self.feedback_wall, self._wait_wall) > \
                self.params["reel_feedback_timeout_s"]:
            self._lose_feedback(wall_s)
        if wall_s - self._resend_wall > self.params["lockstep_resend_s"]:
            self._resend_wall = wall_s
            self.feedback_resends += 1
            self._out.append(RESEND)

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
            self.start_refusal = (f"newest sample stamped {newest.stamp_ns * 1e-9:.6f} s, the "
                                  f"mission starts at {self.sim.t:.6f} s")
            return False
        if abs(newest.length_m - self.sim.reel_length_m) > \
                self.params["reel_feedback_start_tolerance_m"]:
            self.start_refusal = (f"reel at {newest.length_m:.3f} m, the mission starts at "
                                  f"{self.sim.reel_length_m:.3f} m (joint_position_offset_m?)")
            self._out.append(Log(WARNING, f"reel feedback: {self.start_refusal}", "start"))
            return False
        self.feedback_started = True
        self.start_refusal = ""
        self._out.append(Log(INFO, f"reel feedback: reel at {newest.length_m:.3f} m, starting"))
        return True

    def _lose_feedback(self, wall_s: float) -> None:
        self.feedback_lost = True
        self.feedback.lose()  # the next reachable sample re-anchors (a restarted driver too)
        self._lost_at = {"step": self.sim.step_index, "time_s": self.sim.t,
                         "wall": self.feedback_wall}
        self._out += [Log(ERROR, (
            f"reel feedback lost: no valid /joint_states sample for "
            f"{wall_s - self.feedback_wall:.2f} s at step {self.sim.step_index}: "
            + ("waiting for it" if self.lockstep else "tether/state withheld, reel held"))),
            REPORT]

    def _regain_feedback(self, sample: ReelSample, wall_s: float) -> None:
        self.feedback_lost = False
        lost = self._lost_at or {"step": self.sim.step_index, "time_s": self.sim.t,
                                 "wall": self.feedback_wall}
        resync = 0.0 if self.lockstep else sample.length_m - self.sim.reel_length_m
        gap = {"from_step": lost["step"], "to_step": self.sim.step_index,
               "wall_s": wall_s - lost["wall"],
               "simulated_s": self.sim.t - lost["time_s"], "resync_m": resync}
        self.feedback_gaps.append(gap)
        self._out += [Log(WARNING, (
            f"reel feedback back at step {self.sim.step_index} after {gap['wall_s']:.2f} s"
            + ("" if self.lockstep else f" (reel length resynced by {resync:+.3f} m)"))), REPORT]

    def _realtime_feedback_step(self, wall_s: float) -> None:
        """Realtime: step with the newest sample, extrapolated within its bound; while the
        feedback is lost, with the reel held where it was, and no tether/state."""
        if not self._feedback_ready():
            return
        lost = wall_s - self.feedback_wall > self.params["reel_feedback_timeout_s"]
        if lost and not self.feedback_lost:
            self._lose_feedback(wall_s)
        sim = self.sim
        if self.feedback_lost:
            motion = (sim.reel_length_m, 0.0)
        else:
            horizon = self.params["reel_feedback_extrapolation_periods"] * sim.dt
            motion = self.feedback.estimate(self._next_stamp_ns(), horizon)
            self._used(self.feedback.newest)
        if not self._step(motion, wall_s):
            return
        if self.feedback_lost:
            self._out.append(CLOCK)
        else:
            self._publish()

    # -- what it reports -------------------------------------------------------------------------
    def feedback_figures(self) -> dict:
        """The reel feedback's counters (reel_source 'joint_states')."""
        f = self.feedback
        gaps = self.feedback_gaps
        return {
            "samples_received": self.samples_received, "samples_accepted": f.accepted,
            "samples_used": self.samples_used, "duplicates": f.duplicates,
            "refused": dict(f.refused), "reanchors": f.reanchors,
            "publishers": self.joint_publishers, "publishers_max": self.joint_publishers_max,
            "joint_missing": self.joint_missing, "lost_now": self.feedback_lost,
            "gaps": len(gaps), "gap_total_s": sum(g["wall_s"] for g in gaps),
            "gap_max_s": max((g["wall_s"] for g in gaps), default=0.0),
            "gap_episodes": list(gaps), "waits": self.feedback_waits,
            "resends_waiting": self.feedback_resends, "last_refusal": f.last_reason}

    def set_params(self, changed: set[str], mission_config) -> bool:
        """The node's parameters changed (changed: their names; the values are params'):
        the reel's limits (mission_config() the node's MissionConfig) and the samples'
        checks, the lockstep protocol's resends, the watchdog, the command gate. True if the
        realtime timer must be made again (speedup)."""
        params = self.params
        if changed & LIMIT_KEYS:
            self.sim.reel.limits = ReelLimits.from_config(mission_config())
            self.feedback.limits = self.sim.reel.limits  # the samples' checks follow them
        self.protocol.resends_allowed = params["lockstep_resends"]
        self.protocol.resend_s = params["lockstep_resend_s"]
        self.watchdog.timeout_periods = params["command_timeout_periods"]
        self.watchdog.timeout_s = params["command_timeout_s"]
        if "command_stale_periods" in changed:
            self.command_gate.stale_periods = params["command_stale_periods"]
        return "speedup" in changed and not self.lockstep

    def write_summary(self, path: str, messages_by_topic: dict) -> str | None:
        """summary_file: the mission record (mission_record) as JSON at path; the error's
        one line if it cannot be written, else None."""
        import json

        try:
            with open(path, "w") as f:
                json.dump(to_json(self.mission_record(messages_by_topic)), f, indent=1)
        except OSError as exc:
            return f"summary_file {path}: {exc}"
        return None

    def mission_record(self, messages_by_topic: dict) -> dict:
        """The mission summary (PlantSimulator.summary) and this plant's counters
        (messages_by_topic: the node's, by topic)."""
        s = self.sim
        out = s.summary()
        out.update({
            "control_steps": s.step_index, "rejected_commands": self.rejected_commands,
            "state_resends": self.protocol.resends, "messages_by_topic": dict(messages_by_topic),
            "reel_source": self.params["reel_source"],
            "time_mode": "lockstep" if self.lockstep else "realtime", "finished": self.finished,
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

    def diagnostics(self, name: str, wall_s: float) -> list[Status]:
        s = self.sim
        if s.violation is not None:
            level, text = DIAG_ERROR, f"impossible state: stepping stopped, reel held: " \
                                      f"{s.violation}"
        elif self.watchdog_holding:
            level, text = DIAG_WARN, "watchdog: no valid reel command, reel held"
        elif s.saturated:
            level, text = DIAG_WARN, "reel saturated (rate, acceleration or length limit)"
        else:
            level, text = DIAG_OK, "reel holding" if s.reel.holding else "reel following commands"
        reel = Status(f"{name}: reel", level, text, {
            "step": s.step_index, "reel_rate_mps": s.reel_rate_mps,
            "reel_length_m": s.reel_length_m, "holding": s.reel.holding,
            "saturated_now": s.saturated, "saturated_steps": self.saturated_steps,
            "clamped_commands": self.clamped_commands, "watchdog_trips": self.watchdog_trips,
            "watchdog_holding": self.watchdog_holding,
            "missed_steps": self.protocol.missed_steps,
            "command_timeout_periods": self.params["command_timeout_periods"],
            "invalid_state": s.violation or ""})
        first = self.slack_episodes[0] if self.slack_episodes else None
        tether = Status(
            f"{name}: tether", DIAG_WARN if self.slack else DIAG_OK,
            "tether slack" if self.slack else ("taut" if s.attached else "capsule released"), {
                "tension_n": s.tension_n, "slack_now": self.slack,
                "slack_steps": self.slack_steps, "slack_episodes": len(self.slack_episodes),
                "first_slack_alpha_deg": (first["alpha_deg"] if first else ""),
                "capsule_attached": s.attached, "status": s.status})
        bad = self.rejected_commands + self.invalid_commands + self.rejected_separations
        inputs = Status(
            f"{name}: inputs",
            DIAG_WARN if self.invalid_commands or self.rejected_separations else DIAG_OK,
            f"{bad} messages refused" if bad else "all messages valid", {
                "rejected_commands": self.rejected_commands,
                "invalid_commands": self.invalid_commands,
                "rejected_separations": self.rejected_separations,
                "state_resends": self.protocol.resends,
                "last_separation_refusal": self.interlock.last_reason})
        release = Status(
            f"{name}: release", DIAG_OK, "attached" if s.attached else "capsule released", {
                "released": not s.attached,
                "release_step": s.release_info["step"] if s.release_info else "",
                "finished": self.finished})
        out = [reel, tether, inputs, release]
        if self.feedback_mode:
            out.append(self._feedback_status(name, wall_s))
        return out

    def _feedback_status(self, name: str, wall_s: float) -> Status:
        f = self.feedback
        if self.feedback_lost:
            level, text = DIAG_ERROR, (f"reel feedback lost for {wall_s - self.feedback_wall:.2f}"
                                       " s: " + ("waiting for the sample" if self.lockstep
                                                 else "tether/state withheld, reel held"))
        elif not self.feedback_started:
            level, text = DIAG_WARN, "waiting for reel feedback" + (
                f": {self.start_refusal}" if self.start_refusal else "")
        elif self.joint_publishers > 1 or f.refused["source"]:
            level, text = DIAG_WARN, (f"{self.joint_publishers} publishers on /joint_states "
                                      f"({f.refused['source']} samples of another source "
                                      "refused): following the reel's own stream")
        else:
            level, text = DIAG_OK, "reel feedback valid"
        newest = f.newest
        fig = self.feedback_figures()
        fig.pop("gap_episodes")
        fig["refused"] = sum(f.refused.values())
        return Status(f"{name}: reel feedback", level, text, {
            **fig, **{f"refused_{k}": v for k, v in f.refused.items()},
            "started": self.feedback_started,
            "newest_stamp_s": newest.stamp_ns * 1e-9 if newest else "",
            "newest_length_m": newest.length_m if newest else "",
            "newest_rate_mps": newest.rate_mps if newest else "",
            "last_resync_m": self.feedback_gaps[-1]["resync_m"] if self.feedback_gaps else ""})
