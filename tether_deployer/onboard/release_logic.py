"""The release-logic node's behaviour without ROS: ReleaseCore (nodes.release_logic is its ROS
side).

Each state, with its verdict (nodes.validation.state_evidence), goes to
mission.release.ReleaseLogic: the evidence gate, the trigger, the operator's permission and the
plant's confirmation. What this class adds is the node's input policy around it:
- with the estimator's states as input (state_source not truth), a state that is no estimate
  (NaN: the filter diverged) disarms the trigger until it rearms;
- an aiming release_rule ('perigee', 'landing'): the rule (mission.outcome.outcome_rule) takes
  every valid state as the sampled loop and the controller give it (Aim.sample: the tether's
  and the reel's lengths, the reel's rate for its braking, the amplitude for the cap) and arms
  the trigger on its prediction; its report is the summary's guidance (guidance());
- realtime: a state more than state_timeout_periods control periods behind /clock is stale (it
  counts for arming, never for a crossing);
and the Separation's contents (separation_for): computed from the state it was decided on with
core.perigee.release_outcome, from the plant's own state of that step when the input is the
estimate (the plant's interlock compares the fields with the state it published); at exact
gravity the mother's R_dot fitted on the radii the plant published (radial_rate_mps: TetherState
has no R_dot), at linear gravity the conic's (the mother flies it).
The operator's services: arm, disarm, abort (abort latches no-release).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ..core.inertial import radial_rate_from_radii
from ..core.observer import evidence_tolerances
from ..core.perigee import release_outcome
from ..mission.outcome import outcome_rule
from ..mission.release import FIRE, RELEASED, ReleaseLogic
from .actions import DIAG_ERROR, DIAG_OK, DIAG_WARN, INFO, REPORT, WARNING, Log, Status
from .state import PlantState, periods_old

PLANT_STATES_KEPT = 50  # steps of the plant's states kept for the Separation
RADIAL_RATE_STATES = 5  # consecutive states up to the release the mother's R_dot is fitted on


class SeparationOut(NamedTuple):
    """A Separation as plain data (stamp: the state's it was decided on)."""

    stamp_ns: int
    true_anomaly_rad: float
    alpha_rad: float
    alpha_rate_rad_s: float
    length_m: float
    amplitude_rad: float
    delta_h_m: float
    perigee_radius_m: float
    perigee_altitude_m: float
    capsule_position_m: tuple[float, float, float]
    capsule_velocity_mps: tuple[float, float, float]


def separation_for(state: PlantState, orbit, r_dot: float | None = None) -> SeparationOut:
    """The Separation for a release from this state (orbit: core KeplerOrbit of the mother;
    r_dot: the mother's radial rate [m/s], default the orbit's at the state's true anomaly)."""
    if r_dot is None:
        r_dot = orbit.kinematics(state.true_anomaly_rad)[1]
    out = release_outcome(state.orbit_radius_m, r_dot, state.true_anomaly_rate_rad_s,
                          state.alpha_rad, state.alpha_rate_rad_s, state.length_m,
                          state.length_rate_mps, orbit.mu_m3_s2)
    return SeparationOut(state.stamp_ns, state.true_anomaly_rad, state.alpha_rad,
                         state.alpha_rate_rad_s, state.length_m, state.amplitude_estimate_rad,
                         out.delta_h_m, out.perigee_radius_m, out.perigee_altitude_m,
                         tuple(map(float, out.position_m)), tuple(map(float, out.velocity_mps)))


class ReleaseCore:
    """See the module docstring. params: the node's parameter values by name
    (arm_confirm_samples, release_max_gap_steps, evidence_*_tolerance_*, auto_arm,
    release_confirm_steps, control_rate_hz, state_timeout_periods); confirm_window_steps: at
    least this many steps for the plant to confirm a request (lockstep: its reach)."""

    def __init__(self, cfg, params, *, confirm_window_steps: int = 0):
        self.params = params
        self.orbit = cfg.orbit
        jitter = evidence_tolerances(cfg)  # none on the plant's own states
        self.rule = outcome_rule(cfg)
        self.cfg = cfg
        self.estimated = cfg.state_source != "truth"
        # exact gravity: the mother flies its own orbit, not the conic (TetherState has its R,
        # not its R_dot): R_dot from the radii the plant published (radial_rate_mps)
        self.measured_radial_rate = cfg.gravity != "linear"
        # With the estimate as input the Separation still names a state the plant published
        # (its interlock compares the fields): the plant's states of the last steps, by step.
        self.plant_states: dict[int, PlantState] = {}
        self.logic = ReleaseLogic.from_config(
            cfg, arm_confirm_samples=params["arm_confirm_samples"],
            max_gap_steps=params["release_max_gap_steps"],
            alpha_tolerance_rad=max(params["evidence_alpha_tolerance_rad"], jitter[0]),
            rate_tolerance_rad_s=max(params["evidence_rate_tolerance_rad_s"], jitter[1]),
            permitted=params["auto_arm"],
            confirm_window_steps=max(params["release_confirm_steps"], confirm_window_steps))
        self.trigger = self.logic.trigger
        self.separation: SeparationOut | None = None
        self.clock_ns: int | None = None  # realtime: the newest /clock

    @property
    def fired(self) -> bool:
        """A separation is requested or the plant confirmed the release."""
        return self.logic.fired

    def set_config(self, cfg) -> None:
        """The parameters changeable at run time."""
        self.trigger.target_amplitude_rad = cfg.target_amplitude_rad
        self.trigger.arm_after_librations = cfg.release_after_librations

    def diagnostics(self, name: str, active: bool, foreign_separations: int,
                    separation_stamp_s) -> list[Status]:
        """The release status (active: the node's lifecycle; foreign_separations: others'
        Separations seen; separation_stamp_s: the sent one's stamp, "" if none)."""
        logic, trigger = self.logic, self.trigger
        if logic.released:
            level, text = DIAG_OK, "released (confirmed by the plant)"
        elif logic.request_step is not None:
            level, text = DIAG_OK, "fired: waiting for the plant"
        elif logic.aborted:
            level, text = DIAG_ERROR, "aborted: no release"
        elif not active:
            level, text = DIAG_WARN, "inactive: no release"
        elif not logic.permitted:
            level, text = DIAG_WARN, "disarmed by the operator"
        else:
            level, text = DIAG_OK, "armed" if trigger.armed else "waiting for the target"
        return [Status(f"{name}: release", level, text, {
            "active": active, "armed": trigger.armed, "permitted": logic.permitted,
            "aborted": logic.aborted, "fired": self.fired, "released": logic.released,
            "turning_points": trigger.turning_points,
            "interlocked_crossings": logic.interlocked_crossings,
            "refused_requests": logic.refused_requests,
            "rejected_invalid": logic.rejected["invalid"],
            "rejected_sequence": logic.rejected["sequence"],
            "rejected_stale": logic.rejected["stale"], "reanchors": logic.gate.reanchors,
            "foreign_separations": foreign_separations, "last_reject_reason": logic.last_reason,
            "separation_step_stamp_s": separation_stamp_s})]

    # -- the operator ----------------------------------------------------------------------------
    def arm(self) -> tuple[bool, str]:
        logic = self.logic
        if logic.aborted or self.fired:
            return False, "aborted: release latched off" if logic.aborted else "already fired"
        logic.permitted = True
        return True, "release permitted (fires at the vertical once the amplitude target is " \
                     "reached)"

    def disarm(self) -> tuple[bool, str]:
        self.logic.permitted = False
        return not self.fired, "already fired" if self.fired else "release not permitted"

    def abort(self) -> tuple[bool, str]:
        self.logic.aborted = True
        self.logic.permitted = False
        return not self.fired, ("already fired" if self.fired
                                else "aborted: no release for the rest of the mission")

    # -- input ---------------------------------------------------------------------------------
    def on_clock(self, clock_ns: int) -> None:
        self.clock_ns = clock_ns

    def on_plant_state(self, state: PlantState) -> None:
        """The plant's own state (kept for the Separation while the input is the estimate, and
        at exact gravity for the mother's R_dot)."""
        states = self.plant_states
        states[state.step] = state
        for step in [k for k in states if k < state.step - PLANT_STATES_KEPT]:
            del states[step]

    def on_state(self, sample, invalid: str | None, seen: PlantState) -> list:
        """A state's verdict (its Sample and why it is invalid, None if it is valid) and the
        state itself (what the aiming rule and the stale-state rule read of it besides): the
        actions (logs; FIRE: the node asks fire() for the Separation, with the whole state)."""
        logic, trigger, out = self.logic, self.trigger, []
        if logic.released:
            return out
        if self.measured_radial_rate and not self.estimated and invalid is None:
            self.on_plant_state(seen)  # the input is the plant's own state
        if invalid is not None and self.estimated and trigger.armed:
            logic.machine.disarm()  # no estimate (diverged): disarm until it rearms
            out.append(Log(WARNING, f"step {sample.step}: no estimate: disarmed", "disarmed"))
        reached = None
        if self.rule is not None and invalid is None:
            reached, _hold = self.rule.sample(
                sample.time_s, seen.true_anomaly_rad, seen.alpha_rad, seen.alpha_rate_rad_s,
                sample.amplitude_rad, seen.length_m, seen.reel_length_m, seen.reel_rate_mps)
        stale = ""
        periods = periods_old(self.clock_ns, seen.stamp_ns,
                              self.params["control_rate_hz"], self.params["state_timeout_periods"])
        if periods is not None:
            stale = f"stale state, {periods:.1f} control periods old"
        step, amplitude = sample.step, sample.amplitude_rad
        was_armed, reason = trigger.armed, logic.last_reason
        event = logic.on_sample(sample, invalid, stale, reached)
        if logic.last_reason != reason:
            out.append(Log(WARNING, f"tether/state: {logic.last_reason}", "refused"))
        if trigger.armed and not was_armed:
            out.append(Log(INFO, f"release armed at step {step} (amplitude "
                                 f"{math.degrees(amplitude):.2f} deg, {trigger.turning_points} "
                                 "turning points)"))
        if event == FIRE:
            out.append(FIRE)
        elif event == RELEASED:
            out += [Log(INFO, f"the plant's states confirm the capsule is released (step "
                              f"{step}): this node will not fire"), REPORT]
        return out

    def fire(self, state: PlantState) -> list:
        """After FIRE: the Separation for the state it fired on (the plant's own of that step
        when the input is the estimate), to publish, and its log line."""
        source = self.plant_states.get(state.step, state) if self.estimated else state
        r_dot = self.radial_rate_mps(source)
        self.separation = separation_for(source, self.orbit, r_dot)
        if self.rule is not None:  # the aiming rule's prediction from the state it fired on
            self.rule.note_release(release_record_of(source, r_dot))
        return [self.separation, Log(INFO, (
            f"separation at step {state.step}: alpha {state.alpha_rad:.2e} rad, alpha_rate "
            f"{state.alpha_rate_rad_s:.3e} rad/s, perigee altitude "
            f"{self.separation.perigee_altitude_m / 1e3:.1f} km")), REPORT]

    def radial_rate_mps(self, state: PlantState) -> float | None:
        """The mother's R_dot at this state: None (the conic's, separation_for) at linear
        gravity, else fitted on the radii of the RADIAL_RATE_STATES consecutive states the
        plant published up to it (core.inertial.radial_rate_from_radii, as bag.mission does
        for the inclined J2 mother); None without three of them."""
        if not self.measured_radial_rate:
            return None
        got = []
        for step in range(state.step, state.step - RADIAL_RATE_STATES, -1):
            s = state if step == state.step else self.plant_states.get(step)
            if s is None:
                break
            got.append(s)
        if len(got) < 3:
            return None
        return radial_rate_from_radii([s.time_s for s in got], [s.orbit_radius_m for s in got],
                                      state.time_s)

    def guidance_mark(self) -> tuple:
        """What changes the guidance's report: the rule's predictions before the mission, at
        the arming and at the release (a summary_file is written when this changes)."""
        rule = self.rule
        return () if rule is None else (rule.first, rule.at_arm, rule.at_release)

    def guidance(self) -> dict | None:
        """The aiming rule's report (mission.outcome.Aim.report: the predicted miss before the
        mission, at the arming and at the release, whether the target is in reach), None
        without one: the mission summary's guidance."""
        return None if self.rule is None else self.rule.report()


def release_record_of(state: PlantState, r_dot: float | None) -> dict:
    """A release record (flight.simulate.release_record's keys that core.descent's
    release_of_record reads) of a state: with r_dot, the mother's own kinematics."""
    record = {"time_s": state.time_s, "theta_rad": state.true_anomaly_rad,
              "alpha_rad": state.alpha_rad, "alpha_rate_rad_s": state.alpha_rate_rad_s,
              "length_m": state.length_m, "length_rate_mps": state.length_rate_mps}
    if r_dot is not None:
        record.update(orbit_radius_m=state.orbit_radius_m, orbit_radial_rate_mps=r_dot,
                      true_anomaly_rate_rad_s=state.true_anomaly_rate_rad_s)
    return record
