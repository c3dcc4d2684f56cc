"""flight.batch's vectorised forms bound to the scalar code they mirror, input by input.

The rules themselves (mission.rules' conditions, mission.machine's transitions) are not copied in
flight.batch: it calls them on arrays. What is bound here is what is the batch's own: the
vectorised physics, the mission set as a machine of arrays (the rules' conditions on it are their
conditions on each mission's MissionMachine), the transitions applied by mask (the machine's
state after them is each mission's MissionMachine's), the sampled forms over a step (turning
points, arming, the release crossing).

Every test draws a few thousand seeded inputs, with the edge cases of its rule among them (exact
zeros of alpha_rate of both signs, values at the clamp limits, the amplitude at the target
exactly, x > 1, e = 0 and e > 0), and compares the vectorised form with the scalar one on each
input. Bit for bit (== on the lists, and the sign of zeros) where the two do the same
floating-point operations in the same order; within 1e-12 relative otherwise, and the test's
docstring says which operations differ. Predicates (events, turning points, arming) are compared
as booleans, exactly, except the hold, whose event is written on x = sin^2 of the amplitude.

Both sides run on the same numpy and libm: np.sin, np.cos, np.sqrt agree with math's bit for bit
here; numpy's x**3 and x**2 on arrays are not libm's pow, which Python's float ** calls, and
differ from it in the last bit for some x: hence some of the 1e-12 bindings.
"""

import math

import numpy as np
import pytest

from tether_deployer.core import averaging, models, perigee
from tether_deployer.core.config import MissionConfig
from tether_deployer.core.constants import EARTH_RADIUS_M
from tether_deployer.core.orbit import KeplerOrbit
from tether_deployer.core.reel import braking_rate_mps
from tether_deployer.flight import batch
from tether_deployer.flight.plant import HALF_PI
from tether_deployer.mission import rules
from tether_deployer.mission.librations import is_turning_point
from tether_deployer.mission.machine import MissionMachine
from tether_deployer.mission.release import is_release_crossing
from tether_deployer.mission.swing import hold_reached, swing_law_rate_mps

N = 4000
REL = 1e-12


def assert_exact(vectorised, scalar):
    """Bit for bit: equal values and equal signs of zero (and NaN where NaN)."""
    v = np.asarray(vectorised, dtype=float)
    s = np.asarray(scalar, dtype=float)
    assert v.shape == s.shape
    same = (v == s) | (np.isnan(v) & np.isnan(s))
    assert same.all(), list(zip(v[~same][:5], s[~same][:5], strict=True))
    assert (np.signbit(v) == np.signbit(s)).all()


def assert_close(vectorised, scalar, scale=None, rel=REL):
    """|v - s| <= rel * scale (default |s|)."""
    v = np.asarray(vectorised, dtype=float)
    s = np.asarray(scalar, dtype=float)
    scale = np.abs(s) if scale is None else np.asarray(scale)
    err = np.abs(v - s)
    assert (err <= rel * scale).all(), float(np.max(err / np.where(scale > 0, scale, 1e-300)))


def random_orbits(rng, n, circular_share=0.25):
    """n KeplerOrbits: a from low Earth orbit to GEO, e = 0 for a share, else up to what keeps
    the perigee above the Earth."""
    a = rng.uniform(6.7e6, 4.2e7, n)
    e = rng.uniform(0.0, 1.0, n) * (1.0 - 6.45e6 / a)
    e[rng.random(n) < circular_share] = 0.0
    return [KeplerOrbit(ai, ei) for ai, ei in zip(a, e, strict=True)]


def alpha_rates(rng, n, scale=4e-3):
    """alpha_dot [rad/s] with exact zeros of both signs, the smallest numbers and large values."""
    rate = rng.normal(0.0, scale, n)
    k = n // 10
    rate[:k] = 0.0
    rate[k:2 * k] = -0.0
    rate[2 * k:2 * k + 10] = 5e-324
    rate[2 * k + 10:2 * k + 20] = -5e-324
    rate[2 * k + 20:3 * k] *= 1e3
    rng.shuffle(rate)
    return rate


def mission_set(rng, n, orbits=None):
    """A batch mission set (flight.batch._Set) of n missions on the given orbits (default: the
    paper's circular one), its per-mission parameters drawn at random."""
    cfgs = ([MissionConfig()] * n if orbits is None else
            [MissionConfig(orbit_radius_m=o.semi_major_axis_m, eccentricity=o.eccentricity,
                           initial_length_m=min(25e3, 0.09 * o.semi_major_axis_m))
             for o in orbits])
    m, mu = batch._arrays(cfgs)
    m["lambda_m"][:] = rng.uniform(0.0, 1000.0, n)
    m["rate_limit_mps"][:] = rng.uniform(0.2, 5.0, n)
    m["dec"][:] = rng.uniform(0.01, 0.5, n)
    return m, mu, cfgs


def machines(m, cfgs):
    """Each mission's MissionMachine, its parameters and state those of the mission set m (the
    drawn lambda, rate limit and brake; pump, holding, armed, hold time and rate)."""
    out = []
    for i, c in enumerate(cfgs):
        c = c.replace(lambda_m=float(m["lambda_m"][i]),
                      reel_rate_max_mps=float(m["rate_limit_mps"][i]),
                      reel_accel_max_mps2=float(m["dec"][i]))
        machine = MissionMachine(c, release_record_of=lambda t, y: {"time_s": t})
        machine.reel_rate_of = machine.reel_rate_mps  # as simulate drives it
        for k in ("pump", "holding", "armed"):
            setattr(machine, k, bool(m[k][i]))
        machine.hold_t, machine.hold_rate = float(m["hold_t"][i]), float(m["hold_rate"][i])
        machine.hold_x = float(m["hold_x"][i])
        machine.target_amplitude_rad = float(m["target_amplitude_rad"][i])
        out.append(machine)
    return out


def column(y, i):
    """Mission i's state vector (Python floats) of the rows y."""
    return [float(v) for v in y[:, i]]


# ---------------------------------------------------------------------------------------------
# the orbit and the reduced model

def test_kepler_kinematics_is_the_orbits_own():
    """Exact for e > 0: the same operations in the same order as KeplerOrbit.kinematics, on the
    orbit's own p and h (what flight.batch._arrays takes). For e = 0 the scalar one returns its
    constants (a, 0, sqrt(mu / a^3), 0) and the vectorised form computes p / 1, h / p * 0 * sin,
    h / R^2, so theta_dot is within 1e-12 relative (R exact, the zeros zeros)."""
    rng = np.random.default_rng(1)
    orbits = random_orbits(rng, N)
    theta = rng.uniform(-20.0, 20.0, N)
    theta[:8] = [0.0, -0.0, math.pi, -math.pi, 0.5 * math.pi, -0.5 * math.pi, 2 * math.pi, 1e9]
    e, p, h = (np.array([getattr(o, k) for o in orbits]) for k in
               ("eccentricity", "semi_latus_rectum_m", "angular_momentum_m2_s"))
    vec = np.array(batch.kepler_kinematics(theta, e, p, h)).T
    scalar = np.array([o.kinematics(t) for o, t in zip(orbits, theta, strict=True)])
    ecc = e > 0.0
    assert ecc.sum() > 1000 and (~ecc).sum() > 500
    assert_exact(vec[ecc], scalar[ecc])
    r, r_dot, theta_dot, theta_ddot = vec[~ecc].T
    assert_exact(r, scalar[~ecc, 0])
    assert (r_dot == 0.0).all() and (theta_ddot == 0.0).all()
    assert_close(theta_dot, scalar[~ecc, 2])


def test_the_mission_sets_orbit_parameters_are_the_orbits_own():
    """flight.batch._arrays: p, h, the circular constants (theta_dot, n2 = mu/R^3 as
    models.libration_acceleration computes them) from the scalar objects, and the rules' time
    limit (rules.TIME_LIMIT.limit_s) and hold threshold (rules.HOLD.threshold_x, what
    MissionMachine holds), bit for bit."""
    rng = np.random.default_rng(2)
    orbits = random_orbits(rng, 300, circular_share=0.5)
    m, mu, cfgs = mission_set(rng, 300, orbits)
    assert_exact(m["p"], [o.semi_latus_rectum_m for o in orbits])
    assert_exact(m["h"], [o.angular_momentum_m2_s for o in orbits])
    assert_exact(m["tend"], [rules.TIME_LIMIT.limit_s(c) for c in cfgs])
    assert_exact(m["hold_x"], [MissionMachine(c).hold_x for c in cfgs])
    circular = m["e"] == 0.0
    assert_exact(m["td_circ"][circular], [o.kinematics(0.0)[2] for o, c in
                                          zip(orbits, circular, strict=True) if c])
    assert_exact(m["n2_circ"][circular], [o.mu_m3_s2 / o.semi_major_axis_m**3 for o, c in
                                          zip(orbits, circular, strict=True) if c])
    assert mu == orbits[0].mu_m3_s2


def _acceleration_scale(theta_ddot, alpha, rate, length, length_rate, theta_dot, n2):
    """The magnitudes of alpha_ddot's three terms, added: the scale of its rounding."""
    return (np.abs(theta_ddot) + np.abs(2.0 * length_rate / length * (rate + theta_dot))
            + np.abs(3.0 * n2 * np.sin(alpha) * np.cos(alpha)))


def libration_inputs(rng, n):
    alpha = rng.uniform(-1.6, 1.6, n)
    alpha[: n // 10] = 0.0
    alpha[n // 10: n // 10 + 4] = [0.5 * math.pi, -0.5 * math.pi, -0.0, 1e-300]
    length = rng.uniform(100.0, 60e3, n)
    length_rate = rng.uniform(-5.0, 5.0, n)
    length_rate[rng.random(n) < 0.1] = 0.0
    return alpha, alpha_rates(rng, n), length, length_rate


def test_libration_acceleration_is_the_models():
    """Within 1e-12 of the scale of its terms (|theta_ddot| + |2 l_dot/l (alpha_dot +
    theta_dot)| + |3 n2 sin cos|), not of its value: the vectorised form writes
    3 n2 sin(alpha) cos(alpha) as (3/2) n2 sin(2 alpha) (one sine a stage instead of a sine and
    a cosine) and subtracts theta_ddot last, and its n2 = mu / R**3 is numpy's power; each term
    agrees to a few ulps, but the terms may cancel. e > 0 and e = 0 (theta_ddot None: the
    circular constants of the mission set)."""
    rng = np.random.default_rng(3)
    orbits = random_orbits(rng, N, circular_share=0.0)
    theta = rng.uniform(-7.0, 7.0, N)
    alpha, rate, length, length_rate = libration_inputs(rng, N)
    e, p, h = (np.array([getattr(o, k) for o in orbits]) for k in
               ("eccentricity", "semi_latus_rectum_m", "angular_momentum_m2_s"))
    r, _r_dot, theta_dot, theta_ddot = batch.kepler_kinematics(theta, e, p, h)
    n2 = orbits[0].mu_m3_s2 / r**3
    vec = batch.libration_acceleration(alpha, rate, length, length_rate, theta_dot, theta_ddot,
                                       n2)
    scalar = [models.libration_acceleration(o, *args)[0] for o, *args in
              zip(orbits, theta, alpha, rate, length, length_rate, strict=True)]
    assert_close(vec, scalar, _acceleration_scale(theta_ddot, alpha, rate, length, length_rate,
                                                  theta_dot, n2))
    # e = 0: the mission set's constants
    circular = random_orbits(rng, N, circular_share=1.0)
    m, mu, _ = mission_set(rng, N, circular)
    batch._refresh(m, mu)
    assert m.circular
    vec = batch.libration_acceleration(alpha, rate, length, length_rate, m.td_c, None, m.n2_c)
    scalar = [models.libration_acceleration(o, 0.3, *args)[0] for o, *args in
              zip(circular, alpha, rate, length, length_rate, strict=True)]
    assert_close(vec, scalar, _acceleration_scale(0.0, alpha, rate, length, length_rate, m.td_c,
                                                  m.n2_c))
    # where only the gravity-gradient term is left (no reel, circular) the two agree to 1e-12
    # of the value itself
    quiet = (length_rate == 0.0) & (alpha != 0.0)
    assert_close(vec[quiet], np.array(scalar)[quiet])


@pytest.mark.parametrize("eccentric", [False, True])
def test_the_right_hand_side_is_the_reduced_dynamics(eccentric):
    """flight.batch._rhs of a mission set (pumping, braking and stopped missions) against
    ReducedDynamics.derivatives with each mission's MissionMachine.reel_rate_mps (the law, the
    brake, 0 at rest): theta_dot, alpha_dot and the reel rate bit for bit, alpha_ddot as in
    test_libration_acceleration_is_the_models."""
    rng = np.random.default_rng(4 + eccentric)
    n = 3000
    orbits = random_orbits(rng, n, circular_share=0.0 if eccentric else 1.0)
    m, mu, cfgs = mission_set(rng, n, orbits)
    alpha, rate, length, length_rate = libration_inputs(rng, n)
    theta = rng.uniform(-7.0, 7.0, n)
    y = np.vstack([theta, alpha, rate, length])
    t = rng.uniform(0.0, 1e5, n)
    m["pump"][:] = rng.random(n) < 0.5
    m["holding"][:] = ~m["pump"]
    m["hold_t"][:] = t - rng.uniform(0.0, 100.0, n)
    m["hold_rate"][:] = rng.uniform(-5.0, 5.0, n)
    m["t_stop"][:] = m["hold_t"] + np.abs(m["hold_rate"]) / m["dec"]
    m["t"][:] = t
    batch._refresh(m, mu)
    assert m.circular is not eccentric and m.braking.size > 200 and m.stopped.size > 200
    f = batch._rhs(m, t, y)
    rates = [machine.reel_rate_mps(float(t[i]), column(y, i))
             for i, machine in enumerate(machines(m, cfgs))]
    scalar = np.array([models.ReducedDynamics(o, c.capsule_mass_kg).derivatives(yi, u)
                       for o, c, yi, u in zip(orbits, cfgs, y.T.tolist(), rates, strict=True)]).T
    assert_exact(f[0], scalar[0])
    assert_exact(f[1], scalar[1])
    assert_exact(f[3], scalar[3])
    kin = np.array([o.kinematics(th) for o, th in zip(orbits, theta, strict=True)]).T
    n2 = mu / kin[0] ** 3
    assert_close(f[2], scalar[2], _acceleration_scale(kin[3], alpha, rate, length, f[3],
                                                      kin[2], n2))


# ---------------------------------------------------------------------------------------------
# the reel: swing law, clamp, brake

def clamp_inputs(rng, n):
    """alpha_dot, lambda, rate limit with -lambda alpha_dot exactly at +-limit and one ulp on
    either side of it for a tenth of them."""
    lam = rng.uniform(0.0, 1000.0, n)
    lam[:10] = 0.0
    limit = rng.uniform(0.2, 5.0, n)
    rate = alpha_rates(rng, n)
    k = n // 10
    for i in range(3 * k, 4 * k):
        a = -math.copysign(limit[i], rng.uniform(-1, 1)) / lam[i]
        for _ in range(4):  # nudge a until -lam a is exactly the limit (or give up)
            if abs(-lam[i] * a) == limit[i]:
                break
            a = np.nextafter(a, 0.0 if abs(-lam[i] * a) > limit[i] else math.copysign(1.0, a))
        rate[i] = np.nextafter(a, rng.choice([-np.inf, np.inf])) if i % 3 == 0 else a
    return rate, lam, limit


def test_the_reel_rate_of_pumping_missions_is_the_laws_on_each_mission():
    """Exact: the law's kernel on arrays (rules.SwingLaw.rate_mps: -lambda alpha_dot clamped by
    maximum and minimum) and on each float (by comparisons) give the same result for every
    float (the clamp's value at the limit, -0.0 at lambda = 0 or alpha_dot = 0); _reel_rate of
    pumping missions is it, with or without an output array; swing_law_rate_mps is it too."""
    rng = np.random.default_rng(6)
    rate, lam, limit = clamp_inputs(rng, N)
    law = rules.control_law("swing")
    scalar = [law.rate_mps(float(a), float(lm), float(rl))
              for a, lm, rl in zip(rate, lam, limit, strict=True)]
    assert scalar == [swing_law_rate_mps(a, lm, rl) for a, lm, rl in
                      zip(rate.tolist(), lam.tolist(), limit.tolist(), strict=True)]
    at_limit = np.abs(-lam * rate) == limit
    assert at_limit.sum() > 100
    m, mu, _ = mission_set(rng, N)
    m["lambda_m"][:], m["rate_limit_mps"][:] = lam, limit
    batch._refresh(m, mu)
    assert m.law is law
    assert_exact(batch._reel_rate(m, None, rate, np.empty(N)), scalar)
    assert_exact(batch._reel_rate(m, None, rate), scalar)


def test_clamp_switches_are_where_the_law_clamps():
    """The clamp's rows (_events and _G: CLAMP_ON, CLAMP_OFF) are the law's clamp_margin on each
    float, exactly, and its negative, while pumping (-1 off the pump); > 0 exactly where the law
    clamps (its rate is not -lambda alpha_dot)."""
    rng = np.random.default_rng(7)
    rate, lam, limit = clamp_inputs(rng, N)
    m, mu, _ = mission_set(rng, N)
    m["lambda_m"][:], m["rate_limit_mps"][:] = lam, limit
    m["pump"][:] = rng.random(N) < 0.8
    batch._refresh(m, mu)
    y = np.vstack([np.zeros(N), np.zeros(N), rate, np.full(N, 2e4)])
    t = np.zeros(N)
    g = batch._events(m, t, y)
    on, off = g[batch.CLAMP_ON], g[batch.CLAMP_OFF]
    assert_exact(batch._G[batch.CLAMP_ON](m, t, y), on)
    assert_exact(batch._G[batch.CLAMP_OFF](m, t, y), off)
    law = m.law
    margin = [law.clamp_margin(float(a), float(lm), float(rl))
              for a, lm, rl in zip(rate, lam, limit, strict=True)]
    clamps = [law.rate_mps(float(a), float(lm), float(rl)) != -lm * a
              for a, lm, rl in zip(rate, lam, limit, strict=True)]
    pump = m["pump"]
    assert_exact(on[pump], np.array(margin)[pump])
    assert (on[pump] > 0.0).tolist() == np.array(clamps)[pump].tolist()
    assert (off[pump] == -on[pump]).all()
    assert (on[~pump] == -1.0).all() and (off[~pump] == -1.0).all()


def test_braking_rate_is_the_reels():
    """Exact, the sign of zero included: |u| - a max(0, t), then copysign where > 0, else +0.0
    (flight.batch used to give -0.0 at rest from a negative rate; now the scalar's +0.0). Edge
    cases: elapsed < 0, 0, exactly the stop time |u| / a and beyond, u = +-0.0."""
    rng = np.random.default_rng(8)
    u = rng.uniform(-5.0, 5.0, N)
    u[:20] = 0.0
    u[20:40] = -0.0
    decel = rng.uniform(0.01, 0.5, N)
    elapsed = np.abs(u) / decel * rng.uniform(-0.1, 2.0, N)
    k = N // 5
    elapsed[:k] = np.abs(u[:k]) / decel[:k]  # the stop time
    elapsed[k:k + 20] = 0.0
    elapsed[k + 20:k + 40] = -0.0
    vec = batch.braking_rate(u, decel, elapsed)
    assert (vec == 0.0).sum() > k and (vec != 0.0).sum() > N // 3
    assert_exact(vec, [braking_rate_mps(*args) for args in zip(u, decel, elapsed, strict=True)])


# ---------------------------------------------------------------------------------------------
# the amplitude estimate and the hold

def amplitude_inputs(rng, orbits, n):
    alpha = rng.uniform(-1.6, 1.6, n)
    alpha[:4] = [0.0, -0.0, 0.5 * math.pi, -0.5 * math.pi]
    rate = alpha_rates(rng, n, scale=2e-3)  # x > 1 for many of the large ones
    theta = rng.uniform(-7.0, 7.0, n)
    r = np.array([o.radius_m(t) for o, t in zip(orbits, theta, strict=True)])
    return theta, alpha, rate, r


def test_the_amplitude_estimate_on_arrays_is_the_estimate_on_floats():
    """The rules' estimate (rules.AMPLITUDE.x, core.averaging.amplitude_x) on arrays, as the
    batch calls it, on the mission set's radius (radius_of: exact, the orbit's radius_m), within
    1e-12 relative of it on floats: sin^2 alpha + alpha_dot^2 R^3 / (3 mu), the same operations
    in the same order except R**3, numpy's power on arrays and libm's pow on floats, which
    differ in the last bit for some R; x is a sum of non-negative terms, so that is its
    relative error. Exact where alpha_dot = 0."""
    rng = np.random.default_rng(9)
    orbits = random_orbits(rng, N)
    theta, alpha, rate, r = amplitude_inputs(rng, orbits, N)
    m, mu, _ = mission_set(rng, N, orbits)
    batch._refresh(m, mu)
    y = np.vstack([theta, alpha, rate, np.full(N, 2e4)])
    assert_exact(m.radius_of(y), r)
    vec = rules.AMPLITUDE.x(alpha, rate, m.radius_of(y), mu)
    scalar = np.array([rules.AMPLITUDE.x(a, ad, rr, mu) for a, ad, rr in
                       zip(alpha.tolist(), rate.tolist(), r.tolist(), strict=True)])
    assert (vec > 1.0).sum() > 200
    assert_close(vec, scalar)
    still = rate == 0.0
    assert still.sum() > 2 * N // 10 - 10
    assert_exact(vec[still], scalar[still])


def hold_inputs(rng, n):
    """(states, targets): a fifth of them at the target exactly (alpha = +-target, at rest),
    some within 1e-9 and 1e-13 of it, x > 1 for some, the rest anywhere."""
    target = rng.uniform(0.05, 1.55, n)
    theta, alpha, rate = rng.uniform(-7.0, 7.0, n), rng.uniform(-1.6, 1.6, n), alpha_rates(
        rng, n, scale=2e-3)
    k = n // 5
    alpha[:k] = target[:k] * rng.choice([-1.0, 1.0], k)
    rate[:k] = 0.0
    alpha[k:2 * k] = target[k:2 * k] * (1.0 + rng.choice([-1e-9, 1e-9, -1e-13, 1e-13], k))
    rate[k:2 * k] = 0.0
    return theta, alpha, rate, target


def test_the_hold_event_is_the_hold_latch():
    """The hold's row (_events, HOLD_ROW) on the mission set is rules.HOLD.condition on each
    mission's MissionMachine (on floats): the same -1 off the pump, within 1e-12 of max(x,
    hold_x) elsewhere (amplitude_x's R**3). Its sign is the latch's sampled form
    (hold_reached: the amplitude estimate >= target) except where the estimate is within 1e-12
    relative of the target: the event is written on x = sin^2 of the amplitude, smooth up to
    the separatrix (the capped angle is not), and asin(sqrt(x)) >= target and x >=
    sin^2(target) are the same condition in exact arithmetic only."""
    rng = np.random.default_rng(10)
    orbits = random_orbits(rng, N)
    theta, alpha, rate, target = hold_inputs(rng, N)
    m, mu, cfgs = mission_set(rng, N, orbits)
    m["target_amplitude_rad"][:] = target
    m["hold_x"][:] = [rules.HOLD.threshold_x(t) for t in target.tolist()]
    m["pump"][:] = rng.random(N) < 0.9
    batch._refresh(m, mu)
    y = np.vstack([theta, alpha, rate, np.full(N, 2e4)])
    g = batch._events(m, np.zeros(N), y)[batch.HOLD_ROW]
    assert_exact(batch._G[batch.HOLD_ROW](m, np.zeros(N), y), g)
    pump = m["pump"]
    scalar = np.array([rules.HOLD.condition(0.0, column(y, i), machine)
                       for i, machine in enumerate(machines(m, cfgs))])
    assert (g[~pump] == -1.0).all() and (scalar[~pump] == -1.0).all()
    r = [o.radius_m(t) for o, t in zip(orbits, theta, strict=True)]
    x = np.array([averaging.amplitude_x(a, ad, rr, mu) for a, ad, rr in
                  zip(alpha, rate, r, strict=True)])
    assert_close(g[pump], scalar[pump], np.maximum(x, m["hold_x"])[pump])
    amplitude = np.array([averaging.amplitude_estimate_rad(a, ad, rr, mu) for a, ad, rr in
                          zip(alpha, rate, r, strict=True)])
    reached = np.array([hold_reached(a, t) for a, t in zip(amplitude, target, strict=True)])
    differ = pump & ((g >= 0.0) != reached)
    assert (np.abs(amplitude - target)[differ] <= REL * target[differ]).all()
    at_target = pump & (g == 0.0)
    assert at_target.sum() > N // 10  # x = sin^2(target) exactly
    assert (reached & pump).sum() > N // 4 and (~reached & pump).sum() > N // 8


def test_the_start_of_mission_hold_is_the_machines_start():
    """Missions at their target from the start are held (and armed) at t = 0 exactly where
    MissionMachine.start holds them (rules.HOLD.reached_at_start of the estimate: its 1e-9 rad
    margin; the old literal below), by the scalar functions themselves; their recorded
    amplitude is the machine's record's, bit for bit."""
    base = MissionConfig(lambda_m=0.0, time_limit_orbits=0.05)
    steps = [-1e-6, -6.1e-8, -5.6e-8, -1e-12, 0.0, 1e-12, 1e-7]  # deg; 1e-9 rad = 5.73e-8 deg
    cfgs = [base.replace(target_amplitude_deg=40.0, initial_amplitude_deg=40.0 + d,
                         eccentricity=ecc, orbit_radius_m=7000e3, initial_true_anomaly_deg=70.0)
            for d in steps for ecc in (0.0, 0.03)]
    result = batch.simulate_batch(cfgs, workers=1)
    expected = []
    for c in cfgs:
        o = c.orbit
        amplitude = averaging.amplitude_estimate_rad(c.initial_amplitude_rad, 0.0,
                                                     o.radius_m(c.initial_true_anomaly_rad),
                                                     o.mu_m3_s2)
        expected.append((hold_reached(amplitude, c.target_amplitude_rad - 1e-9),
                         math.degrees(amplitude)))
        machine = MissionMachine(c)
        machine.start(0.0, [c.initial_true_anomaly_rad, c.initial_amplitude_rad, 0.0,
                            c.initial_length_m])
        assert machine.holding is expected[-1][0] and machine.armed is expected[-1][0]
        if machine.holding:
            assert machine.hold["amplitude_deg"] == expected[-1][1]
    assert (result.hold_time_s == 0.0).tolist() == [held for held, _ in expected]
    assert [held for held, _ in expected].count(True) == 10
    held = result.hold_time_s == 0.0
    assert_exact(result.hold_amplitude_deg[held], [a for h, a in expected if h])


# ---------------------------------------------------------------------------------------------
# the release, the end events

def test_the_release_is_the_mission_release_crossing():
    """The release over a step (flight.batch._hits, row RELEASE) is exactly armed and the rule's
    sampled form on the step's states (rules.RELEASE.crossed on arrays: is_release_crossing of
    alpha before, alpha after, alpha_dot after, on each float), not a sign change of the row:
    above the vertical a mission armed inside a step jumps from -1 to alpha > 0. The row is
    rules.RELEASE.condition on each mission's MissionMachine, exactly (alpha once armed)."""
    rng = np.random.default_rng(11)
    n = N
    alpha0, alpha1 = rng.normal(0.0, 0.3, n), rng.normal(0.0, 0.3, n)
    for a in (alpha0, alpha1):
        idx = rng.choice(n, n // 4, replace=False)
        a[idx] = rng.choice([0.0, -0.0, 5e-324, -5e-324, 1e-300], idx.size)
    rate0, rate1 = alpha_rates(rng, n), alpha_rates(rng, n)
    # turning points above the vertical: alpha > 0 on both sides, alpha_dot from <= 0 to > 0
    k = n // 10
    alpha0[:k], alpha1[:k] = np.abs(alpha0[:k]) + 1e-3, np.abs(alpha1[:k]) + 1e-3
    rate0[:k], rate1[:k] = -np.abs(rate0[:k]), np.abs(rate1[:k]) + 1e-6
    m, mu, cfgs = mission_set(rng, n)
    m["armed"][:] = rng.random(n) < 0.7
    batch._refresh(m, mu)
    y0 = np.vstack([np.zeros(n), alpha0, rate0, np.full(n, 2e4)])
    y1 = np.vstack([np.zeros(n), alpha1, rate1, np.full(n, 2e4)])
    t = np.zeros(n)
    g0, g1 = batch._events(m, t, y0), batch._events(m, t, y1)
    armed = m["armed"].tolist()
    assert_exact(g1[batch.RELEASE_ROW], [rules.RELEASE.condition(0.0, column(y1, i), machine)
                                         for i, machine in enumerate(machines(m, cfgs))])
    expected = [arm and is_release_crossing(a0, a1, ad1) for arm, a0, a1, ad1 in
                zip(armed, alpha0.tolist(), alpha1.tolist(), rate1.tolist(), strict=True)]
    hits = batch._hits(m, y0, g0, y1, g1)
    assert hits[batch.RELEASE_ROW].tolist() == expected
    assert sum(expected) > n // 20
    assert not hits[batch.RELEASE_ROW, :k].any()


def test_over_the_top_and_the_reel_limits_are_the_scalar_tests():
    """The rows OVER_ROW and REEL_ROW on the mission set (reel limits drawn at random) are
    rules.OVER.condition (|alpha| - pi/2) and rules.REEL.condition (max(lmin - l, l - lmax)) on
    each float, exactly; their signs are the rules' sampled forms (OVER.reached: |alpha| >=
    pi/2, REEL.reached: not lmin < l < lmax), exactly (x - y >= 0 iff x >= y in IEEE
    arithmetic)."""
    rng = np.random.default_rng(12)
    alpha = rng.uniform(-1.7, 1.7, N)
    k = N // 10
    alpha[:k] = rng.choice([HALF_PI, -HALF_PI, np.nextafter(HALF_PI, 0.0),
                            np.nextafter(HALF_PI, 4.0), -np.nextafter(HALF_PI, 0.0)], k)
    m, mu, _ = mission_set(rng, N)
    m["reel_length_min_m"][:] = rng.uniform(10.0, 1000.0, N)
    m["reel_length_max_m"][:] = rng.uniform(2e4, 6e4, N)
    batch._refresh(m, mu)
    lmin, lmax = m["reel_length_min_m"], m["reel_length_max_m"]
    length = rng.uniform(0.0, 7e4, N)
    length[:k] = lmin[:k]
    length[k:2 * k] = lmax[k:2 * k]
    length[2 * k:3 * k] = np.nextafter(lmax[2 * k:3 * k], 0.0)
    length[3 * k:4 * k] = np.nextafter(lmin[3 * k:4 * k], 1e9)
    y = np.vstack([np.zeros(N), alpha, np.zeros(N), length])
    g = batch._events(m, np.zeros(N), y)
    over, reel = g[batch.OVER_ROW], g[batch.REEL_ROW]
    probe = MissionMachine(MissionConfig())
    assert_exact(over, [rules.OVER.condition(0.0, [0.0, a, 0.0, 2e4], probe)
                        for a in alpha.tolist()])
    assert (over >= 0.0).tolist() == [rules.OVER.reached(a) for a in alpha.tolist()]
    assert (over >= 0.0).tolist() == [abs(a) >= HALF_PI for a in alpha]

    def reel_condition(lo, v, hi):
        probe.reel_length_min_m, probe.reel_length_max_m = lo, hi
        return rules.REEL.condition(0.0, [0.0, 0.0, 0.0, v], probe)

    args = list(zip(lmin.tolist(), length.tolist(), lmax.tolist(), strict=True))
    assert_exact(reel, [reel_condition(*a) for a in args])
    assert (reel >= 0.0).tolist() == [rules.REEL.reached(v, lo, hi) for lo, v, hi in args]
    assert (reel >= 0.0).tolist() == [not (lo < v < hi) for lo, v, hi in args]


def release_states(rng, n):
    """Release-like states (alpha near 0, alpha_dot > 0) and any states, on any orbit."""
    orbits = random_orbits(rng, n)
    theta = rng.uniform(-7.0, 7.0, n)
    kin = np.array([o.kinematics(t) for o, t in zip(orbits, theta, strict=True)]).T
    alpha = np.where(rng.random(n) < 0.5, rng.normal(0.0, 1e-3, n), rng.uniform(-1.5, 1.5, n))
    alpha[: n // 10] = 0.0
    rate = np.abs(alpha_rates(rng, n, scale=1.5e-3))
    rate[rng.random(n) < 0.2] *= -1.0
    length = rng.uniform(1e3, 6e4, n)
    length_rate = rng.uniform(-5.0, 5.0, n)
    length_rate[rng.random(n) < 0.3] = 0.0
    return orbits, kin, alpha, rate, length, length_rate


def test_release_outcome_is_the_perigees():
    """delta_h (the paper's formula): within 1e-12 of R, the scalar functions' own code on
    arrays, where (.)**2 is numpy's square and on floats libm's pow (they differ in the last bit
    for some inputs); delta_h is a difference of two radii ~R, so R sets its rounding.

    Perigee radius (two-body): within 1e-12 relative where the capsule's orbit has e >= 1e-3
    (a released capsule's has ~0.01 to 0.05), within 1e-7 relative everywhere: the same
    capsule state and formulas, but |r| by hypot (the scalar: numpy.linalg.norm) and v^2
    summed by numpy (the scalar: a BLAS dot); e = sqrt(1 + 2 E h^2 / mu^2) loses digits as
    e -> 0 (an error d in the argument is d / (2 e) in e)."""
    rng = np.random.default_rng(13)
    orbits, kin, alpha, rate, length, length_rate = release_states(rng, N)
    mu = orbits[0].mu_m3_s2
    r, r_dot, theta_dot, _ = kin
    dh, perigee_r = batch.release_outcome(r, r_dot, theta_dot, alpha, rate, length, length_rate,
                                          mu)
    scalar = [perigee.release_outcome(*args, mu) for args in
              zip(r, r_dot, theta_dot, alpha, rate, length, length_rate, strict=True)]
    finite = np.isfinite([o.delta_h_m for o in scalar])
    assert finite.all()
    assert_close(dh, [o.delta_h_m for o in scalar], r)
    pr = np.array([o.perigee_radius_m for o in scalar])
    ecc = np.array([perigee.two_body_orbit(np.array(o.position_m), np.array(o.velocity_mps),
                                           mu).eccentricity for o in scalar])
    well = ecc >= 1e-3
    assert well.mean() > 0.9
    assert_close(perigee_r[well], pr[well])
    assert_close(perigee_r, pr, rel=1e-7)


def test_the_recorded_amplitudes_and_release_are_the_scalar_ones():
    """What flight.batch records once per mission comes from the scalar functions: the release
    amplitude is amplitude_estimate_rad of the release state on the mission's orbit (bit for
    bit), the orbit kinematics of perigee and delta_h are KeplerOrbit.kinematics'
    (delta_h_two_body + R = perigee radius, perigee altitude above EARTH_RADIUS_M)."""
    cfgs = batch.missions(MissionConfig(), {
        "lambda_m": [400.0, 600.0, 500.0, 700.0], "eccentricity": [0.0, 0.0, 0.02, 0.01],
        "orbit_radius_m": [6645e3, 6645e3, 7000e3, 7100e3],
        "initial_true_anomaly_deg": [0.0, 0.0, 30.0, 200.0]})
    result = batch.simulate_batch(cfgs, workers=1)
    assert (result.status == "released").all()
    for i, c in enumerate(cfgs):
        o = c.orbit
        rec = result.record(i)
        r, r_dot, theta_dot, _ = o.kinematics(rec["release_theta_rad"])
        amplitude = averaging.amplitude_estimate_rad(rec["release_alpha_rad"],
                                                     rec["release_alpha_rate_rad_s"], r,
                                                     o.mu_m3_s2)
        assert rec["release_amplitude_deg"] == math.degrees(amplitude)
        out = perigee.release_outcome(r, r_dot, theta_dot, rec["release_alpha_rad"],
                                      rec["release_alpha_rate_rad_s"], rec["release_length_m"],
                                      rec["release_length_rate_mps"], o.mu_m3_s2)
        assert rec["delta_h_m"] == pytest.approx(out.delta_h_m, abs=REL * r)
        assert rec["delta_h_two_body_m"] + r == pytest.approx(out.perigee_radius_m, rel=REL)
        assert rec["perigee_altitude_m"] + EARTH_RADIUS_M == pytest.approx(
            out.perigee_radius_m, rel=REL)


# ---------------------------------------------------------------------------------------------
# turning points and arming

def test_turning_points_are_the_rules_sign_changes():
    """A turning point over a step (_fires(rules.TURN, ...): its condition alpha_dot through zero
    both ways, direction 0) is TURN.between (is_turning_point) on each pair of floats, exactly:
    zeros of both signs, the smallest numbers, infinities and NaN included."""
    rng = np.random.default_rng(14)
    special = [0.0, -0.0, 5e-324, -5e-324, 1e-3, -1e-3, np.inf, -np.inf, np.nan]
    grid = np.array([(a, b) for a in special for b in special]).T
    rate0 = np.concatenate([grid[0], alpha_rates(rng, N)])
    rate1 = np.concatenate([grid[1], alpha_rates(rng, N)])
    n = rate0.size
    m, mu, _ = mission_set(rng, n)
    batch._refresh(m, mu)
    y0 = np.vstack([np.zeros(n), np.zeros(n), rate0, np.full(n, 2e4)])
    y1 = np.vstack([np.zeros(n), np.zeros(n), rate1, np.full(n, 2e4)])
    vec = batch._fires(rules.TURN, m, np.zeros(n), y0, np.ones(n), y1)
    pairs = list(zip(rate0.tolist(), rate1.tolist(), strict=True))
    assert vec.tolist() == [rules.TURN.between(a, b) for a, b in pairs]
    assert vec.tolist() == [is_turning_point(a, b) for a, b in pairs]
    assert vec.sum() > 100 and (~vec).sum() > 100


def test_arming_after_librations_is_the_machines():
    """_count_turns over a step with a turning point arms exactly the missions whose
    MissionMachine is armed after as many turning points (MissionMachine.turning_point:
    rules.ARM_LIBRATIONS.reached), for every release_after_librations in one set (0: never)."""
    cfgs = [MissionConfig(release_after_librations=k) for k in range(5) for _ in range(14)]
    before = np.array([t for _k in range(5) for t in range(14)], dtype=np.int64)
    m, mu = batch._arrays(cfgs)
    batch._refresh(m, mu)
    assert m["nlib"].tolist()[::14] == [0.0, 1.0, 2.0, 3.0, 4.0]
    n = len(cfgs)
    y0 = np.vstack([np.zeros(n), np.zeros(n), np.full(n, -1e-3), np.full(n, 2e4)])
    y1 = np.vstack([np.zeros(n), np.zeros(n), np.full(n, 1e-3), np.full(n, 2e4)])
    turns, armed = before.copy(), np.zeros(n, bool)
    batch._count_turns(m, np.zeros(n), y0, np.ones(n), y1, turns, armed)
    assert (turns == before + 1).all()
    expected = []
    for c, k in zip(cfgs, turns.tolist(), strict=True):
        machine = MissionMachine(c, length_of=lambda y: y[3])
        for _ in range(k):
            machine.turning_point(0.0, [0.0, 0.0, 0.0, 2e4])
        expected.append(machine.armed)
    assert armed.tolist() == expected
    assert 0 < sum(expected) < n


# ---------------------------------------------------------------------------------------------
# the machine's transitions by mask

def state_of(m, i):
    return {k: m[k][i].item() for k in ("pump", "holding", "armed", "released", "hold_t",
                                        "hold_rate")} | {"status": m["status"][i]}


def machine_state(machine):
    return {k: getattr(machine, k) for k in ("pump", "holding", "armed", "released", "hold_t",
                                             "hold_rate", "status")}


def test_the_transitions_by_mask_are_the_machines_on_each_mission():
    """_apply(rule.transition) on chosen missions of a set (flags mixed: pumping or not, armed
    or not) leaves every mission in the state its own MissionMachine is in after the same
    transition at the same time and state (the others untouched): the hold (the law's rate at
    the hold, bit for bit), the release, over the top, the reel limit, the time limit."""
    rng = np.random.default_rng(15)
    n = 600
    orbits = random_orbits(rng, n)
    m, mu, cfgs = mission_set(rng, n, orbits)
    m["pump"][:] = rng.random(n) < 0.8
    m["holding"][:] = ~m["pump"]
    m["armed"][:] = rng.random(n) < 0.4
    m["hold_t"][~m["pump"]] = rng.uniform(0.0, 100.0, (~m["pump"]).sum())
    batch._refresh(m, mu)
    mach = machines(m, cfgs)
    t = rng.uniform(0.0, 1e4, n)
    y = np.vstack([rng.uniform(-7, 7, n), rng.uniform(-1, 1, n), alpha_rates(rng, n),
                   np.full(n, 2e4)])
    acts = [rules.HOLD.transition, rules.RELEASE.transition, rules.OVER.transition,
            rules.REEL.transition, batch._end_at_time_limit, None]
    which = rng.integers(0, len(acts), n)
    which[~m["pump"] & (which == 0)] = 5  # the hold fires while pumping only
    for k, act in enumerate(acts):
        if act is None:
            continue
        sel = np.flatnonzero(which == k)
        assert sel.size > 20
        batch._apply(m, sel, act, t[sel], y[:, sel])
        for i in sel.tolist():
            act(mach[i], float(t[i]), column(y, i))
    for i in range(n):
        assert state_of(m, i) == machine_state(mach[i]), (i, which[i])
    statuses = {s: (m["status"] == s).sum() for s in set(m["status"].tolist())}
    assert set(statuses) == {rules.STATUS_RUNNING, rules.STATUS_RELEASED,
                             rules.STATUS_OVER_THE_TOP, rules.STATUS_REEL_LIMIT,
                             rules.STATUS_TIME_LIMIT}
    held = which == 0
    assert (~m["pump"][held]).all() and (m["hold_t"][held] == t[held]).all()
    assert (m["hold_rate"][held] != 0.0).sum() > 10


def test_a_transition_that_changes_what_the_batch_does_not_carry_is_refused(monkeypatch):
    """A transition of the machine that changes state the batch has no array for (here a
    made-up counter) raises instead of being dropped: the batch would fly a different mission."""
    original = MissionMachine.enter_hold

    def enter_hold(self, t, y, record=None):
        original(self, t, y, record)
        self.holds = 1

    monkeypatch.setattr(MissionMachine, "enter_hold", enter_hold)
    with pytest.raises(RuntimeError, match="holds"):
        batch.simulate_batch([MissionConfig(target_amplitude_deg=45.0, time_limit_orbits=2.0)],
                             workers=1)


def test_the_located_rules_are_the_machines_events():
    """The batch locates the machine's events (MissionMachine.events, in its order: the order
    ties are taken in) but the turning points, which it counts over each step, and the
    deployment's stages, which it does not fly."""
    events = MissionMachine(MissionConfig(model="reduced")).events()
    assert list(batch.LOCATED) == [r for r in events
                                   if r is not rules.TURN and r is not rules.DEPLOYED]
    assert batch.EVENT_NAMES[:len(batch.LOCATED)] == tuple(r.name for r in batch.LOCATED)
