"""A whole mission: pump with the swing law, hold at the target amplitude, release at the vertical.

The mission is integrated with an adaptive integrator step by step; events are located inside a
step on the cubic Hermite interpolant of the two step ends, and the state at a terminal event
(switch to hold, release) is then integrated to exactly, so that the next phase starts from an
integrated state rather than an interpolated one.

The events and what they do are the mission's rules (mission.rules: each rule's condition,
direction and transition) on the one mission state machine (mission.machine.MissionMachine:
phase, hold, armed, release, turning points, end status); the reel rate of each phase is the
machine's too. This module only locates the conditions and calls the transitions.

Integrators (see docs/derivation.md):
  reduced -- DOP853 (explicit, order 8): the problem is smooth and not stiff.
  full    -- LSODA: the tether's longitudinal mode (period ~17 s for 25 km of 0.5 mm Dyneema and
             6 kg) is stiff against the libration (~3,100 s). An explicit method would be held to
             steps of a few seconds by stability; LSODA switches to BDF and takes steps set by the
             accuracy of the slow motion. The fast mode is damped (Kelvin-Voigt), and BDF damps
             what is left of it numerically; the quasi-static stretch is what the steps follow.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import ode
from scipy.optimize import brentq, minimize_scalar

from ..core.averaging import amplitude_estimate_rad
from ..core.beads import node_count
from ..core.coast import field_release_record
from ..core.config import MissionConfig
from ..core.entry import entry_interface
from ..core.fidelity import dynamics_for
from ..core.perigee import release_outcome
from ..core.reel import braking_rate_mps
from ..mission.machine import MissionMachine
from ..mission.rules import STATUS_OVER_THE_TOP as STATUS_OVER_THE_TOP
from ..mission.rules import STATUS_REEL_LIMIT as STATUS_REEL_LIMIT
from ..mission.rules import STATUS_RELEASED as STATUS_RELEASED
from ..mission.rules import STATUS_RUNNING as STATUS_RUNNING
from ..mission.rules import STATUS_TIME_LIMIT, TIME_LIMIT, SampledInputs, refuse_sampled_law
from ..mission.taut import out_of_plane_amplitude_rad, out_of_plane_frequency_sq

RTOL = {"reduced": 3e-13, "full": 1e-9}  # reduced: energy to 1e-10 over 10 orbits
ATOL = {"reduced": 1e-15, "full": 1e-10}
RTOL["beads"], ATOL["beads"] = 1e-7, 1e-6  # core.beads (positions in m, 1e-6 m of 25 km)

OUTPUT_INTERVAL_S = 20.0  # grid of the full model's samples: 1/150 of a libration
# core.beads: fixed steps of the dynamics' own RK4 (dyn.advance), the reel rate held over each
# (a zero-order hold, as the plant's control period holds it); 1/6000 of a libration
FIXED_STEP_S = 0.5
#: a beads run estimated longer than this gets a progress bar (simulate's progress)
PROGRESS_AFTER_S = 5.0



@dataclass
class MissionResult:
    """Trajectory samples (one per integrator step and event) and the mission's events."""

    config: MissionConfig
    model: str
    status: str
    time_s: np.ndarray
    states: np.ndarray  # one row per sample; columns as in models (reduced 4, full 6)
    theta_rad: np.ndarray
    alpha_rad: np.ndarray
    alpha_rate_rad_s: np.ndarray
    length_m: np.ndarray
    reel_length_m: np.ndarray
    reel_rate_mps: np.ndarray
    tension_n: np.ndarray
    amplitude_rad: np.ndarray
    turning_points: list[dict] = field(default_factory=list)
    hold: dict | None = None
    release: dict | None = None
    deployed: dict | None = None  # end of a deployment phase (hand-over to the swing law)
    stage1: dict | None = None  # dynamic deployment: end of the first stage (brake stage on)
    # simulate's (tension min, max) along the trajectory between the samples (_TensionTrack)
    tension_extremes_n: tuple[float, float] | None = None
    slack: dict | None = None  # simulate's full model: the slack episodes (_TensionTrack)
    # a sampled law on the beads tether (_SampledLaw): every segment's least tension, the time
    # below tension_min_n, the slack episodes of any segment, the out-of-plane amplitude
    segments: dict | None = None
    guidance: dict | None = None  # an aiming release rule's report (mission.outcome.Aim.report)

    def summary(self) -> dict:
        """The summary printed by `simulate --json` (and, from the nodes, `mission --json`).

        The tension range is the samples' and, from simulate, that of the trajectory between
        them (tension_extremes_n): the peak of a snap lies between the full model's 20 s
        samples. From simulate's full model it also has "slack": the slack episodes (tension
        zero) found there (see _TensionTrack.finish)."""
        low, high = float(self.tension_n.min()), float(self.tension_n.max())
        if self.tension_extremes_n is not None:
            low = min(low, self.tension_extremes_n[0])
            high = max(high, self.tension_extremes_n[1])
        out = mission_summary(
            self.model, self.status, self.turning_points, self.hold, self.release, self.deployed,
            self.stage1, SampleExtrema(
                float(self.time_s[0]), float(self.time_s[-1]), float(self.theta_rad[0]),
                float(self.theta_rad[-1]), float(self.length_m.min()),
                float(self.length_m.max()), float(self.reel_length_m.min()),
                float(self.reel_length_m.max()), low, high, float(self.amplitude_rad.max())))
        if self.slack is not None:
            out["slack"] = self.slack
        if self.segments is not None:
            out["segments"] = self.segments
        if self.guidance is not None:
            out["guidance"] = self.guidance
        return out


@dataclass
class SampleExtrema:
    """What a mission summary needs of its samples: first and last time and true anomaly, and
    the ranges of length, reel length, tension and the amplitude estimate (SI)."""

    time_first_s: float
    time_last_s: float
    theta_first_rad: float
    theta_last_rad: float
    length_min_m: float
    length_max_m: float
    reel_length_min_m: float
    reel_length_max_m: float
    tension_min_n: float
    tension_max_n: float
    amplitude_max_rad: float

    def merge(self, later: SampleExtrema) -> None:
        """Fold in the extrema of later samples."""
        self.time_last_s, self.theta_last_rad = later.time_last_s, later.theta_last_rad
        self.length_min_m = min(self.length_min_m, later.length_min_m)
        self.length_max_m = max(self.length_max_m, later.length_max_m)
        self.reel_length_min_m = min(self.reel_length_min_m, later.reel_length_min_m)
        self.reel_length_max_m = max(self.reel_length_max_m, later.reel_length_max_m)
        self.tension_min_n = min(self.tension_min_n, later.tension_min_n)
        self.tension_max_n = max(self.tension_max_n, later.tension_max_n)
        self.amplitude_max_rad = max(self.amplitude_max_rad, later.amplitude_max_rad)


def mission_summary(model: str, status: str, turning_points: list, hold, release, deployed,
                    stage1, extrema: SampleExtrema) -> dict:
    """The mission summary, from the events and the samples' extrema (MissionResult.summary,
    and PlantSimulator.summary for the nodes' long missions without every sample kept)."""
    end_theta = release["theta_rad"] if release else extrema.theta_last_rad
    return {
        "model": model,
        "status": status,
        "turning_points": turning_points,
        "librations": len(turning_points) // 2,
        "hold": hold,
        "release": release,
        "deployed": deployed,
        "stage1": stage1,
        "length_min_m": extrema.length_min_m,
        "length_max_m": extrema.length_max_m,
        "reel_length_min_m": extrema.reel_length_min_m,
        "reel_length_max_m": extrema.reel_length_max_m,
        "tension_min_n": extrema.tension_min_n,
        "tension_max_n": extrema.tension_max_n,
        "amplitude_max_deg": math.degrees(extrema.amplitude_max_rad),
        "orbits": float((end_theta - extrema.theta_first_rad) / (2.0 * math.pi)),
        "mission_time_s": float(extrema.time_last_s - extrema.time_first_s),
    }


def release_record(dyn, time_s: float, y, reel_rate: float, kinematics=None) -> dict:
    """Everything known about a release from state y; shared by simulate, the plant and a bag.
    kinematics: the mother's (R, R_dot, theta_dot) when y does not hold them (a bag's state,
    bag.mission); by default the mother's own (exact gravity) or the orbit's at y[0]."""
    if kinematics is not None:
        r, r_dot, theta_dot = kinematics
    elif hasattr(dyn, "mother_kinematics"):  # exact gravity: the mother's own state
        r, r_dot, theta_dot = dyn.mother_kinematics(y)
    else:
        r, r_dot, theta_dot, _ = dyn.orbit.kinematics(y[0])
    length = dyn.length(y)
    length_rate = dyn.length_rate(y, reel_rate)
    out = release_outcome(r, r_dot, theta_dot, y[1], y[2], length, length_rate,
                          dyn.orbit.mu_m3_s2)
    entry = entry_interface(np.array(out.position_m), np.array(out.velocity_mps),
                            dyn.orbit.mu_m3_s2)
    record = {
        "time_s": time_s,
        "theta_rad": float(y[0]),
        "alpha_rad": float(y[1]),
        "alpha_rate_rad_s": float(y[2]),
        "amplitude_deg": math.degrees(amplitude_estimate_rad(y[1], y[2], r, dyn.orbit.mu_m3_s2)),
        "length_m": float(length),
        "length_rate_mps": float(length_rate),
        "orbit_radius_m": r,
        "delta_h_m": out.delta_h_m,
        "delta_h_two_body_m": out.delta_h_two_body_m,
        "perigee_radius_m": out.perigee_radius_m,
        "perigee_altitude_m": out.perigee_altitude_m,
        "capsule_position_m": list(out.position_m),
        "capsule_velocity_mps": list(out.velocity_mps),
        "entry": entry.as_dict() if entry else None,
    }
    # issue 22: exact gravity, the coast integrated in the mother's field (core.coast)
    record.update(field_release_record(dyn, y, (r, r_dot, theta_dot), length, length_rate) or {})
    return record


def _hermite(t0, y0, f0, t1, y1, f1, t):
    """The cubic Hermite interpolant of two step ends at t: arrays, or lists of floats (the same
    numbers, term by term in the same order, at a float's speed: a list for a list)."""
    h = t1 - t0
    s = (t - t0) / h
    s2, s3 = s * s, s * s * s
    a0, a1, a2, a3 = 2 * s3 - 3 * s2 + 1, (s3 - 2 * s2 + s) * h, -2 * s3 + 3 * s2, (s3 - s2) * h
    if isinstance(y0, list):
        return [a0 * p + a1 * q + a2 * u + a3 * v
                for p, q, u, v in zip(y0, f0, y1, f1, strict=True)]
    return a0 * y0 + a1 * f0 + a2 * y1 + a3 * f1


class _Stepper:
    """Drives scipy's Fortran integrators with little Python overhead per step.

    dop853: on_step after every accepted step (solout). lsoda: on_step on a grid of
    output_interval_s; LSODA keeps its own steps and interpolates to the grid, so the grid costs
    one callback per point and nothing else.

    on_internal(t_prev, t, y, interpolate), if given, watches the trajectory between on_step's
    points, before each of them. dop853: it is called after each of the integrator's steps, with
    interpolate(tt) the cubic Hermite interpolant of the step's ends. lsoda: scipy's ode does not
    offer LSODA's steps (`integrate(step=True)` is not for lsoda), so the trajectory is sampled
    instead: on_internal is called at each sample, at times it chooses (it returns the longest
    spacing it wants next; a first call with t_prev == t starts each run), taken with
    `ode.integrate` to extra output times between the grid's points, always forward.
    `integrate` (itask 1) interpolates inside LSODA's own steps, whose sizes do not depend on
    the output times, so the grid's states are the same with on_internal or without (byte for
    byte: test_core_simulate) -- except on the first interval, where LSODA's first step
    depends on the first output time: it is sampled on a second solver started alike, and the
    main one goes to the grid's first point as without on_internal. interpolate(tt), for
    tt >= t_prev in the same run, is the state integrated afresh from (t_prev, y_prev) (another
    solver; cheapest for rising tt), for the few searches between samples.
    """

    def __init__(self, rhs, t0, y0, t_end, method, rtol, atol, output_interval_s,
                 on_internal=None, advance=None, fixed_step_s=FIXED_STEP_S, end_of=None):
        self.rhs, self.method, self.rtol, self.atol = rhs, method, rtol, atol
        # end_of(t, y): what on_step (and on_internal) need at a step's end, computed once a
        # step; its first two items are dy/dt and y there, both arrays or both lists of floats
        # (the Hermite interpolant's ends)
        self.end_of = end_of or (lambda t, y: (np.asarray(self.rhs(t, y)), y))
        self.fixed_step_s = fixed_step_s
        self.advance = advance  # method "fixed": advance(t, y, h) -> the state at t + h
        self.t0, self.y0, self.t_end = t0, np.asarray(y0, float), t_end
        self.output_interval_s = output_interval_s
        self.on_internal = on_internal

    def _solver(self, t0, y0):
        solver = ode(self.rhs)
        solver.set_integrator(self.method, rtol=self.rtol, atol=self.atol, nsteps=10**6)
        solver.set_initial_value(y0, t0)
        return solver

    @staticmethod
    def _integrate(solver, t):
        y = solver.integrate(t)
        if not solver.successful():
            raise RuntimeError(f"integrator failed at t = {solver.t:.3f} s")
        return y.copy()

    def run(self, on_step):
        """Call on_step(t, y, end) after every step (or grid point) until it returns True or
        t_end; end = end_of(t, y), computed once a step (on_internal gets the same)."""
        end_of = self.end_of
        if self.method == "fixed":  # core.beads: steps of FIXED_STEP_S, as dop853's
            solout = (self._dop853_solout(on_step) if self.on_internal is not None
                      else lambda t, y: -1 if on_step(t, y.copy(), end_of(t, y)) else 0)
            for t, y in self._fixed_steps(self.t0, self.y0, self.t_end):
                if solout(t, y) == -1:
                    return
            return
        solver = self._solver(self.t0, self.y0)
        if self.method == "dop853":
            if self.on_internal is None:
                solver.set_solout(lambda t, y: -1 if on_step(t, y.copy(), end_of(t, y)) else 0)
            else:
                solver.set_solout(self._dop853_solout(on_step))
            solver.integrate(self.t_end)
            return
        watch = self.on_internal
        if watch is not None:
            t_s, y_s = self.t0, self.y0
            spacing = watch(t_s, t_s, y_s, lambda _tt: y_s)
            first = self._solver(self.t0, self.y0)  # samples the first interval (see above)
        k = 1
        while True:
            t = min(self.t0 + k * self.output_interval_s, self.t_end)
            if watch is not None:
                source = first if k == 1 else solver
                while t_s + spacing * (1.0 + 1e-6) < t:  # no sliver before the grid's point
                    t_next = t_s + spacing
                    y_next = self._integrate(source, t_next)
                    spacing = watch(t_s, t_next, y_next, self._interpolator(t_s, y_s))
                    t_s, y_s = t_next, y_next
            solver.integrate(t)
            if not solver.successful():
                raise RuntimeError(f"integrator failed at t = {solver.t:.3f} s")
            y = solver.y.copy()
            end = end_of(t, y)
            if watch is not None:
                spacing = watch(t_s, t, y, self._interpolator(t_s, y_s), end)
                t_s, y_s = t, y
            if on_step(t, y, end) or t >= self.t_end:
                return
            k += 1

    def _interpolator(self, t0, y0):
        """The state at tt >= t0 integrated from (t0, y0) on a solver of its own, made on the
        first call and again when tt goes back."""
        own = {"solver": None}

        def interpolate(tt):
            if tt == t0:
                return y0
            solver = own["solver"]
            if solver is None or tt < solver.t:
                solver = own["solver"] = self._solver(t0, y0)
            return self._integrate(solver, tt)

        return interpolate

    def _dop853_solout(self, on_step):
        """solout calling on_internal with the step's Hermite interpolant (the end slopes: the
        ends' end_of, computed once a step for on_step as well)."""
        last = [self.t0, None, None]  # t, and end_of's (dy/dt, y) there (None: not yet)
        end_of, on_internal = self.end_of, self.on_internal

        def solout(t, y):
            y = y.copy()
            end = end_of(t, y)
            t0 = last[0]
            if t > t0:
                if last[1] is None:
                    last[1:] = end_of(t0, self.y0)[:2]
                f0, y0, f1, y1 = last[1], last[2], end[0], end[1]

                def interpolate(tt):
                    return _hermite(t0, y0, f0, t, y1, f1, tt)

                on_internal(t0, t, y, interpolate, end)
                last[:] = t, f1, y1
            return -1 if on_step(t, y, end) else 0

        return solout

    def _fixed_steps(self, t0, y0, t_end):
        """Method "fixed": (t, y) after each step of fixed_step_s (FIXED_STEP_S; a sampled
        law's: its control period) from t0, the last one shortened to end at t_end."""
        k, y, step = 1, np.asarray(y0, float), self.fixed_step_s
        while True:
            start, t = t0 + (k - 1) * step, min(t0 + k * step, t_end)
            y = self.advance(start, y, t - start)
            yield t, y
            if t >= t_end:
                return
            k += 1

    def state_at(self, t0, y0, t):
        """Integrate exactly from (t0, y0) to t (used at terminal events)."""
        if t == t0:
            return np.asarray(y0, float)
        if self.method == "fixed":  # on run()'s grid from t0, the last step shorter
            *_, (_t, y) = self._fixed_steps(t0, y0, t)
            return y
        solver = self._solver(t0, y0)
        solver.integrate(t)
        return solver.y.copy()


def _start_state(cfg: MissionConfig, dyn):
    if cfg.deployment != "none":  # ejected onto the local vertical, at rest in the frame
        return dyn.initial_state(cfg.initial_true_anomaly_rad, 0.0, 0.0, cfg.deploy_start_length_m)
    return dyn.initial_state(cfg.initial_true_anomaly_rad, cfg.initial_amplitude_rad, 0.0,
                             cfg.initial_length_m)


def beads_wall_estimate_s(cfg: MissionConfig, dyn=None, y0=None) -> float:
    """The wall time [s] a beads run of cfg would take to its time limit, estimated before it
    starts; 0 for the other models. Refused (ValueError naming the keys that make the tether
    stiff) above beads_wall_budget_s.

    The estimate: (time limit / FIXED_STEP_S) x substeps per step (core.beads rk4_substeps: the
    RK4 substep dt = 0.8 min(2.785 / rate, 2.828 / omega), omega = 2 sqrt(EA sum(1/L) / m)
    and rate = 2 C sum(1/L) / m at the lightest node: BeadsDynamics.fastest_modes) x the
    substep's cost timed at the start state (substep_cost_s) x N / (nodes at the start) (a
    deployment adds nodes). At the start state's mesh: as the reel's segment goes from ls / 2
    to 2 ls the substeps vary up to 2x; a mission that releases stops earlier."""
    if dyn is None:
        dyn = dynamics_for(cfg, cfg.model)
    if not hasattr(dyn, "advance"):
        return 0.0
    y0 = np.asarray(_start_state(cfg, dyn) if y0 is None else y0, float)
    t_end = cfg.time_limit_orbits * cfg.orbit.period_s
    steps = math.ceil(t_end / FIXED_STEP_S) * dyn.rk4_substeps(y0, FIXED_STEP_S)
    nodes = node_count(len(y0)) + 1
    estimate = steps * dyn.substep_cost_s(y0) * max(1.0, cfg.tether_segments / nodes)
    if estimate > cfg.beads_wall_budget_s:
        rate, omega = dyn.fastest_modes(y0)
        raise ValueError(
            f"tether_linear_density_kg_m {cfg.tether_linear_density_kg_m:g}, tether_segments "
            f"{cfg.tether_segments}, tether_stiffness_n {cfg.tether_stiffness_n:g}, "
            f"tether_damping_n_s {cfg.tether_damping_n_s:g}: the beads tether is too stiff for "
            f"its node masses: its fastest mode (omega = 2 sqrt(EA sum(1/L) / m) = {omega:.4g} "
            f"rad/s, damping rate 2 C sum(1/L) / m = {rate:.4g} 1/s) sets an RK4 step of "
            f"{dyn.rk4_substep_s(y0):.3g} s, {steps:.3g} steps to the time limit, estimated "
            f"{estimate / 60.0:.3g} min, more than beads_wall_budget_s "
            f"{cfg.beads_wall_budget_s:g} s (heavier nodes, fewer segments or a softer or less "
            f"damped tether; or a larger budget)")
    return estimate


def simulate(cfg: MissionConfig, model: str | None = None,
             output_interval_s: float = OUTPUT_INTERVAL_S, progress=None) -> MissionResult:
    """Run the mission of cfg until release, over-the-top, a reel limit or the time limit.

    output_interval_s: the full model's sample grid (the reduced model samples every step).
    The default 20 s finds every event exactly but samples the tension too coarsely to show the
    peak of a slack tether snapping taut (a ~17 s longitudinal mode): use 1 to 2 s to plot it.
    The summary's tension range and slack episodes hardly depend on it: they come from the
    trajectory between the samples (_TensionTrack: DOP853's every step; LSODA sampled at most
    2 s apart, 8 s where the tension is quiet, finer where it matters).

    progress(total_s): a context manager yielding to(t) or None (cli.progress_bar), entered for
    a beads run estimated longer than PROGRESS_AFTER_S (beads_wall_estimate_s, which refuses
    one over its budget before it starts).
    """
    model = model or cfg.model
    orbit = cfg.orbit
    dyn = dynamics_for(cfg, model)
    t_end = TIME_LIMIT.limit_s(cfg)

    if cfg.deployment == "dynamic" and model != "full":
        raise ValueError(f"model: deployment 'dynamic' needs the full model (the brake acts "
                         f"through the tether's tension), got {model!r}")
    samples: list[tuple[float, np.ndarray, float, float]] = []  # t, y, reel rate, reel accel
    # The mission's state and rules (mission.machine, mission.rules): the phases, the hold, the
    # arming, the release, the turning points and the end status are the machine's; here they
    # are located as events and their transitions called.
    m = MissionMachine(
        cfg, reel=dyn.REEL, radius_of=lambda y: orbit.radius_m(y[0]), length_of=dyn.length,
        reel_rate_of=lambda t, y: reel_rate(t, y), brake_payout_of=dyn.brake_payout_rate_mps
        if hasattr(dyn, "brake_payout_rate_mps") else None,
        release_record_of=lambda t, y: release_record(dyn, t, y, reel_rate(t, y)))
    reel_rate = m.reel_rate_mps
    law = m.law
    zoh = None  # a sampled law (mission.rules): flown as a zero-order hold (_SampledLaw)
    if getattr(law, "sampled", False):
        if not hasattr(dyn, "advance") or cfg.deployment != "none":
            refuse_sampled_law(cfg, "simulate (continuous time) on this model or deployment "
                                    "(its zero-order hold needs model beads, deployment none)")
        zoh = _SampledLaw(cfg, dyn, m, law.controller(cfg, m))
        reel_rate = zoh.rate
    # the reel rate of the phase of this run (m.reel_rate_function: bound again after every
    # terminal event); every right-hand side evaluates it
    rate_now = reel_rate
    # the models whose states are short vectors of floats: their right-hand sides and the
    # rules' conditions take the state as a list of floats (y.tolist(): the same numbers, at a
    # float's speed; numpy's scalars are 2-3x slower in this arithmetic); core.beads: arrays
    plain = not hasattr(dyn, "advance")

    def reel_accel(t, y, rate, f=None) -> float:
        """d(reel rate)/dt, which the reduced model's tension needs; f: dy/dt at (t, y) if
        known (dyn.derivatives(y, rate))."""
        if zoh is not None:  # model beads: its tension takes no reel acceleration
            return 0.0
        if m.stage or (m.handover is not None and m.in_handover(t)):
            h = 1e-3  # along the trajectory, by a forward difference
            if f is None:
                f = dyn.derivatives(y, rate)
            ahead = [yi + h * fi for yi, fi in zip(y, f, strict=True)]
            return (reel_rate(t + h, ahead) - rate) / h
        if m.pump:
            if law.clamped(rate, m.rate_limit_mps):
                return 0.0
            return law.accel_mps2((dyn.derivatives(y, rate) if f is None else f)[2], m.lambda_m)
        return -math.copysign(cfg.reel_accel_max_mps2, rate) if rate != 0.0 else 0.0

    if plain:
        def rhs(t, y):
            y = y.tolist()
            return dyn.derivatives(y, rate_now(t, y))
    else:
        def rhs(t, y):
            return dyn.derivatives(y, rate_now(t, y))

    def sample(t, y):
        rate = reel_rate(t, y)
        samples.append((t, y, rate, reel_accel(t, y, rate)))

    with_tension_accel = model == "reduced"

    def end_of(t, y):
        """What a step's end needs, once a step: (dy/dt, y: both lists of floats (plain) or
        arrays, the reel rate, its rate of change, the tension)."""
        yl = y.tolist() if plain else y
        rate = rate_now(t, yl)
        f = dyn.derivatives(yl, rate)
        accel = reel_accel(t, yl, rate, f)
        return (f if plain else np.asarray(f), yl, rate, accel,
                dyn.tension_n(yl, rate, accel if with_tension_accel else 0.0))

    # The events from the rules: an event is a sign change from - to + inside a step of
    # sign x rule.condition(t, y, m) (a rule of direction -1 is located on -condition, one of
    # direction 0 on both); the conditions bound once.
    located = []  # (rule, sign, condition)
    for rule in m.events():
        if rule.direction >= 0:
            located.append((rule, 1.0, rule.condition))
        if rule.direction <= 0:
            located.append((rule, -1.0, rule.condition))
    if hasattr(dyn, "remesh"):  # core.beads: a node inserted or removed at the reel
        located.append((None, 1.0, lambda _t, y, _m: dyn.g_remesh(y)))
    signed = [(sign, condition) for _rule, sign, condition in located]

    def g_all(t, y) -> list:
        return [sign * condition(t, y, m) for sign, condition in signed]

    def g_of(k):
        """The k-th event's function g(t, y) (for the searches of a step that has it)."""
        _rule, sign, condition = located[k]
        return lambda t, y: sign * condition(t, y, m)

    y0 = _start_state(cfg, dyn)
    t_now, y_now = 0.0, np.asarray(y0, float)
    sample(t_now, y_now)
    m.start(t_now, y_now)
    method = "dop853" if model == "reduced" else "lsoda"
    advance = None
    bar = contextlib.ExitStack()  # a long beads run's progress bar
    if hasattr(dyn, "advance"):  # core.beads: its own fixed-step RK4 (FIXED_STEP_S)
        method = "fixed"
        estimate_s = beads_wall_estimate_s(cfg, dyn, y_now)
        to = (bar.enter_context(progress(t_end))
              if progress is not None and estimate_s > PROGRESS_AFTER_S else None)

        shown = [0.0]  # the bar only moves forward (an event's refinement steps again)

        def advance(t, y, h):
            if zoh is not None:
                zoh.sample(t, y)
            y = dyn.advance(y, reel_rate(t, y), h)
            if zoh is not None:
                zoh.watch(t + h, y)
            if to is not None and t + h > shown[0]:
                shown[0] = t + h
                to(t + h)
            return y

    def tension_at(t, y) -> float:  # inside a run: its phase's rate
        rate = rate_now(t, y)
        return dyn.tension_n(y, rate, reel_accel(t, y, rate) if with_tension_accel else 0.0)

    track = _TensionTrack(tension_at, None if model == "reduced" else
                          lambda y: float(dyn.reel_length(y) - dyn.length(y)), method == "lsoda")
    watch = track.on_internal
    if watch is not None:
        def watch(t_prev, t, y, interpolate, end=None, on_internal=watch):
            return on_internal(t_prev, t, y, interpolate, None if end is None else end[4])

    while True:
        if zoh is None:
            rate_now = m.reel_rate_function()
        stepper = _Stepper(rhs, t_now, y_now, t_end, method, RTOL[model], ATOL[model],
                           output_interval_s, watch, advance,
                           FIXED_STEP_S if zoh is None else zoh.period_s, end_of)
        start = end_of(t_now, y_now)
        # the last step's end: t, y (array), and end_of's dy/dt and y (lists for plain models)
        last = {"t": t_now, "y": y_now, "f": start[0], "yl": start[1],
                "g": g_all(t_now, start[1])}
        hit: dict = {}

        def on_step(t, y, end, last=last, hit=hit, stepper=stepper):
            f, yl = end[0], end[1]
            g_now = g_all(t, yl)
            armed = m.armed
            found = []
            for k, (g0, g1) in enumerate(zip(last["g"], g_now, strict=True)):
                if g0 < 0.0 <= g1:
                    g = g_of(k)

                    def g_of_t(tt, g=g):
                        return g(tt, _hermite(last["t"], last["yl"], last["f"], t, yl, f, tt))
                    tt = brentq(g_of_t, last["t"], t, xtol=1e-9, rtol=1e-14) if g0 != g1 else t
                    found.append((tt, located[k][0], g))
            if found:
                found.sort(key=lambda item: item[0])
                for tt, rule, g in found:
                    if rule is not None and not rule.terminal:  # a turning point: go on
                        rule.transition(m, tt, _hermite(last["t"], last["yl"], last["f"], t, yl,
                                                        f, tt))
                        continue
                    hit.update(t=tt, rule=rule, t0=last["t"], y0=last["y"], g=g)
                    return True
            if zoh is None or zoh.keep_sample(t):
                samples.append((t, y, end[2], end[3]))
            if m.armed != armed:  # armed inside this step: the release's g from its end on
                g_now = g_all(t, yl)
            last.update(t=t, y=y, f=f, yl=yl, g=g_now)
            return False

        stepper.run(on_step)
        if not hit:
            m.end(STATUS_TIME_LIMIT)
            break
        t_now, y_now = _refine_event(stepper, hit["g"], hit["t0"], hit["y0"], hit["t"])
        if hit["rule"] is None:
            y_now = np.asarray(dyn.remesh(y_now, reel_rate(t_now, y_now)), float)
            continue
        hit["rule"].transition(m, t_now, y_now)
        sample(t_now, y_now)
        if not m.running:
            break

    bar.close()
    result = _result(cfg, dyn, samples, m.turning_points, m.outcome(), m.amplitude_of, track)
    if zoh is not None:
        result.segments = zoh.summary(result.release is not None and y_now)
    if m.by_perigee:
        m.aim.note_release(result.release)
        result.guidance = m.aim.report()
    return result


class _SampledLaw:
    """A sampled law (mission.rules: sampled, e.g. mission.taut) flown by simulate as the plant
    flies it: sampled at the start of every fixed step of one control period (1 /
    control_rate_hz) on what the plant would measure (the reel's tension, the capsule's
    out-of-plane angle and rate: flight.plant.PlantSimulator), its rate held over the step (a
    zero-order hold). The mission's hold is the machine's (the HOLD event), passed to the law as
    its latch; a hold the law asks for brakes the reel at reel_accel_max_mps2. After a terminal
    event (hold, remesh) the steps start again from the event: the next sample is there.
    It watches every segment's tension after each step (summary)."""

    def __init__(self, cfg, dyn, machine, controller):
        self.cfg, self.dyn, self.m, self.law = cfg, dyn, machine, controller
        self.period_s = 1.0 / cfg.control_rate_hz
        self.mu = cfg.orbit.mu_m3_s2
        self.held = 0.0  # the reel rate of the step [m/s] (the start: at rest)
        self.last_t = -math.inf
        self.kept_t = -math.inf
        self.floor = cfg.tension_min_n
        self.least = math.inf  # the least tension of any segment [N]
        self.least_t = 0.0
        self.below_s = 0.0  # time with a segment below tension_min_n
        self.slack: list[list[float]] = []  # [start, end] with a segment at zero tension
        self._prev_t = None

    def rate(self, _t, _y) -> float:
        return self.held

    def sample(self, t, y) -> None:
        """The law's call at a step's start (once per step start: an event's refinement
        integrates from the same start again, with the same rate)."""
        if t <= self.last_t:
            return
        dt = t - self.last_t if math.isfinite(self.last_t) else self.period_s
        self.last_t = t
        dyn = self.dyn
        r, _r_dot, theta_dot = dyn.mother_kinematics(y)
        alpha, alpha_rate = float(y[1]), float(y[2])
        beta, beta_rate = (float(y[9]), float(y[10])) if hasattr(dyn, "capsule") else (None,
                                                                                        None)
        inputs = SampledInputs(t, alpha, alpha_rate, float(y[dyn.REEL]), self.held, theta_dot,
                               self.mu / r**3, dyn.tension_n(y, self.held, 0.0), beta,
                               beta_rate)
        hold, rate = self.law.command(alpha_rate, amplitude_estimate_rad(alpha, alpha_rate, r,
                                                                         self.mu),
                                      not self.m.pump, inputs)
        self.held = (braking_rate_mps(self.held, self.cfg.reel_accel_max_mps2, dt) if hold
                     else rate)

    def keep_sample(self, t) -> bool:
        """The result's samples every FIXED_STEP_S (the steps are one control period)."""
        if t - self.kept_t < FIXED_STEP_S - 1e-9:
            return False
        self.kept_t = t
        return True

    def watch(self, t, y) -> None:
        least = float(self.dyn.segment_tensions(y, self.held)[0].min())
        if least < self.least:
            self.least, self.least_t = least, t
        if self._prev_t is not None:
            h = t - self._prev_t
            if least < self.floor:
                self.below_s += h
            if least <= 0.0:
                if self.slack and self.slack[-1][1] >= self._prev_t - 1e-9:
                    self.slack[-1][1] = t
                else:
                    self.slack.append([self._prev_t, t])
        self._prev_t = t

    def summary(self, y_release) -> dict:
        out = {"segment_tension_min_n": self.least, "segment_tension_min_time_s": self.least_t,
               "tension_floor_n": self.floor, "below_floor_s": self.below_s,
               "slack_episodes": [{"start_s": a, "end_s": b} for a, b in self.slack],
               "slack_s": sum(b - a for a, b in self.slack), "out_of_plane_release_deg": None}
        if y_release is not False and hasattr(self.dyn, "capsule"):
            y = y_release
            r, _r_dot, theta_dot = self.dyn.mother_kinematics(y)
            w2 = out_of_plane_frequency_sq(self.mu / r**3, theta_dot, y[1], y[2])
            out["out_of_plane_release_deg"] = math.degrees(float(
                out_of_plane_amplitude_rad(y[9], y[10], w2)))
        return out


def _refine_event(stepper, g, t0, y0, t_guess, iterations: int = 3):
    """The event time and state from the integrated trajectory itself: Newton steps on
    g(t, y(t)) = 0, the state integrated exactly from the step start each time, starting from the
    root found on the Hermite interpolant (which is off by up to ~1e-5 rad on 100 s steps)."""
    t, y = t_guess, stepper.state_at(t0, y0, t_guess)
    h = 1e-3 * max(t_guess - t0, 1e-6)
    for _ in range(iterations):
        g_t = g(t, y)
        slope = (g(t + h, stepper.state_at(t0, y0, t + h)) - g_t) / h
        if slope == 0.0 or abs(g_t) < 1e-14:
            break
        t_next = min(max(t - g_t / slope, t0), t_guess + (t_guess - t0))
        y_next = stepper.state_at(t0, y0, t_next)
        if abs(g(t_next, y_next)) >= abs(g_t):
            break
        t, y = t_next, y_next
    return t, y


class _TensionTrack:
    """The tension along the integrated trajectory between the samples (_Stepper on_internal),
    for its extremes (MissionResult.tension_extremes_n) and, for the full model, its slack
    episodes (MissionResult.slack): the full model's 20 s samples miss the peak of a snap (its
    longitudinal mode has a period of about 17 s).

    On the integrator's steps (DOP853, the reduced model): the tension is taken at every step's
    end. A step with an end within REFINE of the extreme so far is also looked at its midpoint,
    and where the parabola through start, midpoint and end has its vertex at or near the step
    and within VERTEX of the extreme, the extreme is searched on the step's interpolant (bounded
    Brent, to XTOL of the step). Where the tension becomes zero or stops being zero within a
    step, the edge is bisected on the interpolant to EDGE_S. The slack length (reel length minus
    the capsule's distance) is taken at the end of every slack step and searched inside one
    where it stops rising.

    Sampled (sampled=True; LSODA, the full model, whose steps scipy does not offer): the
    tension at samples at most SPACING_S apart (8 a period of the longitudinal mode; where the
    tension is quiet, SPACING_QUIET_S: taut, and the last sample within QUIET of the largest
    tension from the straight line through the two before it, _longest), closer where a taut
    tether's tension or a slack one's slack length falls towards zero (half the
    time a straight line through the last two samples gives to reach it, down to
    SPACING_MIN_S; the spacing at most doubling from one sample to the next), so that slack
    episodes are not stepped over. Where three samples have a largest (or, while the tension
    has not been zero, smallest) middle one, and it or their parabola's vertex is within REFINE
    of the extreme so far, the two spacings are sampled again FINE times as finely on the
    trajectory integrated afresh from the first sample, and the extreme is the vertex of the
    parabola through the finest three (the vertex of the first parabola where the three are
    within FLAT of each other). An edge between two samples is found on the trajectory
    integrated afresh from the first, EDGE_K times more finely on each pass, to EDGE_S; the
    slack length's largest value in an episode is the vertex of the parabola through the three
    samples around it.

    A run (a new integration from an event) that starts before the last one ended drops what
    was recorded after its start; finish() drops what lies after the last sample. (Measured
    against 0.5 s samples and an independent dense integration in test_core_simulate.)
    """

    REFINE = 0.02  # of the largest tension so far: a step's ends this close are looked into
    VERTEX = 0.002  # and a parabola's vertex this close is searched
    XTOL = 1e-3  # of the step, for a search
    EDGE_S = 1e-3  # for an edge
    SPACING_S = 2.0  # sampled: the longest spacing of the samples, except where quiet:
    # sampled: the longest where the tension is quiet (_longest); under half the period of the
    # longitudinal mode at 25 km (17 s): a swing of the mode cannot pass for a straight line
    SPACING_QUIET_S = 8.0
    QUIET = 1e-4  # sampled: of the largest tension, off the straight line of the last two
    SPACING_MIN_S = 1e-3  # sampled: the shortest, near an edge
    SPACING_START_S = 0.1  # sampled: the first of a run
    FINE = 64  # sampled: a candidate extreme's two spacings are sampled this many times finer
    FLAT = 1e-5  # sampled: of the largest tension
    EDGE_K = 8  # sampled: an edge's bracket is this many times narrower after each pass

    def __init__(self, tension, gap=None, sampled=False):
        self.tension = tension  # (t, y) -> tension [N], with the reel law of the phase
        self.gap = gap  # y -> reel length minus the capsule's distance [m]; None: no slack
        self.sampled = sampled  # on_internal gets samples (_Stepper, lsoda), not steps
        self.points: list[tuple[float, float]] = []  # (t, tension)
        self.edges: list[tuple[float, bool]] = []  # (t, slack from t on)
        self.gaps: list[tuple[float, float]] = []  # (t, slack length) while slack
        self._last: tuple[float, float] | None = None  # (t, tension) at the last step's end
        self._low = self._high = 0.0
        self._gap_rising = True  # the slack length rose at the last step's end
        # sampled: the last (up to) two samples: (t, tension, slack length or None, and
        # interpolate from the sample before it)
        self._recent: list[tuple] = []

    def on_internal(self, t_prev, t, y, interpolate, tension_n=None):
        """A step (t_prev, t] ending in state y, or sampled: a sample at t (a run starts where
        t == t_prev); returns the longest spacing wanted before the next sample. tension_n:
        the tension at (t, y) if the integrator has it (else self.tension(t, y))."""
        if self.sampled:
            return self._sample(t_prev, t, y, interpolate, tension_n)
        if self._last is None or t_prev < self._last[0]:
            self._restart(t_prev, interpolate(t_prev))
        t_a, f_a = self._last
        f_b = self.tension(t, y) if tension_n is None else tension_n
        high, low = self._high, self._low
        margin = self.REFINE * abs(high)
        if f_b >= high - margin or f_a >= high - margin or (
                (self.gap is None or low > 0.0)  # the full model's tension is >= 0
                and (f_b <= low + margin or f_a <= low + margin)):
            self._vertex(interpolate, t_a, t, f_a, f_b)
        if self.gap is not None:
            if (f_a == 0.0) != (f_b == 0.0):
                self._edge(interpolate, t_a, t, f_b == 0.0)
            if f_b == 0.0:
                if f_a == 0.0:
                    self._largest_gap(interpolate, t_a, t, y)
                self.gaps.append((t, self.gap(y)))
        self._add(t, f_b)
        self._last = (t, f_b)

    def _sample(self, t_prev, t, y, interpolate, tension_n=None) -> float:
        if t == t_prev:  # a run starts here
            self._restart(t, y)
            f = self._last[1]
            g = self.gap(y) if self.gap is not None and f == 0.0 else None
            self._recent = [(t, f, g, None)]
            return self.SPACING_START_S
        f = self.tension(t, y) if tension_n is None else tension_n
        before = self._recent[0] if len(self._recent) == 2 else None
        t_b, f_b, g_b, interpolate_b = self._recent[-1]
        g = None
        if self.gap is not None:
            if (f_b == 0.0) != (f == 0.0):
                self._edge_sampled(interpolate, t_b, t, f == 0.0)
            if f == 0.0:
                g = self.gap(y)
                self.gaps.append((t, g))
        if len(self._recent) == 2:
            t_a, f_a, g_a, _ = self._recent[0]
            if f_a <= f_b >= f or (f_a >= f_b <= f and self._low > 0.0):
                self._candidate(interpolate_b, (t_a, f_a), (t_b, f_b), (t, f))
            if g is not None and g_a is not None and g_b is not None and g_a <= g_b >= g:
                vertex = _vertex3(t_a, g_a, t_b, g_b, t, g)
                if vertex is not None and t_a <= vertex[0] <= t:
                    self.gaps.append(vertex)
        self._add(t, f)
        self._last = (t, f)
        self._recent = [self._recent[-1], (t, f, g, interpolate)]
        spacing = min(self._longest(before, (t_b, f_b), (t, f)), 2.0 * (t - t_b))
        if f > 0.0 and f_b > f:  # taut and the tension falling towards zero
            spacing = min(spacing, 0.5 * f * (t - t_b) / (f_b - f))
        elif g is not None and g_b is not None and g_b > g:  # slack and the slack closing
            spacing = min(spacing, 0.5 * g * (t - t_b) / (g_b - g))
        return float(max(spacing, self.SPACING_MIN_S))

    def _longest(self, a, b, c) -> float:
        """The longest spacing after samples a, b, c (t, tension; a None at a run's start):
        SPACING_QUIET_S where the tension is quiet (taut at all three, c within QUIET of the
        largest tension from the straight line through a and b: no extreme between them, no
        snap), else SPACING_S."""
        if a is None:
            return self.SPACING_S
        (t_a, f_a), (t_b, f_b), (t_c, f_c) = a[:2], b, c
        if not (f_a > 0.0 and f_b > 0.0 and f_c > 0.0):
            return self.SPACING_S
        high = abs(self._high)
        line = f_b + (f_b - f_a) * (t_c - t_b) / (t_b - t_a)
        if abs(f_c - line) <= self.QUIET * high:
            return self.SPACING_QUIET_S
        return self.SPACING_S

    def _candidate(self, interpolate, a, b, c):
        """Samples a, b, c (t, tension): b a largest (or smallest) of the three near the extreme
        so far is looked into between a and c, on interpolate (from a)."""
        (t_a, f_a), (t_b, f_b), (t_c, f_c) = a, b, c
        margin = self.REFINE * abs(self._high)
        for sign in (-1.0, 1.0):  # a maximum, a minimum
            if sign > 0.0 and not self._low > 0.0:  # the tension has been zero: the minimum
                break
            s_a, s_b, s_c = sign * f_a, sign * f_b, sign * f_c
            if not (s_b <= s_a and s_b <= s_c and s_b < max(s_a, s_c)):
                continue
            vertex = _vertex3(t_a, f_a, t_b, f_b, t_c, f_c)
            inside = vertex is not None and t_a <= vertex[0] <= t_c
            estimate = sign * min(s_b, sign * vertex[1]) if inside else f_b
            if (estimate < self._high - margin) if sign < 0.0 else (estimate > self._low + margin):
                continue
            if inside and max(s_a, s_c) - s_b <= self.FLAT * abs(self._high):
                self._add(*vertex)
            else:
                self._fine(interpolate, t_a, t_c, f_a, f_c, sign)

    def _fine(self, interpolate, t_a, t_c, f_a, f_c, sign):
        """The extreme (sign -1 a maximum, +1 a minimum) on [t_a, t_c] from FINE + 1 samples."""
        n = self.FINE
        times = [t_a + (t_c - t_a) * i / n for i in range(n + 1)]
        values = [f_a] + [self.tension(tt, interpolate(tt)) for tt in times[1:-1]] + [f_c]
        i = min(range(n + 1), key=lambda j: sign * values[j])
        self._add(times[i], values[i])
        if 0 < i < n and min(values[i - 1:i + 2]) > 0.0:  # not on a slack edge
            vertex = _vertex3(times[i - 1], values[i - 1], times[i], values[i], times[i + 1],
                              values[i + 1])
            if vertex is not None and times[i - 1] <= vertex[0] <= times[i + 1]:
                self._add(*vertex)

    def _edge_sampled(self, interpolate, lo, hi, slack_after):
        """The time in (lo, hi] where the tension becomes (or stops being) zero, on interpolate
        (from lo), EDGE_K times more finely on each pass; the tension on its taut side counts
        (a snap's largest tension can be there: the damping's term jumps)."""
        taut = None
        while hi - lo > self.EDGE_S:
            step = (hi - lo) / self.EDGE_K
            start = lo
            for i in range(1, self.EDGE_K):
                tt = start + i * step
                f = self.tension(tt, interpolate(tt))
                if (f == 0.0) == slack_after:
                    hi = tt
                    if not slack_after:
                        taut = (tt, f)
                    break
                lo = tt
                if slack_after:
                    taut = (tt, f)
        if taut is not None:
            self._add(*taut)
        self.edges.append((0.5 * (lo + hi), slack_after))

    def _add(self, t, value):
        self.points.append((t, value))
        if value > self._high:
            self._high = value
        elif value < self._low:
            self._low = value

    def _restart(self, t0, y0):
        self.points = [p for p in self.points if p[0] <= t0]
        self.edges = [e for e in self.edges if e[0] <= t0]
        self.gaps = [g for g in self.gaps if g[0] <= t0]
        f0 = self.tension(t0, y0)
        values = [p[1] for p in self.points] + [f0]
        self._low, self._high = min(values), max(values)
        self.points.append((t0, f0))
        if self.gap is not None:
            if (f0 == 0.0) != (bool(self.edges) and self.edges[-1][1]):
                self.edges.append((t0, f0 == 0.0))
            if f0 == 0.0:
                self._gap_rising = True
                self.gaps.append((t0, self.gap(y0)))
        self._last = (t0, f0)

    @staticmethod
    def _parabola_vertex(f_a, f_m, f_b):
        """(sign of the curvature, value at the vertex) of the parabola through s = 0, 1/2, 1
        if its vertex is at -1/4 < s < 5/4 (one the parabola puts just outside may be just
        inside), else None."""
        c2 = 2.0 * (f_a - 2.0 * f_m + f_b)
        c1 = -3.0 * f_a + 4.0 * f_m - f_b
        if c2 == 0.0 or not -0.25 < -c1 / (2.0 * c2) < 1.25:
            return None
        return math.copysign(1.0, c2), f_a - c1 * c1 / (4.0 * c2)

    def _search(self, f, t_a, t_b, sign):
        """The extreme of f on [t_a, t_b]: sign -1 a maximum, +1 a minimum: (t, f)."""
        found = minimize_scalar(lambda tt: sign * f(tt), bounds=(t_a, t_b), method="bounded",
                                options={"xatol": self.XTOL * (t_b - t_a)})
        return float(found.x), sign * float(found.fun)

    def _vertex(self, interpolate, t_a, t_b, f_a, f_b):
        t_m = 0.5 * (t_a + t_b)
        f_m = self.tension(t_m, interpolate(t_m))
        self._add(t_m, f_m)
        vertex = self._parabola_vertex(f_a, f_m, f_b)
        if vertex is None:
            return
        sign, value = vertex
        margin = self.VERTEX * abs(self._high)
        if (value >= self._high - margin) if sign < 0.0 else (value <= self._low + margin):
            self._add(*self._search(lambda tt: self.tension(tt, interpolate(tt)), t_a, t_b,
                                    sign))

    def _edge(self, interpolate, lo, hi, slack_after):
        """Bisect the time in (lo, hi) where the tension becomes (or stops being) zero."""
        while hi - lo > self.EDGE_S:
            mid = 0.5 * (lo + hi)
            if (self.tension(mid, interpolate(mid)) == 0.0) == slack_after:
                hi = mid
            else:
                lo = mid
        self.edges.append((0.5 * (lo + hi), slack_after))
        if slack_after:
            self._gap_rising = True

    def _largest_gap(self, interpolate, t_a, t_b, y_b):
        """A step slack at both ends: if the slack length rose at its start and falls at its
        end (the sign of its rate at the end from the interpolant just before it), its largest
        value is searched inside."""
        g_b = self.gap(y_b)
        t_before = t_b - 1e-3 * (t_b - t_a)
        rising = g_b > self.gap(interpolate(t_before))
        if self._gap_rising and not rising:
            self.gaps.append(self._search(lambda tt: self.gap(interpolate(tt)), t_a, t_b, -1.0))
        self._gap_rising = rising

    def finish(self, t_end: float):
        """((tension min, max), slack) up to t_end (the last sample). slack (None without gap):
        the number of episodes, their total and longest duration [s], the largest slack
        length (reel length minus the capsule's distance) [m], and each episode's start, end,
        duration and largest slack length."""
        values = [p[1] for p in self.points if p[0] <= t_end]
        extremes = (float(min(values)), float(max(values))) if values else None
        if self.gap is None:
            return extremes, None
        episodes, start = [], None
        for t, slack in [e for e in self.edges if e[0] <= t_end] + [(t_end, False)]:
            if slack and start is None:
                start = t
            elif not slack and start is not None:
                gaps = [g for tg, g in self.gaps if start <= tg <= t]
                start, t = float(start), float(t)
                episodes.append({"start_s": start, "end_s": t, "duration_s": t - start,
                                 "max_slack_m": float(max([0.0, *gaps]))})
                start = None
        return extremes, {
            "episodes": len(episodes),
            "total_s": sum((e["duration_s"] for e in episodes), 0.0),
            "longest_s": max((e["duration_s"] for e in episodes), default=0.0),
            "max_slack_m": max((e["max_slack_m"] for e in episodes), default=0.0),
            "each": episodes}


def _vertex3(t_a, f_a, t_b, f_b, t_c, f_c):
    """(t, value) at the vertex of the parabola through three points, None if they lie on a
    line."""
    d_ab, d_bc = (f_b - f_a) / (t_b - t_a), (f_c - f_b) / (t_c - t_b)
    curvature = (d_bc - d_ab) / (t_c - t_a)
    if curvature == 0.0:
        return None
    t = 0.5 * (t_a + t_b) - d_ab / (2.0 * curvature)
    return t, f_a + d_ab * (t - t_a) + curvature * (t - t_a) * (t - t_b)


def _result(cfg, dyn, samples, turning_points, outcome, amplitude_of, track=None):
    t = np.array([s[0] for s in samples])
    extremes, slack = track.finish(float(t[-1])) if track else (None, None)
    width = getattr(dyn, "record_width", None)  # core.beads: the node count varies
    y = np.array([s[1][:width] for s in samples] if width else [s[1] for s in samples])
    rates = np.array([s[2] for s in samples])
    # the plain models' samples as floats (the same numbers as the arrays', faster); core.beads:
    # its whole states (its tension reads the nodes)
    rows = y.tolist() if width is None else None
    states = rows if rows is not None else [s[1] for s in samples]
    tension = np.array([dyn.tension_n(state, s[2], s[3])
                        for state, s in zip(states, samples, strict=True)])
    rows = rows if rows is not None else y
    lengths = np.array([dyn.length(row) for row in rows])
    return MissionResult(
        config=cfg, model=dyn.name, status=outcome["status"], time_s=t, states=y,
        theta_rad=y[:, 0], alpha_rad=y[:, 1], alpha_rate_rad_s=y[:, 2], length_m=lengths,
        reel_length_m=y[:, dyn.REEL], reel_rate_mps=rates, tension_n=tension,
        amplitude_rad=np.array([amplitude_of(row) for row in rows]),
        turning_points=turning_points, hold=outcome["hold"], release=outcome["release"],
        deployed=outcome["deployed"], stage1=outcome["stage1"], tension_extremes_n=extremes,
        slack=slack)
