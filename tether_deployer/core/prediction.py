"""What a release at the next vertical crossing would give, predicted from a state.

From (theta, alpha, alpha_dot, l) the libration is propagated with the reel held (l_dot = 0) on
the mother's Keplerian orbit (core.models.libration_acceleration: the eccentric orbit's forcing
-theta_ddot included), RK4 in steps of STEP_S, to the first crossing of the local vertical with
alpha_dot > 0 (mission.release.is_release_crossing), located on the cubic Hermite interpolant of
the step. The capsule's two-body orbit from there (core.perigee.release_outcome) is the
prediction. On a circular orbit with the reel held the energy integral gives the crossing's rate
in closed form (alpha_dot^2 = 3 n^2 sin^2 alpha_m): test_prediction checks the two agree.

elastic = (Tether, capsule mass [kg]): the libration of the tether being flown by the full model
(core.models.elastic_libration_acceleration: the stretch on its slow manifold), the length given
then the unstretched one (the reel's, l0); None: the rigid tether of that length.
"""

from __future__ import annotations

import math

import numpy as np

from .models import elastic_libration_acceleration, libration_acceleration
from .orbit import KeplerOrbit
from .perigee import ReleaseOutcome, release_outcome
from .rk4 import rk4_step, rk4_step_floats

STEP_S = 20.0  # against a libration of ~3,000 s: RK4's error ~ (omega h)^5 ~ 1e-7 per step


def _acceleration(orbit, theta, alpha, alpha_rate, length, length_rate, elastic):
    """alpha_ddot and theta_dot: the rigid tether's, or the elastic one's (length: l0)."""
    if elastic is None:
        return libration_acceleration(orbit, theta, alpha, alpha_rate, length, length_rate)[:2]
    return elastic_libration_acceleration(orbit, elastic[0], elastic[1], theta, alpha,
                                          alpha_rate, length, length_rate)[:2]


def _f(orbit: KeplerOrbit, y: tuple[float, float, float], length: float, elastic=None):
    acc, theta_dot = _acceleration(orbit, y[0], y[1], y[2], length, 0.0, elastic)
    return theta_dot, y[2], acc


def _rk4(orbit, y, length, h, elastic=None):
    """One RK4 step (core.rk4) and the slope at its start (the Hermite interpolant's)."""
    k1 = _f(orbit, y, length, elastic)
    return tuple(rk4_step_floats(lambda s: _f(orbit, s, length, elastic), y, h, k1=k1)), k1


BRAKE_STEP_S = 2.0  # the braking reel's steps (its rate changes over tens of seconds)


def braked(orbit: KeplerOrbit, theta: float, alpha: float, alpha_rate: float, length: float,
           reel_rate_mps: float, accel_mps2: float, elastic=None):
    """The libration while a reel at reel_rate_mps brakes to rest at accel_mps2 (RK4, the
    length and its rate in closed form): (time to rest [s], (theta, alpha, alpha_dot) there,
    the length at rest, whether the libration crossed the vertical rising meanwhile: a release
    crossing before the reel is at rest)."""
    t_stop = abs(reel_rate_mps) / accel_mps2
    crossed = False
    decel = math.copysign(accel_mps2, reel_rate_mps)

    def f(z):  # z: (t, theta, alpha, alpha_dot), the time a state (the length moves with it)
        t = z[0]
        lt = length + reel_rate_mps * t - 0.5 * decel * t * t
        acc, theta_dot = _acceleration(orbit, z[1], z[2], z[3], lt, reel_rate_mps - decel * t,
                                       elastic)
        return 1.0, theta_dot, z[3], acc

    z = [0.0, theta, alpha, alpha_rate]
    while z[0] < t_stop - 1e-9:
        h = min(BRAKE_STEP_S, t_stop - z[0])
        z1 = rk4_step_floats(f, z, h)
        z1[0] = z[0] + h  # the time exactly (h/6 * 6 need not be h)
        crossed = crossed or (z[2] < 0.0 <= z1[2] and z1[3] > 0.0)
        z = z1
    y = tuple(z[1:])
    return (t_stop, y, length + reel_rate_mps * t_stop - 0.5 * decel * t_stop * t_stop,
            crossed)


def crossings_ahead(orbit: KeplerOrbit, theta: float, alpha: float, alpha_rate: float,
                    length: float, horizon_s: float, count: int | None = None,
                    brake: tuple[float, float] | None = None, elastic=None
                    ) -> list[tuple[float, float, float]]:
    """Every release crossing within horizon_s (at most count): (time from now [s], theta,
    alpha_dot) each, the reel held; the list ends early over the top. brake: (reel rate [m/s],
    deceleration [m/s^2]) of a reel that brakes to rest first (braked; a crossing within the
    braking is not looked for: it lasts about a minute); the libration after it is the rest
    length's (mission.outcome.rest_length_m). elastic: see the module docstring."""
    out: list[tuple[float, float, float]] = []
    y = (theta, alpha, alpha_rate)
    t = 0.0
    if brake is not None and brake[0] != 0.0:
        t, y, length, _crossed = braked(orbit, theta, alpha, alpha_rate, length, brake[0],
                                        brake[1], elastic)
    while t < horizon_s and (count is None or len(out) < count):
        y1, f0 = _rk4(orbit, y, length, STEP_S, elastic)
        if abs(y1[1]) >= 0.5 * math.pi:
            return out
        if y[1] < 0.0 <= y1[1] and y1[2] > 0.0:
            f1 = _f(orbit, y1, length, elastic)
            s = y[1] / (y[1] - y1[1])  # linear guess, then Newton on the Hermite cubic
            for _ in range(4):
                h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
                h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
                a = h00 * y[1] + h10 * STEP_S * f0[1] + h01 * y1[1] + h11 * STEP_S * f1[1]
                da = ((6 * s * s - 6 * s) * (y[1] - y1[1])
                      + (3 * s * s - 4 * s + 1) * STEP_S * f0[1]
                      + (3 * s * s - 2 * s) * STEP_S * f1[1])
                s = min(1.0, max(0.0, s - a / da)) if da != 0.0 else s
            rate = y[2] + s * (y1[2] - y[2]) + 0.5 * s * (s - 1.0) * STEP_S * (f1[2] - f0[2])
            if t + s * STEP_S < horizon_s:
                out.append((t + s * STEP_S, y[0] + s * (y1[0] - y[0]), rate))
        y = y1
        t += STEP_S
    return out


def next_crossing(orbit: KeplerOrbit, theta: float, alpha: float, alpha_rate: float,
                  length: float, horizon_s: float) -> tuple[float, float, float] | None:
    """(time from now [s], theta, alpha_dot) at the next release crossing, None within the
    horizon (or over the top)."""
    got = crossings_ahead(orbit, theta, alpha, alpha_rate, length, horizon_s, 1)
    return got[0] if got else None


def release_at_crossing(orbit: KeplerOrbit, crossing, length: float) -> ReleaseOutcome:
    """The two-body release outcome at a crossing of crossings_ahead (reel held)."""
    _dt, theta_c, rate = crossing
    r, r_dot, theta_dot, _ = orbit.kinematics(theta_c)
    return release_outcome(r, r_dot, theta_dot, 0.0, rate, length, 0.0, orbit.mu_m3_s2)


def predicted_release(orbit: KeplerOrbit, theta: float, alpha: float, alpha_rate: float,
                      length: float, horizon_s: float | None = None) -> ReleaseOutcome | None:
    """The release outcome at the next vertical crossing with the reel held, or None.
    horizon_s: how far to look (default one orbit: a libration is about 0.6 of one)."""
    horizon = orbit.period_s if horizon_s is None else horizon_s
    crossing = next_crossing(orbit, theta, alpha, alpha_rate, length, horizon)
    if crossing is None:
        return None
    return release_at_crossing(orbit, crossing, length)


def crossings_batch(e, p, h, mu, theta, alpha, alpha_rate, length, reel_rate, decel,
                    horizon_s, count: int = 1):
    """crossings_ahead for many states at once (numpy arrays, one entry per state; orbit
    columns e, p [m], h [m^2/s] as KeplerOrbit's, mu scalar): the same steps (the reel braking
    from reel_rate at decel to rest in BRAKE_STEP_S steps, then held, RK4 in STEP_S steps, the
    crossing on the step's cubic Hermite), bound to it by test/test_landing_batch.py. Returns
    (dt, theta, alpha_dot, length at rest): dt, theta, alpha_dot of shape (count, n), NaN
    where there is no k-th crossing within horizon_s (or over the top before it)."""
    theta, alpha, alpha_rate, length, reel_rate, decel = (
        np.array(v, dtype=float, copy=True) for v in (theta, alpha, alpha_rate, length,
                                                       reel_rate, decel))
    n = theta.shape[0]

    e, p, h = (np.broadcast_to(np.asarray(v, dtype=float), theta.shape) for v in (e, p, h))

    circular = not np.any(e)

    def f(y, lt, lr, i=slice(None)):
        if circular:  # r = p, no r_dot: the same numbers without the cosines
            r = p[i]
            theta_dot = h[i] / (r * r)
            acc = -3.0 * (mu / r**3) * np.sin(y[1]) * np.cos(y[1])
        else:
            r = p[i] / (1.0 + e[i] * np.cos(y[0]))
            theta_dot = h[i] / (r * r)
            r_dot = h[i] / p[i] * e[i] * np.sin(y[0])
            theta_ddot, n2 = -2.0 * theta_dot * r_dot / r, mu / r**3
            acc = -theta_ddot - 3.0 * n2 * np.sin(y[1]) * np.cos(y[1])
        if lr is not None:
            acc = acc - 2.0 * lr / lt * (y[2] + theta_dot)
        out = np.empty((3,) + np.shape(y[1]))
        out[0], out[1], out[2] = theta_dot, y[2], acc
        return out

    y = np.array([theta, alpha, alpha_rate])
    moving = reel_rate != 0.0
    t_stop = np.where(moving, np.abs(reel_rate) / np.where(moving, decel, 1.0), 0.0)
    dec = np.copysign(decel, reel_rate)

    def braking(z):  # z: (t, theta, alpha, alpha_dot) rows, the time a state as in braked()
        t = z[0]
        k = np.empty_like(z)
        k[0] = 1.0
        k[1:] = f(z[1:], length + reel_rate * t - 0.5 * dec * t * t, reel_rate - dec * t)
        return k

    z = np.vstack([np.zeros(n), y])
    while np.any(z[0] < t_stop - 1e-9):  # braked(): BRAKE_STEP_S steps, the last one short
        t = z[0]
        hh = np.where(t < t_stop - 1e-9, np.minimum(BRAKE_STEP_S, t_stop - t), 0.0)
        z = rk4_step(braking, z, hh)
        z[0] = t + hh  # the time exactly, as braked() keeps it
    t, y = z[0], z[1:]
    length = length + reel_rate * t_stop - 0.5 * dec * t_stop * t_stop
    out = np.full((3, count, n), np.nan)
    found = np.zeros(n, np.int64)
    alive = np.ones(n, bool)
    while True:
        alive &= (t < horizon_s) & (found < count)
        if not alive.any():
            break
        f0 = f(y, length, None)
        y1 = rk4_step(f, y, STEP_S, length, None, k1=f0)
        alive &= np.abs(y1[1]) < 0.5 * math.pi  # the list ends over the top
        hit = alive & (y[1] < 0.0) & (y1[1] >= 0.0) & (y1[2] > 0.0)
        if hit.any():
            i = np.flatnonzero(hit)
            ya, yb, fa = y[:, i], y1[:, i], f0[:, i]
            fb = f(yb, length[i], None, i)
            s = ya[1] / (ya[1] - yb[1])
            for _ in range(4):
                h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
                h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
                a = h00 * ya[1] + h10 * STEP_S * fa[1] + h01 * yb[1] + h11 * STEP_S * fb[1]
                da = ((6 * s * s - 6 * s) * (ya[1] - yb[1])
                      + (3 * s * s - 4 * s + 1) * STEP_S * fa[1]
                      + (3 * s * s - 2 * s) * STEP_S * fb[1])
                safe = np.where(da != 0.0, da, 1.0)
                s = np.where(da != 0.0, np.clip(s - a / safe, 0.0, 1.0), s)
            rate = ya[2] + s * (yb[2] - ya[2]) + 0.5 * s * (s - 1.0) * STEP_S * (fb[2] - fa[2])
            dt = t[i] + s * STEP_S
            ok = dt < horizon_s[i] if np.ndim(horizon_s) else dt < horizon_s
            j, k = i[ok], found[i[ok]]
            out[0, k, j] = dt[ok]
            out[1, k, j] = (ya[0] + s * (yb[0] - ya[0]))[ok]
            out[2, k, j] = rate[ok]
            found[j] += 1
        y = np.where(alive, y1, y)
        t = np.where(alive, t + STEP_S, t)
    return out[0], out[1], out[2], length
