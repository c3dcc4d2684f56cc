"""The controller node's behaviour without ROS: ControllerCore (nodes.controller is its ROS side).

The deployment phases, the hand-over and the swing law with its hold latch
(mission.phases.MissionSequencer over mission.swing.SwingController, their state in one
mission.machine.MissionMachine), with an aiming release_rule the rule's hold
(mission.outcome.Aim.sample, which the sampled loop and the release logic call too):
command_for_state.

Every state comes with its verdict (nodes.validation.state_evidence: finite, physically
possible, in the plant's frame, self-consistent) and passes the evidence gate
(mission.evidence: it continues the last accepted state as the dynamics allow). Only accepted
states move the phases and the hold latch. The stale-state hold: the controller holds
(MODE_HOLD), logs why and says so in hold_reason when a state is refused (lockstep: that state
is answered with a hold, for its period only; realtime: it does not refresh the data; hold until
a valid one arrives if it was invalid); realtime: no valid state for state_timeout_s (wall), or
the newest is older than state_timeout_periods control periods behind /clock (simulated time).
In lockstep every state is answered (a resent one again); in realtime each new valid state is
answered on arrival with answer_on_state, and the node's timer (tick) fills the periods in which
none came and holds the reel when the states go stale.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ..core.observer import evidence_tolerances
from ..core.reel import MODE_BRAKE, MODE_HOLD, MODE_RATE
from ..mission.evidence import REFUSED, REPEATED, EvidenceGate, EvidenceLimits
from ..mission.machine import MissionMachine
from ..mission.outcome import Aim, outcome_rule
from ..mission.phases import Command, MissionSequencer
from ..mission.swing import controller_for
from .actions import DIAG_OK, DIAG_WARN, INFO, WARNING, Log, Status
from .state import PlantState, periods_old

PHASE_CHANGED = "phase_changed"  # an action: the phase records changed (summary_file)


class CommandOut(NamedTuple):
    """One ReelCommand to publish: stamp_ns the answered state's (None: keep the last)."""

    stamp_ns: int | None
    state_step: int
    mode: int
    reel_rate_mps: float = 0.0
    brake_force_n: float = 0.0


def command_for_state(sequencer: MissionSequencer, rule: Aim | None,
                      state: PlantState) -> Command:
    """The command for an accepted state of an attached capsule: the aiming rule (if any)
    on it (Aim.sample, as the sampled loop and the release logic call it) and its hold, over
    the phases and the swing law."""
    time_s = state.stamp_ns * 1e-9
    hold = None
    if rule is not None:
        _armed, hold = rule.sample(time_s, state.true_anomaly_rad, state.alpha_rad,
                                   state.alpha_rate_rad_s, state.amplitude_estimate_rad,
                                   state.length_m, state.reel_length_m, state.reel_rate_mps)
    return sequencer.command(
        time_s, state.reel_length_m, state.reel_rate_mps, state.alpha_rad,
        state.alpha_rate_rad_s, state.length_m, state.length_rate_mps,
        state.true_anomaly_rate_rad_s, state.orbit_radius_m, state.amplitude_estimate_rad, hold,
        state.tension_n, (state.out_of_plane_rad, state.out_of_plane_rate_rad_s))


class ControllerCore:
    """See the module docstring. params: the node's parameter values by name (enabled,
    state_timeout_s, state_timeout_periods, control_rate_hz, answer_on_state: read when used)."""

    def __init__(self, cfg, params, *, lockstep: bool):
        self.params = params
        self.lockstep = lockstep
        # the mission's state (phase, hold latch): one MissionMachine, the law's and the phases'
        self.machine = MissionMachine(cfg)
        self.law = controller_for(cfg, self.machine)  # the law cfg.control_law names
        self.law.enabled = params["enabled"]
        self.sequencer = MissionSequencer(cfg, swing=self.law)
        # state_source: the plant's states or the estimator's (jitter allowed on those);
        # release_rule perigee: the hold's condition (mission.outcome)
        self.gate = EvidenceGate(EvidenceLimits.from_config(cfg, 3, *evidence_tolerances(cfg)))
        self.rule = outcome_rule(cfg)
        self.rejected = {"invalid": 0, "out_of_order": 0, "repeated": 0}
        self.stale_holds = 0  # ticks answered with a hold for stale / invalid data
        self.hold_reason = ""  # why the controller holds for safety now ("" = it does not)
        self.last_reject_reason = ""
        self.latest: PlantState | None = None  # realtime: the newest accepted state
        self.latest_wall = 0.0
        self.last_command_wall = 0.0
        self.latest_invalid = ""
        self.clock_ns: int | None = None  # realtime: the newest /clock
        self._announced_hold = False
        self._out: list = []

    def set_config(self, cfg, enabled: bool) -> None:
        """The parameters changeable at run time."""
        self.sequencer.cfg = cfg  # the deployment laws' rate limit (the rest is read-only)
        self.law.lambda_m = cfg.lambda_m
        self.law.target_amplitude_rad = cfg.target_amplitude_rad
        self.law.rate_limit_mps = cfg.reel_rate_max_mps
        self.law.enabled = enabled

    def reset(self) -> None:
        """Configure: no state known."""
        self.latest = None
        self.latest_invalid = ""
        self.gate.reset()

    def hold_now(self, wall_s: float) -> CommandOut:
        """The one hold of a deactivation (stamped as the newest state, if any)."""
        self.last_command_wall = wall_s
        return CommandOut(None if self.latest is None else self.latest.stamp_ns, 0, MODE_HOLD)

    def on_clock(self, clock_ns: int) -> None:
        self.clock_ns = clock_ns

    def diagnostics(self, name: str, active: bool, commands: int) -> list[Status]:
        """The control status (active: the node's lifecycle; commands: published so far)."""
        if not active:
            level, text = DIAG_WARN, "inactive: not commanding"
        elif self.hold_reason:
            level, text = DIAG_WARN, f"holding: {self.hold_reason}"
        elif self.law.holding:
            level, text = DIAG_OK, "target amplitude reached: holding the reel"
        else:
            level, text = DIAG_OK, "pumping" if self.law.enabled else "disabled: holding the reel"
        return [Status(f"{name}: control", level, text, {
            "active": active, "latched_hold": self.law.holding, "enabled": self.law.enabled,
            "commands": commands, "rejected_invalid": self.rejected["invalid"],
            "rejected_out_of_order": self.rejected["out_of_order"],
            "rejected_repeated": self.rejected["repeated"], "stale_holds": self.stale_holds,
            "last_reject_reason": self.last_reject_reason, "phase": self.sequencer.phase,
            "last_step": self.gate.last.step if self.gate.last is not None else ""})]

    def _take(self) -> list:
        out, self._out = self._out, []
        return out

    # -- input ---------------------------------------------------------------------------------
    def _reject(self, kind: str, step: int, reason: str) -> None:
        self.rejected[kind] += 1
        self.last_reject_reason = f"step {step}: {reason}"
        self._out.append(Log(WARNING, f"tether/state refused, {self.last_reject_reason}", kind))

    def on_state(self, state: PlantState, sample, reason: str | None, wall_s: float) -> list:
        """A state and its verdict (sample, reason: nodes.validation.state_evidence's). It
        takes effect (the phases, the hold latch) only as evidence the gate accepts; anything
        else is refused and, in lockstep, answered with a hold for its period only."""
        kind = "invalid"
        if reason is None:
            verdict = self.gate.offer(sample)
            if verdict.kind == REFUSED:
                kind, reason = "out_of_order", verdict.reason
            elif verdict.kind == REPEATED and not self.lockstep:
                self._reject("repeated", state.step, "not newer than the last state")
                return self._take()
        if self.lockstep:
            if reason is not None:
                self._reject(kind, state.step, reason)
                self._hold(state, sample.step, f"{kind.replace('_', ' ')} state: {reason}",
                           wall_s)
            else:
                self.hold_reason = ""
                self._answer(state, sample.step, wall_s)
            return self._take()
        if reason is not None:
            self._reject(kind, state.step, reason)
            if kind == "invalid":
                self.latest_invalid = reason
            return self._take()
        self.latest = state
        self.latest_wall = wall_s
        self.latest_invalid = ""
        if self.params["answer_on_state"]:
            self._command_from(state, wall_s)
        return self._take()

    def stale_reason(self, state: PlantState, wall_s: float) -> str:
        """Realtime: why the newest valid state is too old to act on ("" if it is not)."""
        age_wall = wall_s - self.latest_wall
        if age_wall > self.params["state_timeout_s"]:
            return f"no valid state for {age_wall:.2f} s (wall)"
        periods = periods_old(self.clock_ns, state.stamp_ns, self.params["control_rate_hz"],
                              self.params["state_timeout_periods"])
        if periods is not None:
            return f"state {periods:.1f} control periods old (simulated time)"
        return ""

    def tick(self, wall_s: float, period_wall_s: float) -> list:
        """Realtime: the node's timer (one control period of wall time, period_wall_s)."""
        state = self.latest
        if state is None:
            return []  # nothing measured yet: the reel driver holds on its own timeout
        if self.latest_invalid:
            self._hold(state, 0, f"invalid state: {self.latest_invalid}", wall_s)
            return self._take()
        if (self.params["answer_on_state"] and not self.stale_reason(state, wall_s)
                and wall_s - self.last_command_wall < 0.9 * period_wall_s):
            return []  # answered on arrival within this period: the timer only fills the gaps
        self._command_from(state, wall_s)
        return self._take()

    def _command_from(self, state: PlantState, wall_s: float) -> None:
        """Realtime: the command for the newest valid state, or a hold if it is stale."""
        stale = self.stale_reason(state, wall_s)
        if stale:
            self._hold(state, 0, f"stale state: {stale}", wall_s)
            return
        if self.hold_reason:
            self._out.append(Log(INFO, f"valid states again at step {state.step}: commanding"))
            self.hold_reason = ""
        self._answer(state, 0, wall_s)

    # -- output --------------------------------------------------------------------------------
    def _hold(self, state: PlantState, state_step: int, reason: str, wall_s: float) -> None:
        if reason.split(":")[0] != self.hold_reason.split(":")[0]:
            self._out.append(Log(WARNING, f"holding the reel: {reason}"))
        self.hold_reason = reason
        self.stale_holds += 1
        self.last_command_wall = wall_s
        self._out.append(CommandOut(state.stamp_ns, state_step, MODE_HOLD))

    def _answer(self, state: PlantState, state_step: int, wall_s: float) -> None:
        if state.capsule_attached:
            phase = self.sequencer.phase
            command = command_for_state(self.sequencer, self.rule, state)
            if self.sequencer.phase != phase:
                self._out += [Log(INFO, f"step {state.step}: {phase} -> {self.sequencer.phase} "
                                        f"at reel length {state.reel_length_m:.1f} m"),
                              PHASE_CHANGED]
        else:
            command = Command(MODE_HOLD)
        if self.law.holding and not self._announced_hold:
            self._announced_hold = True
            self._out.append(Log(INFO, f"amplitude {math.degrees(state.amplitude_estimate_rad):.2f}"
                                       " deg reached the target: holding the reel"))
        self.last_command_wall = wall_s
        if command.mode == MODE_HOLD:
            self._out.append(CommandOut(state.stamp_ns, state_step, MODE_HOLD))
        elif command.mode == MODE_BRAKE:
            self._out.append(CommandOut(state.stamp_ns, state_step, MODE_BRAKE, 0.0,
                                        command.brake_force_n))
        else:
            self._out.append(CommandOut(state.stamp_ns, state_step, MODE_RATE,
                                        command.reel_rate_mps))
