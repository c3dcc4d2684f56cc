"""Arming and the release: when the capsule is cut loose.

The release is armed when the amplitude estimate reaches the target (or after
arm_after_librations complete librations) and fires at the next crossing of the local vertical
with alpha_dot > 0: the capsule then moves backwards in the frame, which lowers its inertial
speed (core.perigee). In continuous time (flight.simulate) the crossing is the zero of alpha with
alpha_dot > 0; on samples it lies between two consecutive accepted samples (is_release_crossing).

ReleaseTrigger is the rule on accepted samples (mission.evidence decides which ones count).
ReleaseLogic is what the release-logic node runs: the evidence gate, the trigger, the operator's
permission, and the plant's confirmation. The release is a request until the plant's own states
say the capsule is gone (capsule_attached false on detach_confirm_samples consecutive accepted
states); a request the plant does not act on within confirm_window_steps is counted as refused
and the trigger fires again at the next crossing. No single message changes "released".
"""

from __future__ import annotations

from dataclasses import dataclass, field

from . import rules as _rules
from .evidence import ACCEPTED, REFUSED, REPEATED, EvidenceGate, EvidenceLimits, Sample
from .machine import MissionMachine
from .swing import machine_required


def is_release_crossing(alpha_before: float, alpha_after: float, alpha_rate: float) -> bool:
    """True when the tether crosses the local vertical in the direction that slows the capsule."""
    return bool(_rules.RELEASE.crossed(alpha_before, alpha_after, alpha_rate))


@dataclass
class ReleaseTrigger:
    """Arms at the target amplitude (on arm_confirm_samples consecutive samples) or after N
    complete librations, and fires once at the next release crossing.

    update() takes one accepted attached sample and the sample it continues (None at a new
    start: no turning point and no crossing across it). Armed, fired, the turning points and
    the count at the target are the machine's (mission.machine.MissionMachine: arm, fire,
    rearm, turning_point, count_at_target, disarm): the trigger keeps only its parameters.
    """

    target_amplitude_rad: float
    arm_after_librations: int = 0  # 0: arm on the amplitude only
    arm_confirm_samples: int = 1
    machine: MissionMachine = field(default=None, kw_only=True, repr=False)

    def __post_init__(self):
        machine_required("ReleaseTrigger", self.machine)

    @property
    def armed(self) -> bool:
        return self.machine.armed

    @property
    def fired(self) -> bool:
        return self.machine.fired

    @property
    def turning_points(self) -> int:
        """How many turning points the accepted samples showed (the machine's records)."""
        return len(self.machine.turning_points)

    @property
    def above_target(self) -> int:
        """Consecutive accepted samples at the arming condition (the machine's)."""
        return self.machine.above_target

    def update(self, previous: Sample | None, s: Sample, allow_fire: bool = True,
               reached: bool | None = None) -> bool:
        """True exactly on the sample where the release fires. allow_fire=False: the sample
        counts (turning points, arming) but a crossing on it does not fire (an interlock).
        reached: the arming condition from another rule (mission.outcome.PerigeeRule);
        None: the amplitude at the target (hold_reached)."""
        m = self.machine
        if m.fired:
            return False
        fire = False
        if previous is not None:
            if _rules.TURN.between(previous.alpha_rate_rad_s, s.alpha_rate_rad_s):
                m.turning_point(s.time_s, None, {"time_s": s.time_s, "step": s.step},
                                arm=False)
            fire = (allow_fire and m.armed
                    and is_release_crossing(previous.alpha_rad, s.alpha_rad, s.alpha_rate_rad_s))
        # Arming takes effect from the next sample, so a crossing in this very sample never fires
        # on the strength of an amplitude it only just reached.
        if reached is None:
            reached = _rules.HOLD.reached(s.amplitude_rad, self.target_amplitude_rad)
        if (m.count_at_target(reached, previous is not None) >= self.arm_confirm_samples
                or _rules.ARM_LIBRATIONS.reached(len(m.turning_points),
                                                 self.arm_after_librations)):
            m.arm()
        if fire:
            m.fire()
        return fire

    def rearm(self) -> None:
        """The release that fired was not carried out: fire again at the next crossing."""
        self.machine.rearm()

    def crossing_refused(self, previous: Sample | None, s: Sample) -> bool:
        """An armed release crossing on this sample that an interlock kept from firing."""
        return (self.armed and previous is not None
                and is_release_crossing(previous.alpha_rad, s.alpha_rad, s.alpha_rate_rad_s))


FIRE = "fire"  # publish the separation for this sample
RELEASED = "released"  # the plant's states confirm the capsule is gone


@dataclass
class ReleaseLogic:
    """The release-logic node's rule, without ROS (see the module docstring).

    on_sample(sample, valid_reason, stale) -> FIRE, RELEASED or None; the counters and
    last_reason say what was refused and why.
    """

    trigger: ReleaseTrigger
    gate: EvidenceGate
    permitted: bool = True
    confirm_window_steps: int = 20
    detach_confirm_samples: int = 2
    aborted: bool = False
    request_step: int | None = None  # the state a separation was sent for, awaiting the plant
    refused_requests: int = 0
    interlocked_crossings: int = 0
    rejected: dict = field(default_factory=lambda: {"invalid": 0, "sequence": 0, "stale": 0})
    last_reason: str = ""
    detached_run: int = 0

    @classmethod
    def from_config(cls, cfg, *, arm_confirm_samples: int = 1, max_gap_steps: int = 3,
                    alpha_tolerance_rad: float = 0.0, rate_tolerance_rad_s: float = 0.0,
                    machine: MissionMachine | None = None, **kwargs) -> ReleaseLogic:
        """machine: the mission's state (a new MissionMachine(cfg) if None)."""
        machine = machine if machine is not None else MissionMachine(cfg)
        trigger = ReleaseTrigger(cfg.target_amplitude_rad, cfg.release_after_librations,
                                 arm_confirm_samples, machine=machine)
        limits = EvidenceLimits.from_config(cfg, max_gap_steps, alpha_tolerance_rad,
                                            rate_tolerance_rad_s)
        return cls(trigger, EvidenceGate(limits), **kwargs)

    @property
    def machine(self) -> MissionMachine:
        return self.trigger.machine

    @property
    def released(self) -> bool:
        """The plant's states confirmed the release (the machine's)."""
        return self.trigger.machine.released

    def lost_estimate(self) -> None:
        """Nothing trustworthy to act on (no state seen, a diverged estimator): the evidence
        starts again and the release is disarmed."""
        self.gate.reset()
        self.machine.disarm()

    @property
    def fired(self) -> bool:
        """A release is requested or done: nothing more to fire for now."""
        return self.released or self.request_step is not None

    def on_sample(self, s: Sample, invalid: str | None = None, stale: str = "",
                  reached: bool | None = None) -> str | None:
        """One received state. invalid: why it is not a valid state at all (not finite, out of
        range), None if it is; stale: why it is too old to fire on ("" if fresh); reached:
        the arming condition of another rule (ReleaseTrigger.update)."""
        if self.released:
            return None
        if invalid is not None:
            return self._refuse("invalid", s, invalid)
        before = self.gate.last
        verdict = self.gate.offer(s)
        if verdict.kind == REPEATED:
            return None
        if verdict.kind == REFUSED:
            self._refuse("sequence", s, verdict.reason)
            if s.attached and self.trigger.crossing_refused(before, s):
                self.interlocked_crossings += 1  # a crossing across a gap: reported, not taken
                self.last_reason = f"step {s.step}: release crossing not taken: {verdict.reason}"
            return None
        if not s.attached:
            self.detached_run = self.detached_run + 1 if verdict.kind == ACCEPTED else 1
            if self.detached_run >= self.detach_confirm_samples:
                self.machine.release_at(s.time_s, None, {"step": s.step, "time_s": s.time_s})
                self.request_step = None
                return RELEASED
            return None
        self.detached_run = 0
        previous = verdict.previous if verdict.kind == ACCEPTED else None
        if self.request_step is not None:
            if s.step - self.request_step <= self.confirm_window_steps:
                return None  # the plant is still to act on the request
            self.refused_requests += 1
            self.request_step = None
            self.trigger.rearm()
            self.last_reason = f"step {s.step}: the plant did not release: armed again"
        why = ""
        if stale:
            self.rejected["stale"] += 1
            why = stale
        if self.aborted:
            why = "aborted"
        elif not self.permitted:
            why = "not permitted by the operator"
        if self.trigger.update(previous, s, allow_fire=not why, reached=reached):
            self.request_step = s.step
            return FIRE
        if why and self.trigger.crossing_refused(previous, s):
            self.interlocked_crossings += 1
            self.last_reason = f"step {s.step}: release crossing not taken: {why}"
        return None

    def _refuse(self, kind: str, s: Sample, reason: str) -> None:
        self.rejected[kind] += 1
        self.last_reason = f"step {s.step}: {reason}"
        return None
