"""The one mission state machine: phase, hold, armed, released, turning points, end status.

MissionMachine holds all the state of one mission that the rules (mission.rules) read and
change: the deployment stage and the hand-over, the hold latch and its record, armed, the
release and its record, the turning points, and the end status. Nothing outside mission/ decides
a phase, a hold, an arming, a release or an end status: an integrator evaluates the rules'
conditions and calls their transitions.

How an integrator drives it
---------------------------
    m = MissionMachine(cfg, reel=dyn.REEL, radius_of=..., length_of=..., amplitude_of=...,
                       reel_rate_of=..., release_record_of=...)
    m.start(t0, y0)                    # the start: a mission at its target holds at once
    while m.running:
        events = m.events()            # the rules that apply (their conditions, directions,
                                       # terminal flags): the same list for the whole mission
        ... integrate; an event of rule r is where r.condition(t, y, m) changes sign in
        r.direction (- to + for +1; + to - for -1; both for 0) ...
        r.transition(m, t_event, y_event)   # non-terminal (TURN): go on; terminal: restart
                                            # the integration from (t_event, y_event)
    m.end(STATUS_TIME_LIMIT) at the time limit if nothing ended it before.

flight.simulate (continuous time) locates each condition on its steps (brentq on the step's
Hermite interpolant, then Newton on the integrated trajectory) and calls the transition;
the sampled integrators evaluate the same objects per sample (rules' sampled forms:
HOLD.reached, RELEASE.crossed, TURN.between, OVER.reached, REEL.reached, DEPLOYED.reached) and
call the same transitions; a vectorized integrator (flight.batch) evaluates the conditions on
arrays (y rows of arrays, a machine whose flags and parameters are arrays: the kernels use
mission.rules.select / clip / maximum / absolute, so they take arrays as they take floats) and
applies the transitions by mask.

The integrator supplies what only it knows, as functions of its state vector y:
radius_of(y) the mother's radius the amplitude estimate takes, length_of(y) the tether's
length, amplitude_of(y) the amplitude estimate [rad] for the records, reel_rate_of(t, y) the
reel rate now (before a transition changes it), release_record_of(t, y) the release's record.

The reel-rate law is the config's (mission.rules.control_law_of: "swing" by default), chosen
when the machine is made: m.law.
"""

from __future__ import annotations

import functools
import math

from ..core.deployment import (
    brake_stage_force_n,
    handover_weight,
    static_law_rate_mps,
    static_target_m,
)
from ..core.reel import braking_rate_mps
from . import rules as R
from .outcome import ARM_PERIGEE, aims
from .swing import lasting_hold

# The mission's phases (mission.phases decides them on samples; their names here, with the state)
PHASE_STATIC = "deploy_static"  # the static law (all of a static deployment, stage 1 of dynamic)
PHASE_BRAKE = "deploy_brake"  # dynamic stage 2: payout against the brake
PHASE_HANDOVER = "handover"  # blend from the deployment into the swing law
PHASE_SWING = "swing"  # the paper's law (and its hold latch)


class MissionMachine:
    """All the mission state of one mission (see the module docstring)."""

    def __init__(self, cfg, *, reel: int = 3, radius_of=None, length_of=None, amplitude_of=None,
                 reel_rate_of=None, release_record_of=None, brake_payout_of=None):
        self.cfg = cfg
        self.orbit = cfg.orbit
        self.mu = cfg.orbit.mu_m3_s2
        self.reel = reel
        self.radius_of = radius_of or (lambda y: self.orbit.radius_m(y[0]))
        self.length_of = length_of
        self.amplitude_of = amplitude_of or (lambda y: R.AMPLITUDE.rad(
            y[1], y[2], self.radius_of(y), self.mu))
        self.reel_rate_of = reel_rate_of or (lambda t, y: 0.0)
        self.release_record_of = release_record_of
        self.brake_payout_of = brake_payout_of  # (y, brake force) -> payout rate (full model)
        self.omega = cfg.orbit.mean_motion_rad_s
        self.deploying_config = cfg.deployment != "none"
        # the state
        self.stage: str | None = "static" if self.deploying_config else None
        self.stage_start: tuple[float, float] | None = None  # brake stage: length, speed
        self.handover: tuple[float, float] | None = None  # time, reel rate at its start
        self.handed_over: dict | None = None  # sampled: the first sample past the hand-over
        self.pump = not self.deploying_config  # the reel-rate law commands (not held)
        self.holding = False
        self.hold: dict | None = None
        self.hold_t = 0.0
        self.hold_rate = 0.0
        self.armed = False
        self.above_target = 0  # sampled: consecutive accepted samples at the arming condition
        self.fired = False  # sampled: a release requested, not yet confirmed or refused
        self.released = False
        self.release: dict | None = None
        self.turning_points: list[dict] = []
        self.tp_offset = 0  # turning points before the final phase (not its librations)
        self.stage1: dict | None = None
        self.deployed: dict | None = None
        self.status = R.STATUS_RUNNING

    # -- the parameters the kernels read (a machine of arrays holds arrays here); each read from
    # the config when a rule first needs it, then a plain attribute (a machine that only keeps
    # the records, the plant's, reads none of them: the plant node declares no controller key)
    @functools.cached_property
    def law(self):
        return R.control_law_of(self.cfg)

    @functools.cached_property
    def _law_rate(self):  # the law's rate_mps, bound once (reel_rate_mps: every evaluation)
        return self.law.rate_mps

    @functools.cached_property
    def lambda_m(self):
        return self.cfg.lambda_m

    @functools.cached_property
    def rate_limit_mps(self):
        return self.cfg.reel_rate_max_mps

    @functools.cached_property
    def target_amplitude_rad(self):
        return self.cfg.target_amplitude_rad

    @functools.cached_property
    def hold_x(self):
        return R.HOLD.threshold_x(self.cfg.target_amplitude_rad)

    @functools.cached_property
    def reel_length_min_m(self):
        return self.cfg.reel_length_min_m

    @functools.cached_property
    def reel_length_max_m(self):
        return self.cfg.reel_length_max_m

    @functools.cached_property
    def target_perigee_altitude_m(self):
        return self.cfg.target_perigee_altitude_m

    @functools.cached_property
    def by_perigee(self):
        """An aiming release rule (perigee or landing: mission.outcome) arms, not the hold."""
        return aims(self.cfg.release_rule)

    @functools.cached_property
    def aim(self):
        """The aiming rule's object (mission.outcome.outcome_rule; period 0 in continuous time:
        the perigee's prediction at each evaluation, the landing's cached by the rule)."""
        from .outcome import outcome_rule

        return outcome_rule(self.cfg)

    @functools.cached_property
    def stage_end_m(self):
        """The reel length where the deployment's stage ends (DEPLOYED); set at each stage."""
        return R.DEPLOYED.threshold_m(self.cfg, "static") if self.stage else math.inf

    # -- what the integrator asks ---------------------------------------------------------
    @property
    def deploying(self) -> bool:
        return self.stage is not None

    @property
    def running(self) -> bool:
        return self.status == R.STATUS_RUNNING

    @property
    def phase(self) -> str:
        """The phase's name: a deployment stage, the hand-over (from the deployment's end until
        a sampled controller's first sample past its window: end_handover; in continuous time
        the reel rate blends over the window, in_handover), the swing."""
        if self.stage == "static":
            return PHASE_STATIC
        if self.stage == "brake":
            return PHASE_BRAKE
        if self.handover is not None and self.handed_over is None:
            return PHASE_HANDOVER
        return PHASE_SWING

    @property
    def next_phase(self) -> str:
        """The phase the deployment's present stage hands over to (stage_ends)."""
        if self.stage == "static" and self.cfg.deployment == "dynamic":
            return PHASE_BRAKE
        return PHASE_HANDOVER

    def events(self) -> list:
        """The rules an integrator locates, in the order ties are taken: turning points, the
        hold, the release, over the top, the reel limit, the deployment's stages, and with
        release_rule perigee the perigee's arming."""
        out = [R.TURN, R.HOLD, R.RELEASE, R.OVER, R.REEL, R.DEPLOYED]
        if self.by_perigee:
            out.append(ARM_PERIGEE)
        return out

    def handover_weight(self, t) -> float:
        """The reel-rate law's weight against the deployment's during the hand-over."""
        return handover_weight(t - self.handover[0], self.cfg.handover_s)

    def law_rate_mps(self, alpha_rate):
        """The reel-rate law's rate (clamped)."""
        return self.law.rate_mps(alpha_rate, self.lambda_m, self.rate_limit_mps)

    def reel_rate_mps(self, t, y):
        """The reel rate the phase commands in continuous time: the deployment's law (the
        static law; the brake stage: the payout under the brake law, brake_payout_of), then
        the reel-rate law (blended in over the hand-over window); in the hold the reel brakes
        to rest at its deceleration limit (core.reel.braking_rate_mps)."""
        if self.pump:  # first: most of the mission, called on every evaluation
            law = self._law_rate(y[2], self.lambda_m, self.rate_limit_mps)
            if self.handover is None:
                return law
            w = handover_weight(t - self.handover[0], self.cfg.handover_s)
            return law if w >= 1.0 else (1.0 - w) * self.deployment_rate_mps(t, y) + w * law
        if self.stage == "static":
            return static_law_rate_mps(self.cfg, self.omega, y[self.reel])
        if self.stage == "brake":
            return self.brake_payout_of(y, self.brake_force_n(y))
        return braking_rate_mps(self.hold_rate, self.cfg.reel_accel_max_mps2, t - self.hold_t)

    def reel_rate_function(self):
        """reel_rate_mps as a function of (t, y) for the phase as it is now, valid until the
        next transition (a transition that changes the phase is terminal: the integrator starts
        again there and asks again). Swinging (no hand-over): the law's rate_mps on y[2] with
        its parameters bound once, for an integrator that evaluates it in every right-hand
        side; otherwise reel_rate_mps itself."""
        if self.pump and self.handover is None:
            rate, lambda_m, limit = self._law_rate, self.lambda_m, self.rate_limit_mps
            return lambda _t, y: rate(y[2], lambda_m, limit)
        return self.reel_rate_mps

    def in_handover(self, t) -> bool:
        """Inside the hand-over window (the reel rate blends two laws)."""
        return (self.pump and self.handover is not None
                and t - self.handover[0] < self.cfg.handover_s)

    def deployment_rate_mps(self, t, y):
        """What the deployment alone would command during the hand-over: the static law, or
        the brake stage's stopping profile continued by the motor."""
        if self.cfg.deployment == "static":
            return static_law_rate_mps(self.cfg, self.omega, y[self.reel])
        return braking_rate_mps(self.handover[1], self.cfg.deploy_accel_mps2,
                                t - self.handover[0])

    def brake_force_n(self, y):
        """The brake stage's law (core.deployment.brake_stage_force_n) on the full model's
        state (the orbit's kinematics at y[0])."""
        r, _r_dot, theta_dot, _ = self.orbit.kinematics(y[0])
        return brake_stage_force_n(self.cfg, self.stage_start, y[self.reel], self.mu / r**3,
                                   theta_dot, y[1], y[2], y[3], y[4])

    # -- the start ------------------------------------------------------------------------
    def start(self, t, y) -> None:
        """A mission at its target from the start holds (and arms) at once (the hold's start
        margin); with release_rule perigee one whose prediction is met arms at once."""
        if not self.deploying_config and R.HOLD.reached_at_start(self.amplitude_of(y),
                                                                 self.target_amplitude_rad):
            self.enter_hold(t, y)
        if self.by_perigee and ARM_PERIGEE.condition(t, y, self) > 0.0:
            self.arm_by_perigee(t, y)

    # -- the transitions (called by the rules) --------------------------------------------
    def enter_hold(self, t, y, record: dict | None = None) -> None:
        """Stop pumping (the reel brakes from its present rate) and arm the release (with
        release_rule perigee the hold is the amplitude cap only: ARM_PERIGEE arms).
        record: the hold's record where the integrator has its own (a sampled command's)."""
        rate = self.reel_rate_of(t, y)
        self.pump = False
        self.holding = True
        self.armed = self.armed or not self.by_perigee
        self.hold_t, self.hold_rate = t, rate
        if self.hold is None:
            self.hold = record if record is not None else {
                "time_s": t, "theta_rad": float(y[0]),
                "amplitude_deg": math.degrees(self.amplitude_of(y))}

    def aim_length_of(self, t, y) -> float:
        """The length the aiming rule predicts from; the landing rule also gets the reel's
        rate (LandingRule.set_reel: a hold from now brakes the reel to rest first; the perigee
        rule's prediction holds the reel at once, as before)."""
        if self.cfg.release_rule == "landing":
            rate = self.reel_rate_of(t, y) if self.pump or self.holding else 0.0
            return self.aim.length_for(self.length_of(y), float(y[self.reel]), rate,
                                       self.cfg.reel_accel_max_mps2)
        return self.length_of(y)

    def arm_by_perigee(self, t, y) -> None:
        """The aiming rule's decision at the event's state: hold if pumping, arm if it says so
        (its verdict before the half-swing gate: that gate places the event, Aim.evaluate)."""
        length = self.aim_length_of(t, y)
        self.aim.evaluate(t, y[0], y[1], y[2], length, self.pump)
        d = self.aim.raw
        landing_hold = self.pump and d is not None and d.margin is not None
        if self.pump:
            self.enter_hold(t, y)
        if d is None or d.arm or landing_hold:  # a landing hold is for the next crossing
            self.armed = True
            self.aim.arms(t, y[0], y[1], y[2], length)

    def turning_point(self, t, y, record: dict | None = None, arm: bool = True) -> None:
        """One more turning point; after release_after_librations of the final phase: armed
        (arm=False: a machine that keeps the record only, the plant's: the release logic
        arms)."""
        self.turning_points.append(record if record is not None else R.turning_point_record(
            t, y[0], y[1], self.length_of(y)))
        if arm and not self.deploying and R.ARM_LIBRATIONS.reached(
                len(self.turning_points) - self.tp_offset, self.cfg.release_after_librations):
            self.armed = True

    def stage_done(self, t, y) -> None:
        """The deployment stage ends: the brake stage (dynamic) or the hand-over starts."""
        rate = self.reel_rate_of(t, y)
        record = {"time_s": t, "theta_rad": float(y[0]), "alpha_deg": math.degrees(y[1]),
                  "amplitude_deg": math.degrees(self.amplitude_of(y)),
                  "reel_length_m": float(y[self.reel]), "reel_rate_mps": rate}
        self.stage_ends(t, float(y[self.reel]), rate, record)

    def stage_ends(self, t, reel_length_m: float, rate: float, record: dict) -> None:
        """The deployment's stage ends at reel_length_m, the reel at rate (stage_done; a
        sampled controller's first sample past the threshold, mission.phases): into
        next_phase, with record as its record (stage1 or deployed)."""
        if self.next_phase == PHASE_BRAKE:
            self.stage = "brake"
            self.stage_end_m = R.DEPLOYED.threshold_m(self.cfg, "brake")
            self.stage_start = (reel_length_m, max(0.0, rate))
            self.stage1 = record
        else:
            self.stage = None
            self.stage_end_m = math.inf
            self.pump = True
            self.handover = (t, rate)
            self.tp_offset = len(self.turning_points)
            self.deployed = record

    def end_handover(self, record: dict) -> None:
        """Sampled: the first sample past the hand-over's window (the swing law alone from
        here); record: its record."""
        self.handed_over = record

    def latch_hold(self) -> None:
        """Sampled: the controller's hold latch (the hold's condition on a sample: the reel
        held from here until unlatch_hold)."""
        self.holding = True

    def unlatch_hold(self) -> None:
        self.holding = False

    def arm(self) -> None:
        """Sampled: the release trigger's arming (mission.release.ReleaseTrigger)."""
        self.armed = True

    def count_at_target(self, reached: bool, continues: bool) -> int:
        """Sampled: one more accepted sample; reached: at the arming condition; continues: it
        continues the last (a new start counts from one). The consecutive count."""
        self.above_target = (self.above_target + 1 if continues else 1) if reached else 0
        return self.above_target

    def disarm(self) -> None:
        """Nothing trustworthy to arm on (a lost or diverged estimate): disarmed, the count at
        the target starts again."""
        self.armed = False
        self.above_target = 0

    def fire(self) -> None:
        """Sampled: the trigger fired (a release requested; release_at once it is done)."""
        self.fired = True

    def rearm(self) -> None:
        """The release that fired was not carried out: fire again at the next crossing."""
        self.fired = False

    def release_at(self, t, y, record: dict | None = None) -> None:
        self.released = True
        self.release = record if record is not None else self.release_record_of(t, y)
        self.end(R.STATUS_RELEASED)

    def hold_command(self, holds: bool, make_record=None) -> None:
        """Sampled: one more reel command to the attached capsule (holds: a hold command);
        the mission's hold is the start of the hold that lasts (mission.swing.lasting_hold).
        make_record() builds the record of a hold that starts here."""
        if not holds and self.hold is None:
            return
        starts = holds and self.hold is None
        self.hold = lasting_hold(self.hold, holds, make_record() if starts else None)
        self.holding = self.hold is not None

    def cut_after(self, t) -> None:
        """A release decided on an earlier state (at t): what the records hold after it goes."""
        self.turning_points[:] = [tp for tp in self.turning_points if tp["time_s"] <= t]
        if self.hold is not None and self.hold["time_s"] > t:
            self.hold = None

    def invalid(self) -> None:
        """A state no reel or tether can be in (core.invariants): nothing after it is trusted;
        this status overrides any other."""
        self.status = R.STATUS_INVALID_STATE

    def end(self, status: str) -> None:
        """The mission ends (the first end status is kept)."""
        if self.status == R.STATUS_RUNNING:
            self.status = status

    def outcome(self) -> dict:
        """status, hold, release, deployed, stage1 (MissionResult's fields)."""
        status = self.status if self.status != R.STATUS_RUNNING else R.STATUS_TIME_LIMIT
        return {"status": status, "hold": self.hold, "release": self.release,
                "deployed": self.deployed, "stage1": self.stage1}


__all__ = ["MissionMachine", "static_target_m"]
