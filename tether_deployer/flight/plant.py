"""The plant as a sampled system: the dynamics advanced one control period at a time.

PlantSimulator is what the ROS 2 plant node wraps (and what the closed loop below drives without
ROS). Each call of step() advances the state by one control period dt with a fixed-step RK4, in
n substeps so that substep * sqrt(EA / (m l)) <= 0.5 (the tether's longitudinal mode, the fastest
motion of the full model) and substep <= dt. The reel (core.reel) runs on the same substeps: over
each substep the dynamics see the constant reel rate that gives the reel's exact change of length
over it (its mean rate), and the reel follows the last command (zero-order hold) within its rate,
acceleration and length limits.

Pure Python floats throughout (a state is a list of 4 or 6 floats): no numpy and no solve_ivp per
step, so a step costs tens of microseconds. The adaptive reference integrator is
flight.simulate.simulate; test/test_plant.py checks this one against it.

Outputs are sampled at the end of each step (all TetherState fields as plain floats, state()).
The reduced (inextensible) model's tension depends on the reel acceleration: the sample uses the
mean reel acceleration over the last control period (the delta of the reel rate over dt), which is
what a tension sensor filtered at the control rate shows; the short ramps at the reel's
acceleration limit inside the period are not resolved in the reported tension (they are in the
motion).

Release: release() computes the release record with flight.simulate.release_record from the
current state, or from an earlier sampled state still in the history (release(at_step=k)), so a
release decided on state k gives the same result whenever it reaches the plant. After release the
libration state is frozen (alpha, alpha_rate and length keep their release values, tension 0);
time, the true anomaly and the reel go on.

The mission's record (the hold that lasts over the reel commands, the turning points, the
release, the end status) is a mission.machine.MissionMachine, changed by its transitions only;
the conditions are mission.rules' (OVER, REEL via the reel's limits, TIME_LIMIT), and
run_sampled_mission's controller and release logic (mission.phases, mission.release) take
theirs from the same rule objects and keep their state (phase, hold latch, armed, the turning
points they saw) in one onboard MissionMachine: what the flight software knows, beside the
plant's record of what happened.

Invariants (core.invariants): after every step the state is checked (everything finite, the
tether's length positive, the reel within its length limits and a margin); the first violation
is kept in `violation` and the status becomes STATUS_INVALID_STATE (run_sampled_mission ends
there; the plant node stops stepping, holds the reel and reports).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from ..core.averaging import amplitude_estimate_rad
from ..core.config import MissionConfig
from ..core.fidelity import dynamics_for
from ..core.invariants import LENGTH_MARGIN_M, LengthEnvelope, state_violation
from ..core.observer import Observer
from ..core.reel import MODE_BRAKE, MODE_HOLD, Reel, ReelLimits
from ..core.rk4 import rk4_step, rk4_step_floats
from ..mission.evidence import Sample
from ..mission.librations import turning_point_between
from ..mission.machine import MissionMachine
from ..mission.outcome import outcome_rule
from ..mission.phases import PHASE_BRAKE, PHASE_HANDOVER, Command, MissionSequencer
from ..mission.release import FIRE, ReleaseLogic
from ..mission.rules import HALF_PI as HALF_PI
from ..mission.rules import OVER, STATUS_REEL_LIMIT, STATUS_RUNNING, TIME_LIMIT
from ..mission.rules import STATUS_INVALID_STATE as STATUS_INVALID_STATE
from ..mission.rules import STATUS_OVER_THE_TOP as STATUS_OVER_THE_TOP
from ..mission.rules import STATUS_RELEASED as STATUS_RELEASED
from ..mission.separation import PublishedState
from .simulate import (
    MissionResult,
    SampleExtrema,
    mission_summary,
    release_record,
)

LONGITUDINAL_STEP_LIMIT = 0.5  # substep * sqrt(EA / (m l)) must not exceed this


class PlantSimulator:
    """Dynamics + reel, stepped by one control period. All quantities SI, plain floats.

    cfg: MissionConfig; model: "reduced" or "full" (default cfg.model); dt: control period [s]
    (default 1 / cfg.control_rate_hz); record: True keeps every sample for result() (about
    0.5 kB a step), "summary" only what summary() needs (the extrema, and the last `history` to
    2 `history` samples, which a late release may still cut off), so a mission of millions of
    steps runs in bounded memory; history: how many past samples release(at_step=...) can go
    back to.
    """

    def __init__(self, cfg: MissionConfig, model: str | None = None, dt: float | None = None,
                 record: bool | str = False, history: int = 256):
        self.cfg = cfg
        self.model = model or cfg.model
        self.orbit = cfg.orbit
        self.dyn = dynamics_for(cfg, self.model)  # gravity, beads: core.fidelity
        self.dt = 1.0 / cfg.control_rate_hz if dt is None else float(dt)
        if not (math.isfinite(self.dt) and self.dt > 0.0):
            raise ValueError(f"dt must be finite and > 0, got {dt}")
        self.reel = Reel(ReelLimits.from_config(cfg))
        self.length_envelope = LengthEnvelope(self.reel.limits)  # core.invariants
        self.invariant_margin_m = LENGTH_MARGIN_M
        self.violation: str | None = None  # why the state is impossible (then it stops)
        self._stiffness_per_mass = cfg.tether_stiffness_n / cfg.capsule_mass_kg
        # substeps() is 1 from this stretched length up (most missions, always)
        self._one_substep_length_m = self._stiffness_per_mass * (
            self.dt / LONGITUDINAL_STEP_LIMIT) ** 2
        # core.beads steps itself (compiled RK4 substeps, the mesh): the same signature
        self._rk4 = getattr(self.dyn, "rk4_step", None) or (
            _rk4_6 if self.dyn.n_states == 6 else _rk4)
        self._reel_index = self.dyn.REEL
        self._inertial = hasattr(self.dyn, "mother_kinematics")  # core.inertial, core.beads
        self._mu = self.orbit.mu_m3_s2
        self.t = 0.0
        self.step_index = 0
        if cfg.deployment == "dynamic" and self.model != "full":
            raise ValueError(f"model: deployment 'dynamic' needs the full model, got "
                             f"{self.model!r}")
        if cfg.deployment == "none":
            start = (cfg.initial_amplitude_rad, cfg.initial_length_m)
        else:  # ejected onto the local vertical, at rest in the frame
            start = (0.0, cfg.deploy_start_length_m)
        self.y = [float(v) for v in self.dyn.initial_state(
            cfg.initial_true_anomaly_rad, start[0], 0.0, start[1])]
        self.reel_accel_mps2 = 0.0  # mean over the last control period
        # the mission's record (mission.machine): the hold, the turning points, the release and
        # the end status, changed only by its transitions
        self.machine = MissionMachine(cfg, reel=self._reel_index, length_of=self.dyn.length)
        self.saturated = False  # the reel saturated during the last step
        self._frozen: tuple[float, float, float] | None = None  # alpha, alpha_rate, length
        self._history: deque = deque(maxlen=max(1, int(history)))
        if record not in (False, True, "summary"):
            raise ValueError(f"record must be False, True or 'summary', got {record!r}")
        self._record = record is True
        self._summarize = record == "summary"
        self._samples: list[tuple] = []
        self._window: list[tuple] = []  # "summary": the samples not yet folded into _extrema
        self._window_size = max(1, int(history))
        self._extrema: SampleExtrema | None = None
        self._update_outputs()
        self._history.append((0, 0.0, tuple(self.y), 0.0))

    # -- the mission's record (mission.machine.MissionMachine) ----------------------------
    @property
    def attached(self) -> bool:
        return not self.machine.released

    @property
    def status(self) -> str:
        return self.machine.status

    @property
    def hold_info(self) -> dict | None:
        return self.machine.hold

    @property
    def release_info(self) -> dict | None:
        return self.machine.release

    @property
    def turning_points(self) -> list[dict]:
        return self.machine.turning_points

    # -- commands --------------------------------------------------------------------------
    def command_rate(self, rate_mps: float) -> bool:
        """Zero-order-hold reel rate command [m/s], positive pays out; True if clamped."""
        if self.attached:
            self.machine.hold_command(False)
        return self.reel.command(rate_mps)

    def command_brake(self, force_n: float) -> None:
        """Idle the motor and let the tether slip off against a friction brake of force_n [N]
        (full model only: the payout rate comes from the tension)."""
        if self.model != "full":
            raise ValueError("command_brake: the brake needs the full model")
        if self.attached:
            self.machine.hold_command(False)
        self.reel.brake(force_n)

    def command_hold(self, record: bool = True) -> None:
        """Brake the reel to rest at its deceleration limit and hold it there.

        The mission's hold (MissionResult.hold) is mission.swing.lasting_hold over the
        recorded commands; record=False for holds that are not the controller's (a command
        timeout, say).
        """
        if record and self.attached:
            self.machine.hold_command(True, lambda: {
                "time_s": self.t, "theta_rad": self.y[0],
                "amplitude_deg": math.degrees(self.amplitude_estimate_rad)})
        self.reel.hold()

    # -- stepping --------------------------------------------------------------------------
    def substeps(self) -> int:
        """Number of RK4 substeps for the next step (from the current stretched length)."""
        length = max(self.length_m, 1.0)
        if length >= self._one_substep_length_m:
            return 1
        omega = math.sqrt(self._stiffness_per_mass / length)
        return max(1, math.ceil(self.dt * omega / LONGITUDINAL_STEP_LIMIT - 1e-12))

    def step(self, reel_motion: tuple[float, float] | None = None) -> None:
        """Advance by one control period dt and sample the outputs.

        reel_motion: the reel's measured motion instead of the reel model's (the plant node's
        reel feedback, reel_source 'joint_states'): (reel length [m], reel rate [m/s]) at the
        end of the step. The reel length then moves at the constant rate that reaches that
        length over the step (what RK4 integrates exactly), ends on it exactly, and the reel
        model is not advanced (its commands are kept, for the record). A measured length at
        or beyond a length limit ends the mission as the model's end stop does. None (the
        default): the reel model follows its commands, as always.
        """
        n = self.substeps()
        h = self.dt / n
        reel = self.reel
        rate_start = reel.rate_mps
        saturated = False
        length_limited = False
        y = self.y
        if reel_motion is not None:
            ri = self._reel_index
            length_end, rate_end = float(reel_motion[0]), float(reel_motion[1])
            mean = (length_end - y[ri]) / self.dt
            for _ in range(n):
                if self.attached:
                    y = self._rk4(self.dyn.derivatives, y, mean, h)
                else:
                    y = list(y)
                    y[0] = _rk4_theta(self.orbit, y[0], h)
            y = list(y)
            y[ri] = length_end
            reel.rate_mps = rate_end
            lim = reel.limits
            length_limited = not lim.length_min_m < length_end < lim.length_max_m
            saturated = length_limited or abs(rate_end) >= lim.rate_max_mps
        elif self.attached and reel.mode == MODE_BRAKE:
            # Payout against the brake: the rate is a function of the state, in every stage.
            dyn, force = self.dyn, reel.brake_force_n
            ri = self._reel_index

            def f(state, _rate):
                return dyn.derivatives(state, dyn.brake_payout_rate_mps(state, force))
            for _ in range(n):
                y = self._rk4(f, y, 0.0, h)
            if y[ri] >= reel.limits.length_max_m:  # the tether ran out: end stop
                y[ri] = reel.limits.length_max_m
                length_limited = saturated = True
            reel.rate_mps = dyn.brake_payout_rate_mps(y, force)
        elif self.attached:
            f, rk4 = self.dyn.derivatives, self._rk4
            ri = self._reel_index
            for _ in range(n):
                rs = reel.advance(h, y[ri])
                saturated = saturated or rs.saturated
                length_limited = length_limited or rs.length_limited
                # Constant rate over the substep: RK4 integrates the reel length exactly.
                y = rk4(f, y, rs.rate_mps, h)
        else:
            ri = self._reel_index
            for _ in range(n):
                if reel.braking:  # nothing pulls on the tether any more
                    reel.hold()
                rs = reel.advance(h, y[ri])
                saturated = saturated or rs.saturated
                y = list(y)
                y[0] = _rk4_theta(self.orbit, y[0], h)
                y[ri] += rs.rate_mps * h
        previous = (self.t, self.alpha_rad, self.alpha_rate_rad_s, self.true_anomaly_rad,
                    self.length_m)  # for the turning-point detector
        self.y = y
        self.t = (self.step_index + 1) * self.dt  # no drift from summing dt
        self.step_index += 1
        self.reel_accel_mps2 = (reel.rate_mps - rate_start) / self.dt
        self.saturated = saturated
        self._update_outputs()
        self._history.append((self.step_index, self.t, self._y_tuple, reel.rate_mps))
        envelope = self.length_envelope
        envelope.update(reel.limits)
        violation = state_violation(
            self.length_m, self.reel_length_m,
            (*self._y_tuple, self.reel_rate_mps, self.length_rate_mps, self.tension_n,
             self.amplitude_estimate_rad, self.orbit_radius_m),
            envelope.min_m, envelope.max_m, self.invariant_margin_m)
        if violation is not None:  # the first one is kept: nothing after it is trusted
            self.violation = self.violation or f"step {self.step_index}: {violation}"
            self.machine.invalid()
        elif self.attached:
            self._detect_turning_point(previous)
            if OVER.reached(y[1]):
                self.machine.end(STATUS_OVER_THE_TOP)
            elif length_limited:  # the reel's model (or the measured reel) at a length limit
                self.machine.end(STATUS_REEL_LIMIT)

    # -- release ---------------------------------------------------------------------------
    def release(self, at_step: int | None = None) -> dict:
        """Release the capsule at the current sample or at an earlier one still in the history.

        Returns the release record (flight.simulate.release_record); calling it again returns the
        same record. A step not in the history (too old, or in the future) releases at the current
        sample.
        """
        if not self.attached:
            return self.release_info
        sample = None
        if at_step is not None and at_step != self.step_index:
            for entry in self._history:
                if entry[0] == at_step:
                    sample = entry
                    break
        if sample is None:
            sample = (self.step_index, self.t, tuple(self.y), self.reel.rate_mps)
        step, t, y, rate = sample
        record = release_record(self.dyn, t, list(y), rate)
        record["step"] = int(step)
        self.machine.release_at(t, y, record)
        self._frozen = (y[1], y[2], self.dyn.length(y))
        if self._record:
            while self._samples and self._samples[-1][0] > step:
                self._samples.pop()
        while self._window and self._window[-1][0] > step:
            self._window.pop()
        self.machine.cut_after(t)  # what came after the state the release was decided on
        self._update_outputs()
        return self.release_info

    # -- outputs ---------------------------------------------------------------------------
    def _update_outputs(self) -> None:
        y = self.y
        dyn = self.dyn
        if self._inertial:  # exact gravity: the mother's own state
            r, _r_dot, theta_dot = dyn.mother_kinematics(y)
        else:
            r, _r_dot, theta_dot, _ = self.orbit.kinematics(y[0])
        rate = self.reel.rate_mps
        self.true_anomaly_rad = y[0]
        self.true_anomaly_rate_rad_s = theta_dot
        self.orbit_radius_m = r
        self.reel_length_m = y[self._reel_index]
        self.reel_rate_mps = rate
        self._y_tuple = tuple(y)
        if self.attached:
            alpha, alpha_rate = self.alpha_rad, self.alpha_rate_rad_s = y[1], y[2]
            self.length_m = dyn.length(y)
            self.length_rate_mps = dyn.length_rate(y, rate)
            self.tension_n = dyn.tension_n(y, rate, self.reel_accel_mps2)
        else:
            alpha, alpha_rate, self.length_m = self.alpha_rad, self.alpha_rate_rad_s, _ = (
                self._frozen)
            self.length_rate_mps = 0.0
            self.tension_n = 0.0
        self.amplitude_estimate_rad = amplitude_estimate_rad(alpha, alpha_rate, r, self._mu)
        if self._record and self.attached:
            self._samples.append((self.step_index, self.t, self._y_tuple, rate, self.tension_n,
                                  self.amplitude_estimate_rad, self.length_m))
        elif self._summarize and self.attached:
            window = self._window
            window.append((self.step_index, self.t, y[0], self.length_m, self.reel_length_m,
                           self.tension_n, self.amplitude_estimate_rad))
            if len(window) > 2 * self._window_size:  # fold the older half in one go: those
                old = window[:-self._window_size]   # are too old for a release to cut off
                del window[:-self._window_size]
                self._extrema = _fold(self._extrema, old)

    def state(self) -> dict:
        """The current sample: every TetherState field except the header, as plain values."""
        return {
            "step": self.step_index,
            "alpha_rad": self.alpha_rad,
            "alpha_rate_rad_s": self.alpha_rate_rad_s,
            "length_m": self.length_m,
            "length_rate_mps": self.length_rate_mps,
            "reel_length_m": self.reel_length_m,
            "reel_rate_mps": self.reel_rate_mps,
            "tension_n": self.tension_n,
            "true_anomaly_rad": self.true_anomaly_rad,
            "true_anomaly_rate_rad_s": self.true_anomaly_rate_rad_s,
            "orbit_radius_m": self.orbit_radius_m,
            "amplitude_estimate_rad": self.amplitude_estimate_rad,
            "capsule_attached": self.attached,
            **dict(zip(("out_of_plane_rad", "out_of_plane_rate_rad_s"),
                       self.out_of_plane() or (0.0, 0.0), strict=True)),
        }

    def out_of_plane(self) -> tuple[float, float] | None:
        """(angle [rad], rate [rad/s]) of the capsule out of the orbit plane (core.beads), None
        for the planar models or after the release: TetherState's out_of_plane_rad and
        out_of_plane_rate_rad_s (0 where None), and what the exit-angle sensor's out-of-plane
        channel gives the law with state_source estimate (core.sensors: passed as it is)."""
        if self.attached and hasattr(self.dyn, "capsule"):
            return self.y[9], self.y[10]
        return None

    def capsule_position_m(self) -> tuple[float, float, float]:
        """Capsule position relative to the mother satellite in the orbital frame [m]:
        rho = -l (cos alpha, sin alpha, 0) (x radial outward, y along-track)."""
        if self.attached and hasattr(self.dyn, "capsule"):  # core.beads: in 3-D
            return tuple(float(v) for v in self.dyn.capsule(self.y)[0])
        a, length = self.alpha_rad, self.length_m
        return (-length * math.cos(a), -length * math.sin(a), 0.0)

    def tether_shape_m(self) -> list[tuple[float, float, float]]:
        """The tether's points from the mother (the origin) to the capsule in the orbital frame
        [m]: the beads' nodes (core.beads), else the straight line of the other models."""
        if self.attached and hasattr(self.dyn, "shape"):
            return [tuple(float(v) for v in p) for p in self.dyn.shape(self.y)]
        return [(0.0, 0.0, 0.0), self.capsule_position_m()]

    def tension_vector_n(self) -> tuple[float, float, float]:
        """Tether force on the capsule [N] in the orbital frame: along the tether, toward the
        mother satellite, magnitude tension_n (zero when slack or released)."""
        if self.attached and hasattr(self.dyn, "capsule_force_n"):  # core.beads: its segment's
            return tuple(float(v) for v in self.dyn.capsule_force_n(self.y, self.reel.rate_mps))
        a, tension = self.alpha_rad, self.tension_n
        return (tension * math.cos(a), tension * math.sin(a), 0.0)

    def _detect_turning_point(self, previous) -> None:
        point = turning_point_between(previous, (self.t, self.alpha_rad, self.alpha_rate_rad_s,
                                                 self.true_anomaly_rad, self.length_m))
        if point is not None:
            self.machine.turning_point(point["time_s"], None, record=point, arm=False)

    def published_state(self, step: int) -> PublishedState | None:
        """The attached state of this step as it was sampled (state()), while in the history."""
        for entry in reversed(self._history):
            if entry[0] == step:
                y = entry[2]
                return PublishedState(step, y[0], y[1], y[2], self.dyn.length(y))
            if entry[0] < step:
                break
        return None

    # -- the whole mission -----------------------------------------------------------------
    def result(self) -> MissionResult:
        """The recorded mission (record=True) as a core MissionResult, up to the release."""
        if not self._record or not self._samples:
            raise RuntimeError("result() needs PlantSimulator(record=True)")
        s = self._samples
        width = getattr(self.dyn, "record_width", None)  # core.beads: node count varies
        states = np.array([row[2][:width] for row in s] if width else [row[2] for row in s])
        status = self.machine.outcome()["status"]
        return MissionResult(
            config=self.cfg, model=self.model, status=status,
            time_s=np.array([row[1] for row in s]), states=states,
            theta_rad=states[:, 0], alpha_rad=states[:, 1], alpha_rate_rad_s=states[:, 2],
            length_m=np.array([row[6] for row in s]), reel_length_m=states[:, self._reel_index],
            reel_rate_mps=np.array([row[3] for row in s]),
            tension_n=np.array([row[4] for row in s]),
            amplitude_rad=np.array([row[5] for row in s]),
            turning_points=list(self.turning_points), hold=self.hold_info,
            release=self.release_info)

    def summary(self) -> dict:
        """MissionResult.summary() of the mission so far, up to the release: from result() with
        record=True, from the running extrema with record="summary"."""
        if self._record:
            return self.result().summary()
        if not self._summarize:
            raise RuntimeError("summary() needs PlantSimulator(record=True or 'summary')")
        extrema = None if self._extrema is None else SampleExtrema(**vars(self._extrema))
        if self._window:
            extrema = _fold(extrema, self._window)
        status = self.machine.outcome()["status"]
        return mission_summary(self.model, status, list(self.turning_points), self.hold_info,
                               self.release_info, None, None, extrema)

    @property
    def time_limit_s(self) -> float:
        return TIME_LIMIT.limit_s(self.cfg)


def _fold(extrema: SampleExtrema | None, samples: list[tuple]) -> SampleExtrema:
    """extrema with window samples (step, t, theta, length, reel length, tension, amplitude)
    folded in (min and max over the batch at C speed, not a Python call per sample)."""
    _step, t, theta, _l, _rl, _tn, _amp = samples[-1]
    columns = list(zip(*samples, strict=True))
    batch = SampleExtrema(samples[0][1], t, samples[0][2], theta, min(columns[3]),
                          max(columns[3]), min(columns[4]), max(columns[4]), min(columns[5]),
                          max(columns[5]), max(columns[6]))
    if extrema is None:
        return batch
    extrema.merge(batch)
    return extrema


def _rk4(f, y, rate, h):
    """One RK4 step of dy/dt = f(y, rate) on a state of plain floats (core.rk4)."""
    return rk4_step_floats(f, y, h, rate)


def _rk4_6(f, y, rate, h):
    """_rk4 (core.rk4.rk4_step_floats) written out for the full model's six states, bit for
    bit the same numbers (test_plant checks it): the loops cost about half of a lockstep plant
    step."""
    h2 = 0.5 * h
    y0, y1, y2, y3, y4, y5 = y
    a0, a1, a2, a3, a4, a5 = f(y, rate)
    b0, b1, b2, b3, b4, b5 = f([y0 + h2 * a0, y1 + h2 * a1, y2 + h2 * a2, y3 + h2 * a3,
                                y4 + h2 * a4, y5 + h2 * a5], rate)
    c0, c1, c2, c3, c4, c5 = f([y0 + h2 * b0, y1 + h2 * b1, y2 + h2 * b2, y3 + h2 * b3,
                                y4 + h2 * b4, y5 + h2 * b5], rate)
    d0, d1, d2, d3, d4, d5 = f([y0 + h * c0, y1 + h * c1, y2 + h * c2, y3 + h * c3,
                                y4 + h * c4, y5 + h * c5], rate)
    h6 = h / 6.0
    return [y0 + h6 * (a0 + 2.0 * (b0 + c0) + d0), y1 + h6 * (a1 + 2.0 * (b1 + c1) + d1),
            y2 + h6 * (a2 + 2.0 * (b2 + c2) + d2), y3 + h6 * (a3 + 2.0 * (b3 + c3) + d3),
            y4 + h6 * (a4 + 2.0 * (b4 + c4) + d4), y5 + h6 * (a5 + 2.0 * (b5 + c5) + d5)]


def _rk4_theta(orbit, theta, h):
    """The mother's true anomaly advanced by h (RK4 on dtheta/dt = h_orbit / R^2)."""
    return rk4_step(lambda th: orbit.kinematics(th)[2], theta, h)


def apply_command(plant: PlantSimulator, command: Command) -> None:
    """Hand a core.deployment.Command to the plant's reel."""
    if command.mode == MODE_HOLD:
        plant.command_hold()
    elif command.mode == MODE_BRAKE:
        plant.command_brake(command.brake_force_n)
    else:
        plant.command_rate(command.reel_rate_mps)


def run_sampled_mission(cfg: MissionConfig, model: str | None = None, *, measure=None,
                        delay_steps: int = 0) -> MissionResult:
    """The mission of the node suite in lockstep, without ROS: the same plant, controller and
    release trigger on the same samples, in the same order (release decided on sample k is
    applied at sample k; the command answering sample k is held over the next period).

    For robustness studies: measure(alpha, alpha_rate, amplitude) -> the same three as the
    controller and the release logic see them (e.g. with sensor noise; default: exact), and
    delay_steps control periods between a sample and the command answering it reaching the reel.
    """
    plant = PlantSimulator(cfg, model, record=True)
    controller = MissionSequencer(cfg)
    # cfg.state_source / release_rule (core.observer, mission.outcome): None with the defaults
    observer = Observer(cfg) if cfg.state_source != "truth" else None
    rule = outcome_rule(cfg)
    tolerances = observer.evidence_tolerances() if observer else (0.0, 0.0)
    release = ReleaseLogic.from_config(cfg, alpha_tolerance_rad=tolerances[0],
                                       rate_tolerance_rad_s=tolerances[1],
                                       machine=controller.machine)  # one onboard state
    pending: deque = deque()
    t_end = plant.time_limit_s
    while True:
        seen = (plant.alpha_rad, plant.alpha_rate_rad_s, plant.amplitude_estimate_rad)
        if measure is not None:
            seen = measure(*seen)
        if observer is not None:
            seen = observer.observe(plant)
        armed = hold = None
        if rule is not None and seen is not None:
            armed, hold = rule.sample(plant.t, plant.true_anomaly_rad, seen[0], seen[1], seen[2],
                                      plant.length_m, plant.reel_length_m, plant.reel_rate_mps)
        if seen is None or (observer is not None and observer.diverged):
            plant.command_hold(record=False)  # nothing (trustworthy) to act on: hold, disarm
            release.lost_estimate()
            plant.step()
            if TIME_LIMIT.reached(plant.t, t_end) or plant.violation:
                break
            continue
        if release.on_sample(Sample(plant.step_index, plant.t, *seen), reached=armed) == FIRE:
            plant.release()
        if plant.status != STATUS_RUNNING or TIME_LIMIT.reached(plant.t, t_end):
            break
        pending.append(controller.command(
            plant.t, plant.reel_length_m, plant.reel_rate_mps, seen[0], seen[1], plant.length_m,
            plant.length_rate_mps, plant.true_anomaly_rate_rad_s, plant.orbit_radius_m, seen[2],
            hold, plant.tension_n if observer is None else observer.tension_n,
            plant.out_of_plane()))  # state_source estimate: the exit sensor's second angle
        if len(pending) > delay_steps:
            apply_command(plant, pending.popleft())
        plant.step()
    result = plant.result()
    result.stage1 = controller.record(PHASE_BRAKE)
    result.deployed = controller.record(PHASE_HANDOVER)
    if rule is not None:  # the aiming rule's guidance, as flight.simulate reports it
        rule.note_release(result.release)
        result.guidance = rule.report()
    return result
