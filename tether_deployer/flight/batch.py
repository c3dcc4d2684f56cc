"""Many reduced-model missions at once: a batch integrator for Monte Carlo and parameter sweeps.

The same physics and mission logic as `simulate.simulate(cfg, "reduced")`, with one numpy array
entry per mission instead of one integrator per mission:

  pump    reel rate = the swing law -lambda alpha_dot clamped to +-reel_rate_max_mps
          (`mission.swing.swing_law_rate_mps`), until the amplitude estimate
          sin^2 a + a_dot^2 R^3 / (3 mu) (`averaging.amplitude_estimate_rad`) reaches the target;
  hold    the reel brakes from its rate at the hold to rest at reel_accel_max_mps2
          (`core.reel.braking_rate_mps`) and the release is armed (also armed after
          release_after_librations complete librations, two turning points each, if > 0:
          `mission.librations`);
  release at the next crossing alpha < 0 -> alpha >= 0 with alpha_dot > 0 once armed
          (`mission.release.is_release_crossing` on a step's two states);
  end     over the top (|alpha| = 90 deg), a reel length limit, or the time limit.

Integration: a fixed-step explicit Runge-Kutta scheme of order 8 (the 12 stages of DOP853's
8th-order solution, scipy's coefficients), one time and one step length per mission, so every
mission keeps its own clock. A step never straddles a kink of the right-hand side: steps end at
the brake's stop time and at the time limit, and the switches of the swing law's clamp are
located like events. An event is detected by a sign change of its function g from - to + over a
step (as in simulate), the release by the crossing rule on the step's two states (_hits). The
mission is then parked (its step undone); parked missions are handled together, some dozens at
a time: the root of g on the cubic Hermite interpolant of the step is the first guess, the
state is integrated from the step start to it, then Newton corrections with dg/dt along the
trajectory: integrate to the corrected time, correct once more. Event times are exact to the
integration's accuracy rather than the interpolant's (simulate stops at the interpolant's root:
its hold amplitude misses the target by up to ~3e-6 rad on ~100 s steps, which moves its
release by up to ~1.5e-5 rad). A finished mission is frozen while the others go on; the working
set is compacted as missions end.

Each rule is written once (docs/architecture.md); the functions below are its vectorised form,
and test/test_batch_bindings.py binds each to the scalar rule it mirrors, input by input on a
few thousand seeded inputs with the edge cases: bit for bit ("exact") where both do the same
floating-point operations in the same order, else within 1e-12 (why, in brackets):

  kepler_kinematics       `orbit.KeplerOrbit.kinematics`: exact for e > 0 (on the orbit's own p
                          and h); e = 0: theta_dot 1e-12 (the scalar returns sqrt(mu / a^3))
  libration_acceleration  `models.libration_acceleration`, and _rhs `models.ReducedDynamics.
                          derivatives`: alpha_ddot 1e-12 of its terms' size ((3/2) n2 sin 2 alpha
                          for 3 n2 sin alpha cos alpha, one sine a stage; numpy's R**3), the other
                          rows exact (the e = 0 constants are the scalar model's)
  swing_law_rate          `mission.swing.swing_law_rate_mps`: exact (and _reel_rate's in-place form)
  _g_clamp_on, _off       where `swing_law_rate_mps` clamps: exact
  braking_rate            `core.reel.braking_rate_mps`: exact, +0.0 at rest
  amplitude_x             `averaging.amplitude_x`: 1e-12 (numpy's R**3 is not libm's pow)
  _g_hold                 `mission.swing.hold_reached` of `averaging.amplitude_estimate_rad`: on
                          x = sin^2 of the amplitude (smooth, as simulate's); its sign agrees except
                          within 1e-12 of the target
  _hits, _release_crossing  `mission.release.is_release_crossing` once armed: exact; _g_release
                          (simulate's g_release) only locates the crossing within the step
  _g_over, _g_reel        `flight.plant`'s |alpha| >= pi/2, the bag's reel-limit status, simulate's
                          g_over and g_reel: exact
  _turned                 `mission.librations.is_turning_point`: exact
  _librations_complete    `mission.librations.librations_complete`: exact
  release_outcome         `perigee.release_outcome`: delta_h within 1e-12 of R (the paper's
                          scalar formula called on arrays, where x**2 is numpy's square, not
                          libm's pow), the perigee 1e-12 for capsule orbits with e >= 1e-3 (hypot
                          and numpy's sums for norm and BLAS's dot; e -> 0 loses digits)

What is done once per mission calls the scalar functions themselves: the hold of a mission at
its target from the start (`hold_reached`, `amplitude_estimate_rad`, simulate's 1e-9 rad margin),
the recorded hold and release amplitudes (`amplitude_estimate_rad`), the orbit's p, h, period
and the release's kinematics (`KeplerOrbit`), the hold threshold (simulate's sin(target)**2).
release_outcome stays vectorised: its scalar form costs ~45 us a mission.

Large batches run in parts of at most CHUNK_MISSIONS; `simulate_batch(..., workers=2)` spreads
interleaved parts over a process pool (the default from PARALLEL_MIN_MISSIONS missions).
"""

from __future__ import annotations

import math
import multiprocessing
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import DOP853

from ..core.averaging import amplitude_estimate_rad
from ..core.config import MissionConfig, coerce
from ..core.constants import EARTH_RADIUS_M
from ..core.perigee import paper_delta_h_m, paper_release_speed_mps
from ..mission.swing import hold_reached
from .simulate import (
    STATUS_OVER_THE_TOP,
    STATUS_REEL_LIMIT,
    STATUS_RELEASED,
    STATUS_TIME_LIMIT,
)

#: Fixed step [s], about 1/26 of a libration. On the benchmark's missions the release true
#: anomaly and amplitude agree with DOP853 at rtol 1e-13 to 1.6e-8 rad (1.2e-7 at 150 s, 6e-7
#: at 180 s, 4e-9 at 90 s; bench/bench_sweep.py measures it).
DEFAULT_STEP_S = 120.0
#: From this many missions simulate_batch splits the work over two processes by default. Below,
#: a second process does not pay: each process has the same number of steps to take, and at
#: 1,000 missions the cost of a step is still mostly numpy's per-call overhead (a step of 500
#: missions costs about 3/4 of one of 1,000). Measured in bench/bench_sweep.py.
PARALLEL_MIN_MISSIONS = 2000
#: At most this many missions are integrated together (larger batches run in parts, one after
#: the other or over the processes): beyond this OpenBLAS threads the stage sums (matrix-vector
#: products of 12 x 4n), which on a 2-core machine shared with other work made steps ~3x slower.
CHUNK_MISSIONS = 2000

# 8th-order explicit Runge-Kutta: the 12 stages of Dormand and Prince's DOP853, from scipy's
# public solver class (its tableau attributes).
_STAGES = DOP853.n_stages
_A = np.ascontiguousarray(DOP853.A)
_B = np.ascontiguousarray(DOP853.B)
_C = np.ascontiguousarray(DOP853.C)

# Event functions, in this order (rows of the arrays of g values).
HOLD, RELEASE, OVER, REEL, CLAMP_ON, CLAMP_OFF = range(6)
EVENT_NAMES = ("hold", "release", "over_the_top", "reel_limit", "clamp_on", "clamp_off")
_TERMINAL = {RELEASE: STATUS_RELEASED, OVER: STATUS_OVER_THE_TOP, REEL: STATUS_REEL_LIMIT}
_HALF_PI = 0.5 * math.pi


# ---------------------------------------------------------------------------------------------
# The vectorised model: one definition, used by the step, the events and the outputs.

def kepler_kinematics(theta, e, p, h):
    """(R, dR/dt, dtheta/dt, d2theta/dt2) of the Keplerian orbit (`KeplerOrbit.kinematics`).

    e: eccentricity, p: semi-latus rectum [m], h: specific angular momentum [m^2/s], all arrays.
    """
    r = p / (1.0 + e * np.cos(theta))
    r_dot = h / p * e * np.sin(theta)
    theta_dot = h / (r * r)
    return r, r_dot, theta_dot, -2.0 * theta_dot * r_dot / r


def swing_law_rate(alpha_rate, lambda_m, rate_limit):
    """The swing law's reel rate [m/s], clamped (`mission.swing.swing_law_rate_mps`)."""
    return np.minimum(rate_limit, np.maximum(-rate_limit, -lambda_m * alpha_rate))


def braking_rate(initial_rate, decel, elapsed):
    """Reel rate [m/s] while braking to rest at decel (`core.reel.braking_rate_mps`): +0.0 at
    rest whatever the sign of initial_rate, as the scalar one."""
    remaining = np.abs(initial_rate) - decel * np.maximum(0.0, elapsed)
    return np.where(remaining > 0.0, np.copysign(remaining, initial_rate), 0.0)


def amplitude_x(alpha, alpha_rate, r, mu):
    """sin^2 of the amplitude estimate (`averaging.amplitude_estimate_rad`, before the asin)."""
    s = np.sin(alpha)
    return s * s + alpha_rate * alpha_rate * r**3 / (3.0 * mu)


def release_outcome(r, r_dot, theta_dot, alpha, alpha_rate, length, length_rate, mu):
    """(delta_h_m, perigee_radius_m) of releases from these states (`perigee.release_outcome`).

    The capsule's inertial state (`perigee.capsule_inertial_state`) and the perigee of its
    two-body orbit (`perigee.two_body_orbit`); the paper's formula is the scalar functions'
    own arithmetic (`perigee.paper_release_speed_mps`, `perigee.paper_delta_h_m`).
    """
    ca, sa = np.cos(alpha), np.sin(alpha)
    w = alpha_rate + theta_dot
    x, y = r - length * ca, -length * sa
    vx = r_dot - length_rate * ca + length * w * sa
    vy = r * theta_dot - length_rate * sa - length * w * ca
    h = x * vy - y * vx
    energy = 0.5 * (vx * vx + vy * vy) - mu / np.hypot(x, y)
    ecc = np.sqrt(np.maximum(0.0, 1.0 + 2.0 * energy * h * h / mu**2))
    v_a = paper_release_speed_mps(r, length, alpha_rate / theta_dot, theta_dot)
    return paper_delta_h_m(r - length, v_a, r, mu), h * h / mu / (1.0 + ecc)


def libration_acceleration(alpha, alpha_rate, length, length_rate, theta_dot, theta_ddot, n2):
    """alpha_ddot [rad/s^2] of the angular equation (`models.libration_acceleration`):
    -theta_ddot - 2 (l_dot / l)(alpha_dot + theta_dot) - 3 n2 sin(alpha) cos(alpha), the last
    term written (3/2) n2 sin(2 alpha). theta_ddot None: a circular orbit (theta_ddot = 0)."""
    acc = -2.0 * length_rate / length * (alpha_rate + theta_dot) - 1.5 * n2 * np.sin(2.0 * alpha)
    return acc if theta_ddot is None else acc - theta_ddot


# ---------------------------------------------------------------------------------------------
# Per-mission arrays. Parameters (constant), then the state and the mission's phase.

class _Set(dict):
    """A set of missions: a dict of arrays whose last axis is the mission.

    Parameters: lam, rmax (rate limit), dec (brake), orbit (the KeplerOrbit), e, p, h (its
    eccentricity, semi-latus rectum, angular momentum), td_circ, n2_circ (theta_dot and mu / R^3
    if e = 0), tend (time limit), lmin, lmax (reel limits), xt (sin^2 of the target amplitude),
    nlib (release_after_librations), theta0.
    State: t, y (rows theta, alpha, alpha_dot, l0), g (event functions at y), pump, armed,
    hold_t, hold_rate, t_stop (the brake's stop), turns (turning points), idx (position in the
    batch); parked, done, and for a parked mission its step: step (length), y1 (end), hit.
    """

    def take(self, sel) -> _Set:
        return _Set({k: v[..., sel] for k, v in self.items()})

    @property
    def n(self) -> int:
        return self["t"].shape[0]


def _reel_rate(m: _Set, t, alpha_rate, out=None):
    """The reel rate of every mission: the swing law while pumping, else the brake."""
    u = swing_law_rate(alpha_rate, m["lam"], m["rmax"]) if out is None else out
    if out is not None:  # the swing law again, in place (it runs in every stage)
        np.multiply(m.neg_lam, alpha_rate, out=u)
        np.maximum(u, m.neg_rmax, out=u)
        np.minimum(u, m["rmax"], out=u)
    if m.held.size:
        u[m.stopped] = 0.0
        if m.braking.size:
            i = m.braking
            u[i] = braking_rate(m["hold_rate"][i], m["dec"][i], t[i] - m["hold_t"][i])
    return u


def _rhs(m: _Set, t, y, out=None, theta_row_set=False):
    """dy/dt of the reduced model, y = [theta, alpha, alpha_dot, l0] (rows) for every mission.

    theta_row_set: out[0] holds theta_dot already (constant on circular orbits).
    """
    if out is None:
        out = np.empty_like(y)
    u = _reel_rate(m, t, y[2], out[3])
    if m.circular:
        theta_dot, theta_ddot, n2 = m.td_c, None, m.n2_c
        if not theta_row_set:
            out[0] = theta_dot
    else:
        r, _r_dot, theta_dot, theta_ddot = kepler_kinematics(y[0], m["e"], m["p"], m["h"])
        n2 = m.mu / r**3
        out[0] = theta_dot
    out[1] = y[2]
    out[2] = libration_acceleration(y[1], y[2], y[3], u, theta_dot, theta_ddot, n2)
    return out


def _rk_step(m: _Set, t, y, h):
    """One step of the 8th-order scheme, a step length h per mission; returns y(t + h)."""
    n = y.shape[1]
    k = np.empty((_STAGES, 4 * n))
    stage = k.reshape(_STAGES, 4, n)
    ys = np.empty((4, n))
    if m.circular:
        stage[:, 0] = m.td_c
    timed = m.held.size > 0 and m.braking.size > 0  # the stage times matter to the brake only
    _rhs(m, t, y, stage[0], m.circular)
    for i in range(1, _STAGES):
        np.multiply(np.dot(_A[i, :i], k[:i]).reshape(4, n), h, out=ys)
        ys += y
        _rhs(m, t + _C[i] * h if timed else None, ys, stage[i], m.circular)
    np.multiply(np.dot(_B, k).reshape(4, n), h, out=ys)
    ys += y
    return ys


# Event functions g(m, y); an event is a sign change of g from - to + over a step.
def _g_hold(m: _Set, y):
    r = m.r_c if m.circular else m["p"] / (1.0 + m["e"] * np.cos(y[0]))
    g = amplitude_x(y[1], y[2], r, m.mu) - m["xt"]
    return g if m.all_pump else np.where(m["pump"], g, -1.0)


def _g_release(m: _Set, y):
    return np.where(m["armed"] & (y[2] > 0.0), y[1], -1.0)


def _g_over(m: _Set, y):
    return np.abs(y[1]) - _HALF_PI


def _g_reel(m: _Set, y):
    return np.maximum(m["lmin"] - y[3], y[3] - m["lmax"])


def _g_clamp_on(m: _Set, y):
    g = m["lam"] * np.abs(y[2]) - m["rmax"]
    return g if m.all_pump else np.where(m["pump"], g, -1.0)


def _g_clamp_off(m: _Set, y):
    g = m["rmax"] - m["lam"] * np.abs(y[2])
    return g if m.all_pump else np.where(m["pump"], g, -1.0)


_G = (_g_hold, _g_release, _g_over, _g_reel, _g_clamp_on, _g_clamp_off)  # EVENT_NAMES order


def _events(m: _Set, y):
    """g of every event (rows in EVENT_NAMES order) at states y."""
    g = np.empty((len(_G), y.shape[1]))
    for k, fn in enumerate(_G):
        g[k] = fn(m, y)
    return g


def _turned(rate0, rate1):
    """A turning point between two consecutive states: `mission.librations.is_turning_point`,
    alpha_dot from < 0 to >= 0 or from > 0 to <= 0."""
    return ((rate0 < 0.0) & (rate1 >= 0.0)) | ((rate0 > 0.0) & (rate1 <= 0.0))


def _librations_complete(turns, nlib):
    """`mission.librations.librations_complete`: nlib > 0 complete librations (two turning
    points each) in turns."""
    return (nlib > 0) & (turns >= 2 * nlib)


def _release_crossing(alpha0, alpha1, alpha_rate1):
    """`mission.release.is_release_crossing` between consecutive states: alpha from < 0 to
    >= 0, alpha_dot > 0 at the second."""
    return (alpha0 < 0.0) & (alpha1 >= 0.0) & (alpha_rate1 > 0.0)


def _hits(m: _Set, y0, g0, y1, g1):
    """Which events happen over steps from states y0 (event values g0) to y1 (g1), rows in
    EVENT_NAMES order: a sign change of g from - to +; the release is the mission's rule on the
    two states (an armed mission and `_release_crossing`), not a sign change of _g_release,
    which also jumps from -1 to alpha > 0 where alpha_dot turns positive above the vertical.
    _g_release locates the crossing inside the step; armed is the flag the step began with."""
    hit = (g0 < 0.0) & (g1 >= 0.0)
    hit[RELEASE] = m["armed"] & _release_crossing(y0[1], y1[1], y1[2])
    return hit


def _hermite_coefficients(y0, f0, h, y1, f1):
    """Coefficients c0..c3 of the cubic Hermite interpolant y(s) = c0 + c1 s + c2 s^2 + c3 s^3 of
    a step (s = (t - t0) / h in [0, 1]) from the values and derivatives at its ends."""
    d0, d1, dy = h * f0, h * f1, y1 - y0
    return y0, d0, 3.0 * dy - 2.0 * d0 - d1, d0 + d1 - 2.0 * dy


def _hermite(c, s):
    return c[0] + s * (c[1] + s * (c[2] + s * c[3]))


# ---------------------------------------------------------------------------------------------
# Results

@dataclass
class BatchResult:
    """One array entry per mission, in the order of the configs. NaN where a value does not apply
    (no hold, no release)."""

    configs: list[MissionConfig]
    status: np.ndarray  # str: released, time_limit, over_the_top, reel_limit
    end_time_s: np.ndarray
    end_theta_rad: np.ndarray
    orbits: np.ndarray  # (end theta - initial theta) / 2 pi, end = release if released
    turning_points: np.ndarray
    hold_time_s: np.ndarray
    hold_theta_rad: np.ndarray
    hold_amplitude_deg: np.ndarray
    release_time_s: np.ndarray
    release_theta_rad: np.ndarray
    release_alpha_rad: np.ndarray
    release_alpha_rate_rad_s: np.ndarray
    release_length_m: np.ndarray
    release_length_rate_mps: np.ndarray
    release_amplitude_deg: np.ndarray
    delta_h_m: np.ndarray  # the paper's formula
    delta_h_two_body_m: np.ndarray
    perigee_altitude_m: np.ndarray  # two-body
    extra: dict = field(default_factory=dict)  # e.g. the counts of steps and event groups

    ARRAYS = ("status", "end_time_s", "end_theta_rad", "orbits", "turning_points", "hold_time_s",
              "hold_theta_rad", "hold_amplitude_deg", "release_time_s", "release_theta_rad",
              "release_alpha_rad", "release_alpha_rate_rad_s", "release_length_m",
              "release_length_rate_mps", "release_amplitude_deg", "delta_h_m",
              "delta_h_two_body_m", "perigee_altitude_m")

    def __len__(self) -> int:
        return len(self.configs)

    @property
    def librations(self) -> np.ndarray:
        return self.turning_points // 2

    def record(self, i: int) -> dict:
        """Mission i as plain Python values."""
        out = {}
        for name in self.ARRAYS:
            value = getattr(self, name)[i]
            out[name] = value.item() if hasattr(value, "item") else value
        return out

    @staticmethod
    def concatenate(parts: Sequence[BatchResult], order: np.ndarray) -> BatchResult:
        """Join results of parts; order[j] is the position of the j-th joined mission."""
        configs_in = [c for part in parts for c in part.configs]
        configs: list = [None] * len(configs_in)
        for j, pos in enumerate(order):
            configs[pos] = configs_in[j]
        arrays = {}
        for name in BatchResult.ARRAYS:
            joined = np.concatenate([getattr(part, name) for part in parts])
            out = np.empty_like(joined)
            out[order] = joined
            arrays[name] = out
        extra = {"parts": [part.extra for part in parts]}
        return BatchResult(configs=configs, extra=extra, **arrays)


# ---------------------------------------------------------------------------------------------
# Building the missions

def missions(base: MissionConfig, columns: Mapping[str, Sequence] | None = None
             ) -> list[MissionConfig]:
    """One config per row of columns (key -> values, all of one length) over base.

    Every value goes through `config.coerce` and MissionConfig's checks: a bad key or value
    raises ValueError naming the key (and the mission's row).
    """
    columns = dict(columns or {})
    for key, values in columns.items():
        if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
            raise ValueError(f"{key}: expected a sequence of values, got {values!r}")
    lengths = {len(v) for v in columns.values()}
    if len(lengths) > 1:
        raise ValueError(f"{', '.join(columns)}: need as many values each, got lengths "
                         f"{sorted(lengths)}")
    n = lengths.pop() if lengths else 1
    coerced = {}
    for key, values in columns.items():
        coerced[key] = [coerce(key, v.item() if hasattr(v, "item") else v) for v in values]
    out = []
    for i in range(n):
        row = {k: v[i] for k, v in coerced.items()}
        try:
            out.append(base.replace(**row))
        except ValueError as exc:
            raise ValueError(f"{exc} (mission {i})") from None
    return out


def _arrays(configs: Sequence[MissionConfig]) -> tuple[_Set, float]:
    def col(name):
        return np.array([getattr(c, name) for c in configs], dtype=float)

    n = len(configs)
    # Each mission's KeplerOrbit (one per distinct orbit) and the orbit's own p and h, so that
    # kepler_kinematics computes what KeplerOrbit.kinematics does; at e = 0 the scalar model's
    # constants: KeplerOrbit's theta_dot = sqrt(mu / a^3) and models' n2 = mu / R^3.
    keys = [(c.orbit_radius_m, c.eccentricity) for c in configs]
    known: dict = {}
    for key, c in zip(keys, configs, strict=True):
        if key not in known:
            o = c.orbit
            r, _r_dot, theta_dot, _ = o.kinematics(0.0)
            known[key] = (o, o.semi_latus_rectum_m, o.angular_momentum_m2_s, o.period_s,
                          theta_dot, o.mu_m3_s2 / r**3)
    rows = [known[key] for key in keys]
    orbit = np.empty(n, dtype=object)
    orbit[:] = [row[0] for row in rows]
    per_orbit = np.array([row[1:] for row in rows]).T
    mu = orbit[0].mu_m3_s2
    p, h, period, theta_dot_c, n2_c = per_orbit
    m = _Set(lam=col("lambda_m"), rmax=col("reel_rate_max_mps"), dec=col("reel_accel_max_mps2"),
             e=col("eccentricity"), p=p, h=h, td_circ=theta_dot_c, n2_circ=n2_c, orbit=orbit,
             tend=col("time_limit_orbits") * period,  # simulate's t_end
             lmin=col("reel_length_min_m"), lmax=col("reel_length_max_m"),
             xt=np.array([math.sin(c.target_amplitude_rad) ** 2 for c in configs]),  # simulate's
             nlib=col("release_after_librations"),
             theta0=np.radians(col("initial_true_anomaly_deg")))
    theta0 = m["theta0"]
    y = np.vstack([theta0, np.radians(col("initial_amplitude_deg")), np.zeros(n),
                   col("initial_length_m")])
    m.update(t=np.zeros(n), y=y, g=np.zeros((6, n)), pump=np.ones(n, bool),
             armed=np.zeros(n, bool), hold_t=np.zeros(n), hold_rate=np.zeros(n),
             t_stop=np.full(n, -np.inf), turns=np.zeros(n, np.int64),
             parked=np.zeros(n, bool), done=np.zeros(n, bool), step=np.zeros(n),
             y1=np.zeros((4, n)), hit=np.zeros((6, n), bool), idx=np.arange(n))
    return m, mu


def _split_held(m: _Set) -> None:
    """The holding missions that still brake, and those whose reel has stopped. Steps end at the
    brake's stop, so this holds for a whole step from the set's present times."""
    held = m.held
    if held.size:
        braking = m["t_stop"][held] > m["t"][held]
        m.braking, m.stopped = held[braking], held[~braking]


def _refresh(m: _Set, mu: float) -> _Set:
    """Cache what the right-hand side needs to know about the whole set."""
    m.mu = mu
    m.circular = bool(np.all(m["e"] == 0.0))
    if m.circular:
        m.r_c = m["p"]  # = a
        m.td_c = m["td_circ"]
        m.n2_c = m["n2_circ"]
    m.held = np.flatnonzero(~m["pump"])
    m.all_pump = not m.held.size
    _split_held(m)
    m.neg_lam = -m["lam"]
    m.neg_rmax = -m["rmax"]
    m.by_librations = bool(np.any(m["nlib"] > 0))
    return m


# ---------------------------------------------------------------------------------------------
# The integrator

def _run(configs: Sequence[MissionConfig], step_s: float) -> BatchResult:
    configs = list(configs)
    n = len(configs)
    work, mu = _arrays(configs)
    params = work.take(slice(None))  # the parameters, kept whole as the working set shrinks
    out = {name: np.full(n, np.nan) for name in
           ("end_time_s", "end_theta_rad", "hold_time_s", "hold_theta_rad", "hold_amplitude_deg",
            "release_time_s")}
    status = np.full(n, STATUS_TIME_LIMIT, dtype=object)
    turns = np.zeros(n, np.int64)
    release_state = np.full((4, n), np.nan)
    release_rate = np.full(n, np.nan)
    counts = {"steps": 0, "event_groups": 0, "events": 0}

    _refresh(work, mu)
    # At the target already (within 1e-9 rad, as simulate): no pumping, armed at once. Once per
    # mission: the scalar rule itself.
    start_held = np.array([
        hold_reached(amplitude_estimate_rad(alpha, rate, o.radius_m(theta), mu), target - 1e-9)
        for o, (theta, alpha, rate, _l), target in zip(
            work["orbit"], work["y"].T.tolist(), (c.target_amplitude_rad for c in configs),
            strict=True)], dtype=bool)
    if start_held.any():
        _enter_hold(work, np.flatnonzero(start_held), out, mu)
        _refresh(work, mu)
    work["g"] = _events(work, work["y"])

    def finish(m: _Set, sel, why=None):
        """Record the missions sel of set m as ended (why: status, default the time limit)."""
        idx = m["idx"][sel]
        y = m["y"][:, sel]
        out["end_time_s"][idx] = m["t"][sel]
        out["end_theta_rad"][idx] = y[0]
        turns[idx] = m["turns"][sel]
        if why is not None:
            status[idx] = why
        m["done"][sel] = True

    while work.n:
        inactive = work["parked"] | work["done"]
        park_limit = max(16, work.n // 8)
        n_parked = int(np.count_nonzero(work["parked"]))
        if n_parked and (n_parked >= park_limit or n_parked == work.n - np.count_nonzero(
                work["done"])):
            counts["event_groups"] += 1
            counts["events"] += n_parked
            terminal = _process_events(work, out, mu, release_state, release_rate)
            _refresh(work, mu)  # some now hold
            for code, name in _TERMINAL.items():
                sel = terminal == code
                if sel.any():
                    finish(work, sel, name)
            inactive = work["parked"] | work["done"]
        if inactive.all() or np.count_nonzero(inactive) > work.n // 4:
            work = _refresh(work.take(~work["done"]), mu)
            if not work.n:
                break
            inactive = work["parked"]
            if inactive.all():
                continue

        t, y = work["t"], work["y"]
        # a step ends at the time limit and at the brake's stop (a kink of the reel rate)
        limit = work["tend"]
        if work.held.size:
            _split_held(work)
            if work.braking.size:
                limit = limit.copy()
                i = work.braking
                limit[i] = np.minimum(limit[i], work["t_stop"][i])
        t_next = np.where(inactive, t, np.minimum(t + step_s, limit))
        h = t_next - t
        y1 = _rk_step(work, t, y, h)
        counts["steps"] += 1
        g1 = _events(work, y1)
        hit = _hits(work, y, work["g"], y1, g1)
        hit_any = hit.any(axis=0) & ~inactive
        if hit_any.any():
            sel = np.flatnonzero(hit_any)
            work["parked"][sel] = True
            work["step"][sel] = h[sel]
            work["y1"][:, sel] = y1[:, sel]
            work["hit"][:, sel] = hit[:, sel]
            keep = ~hit_any
            work["t"] = np.where(keep, t_next, t)
            work["y"] = np.where(keep, y1, y)
            work["g"] = np.where(keep, g1, work["g"])
            work["turns"] += _turned(y[2], y1[2]) & keep
        else:
            work["t"] = t_next
            work["y"] = y1
            work["g"] = g1
            work["turns"] += _turned(y[2], y1[2])
        if work.by_librations:
            work["armed"] |= _librations_complete(work["turns"], work["nlib"])
        ended = (work["t"] >= work["tend"]) & ~work["parked"] & ~work["done"]
        if ended.any():
            finish(work, ended)

    return _outputs(configs, params, mu, out, status, turns, release_state, release_rate, counts)


def _enter_hold(m: _Set, sel, out, mu):
    """Stop pumping in missions sel of m (the reel brakes from its present rate); arm."""
    y = m["y"][:, sel]
    rate = swing_law_rate(y[2], m["lam"][sel], m["rmax"][sel])
    t = m["t"][sel]
    m["pump"][sel] = False
    m["armed"][sel] = True
    m["hold_t"][sel] = t
    m["hold_rate"][sel] = rate
    m["t_stop"][sel] = t + np.abs(rate) / m["dec"][sel]
    idx = m["idx"][sel]
    out["hold_time_s"][idx] = t
    out["hold_theta_rad"][idx] = y[0]
    out["hold_amplitude_deg"][idx] = _amplitudes_deg(m["orbit"][sel], y, mu)


def _process_events(m: _Set, out, mu, release_state, release_rate) -> np.ndarray:
    """Locate the first event in the step of every parked mission and apply it.

    Returns an array over m: the terminal event's code where a mission ended, else -1.
    """
    sel = np.flatnonzero(m["parked"])
    p = _refresh(m.take(sel), mu)
    t0, y0, h, y1, hit = p["t"], p["y"], p["step"], p["y1"], p["hit"]
    f0 = _rhs(p, t0, y0)
    f1 = _rhs(p, t0 + h, y1)

    # 1. the first root on the Hermite interpolant (Illinois on each event that has one)
    s_first = np.full(p.n, np.inf)
    which = np.full(p.n, -1)
    for k in np.flatnonzero(hit.any(axis=1)):
        j = np.flatnonzero(hit[k])
        q = p.take(j)
        _refresh(q, mu)
        a, b = np.zeros(j.size), np.ones(j.size)
        g_of = _G[k]
        ga, gb = p["g"][k, j], g_of(q, y1[:, j])
        c = _hermite_coefficients(y0[:, j], f0[:, j], h[j], y1[:, j], f1[:, j])
        side = np.zeros(j.size)
        s_last = np.full(j.size, -1.0)
        for _ in range(40):
            s = b - gb * (b - a) / (gb - ga)
            s = np.where(np.isfinite(s) & (s > a) & (s < b), s, 0.5 * (a + b))
            gs = g_of(q, _hermite(c, s))
            up = gs >= 0.0
            # Illinois: halve the retained end's g when the same end is kept twice
            ga = np.where(up, np.where(side == -1, 0.5 * ga, ga), gs)
            gb = np.where(up, gs, np.where(side == 1, 0.5 * gb, gb))
            side = np.where(up, -1, 1)
            a, b = np.where(up, a, s), np.where(up, s, b)
            # the interpolant's root is off the true one by its error, some 1e-3 of a step
            # for these steps: 1e-5 is ample for the Newton steps below
            if np.all(np.abs(s - s_last) < 1e-5):
                break
            s_last = s
        s_root = s
        better = s_root < s_first[j]
        s_first[j] = np.where(better, s_root, s_first[j])
        which[j] = np.where(better, k, which[j])

    # 2. Newton on the integrated state: integrate to the guess, correct it with dg/dt along the
    # trajectory, integrate to the corrected time, correct once more (to first order in the
    # state: the second correction is some 1e-5 s)
    cols = np.arange(p.n)
    tau = s_first * h
    y_e = _rk_step(p, t0, y0, tau)
    f_e = _rhs(p, t0 + tau, y_e)
    eps = np.maximum(1e-3 * h, 1e-6)
    slope = (_events(p, y_e + eps * f_e)[which, cols]
             - _events(p, y_e - eps * f_e)[which, cols]) / (2.0 * eps)
    slope = np.where(slope > 0.0, slope, np.inf)  # no correction where g does not rise

    def corrected(tau, y):
        return np.clip(tau - _events(p, y)[which, cols] / slope, 0.0, h)

    tau1 = corrected(tau, y_e)
    y_e = _rk_step(p, t0, y0, tau1)
    tau = corrected(tau1, y_e)
    y_e = y_e + (tau - tau1) * _rhs(p, t0 + tau1, y_e)
    t_e = t0 + tau

    # 3. apply: count the turning point, if any, on the way; then the event
    m["turns"][sel] += _turned(y0[2], y_e[2])
    m["t"][sel] = t_e
    m["y"][:, sel] = y_e
    m["parked"][sel] = False
    m["armed"][sel] |= _librations_complete(m["turns"][sel], m["nlib"][sel])
    held = sel[which == HOLD]
    if held.size:
        _enter_hold(m, held, out, mu)
    q = _refresh(m.take(sel), mu)
    g = _events(q, y_e)
    switch = (which == CLAMP_ON) | (which == CLAMP_OFF)
    # a switch is left with g >= 0 so that the same root is not found again at the step start
    g[which[switch], cols[switch]] = np.maximum(g[which[switch], cols[switch]], 0.0)
    m["g"][:, sel] = g

    terminal = np.full(m.n, -1)
    ended = np.isin(which, list(_TERMINAL))
    terminal[sel[ended]] = which[ended]
    rel = sel[which == RELEASE]
    if rel.size:
        idx = m["idx"][rel]
        release_state[:, idx] = m["y"][:, rel]
        release_rate[idx] = _reel_rate(q, q["t"], q["y"][2])[which == RELEASE]
        out["release_time_s"][idx] = m["t"][rel]
    return terminal


def _amplitudes_deg(orbits, y, mu):
    """The amplitude estimate [deg] of states y (rows theta, alpha, alpha_dot, ...) on their
    missions' orbits: once per mission, so by the scalar functions (as simulate records it)."""
    return np.array([math.degrees(amplitude_estimate_rad(alpha, rate, o.radius_m(theta), mu))
                     for o, theta, alpha, rate in zip(orbits, y[0].tolist(), y[1].tolist(),
                                                      y[2].tolist(), strict=True)])


def _outputs(configs, m0: _Set, mu, out, status, turns, release_state, release_rate, counts):
    n = len(configs)
    rel = {name: np.full(n, np.nan) for name in
           ("release_theta_rad", "release_alpha_rad", "release_alpha_rate_rad_s",
            "release_length_m", "release_length_rate_mps", "release_amplitude_deg", "delta_h_m",
            "delta_h_two_body_m", "perigee_altitude_m")}
    i = np.flatnonzero(status == STATUS_RELEASED)
    y, rate = release_state[:, i], release_rate[i]
    # once per mission, the orbit's own kinematics; release_outcome stays vectorised (its scalar
    # form costs ~45 us a mission, a quarter of a whole mission's integration)
    kin = [o.kinematics(theta) for o, theta in zip(m0["orbit"][i], y[0].tolist(), strict=True)]
    r, r_dot, theta_dot = np.array(kin).reshape(-1, 4).T[:3]
    delta_h, perigee = release_outcome(r, r_dot, theta_dot, y[1], y[2], y[3], rate, mu)
    for name, value in (("release_theta_rad", y[0]), ("release_alpha_rad", y[1]),
                        ("release_alpha_rate_rad_s", y[2]), ("release_length_m", y[3]),
                        # no -0.0: the swing law's -lambda alpha_dot at lambda = 0
                        ("release_length_rate_mps", rate + 0.0),
                        ("release_amplitude_deg", _amplitudes_deg(m0["orbit"][i], y, mu)),
                        ("delta_h_m", delta_h), ("delta_h_two_body_m", perigee - r),
                        ("perigee_altitude_m", perigee - EARTH_RADIUS_M)):
        rel[name][i] = value
    return BatchResult(
        configs=configs, status=status, end_time_s=out["end_time_s"],
        end_theta_rad=out["end_theta_rad"],
        orbits=(out["end_theta_rad"] - m0["theta0"]) / (2.0 * math.pi),
        turning_points=turns, hold_time_s=out["hold_time_s"],
        hold_theta_rad=out["hold_theta_rad"], hold_amplitude_deg=out["hold_amplitude_deg"],
        release_time_s=out["release_time_s"], extra=counts, **rel)


def _run_part(args):
    configs, step_s = args
    return _run(configs, step_s)


def simulate_batch(configs: Sequence[MissionConfig] | MissionConfig,
                   columns: Mapping[str, Sequence] | None = None, *,
                   step_s: float = DEFAULT_STEP_S, workers: int | None = None) -> BatchResult:
    """Run many reduced-model missions; one result entry per mission, in order.

    configs: a list of MissionConfig, or one MissionConfig as the base of `columns`
    (key -> values, see `missions`). The config's `model` key is ignored: this is the reduced
    model. workers: processes (None: 2 from PARALLEL_MIN_MISSIONS missions on 2 cores or more).
    """
    if isinstance(configs, MissionConfig):
        configs = missions(configs, columns)
    elif columns:
        raise ValueError("columns: give a single base MissionConfig with columns")
    configs = list(configs)
    if not configs:
        raise ValueError("configs: no missions")
    for i, cfg in enumerate(configs):
        if not isinstance(cfg, MissionConfig):
            raise ValueError(f"configs: mission {i} is not a MissionConfig ({type(cfg).__name__})")
        if cfg.deployment != "none":
            raise ValueError(f"deployment: mission {i} has {cfg.deployment!r}; the batch "
                             "integrator runs the final phase only (use simulate)")
        if cfg.release_rule != "amplitude":
            raise ValueError(f"release_rule: mission {i} has {cfg.release_rule!r}; the batch "
                             "integrator flies the amplitude rule only (use simulate, or "
                             "montecarlo --model full)")
    if not (math.isfinite(step_s) and step_s > 0.0):
        raise ValueError(f"step_s: must be finite and > 0, got {step_s}")
    if workers is None:
        workers = 2 if len(configs) >= PARALLEL_MIN_MISSIONS and (os.cpu_count() or 1) >= 2 else 1
    n = len(configs)
    workers = max(1, min(int(workers), n))
    n_parts = max(workers, -(-n // CHUNK_MISSIONS))
    if n_parts == 1:
        return _run(configs, step_s)
    # interleaved parts: a grid's slow corner is shared out instead of landing in one part
    order = np.concatenate([np.arange(n)[k::n_parts] for k in range(n_parts)])
    parts_in = [(configs[k::n_parts], step_s) for k in range(n_parts)]
    if workers == 1:
        parts = [_run_part(part) for part in parts_in]
    else:
        context = multiprocessing.get_context("fork") if os.name == "posix" else None
        with ProcessPoolExecutor(workers, mp_context=context) as pool:
            parts = list(pool.map(_run_part, parts_in))
    return BatchResult.concatenate(parts, order)
