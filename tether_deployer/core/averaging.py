"""Energy integral and averaged amplitude equations of the paper (Section III), corrected.

Unperturbed libration (eq. [9]): alpha'' + nu^2 sin(alpha) cos(alpha) = 0, nu^2 = 3, in the true
anomaly theta. Its energy integral (eq. [10]) is W = alpha'^2 / 2 - (nu^2 / 4) cos(2 alpha).
With the swing law, eq. [8]: alpha'' + nu^2 sin cos = 2 eps (alpha' + 1) alpha', eps = lambda / l0,
so W' = 2 eps (alpha' + 1) alpha'^2. Over one libration the alpha'^3 part integrates to zero
(it is alpha'^2 dalpha around a closed loop), leaving W' = 2 eps <alpha'^2> > 0: the law pumps.

With x = sin^2(alpha_m) = k^2 and sin(alpha) = k sin(phi), the integrals become complete elliptic
integrals of the *parameter* m = k^2 (scipy's ellipk(m), ellipe(m); the integrands are
sqrt(1 - m sin^2 phi), not the printed 1 + k^2 sin^2 phi):

    T_theta = (4 / nu) K(x)                                     (eq. [13], correct as printed)
    W'      = 2 eps nu^2 [E(x)/K(x) - (1 - x)]                  (eq. [13], correct as printed)
    W       = (nu^2 / 4)(2 x - 1)                               (printed [14] drops nu^2 / 4)
    x'      = 4 eps [E(x)/K(x) - (1 - x)]                       (exact averaged equation)
    x'     ~= (eps / 8) x (16 - 2 x - x^2)                      (cubic; printed [15] has the
                                                                  wrong sign of 16: it decays)

The cubic is the Taylor series E/K = 1 - x/2 - x^2/16 - x^3/32 + O(x^4). Its closed form, with
a = 17 (the roots of x^2 + 2x - 16 are -1 +- sqrt(17)):

    4 a eps (theta - theta0) = [(sqrt(a) - a) ln(sqrt(a) + 1 + x)
                                - (sqrt(a) + a) ln(sqrt(a) - 1 - x) + 2 a ln(x)]  from x0 to x

(eq. [16]; the printed 2 ln(x) must be 2 a ln(x) for the partial fractions to add up).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.special import ellipe, ellipk

from .constants import MU_EARTH_M3_S2

NU2 = 3.0  # nu^2: the gravity-gradient libration constant of a dumbbell on a circular orbit
CUBIC_A = 17.0  # a in eq. [16]


def energy(alpha, alpha_prime):
    """Energy integral W of eq. [10] (alpha' = dalpha/dtheta)."""
    return 0.5 * np.asarray(alpha_prime) ** 2 - 0.25 * NU2 * np.cos(2.0 * np.asarray(alpha))


def amplitude_from_state(alpha, alpha_prime):
    """Libration amplitude alpha_m [rad] whose free libration has this energy.

    sin^2(alpha_m) = sin^2(alpha) + alpha'^2 / nu^2 (from W = (nu^2/4)(2 sin^2 alpha_m - 1)),
    capped at pi/2 (an energy above the separatrix means the tether would go over the top).
    """
    x = np.sin(alpha) ** 2 + np.asarray(alpha_prime) ** 2 / NU2
    return np.arcsin(np.sqrt(np.minimum(x, 1.0)))


def amplitude_x(alpha: float, alpha_rate: float, orbit_radius_m: float,
                mu: float = MU_EARTH_M3_S2) -> float:
    """x = sin^2(alpha_m) estimated from a measured state (what the nodes and the rules use).

    sin^2(alpha_m) = sin^2(alpha) + alpha_dot^2 / (3 mu / R^3): the local pendulum energy with
    the gravity-gradient stiffness at the mother's radius R (on a circular orbit alpha' =
    alpha_dot / omega and this is amplitude_from_state). Above 1 the swing would go over the top.
    Takes arrays too (mission.rules' kernels): numpy's sin there, the same numbers.
    """
    s = math.sin(alpha) if isinstance(alpha, float) else np.sin(alpha)
    return s * s + alpha_rate * alpha_rate * orbit_radius_m**3 / (NU2 * mu)


def amplitude_estimate_rad(alpha: float, alpha_rate: float, orbit_radius_m: float,
                           mu: float = MU_EARTH_M3_S2) -> float:
    """Amplitude estimate [rad] from a measured state: asin(sqrt(x)), capped at pi/2."""
    return math.asin(math.sqrt(min(amplitude_x(alpha, alpha_rate, orbit_radius_m, mu), 1.0)))


def libration_period(amplitude_rad):
    """Period in theta of the free libration of amplitude alpha_m: (4 / nu) K(sin^2 alpha_m)."""
    return 4.0 / math.sqrt(NU2) * ellipk(np.sin(amplitude_rad) ** 2)


def x_rate_exact(x, eps):
    """dx/dtheta of the exact averaged equation, x = sin^2(alpha_m)."""
    x = np.asarray(x, dtype=float)
    return 4.0 * eps * (ellipe(x) / ellipk(x) - (1.0 - x))


def x_rate_cubic(x, eps):
    """dx/dtheta of the cubic approximation (corrected eq. [15])."""
    x = np.asarray(x, dtype=float)
    return eps / 8.0 * x * (16.0 - 2.0 * x - x * x)


def x_rate_printed_eq15(x, eps):
    """eq. [15] exactly as printed, -(eps/8) x (x^2 + 2x + 16): for comparison only (it decays)."""
    x = np.asarray(x, dtype=float)
    return -eps / 8.0 * x * (x * x + 2.0 * x + 16.0)


def _closed_form_primitive(x):
    a = CUBIC_A
    sa = math.sqrt(a)
    return ((sa - a) * np.log(sa + 1.0 + x) - (sa + a) * np.log(sa - 1.0 - x)
            + 2.0 * a * np.log(x))


def closed_form_theta(x, x0, eps):
    """theta - theta0 at which the cubic reaches x from x0 (corrected eq. [16])."""
    return (_closed_form_primitive(np.asarray(x, dtype=float)) - _closed_form_primitive(x0)) / (
        4.0 * CUBIC_A * eps)


def amplitude_history(theta, amplitude0_rad, eps, law="exact"):
    """alpha_m(theta) [rad] on the given theta grid (theta[0] = theta0) from an averaged law.

    law: "exact" (elliptic integrals), "cubic" (eq. [15] corrected) or "closed" (eq. [16],
    inverted numerically; identical to "cubic" up to the root finder's tolerance).
    """
    theta = np.asarray(theta, dtype=float)
    x0 = math.sin(amplitude0_rad) ** 2
    if law == "closed":
        from scipy.optimize import brentq

        xs = []
        for th in theta - theta[0]:
            if th <= 0.0:
                xs.append(x0)
                continue
            f = lambda x, th=th: closed_form_theta(x, x0, eps) - th  # noqa: E731
            xs.append(brentq(f, x0, 1.0 - 1e-15, xtol=1e-14) if f(1.0 - 1e-15) > 0 else 1.0)
        return np.arcsin(np.sqrt(np.asarray(xs)))
    rate = {"exact": x_rate_exact, "cubic": x_rate_cubic}[law]

    def rhs(_t, y):
        return [float(rate(min(y[0], 1.0 - 1e-15), eps))]

    def reached_one(_t, y):
        return y[0] - (1.0 - 1e-12)

    reached_one.terminal = True
    sol = solve_ivp(rhs, (theta[0], theta[-1]), [x0], t_eval=theta, rtol=1e-11, atol=1e-13,
                    events=reached_one)
    x = np.ones_like(theta)
    x[: sol.y.shape[1]] = sol.y[0]
    return np.arcsin(np.sqrt(np.clip(x, 0.0, 1.0)))
