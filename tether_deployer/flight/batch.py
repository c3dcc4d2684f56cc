"""Many reduced-model missions at once: a batch integrator for Monte Carlo and parameter sweeps.

The same physics and the same mission rules as `simulate.simulate(cfg, "reduced")`, with one
numpy array entry per mission instead of one integrator per mission. The rules are mission.rules'
objects and mission.machine's transitions, driven here on arrays (nothing below decides a hold,
an arming, a release or an end status):

  pump    reel rate = the config's reel-rate law (`mission.rules.control_law_of`: the swing law
          -lambda alpha_dot clamped to +-reel_rate_max_mps by default), its `rate_mps` kernel
          on arrays, until the hold's condition (`rules.HOLD.condition`: the amplitude estimate
          `rules.AMPLITUDE.x` against `HOLD.threshold_x`) rises through zero;
  hold    `HOLD.transition` (`MissionMachine.enter_hold`): the reel brakes from its rate at the
          hold to rest at reel_accel_max_mps2 (`core.reel.braking_rate_mps`, vectorised below)
          and the release is armed (also armed after release_after_librations complete
          librations: turning points are `rules.TURN.condition`'s sign changes over a step, the
          arming `rules.ARM_LIBRATIONS.reached`);
  release once armed, `rules.RELEASE.crossed` on a step's two states; located on
          `RELEASE.condition`; `RELEASE.transition`;
  end     `rules.OVER`, `rules.REEL` (conditions and transitions), the time limit
          (`rules.TIME_LIMIT.limit_s`, `MissionMachine.end`); the statuses are mission.rules'.

The transitions are MissionMachine's own methods, applied by mask (_apply): the missions that
take a transition together are grouped by the machine's flags (pump, holding, armed, released,
status), and for each group the machine's method runs once on a MissionMachine standing for the
group, its flags the group's and its numbers (hold time, hold rate) and parameters the group's
arrays; what it sets is written back to the group's entries. A transition that changes anything
the batch does not carry raises (the batch would otherwise go its own way). The hold and the
release records are the batch's columns (`BatchResult`), the same fields as the machine's.

Integration: a fixed-step explicit Runge-Kutta scheme of order 8 (the 12 stages of DOP853's
8th-order solution, scipy's coefficients), one time and one step length per mission, so every
mission keeps its own clock. A step never straddles a kink of the right-hand side: steps end at
the brake's stop time and at the time limit, and the switches of the law's clamp (its
`clamp_margin`) are located like events. An event is detected by a sign change of its function
g from - to + over a step (as in simulate), the release by the crossing rule on the step's two
states (_hits). The mission is then parked (its step undone); parked missions are handled
together, some dozens at a time: the root of g on the cubic Hermite interpolant of the step is
the first guess, the state is integrated from the step start to it, then Newton corrections with
dg/dt along the trajectory: integrate to the corrected time, correct once more. Event times are
exact to the integration's accuracy rather than the interpolant's (simulate stops at the
interpolant's root: its hold amplitude misses the target by up to ~3e-6 rad on ~100 s steps,
which moves its release by up to ~1.5e-5 rad). A finished mission is frozen while the others go
on; the working set is compacted as missions end.

What stays here is physics in vectorised form and the integrator's own bookkeeping;
test/test_batch_bindings.py binds each piece to the scalar one it mirrors, input by input on a
few thousand seeded inputs with the edge cases: bit for bit ("exact") where both do the same
floating-point operations in the same order, else within 1e-12 (why, in brackets):

  kepler_kinematics       `orbit.KeplerOrbit.kinematics`: exact for e > 0 (on the orbit's own p
                          and h); e = 0: theta_dot 1e-12 (the scalar returns sqrt(mu / a^3))
  libration_acceleration  `models.libration_acceleration`, and _rhs `models.ReducedDynamics.
                          derivatives`: alpha_ddot 1e-12 of its terms' size ((3/2) n2 sin 2 alpha
                          for 3 n2 sin alpha cos alpha, one sine a stage; numpy's R**3), the other
                          rows exact (the e = 0 constants are the scalar model's)
  braking_rate            `core.reel.braking_rate_mps`: exact, +0.0 at rest
  _reel_rate              `MissionMachine.reel_rate_mps` (the law, the brake, 0 at rest): exact
  the mission set         a machine of arrays: the rules' conditions on it are their conditions
                          on each mission's MissionMachine (the hold's within 1e-12: numpy's
                          R**3; the others exact); _apply is the machine's transitions
  release_outcome         `perigee.release_outcome`: delta_h within 1e-12 of R (the paper's
                          scalar formula called on arrays, where x**2 is numpy's square, not
                          libm's pow), the perigee 1e-12 for capsule orbits with e >= 1e-3 (hypot
                          and numpy's sums for norm and BLAS's dot; e -> 0 loses digits)

What is done once per mission calls the scalar functions themselves: the amplitude estimate at
the start (for the hold's start margin, `HOLD.reached_at_start`) and in the recorded hold and
release amplitudes (`rules.AMPLITUDE.rad`), the orbit's p, h, period and the release's
kinematics (`KeplerOrbit`), the hold threshold (`HOLD.threshold_x`). release_outcome stays
vectorised: its scalar form costs ~45 us a mission.

The batch flies release_rule amplitude and landing (not perigee: use simulate), no deployment,
and one reel-rate law per part (missions of several laws run as one part per law). The landing
rule (mission.outcome.LandingRule) is its margin on arrays: while pumping, each state's next
crossing (the reel braking to rest, then held) and its landing are predicted for all the
missions at once (mission.outcome.landing_ahead_batch: core.prediction.crossings_batch, then
core.descent.deliver's start_batch and descend_batch), and mission.outcome.landing_margin, the
rule's own, is an event row (AIM_ROW, located as the others); its hold is the hold's transition,
armed for the next crossing. The rule's memory of a crossing (the sign of its first along-track
miss, the least miss) is kept per mission on the accepted states (_aim_note); a crossing whose
track passes far from the target is not predicted again until shortly before it (its margin is
below zero either way). At the amplitude cap the crossing ahead whose landing is nearest the
target is chosen once (_aim_choose) and armed half way before it. Against simulate: the same
crossing, the landing within 30 km on the along-track zero, 250 km on the late window's
fallback (test_landing_batch.py). seen_error: the angle and rate errors the prediction sees.

Large batches run in parts of at most CHUNK_MISSIONS; `simulate_batch(..., workers=2)` spreads
interleaved parts over a process pool (the default from PARALLEL_MIN_MISSIONS missions).
"""

from __future__ import annotations

import functools
import math
import multiprocessing
import operator
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import DOP853

from ..core.config import MissionConfig, coerce
from ..core.constants import EARTH_RADIUS_M
from ..core.perigee import paper_delta_h_m, paper_release_speed_mps
from ..mission.machine import MissionMachine
from ..mission.outcome import (
    AIM_TIE_M,
    ARM_PERIGEE,
    SAME_CROSSING_S,
    landing_ahead_batch,
    landing_margin,
)
from ..mission.rules import (
    AMPLITUDE,
    ARM_LIBRATIONS,
    HOLD,
    OVER,
    REEL,
    RELEASE,
    STATUS_RELEASED,
    STATUS_RUNNING,
    STATUS_TIME_LIMIT,
    TIME_LIMIT,
    TURN,
    control_law_of,
    refuse_sampled_law,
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
#: The crossings ahead the landing rule chooses among at the amplitude cap's hold (its
#: AIM_HORIZON_ORBITS hold three or four).
AIM_CHOICES = 5
#: A next crossing whose ground track passes far from the target is predicted again this long
#: before its time (the pumping moves a crossing by some tens of seconds) [s].
FAR_RECHECK_S = 300.0

# 8th-order explicit Runge-Kutta: the 12 stages of Dormand and Prince's DOP853, from scipy's
# public solver class (its tableau attributes).
_STAGES = DOP853.n_stages
_A = np.ascontiguousarray(DOP853.A)
_B = np.ascontiguousarray(DOP853.B)
_C = np.ascontiguousarray(DOP853.C)
_A_ROWS = [_A[i, :i] for i in range(_STAGES)]

# The rules located as events, in MissionMachine.events()'s order (the order ties are taken in),
# less the turning points (counted over each step: TURN) and the deployment's stages (the batch
# flies none); then the two switches of the law's clamp (kinks of the right-hand side, not
# rules: a step must not straddle them). Rows of the arrays of g values, in this order.
LOCATED = (HOLD, RELEASE, OVER, REEL)
# Last, the landing rule's margin (release_rule landing, while pumping: mission.outcome.
# landing_margin on the batch's predictions, _g_aim), ARM_PERIGEE's place in simulate's events.
HOLD_ROW, RELEASE_ROW, OVER_ROW, REEL_ROW, CLAMP_ON, CLAMP_OFF, AIM_ROW = range(7)
EVENT_NAMES = tuple(rule.name for rule in LOCATED) + ("clamp_on", "clamp_off", ARM_PERIGEE.name)


# ---------------------------------------------------------------------------------------------
# The vectorised model: one definition, used by the step, the events and the outputs.

def kepler_kinematics(theta, e, p, h, h_p_e=None):
    """(R, dR/dt, dtheta/dt, d2theta/dt2) of the Keplerian orbit (`KeplerOrbit.kinematics`).

    e: eccentricity, p: semi-latus rectum [m], h: specific angular momentum [m^2/s], all arrays.
    h_p_e: h / p * e if known (the same product, computed once a set).
    """
    r = p / (1.0 + e * np.cos(theta))
    r_dot = (h / p * e if h_p_e is None else h_p_e) * np.sin(theta)
    theta_dot = h / (r * r)
    return r, r_dot, theta_dot, -2.0 * theta_dot * r_dot / r



def braking_rate(initial_rate, decel, elapsed):
    """Reel rate [m/s] while braking to rest at decel (`core.reel.braking_rate_mps`): +0.0 at
    rest whatever the sign of initial_rate, as the scalar one."""
    remaining = np.abs(initial_rate) - decel * np.maximum(0.0, elapsed)
    return np.where(remaining > 0.0, np.copysign(remaining, initial_rate), 0.0)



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


def libration_acceleration(alpha, alpha_rate, length, length_rate, theta_dot, theta_ddot, n2,
                           gradient=None):
    """alpha_ddot [rad/s^2] of the angular equation (`models.libration_acceleration`):
    -theta_ddot - 2 (l_dot / l)(alpha_dot + theta_dot) - 3 n2 sin(alpha) cos(alpha), the last
    term written (3/2) n2 sin(2 alpha). theta_ddot None: a circular orbit (theta_ddot = 0).
    gradient: 1.5 n2 if known (the same product, computed once a set on circular orbits)."""
    acc = (-2.0 * length_rate / length * (alpha_rate + theta_dot)
           - (1.5 * n2 if gradient is None else gradient) * np.sin(2.0 * alpha))
    return acc if theta_ddot is None else acc - theta_ddot



# ---------------------------------------------------------------------------------------------
# Per-mission arrays: a machine of arrays. Parameters (constant), then the state.

class _Set(dict):
    """A set of missions: a dict of arrays whose last axis is the mission, and the machine of
    arrays the rules' kernels read (mission.rules: a key is read as an attribute, m.pump for
    m["pump"], under MissionMachine's names).

    Parameters: lambda_m, rate_limit_mps (the law's), dec (brake), orbit (the KeplerOrbit), e,
    p, h (its eccentricity, semi-latus rectum, angular momentum), td_circ, n2_circ (theta_dot and
    mu / R^3 if e = 0), tend (time limit), reel_length_min_m, reel_length_max_m, hold_x
    (HOLD.threshold_x of the target), target_amplitude_rad, nlib (release_after_librations),
    theta0. The machine's state: pump, holding, armed, released, status, hold_t, hold_rate. The
    integrator's: t, y (rows theta, alpha, alpha_dot, l0), g (event functions at y), t_stop (the
    brake's stop), turns (turning points), idx (position in the batch); parked, done, and for a
    parked mission its step: step (length), y1 (end), hit. Not arrays: law (the reel-rate law),
    mu, and what _refresh caches.
    """

    reel = 3  # the row of the reel length in y (MissionMachine.reel)

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None

    def take(self, sel) -> _Set:
        """The missions sel (a slice: views; a mask or indices: copies) of the set."""
        if isinstance(sel, slice):
            out = _Set({k: v[..., sel] for k, v in self.items()})
        else:  # by indices, the last axis (numpy's fastest way for these sizes)
            idx = np.flatnonzero(sel) if np.asarray(sel).dtype == bool else sel
            out = _Set({k: v[idx] if v.ndim == 1 else v.take(idx, axis=-1)
                        for k, v in self.items()})
        out.law, out.librations = self.law, self.librations
        return out

    @property
    def n(self) -> int:
        return self["t"].shape[0]

    def radius_of(self, y):
        """The mother's orbit radius at states y (MissionMachine.radius_of, the orbit's
        radius_m: the same p / (1 + e cos theta), a on circular orbits)."""
        return self.r_c if self.circular else self["p"] / (1.0 + self["e"] * np.cos(y[0]))


# the machine's names the kernels read, as properties (a dict key through __getattr__ is slower)
for _name in ("pump", "holding", "armed", "released", "status", "hold_t", "hold_rate",
              "lambda_m", "rate_limit_mps", "hold_x", "target_amplitude_rad",
              "reel_length_min_m", "reel_length_max_m"):
    setattr(_Set, _name, property(operator.itemgetter(_name)))


def _reel_rate(m: _Set, t, alpha_rate, out=None):
    """The reel rate of every mission (MissionMachine.reel_rate_mps): the law while pumping,
    else the brake, 0 at rest."""
    u = m.law.rate_mps(alpha_rate, m.lambda_m, m.rate_limit_mps)
    if out is not None:
        out[...] = u
        u = out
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
        theta_dot, theta_ddot, n2, gradient = m.td_c, None, m.n2_c, m.gradient_c
        if not theta_row_set:
            out[0] = theta_dot
    else:
        r, _r_dot, theta_dot, theta_ddot = kepler_kinematics(y[0], m["e"], m["p"], m["h"],
                                                             m.h_p_e)
        n2, gradient = m.mu / r**3, None
        out[0] = theta_dot
    out[1] = y[2]
    out[2] = libration_acceleration(y[1], y[2], y[3], u, theta_dot, theta_ddot, n2, gradient)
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
        np.multiply(np.dot(_A_ROWS[i], k[:i]).reshape(4, n), h, out=ys)
        ys += y
        _rhs(m, t + _C[i] * h if timed else None, ys, stage[i], m.circular)
    np.multiply(np.dot(_B, k).reshape(4, n), h, out=ys)
    ys += y
    return ys




# Event functions g(m, t, y); an event is a sign change of g from - to + over a step. The rules'
# own conditions (direction +1 each: checked here), then the clamp's switches: the law's
# clamp_margin rising through zero and falling through zero, while pumping.
def _clamp_margin(m: _Set, y):
    return m.law.clamp_margin(y[2], m.lambda_m, m.rate_limit_mps)


def _g_clamp_on(m: _Set, t, y):
    g = _clamp_margin(m, y)
    return g if m.all_pump else np.where(m.pump, g, -1.0)


def _g_clamp_off(m: _Set, t, y):
    g = -_clamp_margin(m, y)
    return g if m.all_pump else np.where(m.pump, g, -1.0)


for _rule in LOCATED:  # located on g = condition: a rule of another direction needs its own g
    assert _rule.direction == 1 and _rule.terminal, _rule.name
def _aim_prediction(m: _Set, t, y, sel, count=1, rate=None, near_only=False):
    """The landing rule's prediction (mission.outcome.landing_ahead_batch) for the missions sel
    of m at times t and states y (their columns): the reel braking from its rate now (the law's
    while pumping; rate if given) to rest, then held."""
    if rate is None:
        rate = m.law.rate_mps(y[2], m["lambda_m"][sel], m["rate_limit_mps"][sel])
    error = m["aim_error"][:, sel]  # the angle and rate errors the prediction sees
    return landing_ahead_batch(list(m["cfg"][sel]), t, y[0], y[1] + error[0], y[2] + error[1],
                               y[3], rate, count, near_only)


def _g_aim(m: _Set, t, y):
    """The landing rule's margin (mission.outcome.landing_margin) where a landing mission
    pumps, -1 elsewhere: its next crossing's landing predicted on arrays, the sign and the least
    miss of the crossing as the set keeps them (aim_ct, aim_sign, aim_least, updated on each
    accepted state by _aim_note). What was predicted is kept for _aim_note (m.aim_seen)."""
    g = np.full(y.shape[1], -1.0)
    # a next crossing known to pass far from the target (landing_ahead_batch's near_only) is
    # not predicted again until shortly before it: its margin is -1 (below zero either way)
    sel = np.flatnonzero(m["aim"] & m["pump"] & ~(t < m["aim_far_t"]))
    m.aim_seen = None
    if not sel.size:
        return g
    got = _aim_prediction(m, t[sel], y[:, sel], sel, near_only=True)
    ct, along, miss, track = (got[k][0] for k in ("crossing_s", "along_m", "miss_m", "track_m"))
    same = np.abs(ct - m["aim_ct"][sel]) <= SAME_CROSSING_S
    sign = np.where(same, m["aim_sign"][sel], np.where(along >= 0.0, 1.0, -1.0))
    least = np.where(same, np.minimum(m["aim_least"][sel], miss), miss)
    g[sel] = landing_margin(along, miss, sign, least, m["reach_m"][sel], track)
    landed = np.isfinite(along)  # a crossing's memory starts at its first landing predicted
    far = np.isfinite(ct) & ~landed
    m.aim_seen = (sel[landed], ct[landed], sign[landed], least[landed], sel[far],
                  ct[far] - FAR_RECHECK_S)
    return g


def _aim_note(m: _Set, target: _Set | None = None, cols=None, keep=None) -> None:
    """Keep the crossing, its sign and least miss of the states _g_aim last saw on m (into
    target's missions cols, default m's own), where keep (a mask over m) says they are taken."""
    seen = m.__dict__.get("aim_seen")
    if seen is None:
        return
    sel, ct, sign, least, far, far_t = seen
    if keep is not None:
        k = keep[sel]
        sel, ct, sign, least = sel[k], ct[k], sign[k], least[k]
        k = keep[far]
        far, far_t = far[k], far_t[k]
    target = m if target is None else target
    dest = sel if cols is None else cols[sel]
    target["aim_ct"][dest], target["aim_sign"][dest], target["aim_least"][dest] = ct, sign, least
    target["aim_far_t"][far if cols is None else cols[far]] = far_t


_G = tuple((lambda m, t, y, r=rule: r.condition(t, y, m)) for rule in LOCATED) + (
    _g_clamp_on, _g_clamp_off, _g_aim)  # EVENT_NAMES order


def _events(m: _Set, t, y):
    """g of every event (rows in EVENT_NAMES order) at times t, states y (the clamp's margin
    computed once for both its rows)."""
    g = np.empty((len(_G), y.shape[1]))
    for k, rule in enumerate(LOCATED):
        g[k] = rule.condition(t, y, m)
    margin = _clamp_margin(m, y)
    if m.all_pump:
        g[CLAMP_ON] = margin
        np.negative(margin, out=g[CLAMP_OFF])
    else:
        g[CLAMP_ON] = np.where(m.pump, margin, -1.0)
        g[CLAMP_OFF] = np.where(m.pump, -margin, -1.0)
    g[AIM_ROW] = _g_aim(m, t, y) if m["aim"].any() else -1.0
    return g


def _fires(rule, m: _Set, t0, y0, t1, y1):
    """Where rule's condition changes sign in its direction between states y0 and y1 (- to +
    for +1, + to - for -1, both for 0: solve_ivp's event.direction)."""
    g0, g1 = rule.condition(t0, y0, m), rule.condition(t1, y1, m)
    up = (g0 < 0.0) & (g1 >= 0.0) if rule.direction >= 0 else None
    down = (g0 > 0.0) & (g1 <= 0.0) if rule.direction <= 0 else None
    return down if up is None else up if down is None else up | down


def _hits(m: _Set, y0, g0, y1, g1):
    """Which events happen over steps from states y0 (event values g0) to y1 (g1), rows in
    EVENT_NAMES order: a sign change of g from - to +; the release is the rule's sampled form on
    the two states (armed and RELEASE.crossed), not a sign change of its condition, which also
    jumps from -1 to alpha > 0 where a mission is armed above the vertical. The condition
    locates the crossing inside the step; armed is the flag the step began with."""
    hit = (g0 < 0.0) & (g1 >= 0.0)
    hit[RELEASE_ROW] = m.armed & RELEASE.crossed(y0[1], y1[1], y1[2])
    return hit


def _by_librations(m: _Set):
    """(release_after_librations value, the mask of m's missions that take it, None for all),
    once a set."""
    groups = m.__dict__.get("by_librations")
    if groups is None:
        nlib = m["nlib"]
        groups = m.by_librations = [(k, None if len(m.librations) == 1 else nlib == k)
                                    for k in m.librations]
    return groups


def _count_turns(m: _Set, t0, y0, t1, y1, turns, armed, keep=None):
    """Turning points (rules.TURN) between states y0 and y1 of the set m added to turns, and the
    missions whose librations are then complete armed (MissionMachine.turning_point's arming,
    rules.ARM_LIBRATIONS.reached, for each release_after_librations value on the missions that
    take it; no deployment here: every turning point is the final phase's). turns, armed: m's
    arrays or arrays over m's missions; changed in place. keep: count only there (a mask)."""
    turned = _fires(TURN, m, t0, y0, t1, y1)
    turns += turned if keep is None else turned & keep
    for librations, mask in _by_librations(m):
        reached = ARM_LIBRATIONS.reached(turns, librations)
        if reached is not False:
            armed |= reached if mask is None else reached & mask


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




def _arrays(configs: Sequence[MissionConfig], laws=None) -> tuple[_Set, float]:
    """The mission set of configs (laws: their reel-rate laws, control_law_of, if known)."""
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
    target = np.array([c.target_amplitude_rad for c in configs])
    m = _Set(lambda_m=col("lambda_m"), rate_limit_mps=col("reel_rate_max_mps"),
             dec=col("reel_accel_max_mps2"), e=col("eccentricity"), p=p, h=h,
             td_circ=theta_dot_c, n2_circ=n2_c, orbit=orbit,
             # the rule's time limit on the configs' columns (one period a distinct orbit)
             tend=TIME_LIMIT.limit_s(_Columns(time_limit_orbits=col("time_limit_orbits"),
                                              orbit=_Columns(period_s=period))),
             reel_length_min_m=col("reel_length_min_m"),
             reel_length_max_m=col("reel_length_max_m"),
             hold_x=np.array([HOLD.threshold_x(a) for a in target.tolist()]),
             target_amplitude_rad=target, nlib=col("release_after_librations"),
             theta0=np.radians(col("initial_true_anomaly_deg")),
             # release_rule landing (mission.outcome.LandingRule): the configs, the reach, and
             # the rule's memory of the next crossing (its time, sign, least miss) and the time
             # to arm at for a crossing chosen at the amplitude cap's hold
             aim=np.array([c.release_rule == "landing" for c in configs]),
             reach_m=col("target_reach_m"), aim_ct=np.full(n, np.nan), aim_sign=np.zeros(n),
             aim_least=np.full(n, np.inf), aim_arm_t=np.full(n, np.inf),
             aim_far_t=np.full(n, -np.inf))
    m["cfg"] = np.empty(n, dtype=object)
    m["cfg"][:] = configs
    laws = set(laws if laws is not None else map(control_law_of, configs))
    if len(laws) != 1:
        raise ValueError("control_law: one reel-rate law a part (simulate_batch splits them)")
    m.law = laws.pop()
    m.librations = sorted({c.release_after_librations for c in configs})  # the values taken
    theta0 = m["theta0"]
    y = np.vstack([theta0, np.radians(col("initial_amplitude_deg")), np.zeros(n),
                   col("initial_length_m")])
    # the machine's state (MissionMachine's names and initial values, the batch flying no
    # deployment) and the integrator's
    m.update(pump=np.ones(n, bool), holding=np.zeros(n, bool), armed=np.zeros(n, bool),
             released=np.zeros(n, bool), status=np.full(n, STATUS_RUNNING, dtype=object),
             hold_t=np.zeros(n), hold_rate=np.zeros(n),
             t=np.zeros(n), y=y, g=np.zeros((len(_G), n)), t_stop=np.full(n, -np.inf),
             turns=np.zeros(n, np.int64), parked=np.zeros(n, bool), done=np.zeros(n, bool),
             step=np.zeros(n), y1=np.zeros((4, n)), hit=np.zeros((len(_G), n), bool),
             idx=np.arange(n))
    return m, mu


class _Columns:
    """Named columns for a rule's kernel that reads a config's attributes (TIME_LIMIT.limit_s)."""

    def __init__(self, **columns):
        self.__dict__.update(columns)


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
        m.gradient_c = 1.5 * m.n2_c  # libration_acceleration's 1.5 n2, once
    else:
        m.h_p_e = m["h"] / m["p"] * m["e"]  # kepler_kinematics' h / p * e, once
    m.held = np.flatnonzero(~m["pump"])
    m.all_pump = not m.held.size
    _split_held(m)
    return m


# ---------------------------------------------------------------------------------------------
# The machine's transitions by mask

# What the batch carries of MissionMachine's state (arrays of _Set under the machine's names):
# flags (a Python value in a group's stand-in) and numbers (the group's arrays).
_FLAGS = ("pump", "holding", "armed", "released", "status")
_NUMBERS = ("hold_t", "hold_rate")
_WRITTEN = frozenset(_FLAGS + _NUMBERS)
#: the machine's cached properties (its parameters and bound laws, computed on first use): a
#: transition that first reads one caches it on the stand-in; that is not a change of state
_CACHES = frozenset(k for k, v in vars(MissionMachine).items()
                    if isinstance(v, functools.cached_property))
# The parameters the machine's transitions read (arrays: the law's, for the reel rate at a hold)
_PARAMETERS = ("lambda_m", "rate_limit_mps")
#: the hold's and the release's records are the batch's columns (the same fields)
RECORDED = "recorded in flight.batch.BatchResult's columns"


def _record_elsewhere(t, y):
    return RECORDED


def _stand_in(m: _Set, idx, flags) -> MissionMachine:
    """A MissionMachine standing for the missions idx of m, which share the flags: its flags
    those, its numbers and parameters their arrays, the law and mu the set's, no deployment and
    no perigee arming (the batch flies neither). Nothing else: a transition that reads any other
    attribute (a config, a deployment's state) fails here rather than guess."""
    machine = MissionMachine.__new__(MissionMachine)
    state = machine.__dict__
    state.update(zip(_FLAGS, flags, strict=True))
    for k in _NUMBERS + _PARAMETERS:
        state[k] = m[k][idx]
    state.update(mu=m.mu, reel=m.reel, law=m.law, by_perigee=False, deploying_config=False,
                 stage=None, handover=None, hold=RECORDED, release=None,
                 reel_rate_of=machine.reel_rate_mps, release_record_of=_record_elsewhere)
    return machine


def _apply(m: _Set, sel, act, t, y) -> None:
    """act(machine, t, y), a transition of mission.machine.MissionMachine (a rule's
    transition, or the machine's end), on the missions sel (indices into m) at times t and
    states y (their columns). The missions are grouped by the machine's flags; act runs once a
    group on its stand-in (_stand_in) and what it sets is written to the group's entries."""
    sel = np.asarray(sel)
    if not sel.size:
        return
    keys = list(zip(*(m[k][sel].tolist() for k in _FLAGS), strict=True))
    groups = dict.fromkeys(keys)
    for flags in groups:
        pos = (slice(None) if len(groups) == 1 else
               np.array([j for j, key in enumerate(keys) if key == flags]))
        idx = sel[pos]
        machine = _stand_in(m, idx, flags)
        before = dict(machine.__dict__)
        act(machine, t[pos], y[:, pos])
        changed = [k for k, v in machine.__dict__.items()
                   if k not in before or v is not before[k]]
        unknown = sorted(set(changed) - _WRITTEN - _CACHES - {"hold", "release"})
        if unknown:
            raise RuntimeError(f"flight.batch: the transition {act.__qualname__} sets "
                               f"{', '.join(unknown)}, which the batch does not carry")
        for k in changed:
            if k in _WRITTEN:
                m[k][idx] = machine.__dict__[k]


def _end_at_time_limit(machine: MissionMachine, t, y) -> None:
    """The time limit (rules.TIME_LIMIT) ends the mission (as simulate: MissionMachine.end)."""
    machine.end(STATUS_TIME_LIMIT)


# ---------------------------------------------------------------------------------------------
# The integrator

def _run(configs: Sequence[MissionConfig], step_s: float, seen_error=None,
         believed=None) -> BatchResult:
    configs = list(configs)
    n = len(configs)
    if seen_error is None:
        seen_error = np.zeros((2, n))
    believed = configs if believed is None else list(believed)
    laws = [control_law_of(c) for c in configs]
    for c in configs:  # its kernels are a law's rate on arrays: never a sampled law's stand-in
        refuse_sampled_law(c, "the batch (sweep, montecarlo)")
    if len(set(laws)) > 1:  # one law a part: the right-hand side calls one law's kernel
        parts = [[j for j in range(n) if laws[j] is law] for law in dict.fromkeys(laws)]
        return BatchResult.concatenate([_run([configs[j] for j in part], step_s,
                                             seen_error[:, part], [believed[j] for j in part])
                                        for part in parts], np.concatenate(parts))
    work, mu = _arrays(configs, laws[:1])
    work["aim_error"] = np.asarray(seen_error, dtype=float).reshape(2, n)
    work["cfg"][:] = believed  # what the landing rule predicts with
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
    # MissionMachine.start: a mission at its target from the start holds (and arms) at once,
    # HOLD.reached_at_start of the amplitude estimate (once per mission: the scalar estimate)
    amplitude = [AMPLITUDE.rad(alpha, rate, o.radius_m(theta), mu)
                 for o, (theta, alpha, rate, _l) in zip(work["orbit"], work["y"].T.tolist(),
                                                        strict=True)]
    start_held = HOLD.reached_at_start(np.array(amplitude), work["target_amplitude_rad"])
    if start_held.any():
        _enter_hold(work, np.flatnonzero(start_held), out, mu)
        _refresh(work, mu)
    work["g"] = _events(work, work["t"], work["y"])
    _aim_note(work)

    def finish(m: _Set, sel):
        """Record the missions sel of set m as ended (their status is the machine's)."""
        idx = m["idx"][sel]
        y = m["y"][:, sel]
        out["end_time_s"][idx] = m["t"][sel]
        out["end_theta_rad"][idx] = y[0]
        turns[idx] = m["turns"][sel]
        status[idx] = m["status"][sel]
        m["done"][sel] = True

    while work.n:
        inactive = work["parked"] | work["done"]
        park_limit = max(16, work.n // 8)
        n_parked = int(np.count_nonzero(work["parked"]))
        if n_parked and (n_parked >= park_limit or n_parked == work.n - np.count_nonzero(
                work["done"])):
            counts["event_groups"] += 1
            counts["events"] += n_parked
            _process_events(work, out, mu, release_state, release_rate)
            _refresh(work, mu)  # some now hold
            ended = (work["status"] != STATUS_RUNNING) & ~work["done"]
            if ended.any():
                finish(work, ended)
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
        if work["aim"].any():  # a crossing chosen at the cap's hold: armed at aim_arm_t
            later = work["aim_arm_t"] > t
            if later.any():
                limit = np.where(later, np.minimum(limit, work["aim_arm_t"]), limit)
        t_next = np.where(inactive, t, np.minimum(t + step_s, limit))
        h = t_next - t
        y1 = _rk_step(work, t, y, h)
        counts["steps"] += 1
        g1 = _events(work, t_next, y1)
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
            _count_turns(work, t, y, t_next, y1, work["turns"], work["armed"], keep)
        else:
            work["t"] = t_next
            work["y"] = y1
            work["g"] = g1
            _count_turns(work, t, y, t_next, y1, work["turns"], work["armed"])
        if work["aim"].any():
            _aim_note(work, keep=~hit_any)
            due = (work["t"] >= work["aim_arm_t"]) & ~work["armed"]
            if due.any():  # ARM_PERIGEE's transition once held: arm (MissionMachine.armed)
                work["armed"][due] = True
                work["aim_arm_t"][due] = np.inf
                work["g"][RELEASE_ROW, due] = RELEASE.condition(
                    work["t"][due], work["y"][:, due], work.take(due))
        ended = (work["t"] >= work["tend"]) & ~work["parked"] & ~work["done"]
        if ended.any():
            sel = np.flatnonzero(ended)
            _apply(work, sel, _end_at_time_limit, work["t"][sel], work["y"][:, sel])
            finish(work, sel)

    return _outputs(configs, params, mu, out, status, turns, release_state, release_rate, counts)


def _enter_hold(m: _Set, sel, out, mu):
    """The hold (rules.HOLD.transition: MissionMachine.enter_hold) in missions sel of m, with
    its record and the brake's stop time (a kink of the reel rate: steps end there)."""
    y = m["y"][:, sel]
    _apply(m, sel, HOLD.transition, m["t"][sel], y)
    t, rate = m["hold_t"][sel], m["hold_rate"][sel]
    m["t_stop"][sel] = t + np.abs(rate) / m["dec"][sel]
    idx = m["idx"][sel]
    out["hold_time_s"][idx] = t
    out["hold_theta_rad"][idx] = y[0]
    out["hold_amplitude_deg"][idx] = _amplitudes_deg(m["orbit"][sel], y, mu)


def _aim_choose(m: _Set, sel) -> None:
    """The landing rule held at the amplitude cap (its margin never rose): it arms at the
    crossing ahead whose predicted landing is nearest the target (LandingRule's held verdict:
    mission.outcome.nearest_index's tie, AIM_TIE_M), the reel braking from its hold rate. The
    missions sel of m are armed now for the next crossing, or at aim_arm_t, half way between
    the crossing before the chosen one and it; never where no crossing lands."""
    t, y = m["t"][sel], m["y"][:, sel]
    got = _aim_prediction(m, t, y, sel, AIM_CHOICES, m["hold_rate"][sel])
    if not np.isfinite(got["crossing_s"][0]).all():  # a crossing while braking: held at once
        got = _aim_prediction(m, t, y, sel, AIM_CHOICES, np.zeros(sel.size))
    miss = got["miss_m"]
    best = miss.min(axis=0)
    k = np.argmax(miss <= best + AIM_TIE_M, axis=0)
    ct = got["crossing_s"]
    cols = np.arange(sel.size)
    before = np.where(k > 0, ct[np.maximum(k - 1, 0), cols], t)
    at = np.where(np.isfinite(best), np.where(k > 0, 0.5 * (before + ct[k, cols]), -np.inf),
                  np.inf)
    m["armed"][sel] = at == -np.inf
    m["aim_arm_t"][sel] = np.where(at == -np.inf, np.inf, at)


def _process_events(m: _Set, out, mu, release_state, release_rate) -> None:
    """Locate the first event in the step of every parked mission and apply its rule's
    transition (the missions a terminal one ends have their status set)."""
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
        tj, hj = t0[j], h[j]
        y0j, y1j, f0j, f1j = (a.take(j, axis=1) for a in (y0, y1, f0, f1))
        ga, gb = p["g"][k, j], g_of(q, tj + hj, y1j)
        c = _hermite_coefficients(y0j, f0j, hj, y1j, f1j)
        side = np.zeros(j.size)
        s_last = np.full(j.size, -1.0)
        for _ in range(40):
            s = b - gb * (b - a) / (gb - ga)
            s = np.where(np.isfinite(s) & (s > a) & (s < b), s, 0.5 * (a + b))
            gs = g_of(q, tj + s * hj, _hermite(c, s))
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
    slope = (_events(p, t0 + tau + eps, y_e + eps * f_e)[which, cols]
             - _events(p, t0 + tau - eps, y_e - eps * f_e)[which, cols]) / (2.0 * eps)
    slope = np.where(slope > 0.0, slope, np.inf)  # no correction where g does not rise

    def corrected(tau, y):
        return np.clip(tau - _events(p, t0 + tau, y)[which, cols] / slope, 0.0, h)

    tau1 = corrected(tau, y_e)
    y_e = _rk_step(p, t0, y0, tau1)
    tau = corrected(tau1, y_e)
    y_e = y_e + (tau - tau1) * _rhs(p, t0 + tau1, y_e)
    t_e = t0 + tau

    # 3. apply: count the turning point, if any, on the way; then the event's rule
    turns, armed = m["turns"][sel], m["armed"][sel]
    _count_turns(p, t0, y0, t_e, y_e, turns, armed)
    m["turns"][sel], m["armed"][sel] = turns, armed
    m["t"][sel] = t_e
    m["y"][:, sel] = y_e
    m["parked"][sel] = False
    held = sel[which == HOLD_ROW]
    if held.size:
        _enter_hold(m, held, out, mu)
        capped = held[m["aim"][held]]
        if capped.size:
            _aim_choose(m, capped)
    aimed = sel[which == AIM_ROW]
    if aimed.size:  # the landing rule holds: the hold's transition, armed for the next crossing
        _enter_hold(m, aimed, out, mu)
    q = _refresh(m.take(sel), mu)
    g = _events(q, t_e, y_e)
    _aim_note(q, m, sel)
    switch = (which == CLAMP_ON) | (which == CLAMP_OFF)
    # a switch is left with g >= 0 so that the same root is not found again at the step start
    g[which[switch], cols[switch]] = np.maximum(g[which[switch], cols[switch]], 0.0)
    m["g"][:, sel] = g

    for row, rule in enumerate(LOCATED):
        k = which == row
        if rule is not HOLD and k.any():
            _apply(m, sel[k], rule.transition, t_e[k], y_e[:, k])
    rel = sel[which == RELEASE_ROW]
    if rel.size:
        idx = m["idx"][rel]
        release_state[:, idx] = m["y"][:, rel]
        release_rate[idx] = _reel_rate(q, q["t"], q["y"][2])[which == RELEASE_ROW]
        out["release_time_s"][idx] = m["t"][rel]


def _amplitudes_deg(orbits, y, mu):
    """The amplitude estimate [deg] of states y (rows theta, alpha, alpha_dot, ...) on their
    missions' orbits (rules.AMPLITUDE.rad): once per mission, so by the scalar functions (as
    MissionMachine records it)."""
    return np.array([math.degrees(AMPLITUDE.rad(alpha, rate, o.radius_m(theta), mu))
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
    configs, step_s, seen_error, believed = args
    return _run(configs, step_s, seen_error, believed)


def simulate_batch(configs: Sequence[MissionConfig] | MissionConfig,
                   columns: Mapping[str, Sequence] | None = None, *,
                   step_s: float = DEFAULT_STEP_S, workers: int | None = None,
                   seen_error=None, believed=None) -> BatchResult:
    """Run many reduced-model missions; one result entry per mission, in order.

    seen_error: (angle [rad], rate [rad/s]) arrays, one entry a mission: the errors of the
    state the landing rule's prediction sees (montecarlo's sensor_angle_error_rad,
    sensor_rate_error_rad_s); none by default. believed: the configs the landing rule predicts
    the descent with, one a mission (montecarlo: the base config's capsule and atmosphere, not
    the sample's drawn ones, which the mission cannot know); by default each mission's own.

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
        if cfg.release_rule not in ("amplitude", "landing"):
            raise ValueError(f"release_rule: mission {i} has {cfg.release_rule!r}; the batch "
                             "integrator flies the amplitude and landing rules only (use "
                             "simulate, or montecarlo --model full)")
    if not (math.isfinite(step_s) and step_s > 0.0):
        raise ValueError(f"step_s: must be finite and > 0, got {step_s}")
    seen_error = (np.zeros((2, len(configs))) if seen_error is None else
                  np.asarray(seen_error, dtype=float).reshape(2, len(configs)))
    believed = configs if believed is None else list(believed)
    if len(believed) != len(configs):
        raise ValueError(f"believed: {len(believed)} configs for {len(configs)} missions")
    if workers is None:
        workers = 2 if len(configs) >= PARALLEL_MIN_MISSIONS and (os.cpu_count() or 1) >= 2 else 1
    n = len(configs)
    workers = max(1, min(int(workers), n))
    n_parts = max(workers, -(-n // CHUNK_MISSIONS))
    if n_parts == 1:
        return _run(configs, step_s, seen_error, believed)
    # interleaved parts: a grid's slow corner is shared out instead of landing in one part
    order = np.concatenate([np.arange(n)[k::n_parts] for k in range(n_parts)])
    parts_in = [(configs[k::n_parts], step_s, seen_error[:, k::n_parts],
                 believed[k::n_parts]) for k in range(n_parts)]
    if workers == 1:
        parts = [_run_part(part) for part in parts_in]
    else:
        context = multiprocessing.get_context("fork") if os.name == "posix" else None
        with ProcessPoolExecutor(workers, mp_context=context) as pool:
            parts = list(pool.map(_run_part, parts_in))
    return BatchResult.concatenate(parts, order)
