"""The bound: the largest two-body perigee drop that any reel profile can give (issue 26).

An optimal-control problem solved by direct collocation (CasADi, IPOPT) on the reduced model
(core.models.ReducedDynamics: the inextensible tether, its tension from the radial equation),
or on the full model (core.models.FullDynamics: the Kelvin-Voigt tether, two more states, the
stretch and its rate; model="full", FullScaled):

    minimise   r_p(t_f) - R                  the two-body perigee of the release (objective.py)
    subject to the reduced model's equations, l0_dot = v, v_dot = a (a: the control)
               T(t) >= tension_min_n         at every collocation point (and t = 0)
               |v| <= reel_rate_max_mps, |a| <= reel_accel_max_mps2
               reel_length_min_m <= l0 <= min(length cap, reel_length_max_m)
               |alpha| <= 90 deg             (no pass over the top)
               alpha(t_f) = 0, alpha_dot(t_f) >= 0   release at the local vertical
               0 < t_f <= orbits * period     (free final time)
    from the mission's initial state (alpha = initial amplitude, alpha_dot = 0, l0 = initial
    length, v = 0).

Variables are scaled by the orbit (tau = n t, lengths in units of the initial length L0,
tension in m n^2 L0). The mesh: `intervals` equal intervals of t_f, Legendre-Radau collocation
of degree 3, the reel acceleration constant on each interval. The problem has local optima
(one per number of librations): it is solved from several warm starts, each the trajectory of
the paper's swing law flown by flight.simulate (at several targets and gains, released after 2
to 6 librations), and the best converged solution is the bound.

The dynamics are written here again in CasADi symbols (core's use math, which CasADi cannot
trace); test_bound.py binds them to ReducedDynamics.derivatives and tension_n at random states,
and the objective to core.perigee.release_outcome. reflight() flies a solution's reel profile
again by an independent integration (scipy solve_ivp of core's dynamics) to check it.
Circular orbits only (e = 0, the paper's case).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from ..core.config import MissionConfig
from ..core.models import FullDynamics, ReducedDynamics
from ..flight.simulate import release_record, simulate
from .objective import perigee_radius_sym

DEGREE = 3
OBJECTIVE_SCALE_M = 1.0e5  # the objective in units of 100 km
ALPHA_RELEASE_RATE_MIN = 0.0  # alpha_dot(t_f) >= 0 (in units of n): the crossing rising


@dataclass(frozen=True)
class WarmStart:
    """A warm start: the paper's law (lambda_m, target) flown by flight.simulate on the reduced
    model, released after `librations` complete librations (0: at the target)."""

    name: str
    lambda_m: float
    target_amplitude_deg: float
    librations: int = 0


def default_warm_starts(orbits: float) -> list[WarmStart]:
    """The paper's law at 65, 74.5 and 85 deg (lambda 750 m), and released after 2, 3, 4 (and,
    given the time, 6 and 8) librations (lambda 500 m, less for 6 and 8 so that the law takes
    them before its 85 deg target)."""
    starts = [WarmStart(f"law {t:g} deg", 750.0, t) for t in (65.0, 74.5, 85.0)]
    starts += [WarmStart(f"{k} librations", min(500.0, 2000.0 / k), 85.0, k)
               for k in (2, 3, 4, 6, 8) if k <= 1.6 * orbits]  # about 1.4 librations per orbit
    return starts


@dataclass
class BoundSolution:
    """One IPOPT solve: its status and, in SI, the trajectory on the mesh."""

    warm_start: str
    success: bool
    status: str
    solve_time_s: float
    iterations: int
    delta_h_two_body_m: float
    final_time_s: float
    time_s: np.ndarray  # the mesh nodes (intervals + 1)
    alpha_rad: np.ndarray
    alpha_rate_rad_s: np.ndarray
    reel_length_m: np.ndarray
    reel_rate_mps: np.ndarray
    reel_accel_mps2: np.ndarray  # per interval (intervals)
    colloc_time_s: np.ndarray  # the collocation points
    colloc_tension_n: np.ndarray  # tension there (with the interval's acceleration)
    tension_start_n: float
    librations: int

    @property
    def tension_min_n(self) -> float:
        return float(min(self.colloc_tension_n.min(), self.tension_start_n))

    def reel_rate_at(self, t):
        """The profile's reel rate [m/s] at t (linear on each interval: a is constant there),
        held after t_f."""
        return np.interp(t, self.time_s, self.reel_rate_mps)

    def reel_accel_at(self, t):
        k = np.clip(np.searchsorted(self.time_s, t, side="right") - 1, 0,
                    len(self.reel_accel_mps2) - 1)
        return np.where(np.asarray(t) > self.time_s[-1], 0.0, self.reel_accel_mps2[k])

    def summary(self) -> dict:
        return {"warm_start": self.warm_start, "success": self.success, "status": self.status,
                "solve_time_s": self.solve_time_s, "iterations": self.iterations,
                "delta_h_two_body_m": self.delta_h_two_body_m,
                "final_time_s": self.final_time_s, "tension_min_n": self.tension_min_n,
                "reel_length_max_m": float(self.reel_length_m.max()),
                "reel_rate_max_mps": float(np.abs(self.reel_rate_mps).max()),
                "librations": self.librations}


@dataclass
class BoundResult:
    """The bound for one set of constraints: the best converged solve of all warm starts."""

    tension_min_n: float
    length_cap_m: float
    orbits: float
    intervals: int
    solutions: list[BoundSolution] = field(default_factory=list)
    build_time_s: float = 0.0
    model: str = "reduced"

    @property
    def best(self) -> BoundSolution | None:
        ok = [s for s in self.solutions if s.success]
        return min(ok, key=lambda s: s.delta_h_two_body_m) if ok else None

    def summary(self) -> dict:
        best = self.best
        return {"model": self.model, "tension_min_n": self.tension_min_n,
                "length_cap_m": self.length_cap_m, "orbits": self.orbits,
                "intervals": self.intervals, "feasible": best is not None,
                "delta_h_two_body_m": best.delta_h_two_body_m if best else None,
                "best": best.summary() if best else None, "build_time_s": self.build_time_s,
                "solves": [s.summary() for s in self.solutions]}


def _collocation_matrices(d: int):
    """Radau collocation: C[r, j] the derivative of the r-th Lagrange basis at tau_j, D[r] its
    value at 1 (CasADi's direct_collocation example)."""
    tau = np.append(0.0, ca.collocation_points(d, "radau"))
    c = np.zeros((d + 1, d + 1))
    dcoef = np.zeros(d + 1)
    for j in range(d + 1):
        p = np.poly1d([1.0])
        for r in range(d + 1):
            if r != j:
                p *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        dcoef[j] = p(1.0)
        dp = np.polyder(p)
        for r in range(d + 1):
            c[j, r] = dp(tau[r])
    return tau, c, dcoef


def reduced_rhs_scaled(x, a):
    """d/dtau of x = [alpha, alpha' (= alpha_dot / n), L = l0 / L0, V = v / (n L0)] with the
    scaled reel acceleration a = (dv/dt) / (n^2 L0): the reduced model on a circular orbit."""
    alpha, p, length, v = x[0], x[1], x[2], x[3]
    pdot = -2.0 * v / length * (p + 1.0) - 3.0 * ca.sin(alpha) * ca.cos(alpha)
    return ca.vertcat(p, pdot, v, a)


def reduced_tension_scaled(x, a):
    """The reduced model's tension in units of m n^2 L0 (core.models.reduced_tension_n)."""
    alpha, p, length = x[0], x[1], x[2]
    return length * ((p + 1.0) ** 2 + 3.0 * ca.cos(alpha) ** 2 - 1.0) - a


class FullScaled:
    """The full model (core.models.FullDynamics: Kelvin-Voigt tether) in the scaled variables
    x = [alpha, alpha', L0 = l0 / L0s, V = v / (n L0s), e, e'] with e = l - l0 the stretch in
    metres and e' = (de/dt) / n. Its tension is the smooth Kelvin-Voigt formula: the floor
    T >= tension_min_n (>= 0) keeps the tether taut, so this bound is over taut profiles."""

    def __init__(self, cfg: MissionConfig, n: float, l_scale: float):
        self.ea, self.c = cfg.tether_stiffness_n, cfg.tether_damping_n_s
        self.m, self.n, self.l_scale = cfg.capsule_mass_kg, n, l_scale
        self.t_scale = self.m * n * n * l_scale

    def tension_n(self, x):
        l0 = x[2] * self.l_scale
        v = x[3] * self.n * self.l_scale
        e, edot = x[4], x[5] * self.n
        return self.ea * e / l0 + self.c * (edot * l0 - e * v) / (l0 * l0)

    def rhs(self, x, a):
        n, ls = self.n, self.l_scale
        alpha, p = x[0], x[1]
        l0, v = x[2] * ls, x[3] * n * ls
        e, edot = x[4], x[5] * n
        length, length_rate = l0 + e, v + edot
        w = (p + 1.0) * n
        alpha_ddot = -2.0 * length_rate / length * w - 3.0 * n * n * ca.sin(alpha) * ca.cos(alpha)
        length_ddot = (length * (w * w + n * n * (3.0 * ca.cos(alpha) ** 2 - 1.0))
                       - self.tension_n(x) / self.m)
        accel = a * n * n * ls
        return ca.vertcat(p, alpha_ddot / (n * n), x[3], a, x[5],
                          (length_ddot - accel) / (n * n))

    def tension_scaled(self, x, a):
        return self.tension_n(x) / self.t_scale


class BoundProblem:
    """The collocation NLP for one mission and mesh; the constraints' values (tension floor,
    length cap, time allowed) are bounds, so one built problem serves many solves."""

    def __init__(self, cfg: MissionConfig, intervals: int, *, model: str = "reduced",
                 max_iter: int = 1500, max_wall_s: float = 120.0):
        if cfg.eccentricity != 0.0:
            raise ValueError(f"eccentricity: the bound is for circular orbits (0), got "
                             f"{cfg.eccentricity}")
        if intervals < 4:
            raise ValueError(f"--mesh: at least 4 intervals, got {intervals}")
        if model not in ("reduced", "full"):
            raise ValueError(f"model: the bound solves 'reduced' or 'full', got {model!r}")
        t0 = time.perf_counter()
        self.cfg, self.intervals = cfg, intervals
        orbit = cfg.orbit
        self.n = orbit.mean_motion_rad_s
        self.l_scale = cfg.initial_length_m
        self.t_scale = cfg.capsule_mass_kg * self.n**2 * self.l_scale  # tension unit [N]
        self.model = model
        nx = self.nx = 4 if model == "reduced" else 6
        n_int, d = intervals, DEGREE
        self.tau, c, dcoef = _collocation_matrices(d)
        xs, us = ca.SX.sym("x", nx), ca.SX.sym("u")
        if model == "reduced":
            rhs, tension_expr = reduced_rhs_scaled(xs, us), reduced_tension_scaled(xs, us)
        else:
            self.full = FullScaled(cfg, self.n, self.l_scale)
            rhs, tension_expr = self.full.rhs(xs, us), self.full.tension_scaled(xs, us)
        f = ca.Function("f", [xs, us], [rhs])
        g_t = ca.Function("T", [xs, us], [tension_expr])
        xk = ca.SX.sym("Xk", nx, n_int + 1)
        xc = ca.SX.sym("Xc", nx, n_int * d)
        u = ca.SX.sym("U", 1, n_int)
        tf = ca.SX.sym("tf")
        h = tf / n_int
        u_rep = ca.reshape(ca.repmat(u, d, 1), 1, n_int * d)
        fc = f.map(n_int * d)(xc, u_rep)
        eqs = []
        cols = [xk[:, :n_int]] + [xc[:, j::d] for j in range(d)]
        for j in range(1, d + 1):
            xp = sum(c[r, j] * cols[r] for r in range(d + 1))
            eqs.append(ca.vec(h * fc[:, j - 1::d] - xp))
        end = sum(dcoef[r] * cols[r] for r in range(d + 1))
        eqs.append(ca.vec(xk[:, 1:] - end))
        n_eq = sum(e.numel() for e in eqs)
        tension = ca.horzcat(g_t(xk[:, 0], u[0]), g_t.map(n_int * d)(xc, u_rep))
        self.n_tension = tension.numel()
        g = ca.vertcat(*eqs, ca.vec(tension))
        self.lbg_eq = np.zeros(n_eq)
        mu = orbit.mu_m3_s2
        r = orbit.semi_major_axis_m
        xf = xk[:, n_int]
        length_f, rate_f = xf[2] * self.l_scale, xf[3] * self.n * self.l_scale
        if model == "full":
            length_f, rate_f = length_f + xf[4], rate_f + xf[5] * self.n
        rp = perigee_radius_sym(r, 0.0, self.n, xf[0], xf[1] * self.n, length_f, rate_f, mu)
        objective = (rp - r) / OBJECTIVE_SCALE_M
        w = ca.vertcat(ca.vec(xk), ca.vec(xc), ca.vec(u), tf)
        self.n_w = w.numel()
        self._shapes = (nx * (n_int + 1), nx * n_int * d, n_int)
        self._objective = ca.Function("J", [w], [objective])
        self._tension = ca.Function("T", [w], [tension])
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.max_iter": max_iter,
                "ipopt.tol": 1e-8, "ipopt.acceptable_tol": 1e-6,
                "ipopt.max_wall_time": max_wall_s, "ipopt.sb": "yes"}
        self.solver = ca.nlpsol("bound", "ipopt", {"x": w, "f": objective, "g": g}, opts)
        # the largest floor (max_floor_n): the same collocation, objective -s, T - s >= 0
        floor = ca.SX.sym("s")
        self.floor_solver = ca.nlpsol(
            "floor", "ipopt", {"x": ca.vertcat(w, floor), "f": -floor,
                               "g": ca.vertcat(*eqs, ca.vec(tension) - floor)}, opts)
        self.build_time_s = time.perf_counter() - t0

    # -- bounds ---------------------------------------------------------------------------------
    def _bounds(self, tension_min_n: float, length_cap_m: float, orbits: float):
        cfg, n_int = self.cfg, self.intervals
        vmax = cfg.reel_rate_max_mps / (self.n * self.l_scale)
        amax = cfg.reel_accel_max_mps2 / (self.n**2 * self.l_scale)
        lmin = cfg.reel_length_min_m / self.l_scale
        lmax = min(length_cap_m, cfg.reel_length_max_m) / self.l_scale
        lo_x = np.array([-0.5 * math.pi, -10.0, lmin, -vmax, -np.inf, -np.inf][:self.nx])
        hi_x = np.array([0.5 * math.pi, 10.0, lmax, vmax, np.inf, np.inf][:self.nx])
        nx = self.nx
        nk, nc, nu = self._shapes
        lbx = np.concatenate([np.tile(lo_x, nk // nx), np.tile(lo_x, nc // nx),
                              np.full(nu, -amax), [1e-3]])
        ubx = np.concatenate([np.tile(hi_x, nk // nx), np.tile(hi_x, nc // nx),
                              np.full(nu, amax), [orbits * 2.0 * math.pi]])
        x0 = self.initial_state()
        lbx[:nx] = ubx[:nx] = x0
        last = nx * n_int
        lbx[last], ubx[last] = 0.0, 0.0  # alpha(t_f) = 0
        lbx[last + 1] = ALPHA_RELEASE_RATE_MIN  # rising through the vertical
        lbg = np.concatenate([self.lbg_eq, np.full(self.n_tension,
                                                   tension_min_n / self.t_scale)])
        ubg = np.concatenate([self.lbg_eq, np.full(self.n_tension, np.inf)])
        return lbx, ubx, lbg, ubg

    def initial_state(self) -> np.ndarray:
        """The mission's start, scaled; the full model's tether at its quasi-static stretch
        (FullDynamics.initial_state)."""
        cfg = self.cfg
        x0 = [cfg.initial_amplitude_rad, 0.0, 1.0, 0.0]
        if self.model == "full":
            dyn = FullDynamics(cfg.orbit, cfg.tether, cfg.capsule_mass_kg)
            y0 = dyn.initial_state(cfg.initial_true_anomaly_rad, cfg.initial_amplitude_rad,
                                   0.0, cfg.initial_length_m)
            x0 += [y0[3] - y0[5], 0.0]
        return np.array(x0)

    def mesh_times(self, tf_s: float) -> tuple[np.ndarray, np.ndarray]:
        """(nodes, collocation points) [s] of a mesh over [0, tf_s]."""
        h = tf_s / self.intervals
        nodes = np.arange(self.intervals + 1) * h
        colloc = (nodes[:-1, None] + h * self.tau[None, 1:]).ravel()
        return nodes, colloc

    def max_floor_n(self, horizon_s: float, length_cap_m: float | None = None,
                    warm: WarmStart | None = None) -> tuple[float, str]:
        """The largest tension floor any reel profile keeps over [0, horizon_s] (no release
        condition): (floor [N], IPOPT's status). A floor above it is infeasible for any time
        allowed and any release, since every mission flies this first stretch."""
        length_cap_m = self.cfg.reel_length_max_m if length_cap_m is None else length_cap_m
        orbits = horizon_s / self.cfg.orbit.period_s
        lbx, ubx, _lbg, _ubg = self._bounds(0.0, length_cap_m, orbits)
        last = self.nx * self.intervals
        lbx[last], ubx[last] = -0.5 * math.pi, 0.5 * math.pi  # no release condition
        lbx[last + 1], ubx[last + 1] = -10.0, 10.0
        lbx[-1] = ubx[-1] = horizon_s * self.n
        w0 = self.initial_guess(warm or WarmStart("law 74.5 deg", 750.0, 74.5), orbits,
                                length_cap_m)
        w0[-1] = horizon_s * self.n
        eq = np.zeros(len(self.lbg_eq) + self.n_tension)
        ubg = np.concatenate([self.lbg_eq, np.full(self.n_tension, np.inf)])
        sol = self.floor_solver(x0=np.append(np.clip(w0, lbx, ubx), 0.0),
                                lbx=np.append(lbx, -np.inf), ubx=np.append(ubx, np.inf),
                                lbg=eq, ubg=ubg)
        status = str(self.floor_solver.stats()["return_status"])
        return float(np.asarray(sol["x"]).ravel()[-1]) * self.t_scale, status

    # -- warm starts ----------------------------------------------------------------------------
    def initial_guess(self, warm: WarmStart, orbits: float, length_cap_m: float) -> np.ndarray:
        """The decision vector of the paper's law's trajectory (flight.simulate, reduced),
        stretched to end at its release (or at the time allowed)."""
        cfg = replace(self.cfg, model="reduced", lambda_m=warm.lambda_m,
                      target_amplitude_deg=warm.target_amplitude_deg,
                      release_after_librations=warm.librations,
                      reel_length_max_m=min(length_cap_m, self.cfg.reel_length_max_m),
                      time_limit_orbits=orbits)
        res = simulate(cfg)
        t_end = res.release["time_s"] if res.release else float(res.time_s[-1])
        tf_s = min(t_end, orbits * cfg.orbit.period_s)
        nodes, colloc = self.mesh_times(tf_s)

        def states(t):
            rows = [np.interp(t, res.time_s, res.alpha_rad),
                    np.interp(t, res.time_s, res.alpha_rate_rad_s) / self.n,
                    np.interp(t, res.time_s, res.reel_length_m) / self.l_scale,
                    np.interp(t, res.time_s, res.reel_rate_mps) / (self.n * self.l_scale)]
            if self.model == "full":  # the quasi-static stretch of the rigid tension
                stretch = (np.maximum(np.interp(t, res.time_s, res.tension_n), 0.0)
                           * np.interp(t, res.time_s, res.reel_length_m)
                           / self.cfg.tether_stiffness_n)
                rows += [stretch, np.zeros_like(t)]
            return np.vstack(rows)
        xk, xc = states(nodes), states(colloc)
        rate = np.interp(nodes, res.time_s, res.reel_rate_mps)
        accel = np.diff(rate) / np.diff(nodes) / (self.n**2 * self.l_scale)
        lbx, ubx, _lbg, _ubg = self._bounds(0.0, length_cap_m, orbits)
        w0 = np.concatenate([xk.T.ravel(), xc.T.ravel(), accel, [tf_s * self.n]])
        return np.clip(w0, lbx, ubx)

    # -- solve ----------------------------------------------------------------------------------
    def solve(self, tension_min_n: float, length_cap_m: float, orbits: float, w0: np.ndarray,
              name: str) -> BoundSolution:
        lbx, ubx, lbg, ubg = self._bounds(tension_min_n, length_cap_m, orbits)
        t0 = time.perf_counter()
        sol = self.solver(x0=np.clip(w0, lbx, ubx), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        wall = time.perf_counter() - t0
        stats = self.solver.stats()
        w = np.asarray(sol["x"]).ravel()
        return self._solution(w, name, bool(stats["success"]), str(stats["return_status"]),
                              wall, int(stats.get("iter_count", -1)))

    def _solution(self, w, name, success, status, wall, iterations) -> BoundSolution:
        n_int = self.intervals
        nk, nc, nu = self._shapes
        xk = w[:nk].reshape(n_int + 1, self.nx).T
        u = w[nk + nc:nk + nc + nu]
        tf_s = w[-1] / self.n
        nodes, colloc = self.mesh_times(tf_s)
        tension = np.asarray(self._tension(w)).ravel() * self.t_scale
        dh = float(self._objective(w)) * OBJECTIVE_SCALE_M
        alpha_rate = xk[1] * self.n
        turns = int(np.sum(np.sign(alpha_rate[1:]) * np.sign(alpha_rate[:-1]) < 0))
        return BoundSolution(
            warm_start=name, success=success, status=status, solve_time_s=wall,
            iterations=iterations, delta_h_two_body_m=dh, final_time_s=float(tf_s),
            time_s=nodes, alpha_rad=xk[0], alpha_rate_rad_s=alpha_rate,
            reel_length_m=xk[2] * self.l_scale, reel_rate_mps=xk[3] * self.n * self.l_scale,
            reel_accel_mps2=u * self.n**2 * self.l_scale, colloc_time_s=colloc,
            colloc_tension_n=tension[1:], tension_start_n=float(tension[0]),
            librations=turns // 2)

    def bound(self, tension_min_n: float = 0.0, length_cap_m: float | None = None,
              orbits: float | None = None, warm_starts=None,
              give_up_after: int | None = None) -> BoundResult:
        """The bound: every warm start solved, the best converged one kept (BoundResult.best).
        give_up_after k: stop once the first k warm starts all ended in IPOPT's
        Infeasible_Problem_Detected (a local verdict: the study's 0.5 N column)."""
        length_cap_m = self.cfg.reel_length_max_m if length_cap_m is None else length_cap_m
        orbits = self.cfg.time_limit_orbits if orbits is None else orbits
        check_bound_inputs(self.cfg, tension_min_n, length_cap_m, orbits)
        result = BoundResult(tension_min_n, length_cap_m, orbits, self.intervals,
                             build_time_s=self.build_time_s, model=self.model)
        for warm in (default_warm_starts(orbits) if warm_starts is None else warm_starts):
            w0 = self.initial_guess(warm, orbits, length_cap_m)
            result.solutions.append(self.solve(tension_min_n, length_cap_m, orbits, w0,
                                               warm.name))
            if give_up_after is not None and len(result.solutions) == give_up_after and all(
                    s.status == "Infeasible_Problem_Detected" for s in result.solutions):
                break
        return result


def check_bound_inputs(cfg: MissionConfig, tension_min_n: float, length_cap_m: float,
                       orbits: float) -> None:
    """ValueError naming the flag for a value the problem cannot take."""
    if not (math.isfinite(tension_min_n) and tension_min_n >= 0.0):
        raise ValueError(f"--tension-min-n: must be finite and >= 0, got {tension_min_n}")
    if not (math.isfinite(length_cap_m) and length_cap_m >= cfg.initial_length_m):
        raise ValueError(f"--length-cap-m: must be at least initial_length_m "
                         f"({cfg.initial_length_m:g} m), got {length_cap_m}")
    if not (math.isfinite(orbits) and 0.0 < orbits <= 20.0):
        raise ValueError(f"--orbits: must be in (0, 20], got {orbits}")


def solve_bound(cfg: MissionConfig, tension_min_n: float = 0.0,
                length_cap_m: float | None = None, orbits: float | None = None,
                intervals: int = 60, warm_starts=None, model: str = "reduced") -> BoundResult:
    """The bound for one set of constraints (a new problem of `intervals` intervals)."""
    problem = BoundProblem(cfg, intervals, model=model)
    return problem.bound(tension_min_n, length_cap_m, orbits, warm_starts)


# -- the independent check ---------------------------------------------------------------------
@dataclass
class Reflight:
    """A solution's reel profile flown again by scipy's solve_ivp on core's dynamics."""

    model: str
    released: bool
    release_time_s: float
    delta_h_two_body_m: float
    tension_min_n: float
    alpha_release_rad: float
    reel_length_min_m: float
    reel_length_max_m: float
    wall_time_s: float


def reflight(cfg: MissionConfig, sol: BoundSolution, model: str = "reduced",
             rtol: float = 1e-10, atol: float = 1e-10, tension_step_s: float = 1.0) -> Reflight:
    """Fly sol's reel profile (rate linear per interval, acceleration constant) on core's
    ReducedDynamics (or FullDynamics, model "full") from the mission's initial state with
    solve_ivp, to the rising crossing of the vertical nearest sol's final time. The tension is
    core's tension_n along the trajectory (every tension_step_s and at the collocation points)."""
    from scipy.integrate import solve_ivp

    t0 = time.perf_counter()
    orbit = cfg.orbit
    if model == "reduced":
        dyn = ReducedDynamics(orbit, cfg.capsule_mass_kg)
        method = "DOP853"
    else:
        dyn = FullDynamics(orbit, cfg.tether, cfg.capsule_mass_kg)
        method, rtol, atol = "LSODA", max(rtol, 1e-9), max(atol, 1e-9)
    y0 = np.asarray(dyn.initial_state(cfg.initial_true_anomaly_rad, cfg.initial_amplitude_rad,
                                      0.0, cfg.initial_length_m), float)

    def rhs(t, y):
        return dyn.derivatives(y, float(sol.reel_rate_at(t)))

    def crossing(t, y):
        return y[1]
    crossing.direction = 1.0
    t_end = sol.final_time_s * 1.02 + 60.0
    out = solve_ivp(rhs, (0.0, t_end), y0, method=method, rtol=rtol, atol=atol,
                    events=crossing, dense_output=True)
    times = out.t_events[0]
    released = len(times) > 0
    t_rel = float(times[np.argmin(np.abs(times - sol.final_time_s))]) if released else t_end
    y_rel = out.sol(t_rel)
    rate = float(sol.reel_rate_at(t_rel))
    dh = release_record(dyn, t_rel, y_rel, rate)["delta_h_two_body_m"] if released else math.nan
    grid = np.union1d(np.arange(0.0, t_rel, tension_step_s),
                      sol.colloc_time_s[sol.colloc_time_s < t_rel])
    ys = out.sol(grid)
    rates, accels = sol.reel_rate_at(grid), sol.reel_accel_at(grid)
    tension = min(dyn.tension_n(ys[:, i], float(rates[i]), float(accels[i]))
                  for i in range(len(grid)))
    reel = ys[dyn.REEL]
    return Reflight(model, released, t_rel, float(dh), float(tension), float(y_rel[1]),
                    float(reel.min()), float(reel.max()), time.perf_counter() - t0)
