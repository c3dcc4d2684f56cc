"""Equations of motion of the capsule relative to the mother satellite (planar, l << R).

Frame and angles (see docs/derivation.md for the derivation by Lagrange's equations):
the orbital frame has x along the local vertical (radial, outward) and y along-track. The capsule
sits at rho = -l (cos(alpha) x + sin(alpha) y): alpha = 0 hangs it below the mother satellite,
alpha > 0 makes it trail. The inertial direction angle of the tether is theta + alpha, so its
angular momentum per unit mass is l^2 (alpha_dot + theta_dot); the linearised gravity gradient
gives the torque -3 (mu/R^3) l^2 sin(alpha) cos(alpha) and the radial tidal acceleration
(mu/R^3) l (3 cos^2(alpha) - 1). With n2 = mu / R^3:

    alpha_ddot = -theta_ddot - 2 (l_dot / l)(alpha_dot + theta_dot) - 3 n2 sin(alpha) cos(alpha)
    l_ddot     = l (alpha_dot + theta_dot)^2 + n2 l (3 cos^2(alpha) - 1) - T / m_c

Reduced model (inextensible, the paper's eq. [5]): l = l0, the reel length, so l_dot = reel rate
and the radial equation gives the tension instead. On a circular orbit with theta = omega t,
d/dt = omega d/dtheta and dl0/dt = -lambda dalpha/dt this is exactly
alpha'' + 3 sin(alpha) cos(alpha) - 2 (lambda alpha' / l0)(alpha' + 1) = 0.

Full model: a Kelvin-Voigt tether of unstretched length l0 between two point masses:
T = EA (l - l0)/l0 + C d/dt[(l - l0)/l0], never negative, zero when slack (l <= l0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .orbit import KeplerOrbit


@dataclass(frozen=True)
class Tether:
    """Viscoelastic (Kelvin-Voigt) tether properties.

    stiffness_n: EA, axial stiffness [N] (Young's modulus times cross-section).
    damping_n_s: C, coefficient of the strain rate [N s] (material viscosity times cross-section).
    """

    stiffness_n: float
    damping_n_s: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.stiffness_n) and self.stiffness_n > 0.0):
            raise ValueError(f"tether_stiffness_n must be finite and > 0, got {self.stiffness_n}")
        if not (math.isfinite(self.damping_n_s) and self.damping_n_s >= 0.0):
            raise ValueError(f"tether_damping_n_s must be finite and >= 0, got {self.damping_n_s}")

    def tension_n(self, length: float, length_rate: float, reel_length: float,
                  reel_rate: float) -> float:
        """Tension [N]: elastic plus viscous strain terms, never negative, zero when slack."""
        if length <= reel_length:
            return 0.0
        strain = (length - reel_length) / reel_length
        strain_rate = (length_rate * reel_length - length * reel_rate) / reel_length**2
        return max(0.0, self.stiffness_n * strain + self.damping_n_s * strain_rate)


def libration_acceleration(orbit: KeplerOrbit, theta: float, alpha: float, alpha_rate: float,
                           length: float, length_rate: float) -> tuple[float, float, float]:
    """(alpha_ddot [rad/s^2], theta_dot [rad/s], n2 = mu/R^3 [1/s^2]) from the angular equation."""
    r, _r_dot, theta_dot, theta_ddot = orbit.kinematics(theta)
    n2 = orbit.mu_m3_s2 / r**3
    alpha_ddot = (-theta_ddot - 2.0 * length_rate / length * (alpha_rate + theta_dot)
                  - 3.0 * n2 * math.sin(alpha) * math.cos(alpha))
    return alpha_ddot, theta_dot, n2


def radial_tidal_and_centripetal(n2: float, theta_dot: float, alpha: float, alpha_rate: float,
                                 length: float) -> float:
    """l (alpha_dot + theta_dot)^2 + n2 l (3 cos^2 alpha - 1) [m/s^2]: l_ddot without tension."""
    return length * ((alpha_rate + theta_dot) ** 2 + n2 * (3.0 * math.cos(alpha) ** 2 - 1.0))


def reduced_tension_n(capsule_mass_kg: float, n2: float, theta_dot: float, alpha: float,
                      alpha_rate: float, reel_length: float, reel_accel: float) -> float:
    """Tension of the inextensible tether [N] (the project's eq. [6]).

    From the radial equation with l = l0: T = m (l0 (alpha_dot + theta_dot)^2
    + n2 l0 (3 cos^2 alpha - 1) - l0_ddot). With the swing law l0_ddot = -lambda alpha_ddot, on a
    circular orbit, in theta: T = m w^2 (lambda alpha'' + l0 (alpha'^2 + 2 alpha' + 3 cos^2 alpha)).
    The printed eq. [6] has 2 cos^2 alpha and no Coriolis term 2 alpha' (docs/derivation.md).
    A negative value means the inextensible model would need compression: reported as it is.
    """
    return capsule_mass_kg * (radial_tidal_and_centripetal(n2, theta_dot, alpha, alpha_rate,
                                                           reel_length) - reel_accel)


def paper_eq6_tension_n(capsule_mass_kg: float, omega: float, alpha: float, alpha_prime: float,
                        alpha_second: float, reel_length: float, lambda_m: float) -> float:
    """The tension exactly as printed in the paper's eq. [6], for comparison only.

    T = m (w^2 (lambda alpha'' + alpha'^2 l0) + 2 g0 l0 / R0 cos^2 alpha), with g0 / R0 = w^2.
    """
    return capsule_mass_kg * omega**2 * (lambda_m * alpha_second + alpha_prime**2 * reel_length
                                         + 2.0 * reel_length * math.cos(alpha) ** 2)


def quasi_static_length_m(tether: Tether, capsule_mass_kg: float, n2: float, theta_dot: float,
                          alpha: float, reel_length: float, alpha_rate: float = 0.0) -> float:
    """Stretched length in equilibrium in the frame at this alpha and alpha_dot (l_dot = 0, no
    axial oscillation: the elastic mode's slow manifold; alpha_dot = 0: at rest in the frame).

    Solves m l ((alpha_dot + theta_dot)^2 + n2 (3 cos^2 alpha - 1)) = EA (l - l0) / l0 for l.
    """
    k = capsule_mass_kg * ((alpha_rate + theta_dot) ** 2
                           + n2 * (3.0 * math.cos(alpha) ** 2 - 1.0))
    denom = 1.0 - k * reel_length / tether.stiffness_n
    if k <= 0.0 or denom <= 0.0:
        return reel_length
    return reel_length / denom


def elastic_libration_acceleration(orbit: KeplerOrbit, tether: Tether, capsule_mass_kg: float,
                                   theta: float, alpha: float, alpha_rate: float,
                                   reel_length: float, reel_rate: float
                                   ) -> tuple[float, float, float]:
    """libration_acceleration's angular equation with the elastic tether on its slow manifold:
    l = quasi_static_length_m(alpha, alpha_dot, l0) at every instant (the axial mode, ~17 s
    against a libration of ~3,000 s, left out) and l_dot its time derivative, which holds
    alpha_ddot itself: l_dot = E alpha_ddot + D, so alpha_ddot = (A - B D) / (1 + B E) with
    A = -theta_ddot - 3 n2 sin cos, B = 2 (alpha_dot + theta_dot) / l. The stretch (about
    0.8 m on 25 km) breathes with the tension twice a libration, and its Coriolis term moves
    the crossing of a held libration by ~0.6 s over 4,000 s against the rigid tether's
    (core.prediction with elastic). (alpha_ddot, theta_dot, l [m]); a slack or unphysical
    tension: the rigid tether's (l = l0)."""
    r, r_dot, theta_dot, theta_ddot = orbit.kinematics(theta)
    n2 = orbit.mu_m3_s2 / r**3
    s, c = math.sin(alpha), math.cos(alpha)
    w = alpha_rate + theta_dot
    g = w * w + n2 * (3.0 * c * c - 1.0)
    q = capsule_mass_kg * reel_length / tether.stiffness_n
    denom = 1.0 - q * g
    a = -theta_ddot - 3.0 * n2 * s * c
    if g <= 0.0 or denom <= 0.0:
        return a - 2.0 * reel_rate / reel_length * w, theta_dot, reel_length
    length = reel_length / denom
    p = reel_length * q / (denom * denom)  # dl/dg
    n2_dot = -3.0 * n2 * r_dot / r
    d = (p * (2.0 * w * theta_ddot + n2_dot * (3.0 * c * c - 1.0) - 6.0 * n2 * c * s * alpha_rate)
         + reel_rate / (denom * denom))
    e = 2.0 * w * p
    b = 2.0 * w / length
    return (a - b * d) / (1.0 + b * e), theta_dot, length


# ---------------------------------------------------------------------------------------------
# State-vector form used by both the mission integrator (simulate) and the plant's stepper.
# Indices of the state vector y (time domain, SI):
THETA, ALPHA, ALPHA_RATE = 0, 1, 2
# reduced: y = [theta, alpha, alpha_dot, l0]; full: y = [theta, alpha, alpha_dot, l, l_dot, l0]


class ReducedDynamics:
    """Inextensible tether (l = l0) on the Keplerian orbit; the paper's eq. [5] at e = 0."""

    name = "reduced"
    n_states = 4
    REEL = 3

    def __init__(self, orbit: KeplerOrbit, capsule_mass_kg: float):
        self.orbit = orbit
        self.capsule_mass_kg = capsule_mass_kg

    def derivatives(self, y, reel_rate: float) -> list[float]:
        alpha_ddot, theta_dot, _n2 = libration_acceleration(self.orbit, y[0], y[1], y[2], y[3],
                                                            reel_rate)
        return [theta_dot, y[2], alpha_ddot, reel_rate]

    def length(self, y) -> float:
        return y[3]

    def length_rate(self, y, reel_rate: float) -> float:
        return reel_rate

    def reel_length(self, y) -> float:
        return y[3]

    def tension_n(self, y, reel_rate: float, reel_accel: float) -> float:
        _r, _rd, theta_dot, _tdd = self.orbit.kinematics(y[0])
        n2 = self.orbit.mu_m3_s2 / _r**3
        return reduced_tension_n(self.capsule_mass_kg, n2, theta_dot, y[1], y[2], y[3], reel_accel)

    def initial_state(self, theta0: float, alpha0: float, alpha_rate0: float, reel_length: float):
        return [theta0, alpha0, alpha_rate0, reel_length]


class ElasticStateAccessors:
    """The tether's lengths in a state [theta, alpha, alpha_rate, l, l_dot, l0, ...]: the full
    model's layout, which the exact-gravity and beads models keep (core.inertial, core.beads)."""

    def length(self, y) -> float:
        return y[3]

    def length_rate(self, y, reel_rate: float) -> float:
        return y[4]

    def reel_length(self, y) -> float:
        return y[5]


class FullDynamics(ElasticStateAccessors):
    """Viscoelastic tether of unstretched length l0 paid out by the reel at dl0/dt = reel rate."""

    name = "full"
    n_states = 6
    REEL = 5

    def __init__(self, orbit: KeplerOrbit, tether: Tether, capsule_mass_kg: float):
        self.orbit = orbit
        self.tether = tether
        self.capsule_mass_kg = capsule_mass_kg
        self._mu = orbit.mu_m3_s2
        self._stiffness, self._damping = tether.stiffness_n, tether.damping_n_s
        # e = 0: theta_dot, theta_ddot and n2 are constants (no kinematics call per evaluation)
        self._circular = None
        if orbit._circular is not None:
            r, _r_dot, theta_dot, theta_ddot = orbit._circular
            self._circular = (theta_dot, theta_ddot, self._mu / (r * r * r))

    def derivatives(self, y, reel_rate: float) -> list[float]:
        """dy/dt: the two equations of the module docstring with the Kelvin-Voigt tension.

        Written out in one function, not through libration_acceleration,
        radial_tidal_and_centripetal and Tether.tension_n, because the plant calls it four times
        per control step (test_core_models checks that it equals those three, term for term).
        """
        theta, alpha, alpha_rate, length, length_rate, reel_length = y
        if self._circular is None:
            r, _r_dot, theta_dot, theta_ddot = self.orbit.kinematics(theta)
            n2 = self._mu / (r * r * r)
        else:
            theta_dot, theta_ddot, n2 = self._circular
        s, c = math.sin(alpha), math.cos(alpha)
        w = alpha_rate + theta_dot
        alpha_ddot = -theta_ddot - 2.0 * length_rate / length * w - 3.0 * n2 * s * c
        length_ddot = length * (w * w + n2 * (3.0 * c * c - 1.0))
        if length > reel_length:
            tension = (self._stiffness * (length - reel_length) * reel_length + self._damping
                       * (length_rate * reel_length - length * reel_rate)) / (reel_length
                                                                              * reel_length)
            if tension > 0.0:
                length_ddot -= tension / self.capsule_mass_kg
        return [theta_dot, alpha_rate, alpha_ddot, length_rate, length_ddot, reel_rate]

    def brake_payout_rate_mps(self, y, brake_force_n: float) -> float:
        """dl0/dt of a massless spool held by a friction brake of force brake_force_n [N].

        The tether slips off the spool while its tension would exceed the brake force, at the
        payout rate that keeps T = F_b; otherwise it sticks (0). With the Kelvin-Voigt law
        T = EA e + C (l_dot l0 - l l0_dot) / l0^2, T = F_b gives
            l0_dot = (l0 / l) (l_dot - (F_b - EA e) l0 / C),       e = (l - l0) / l0,
        so the strain relaxes to F_b / EA with the time constant C / EA. A slack tether pulls
        nothing off the spool. Needs C > 0 (with C = 0 the payout is a constraint, not a rate).
        """
        length, length_rate, reel_length = y[3], y[4], y[5]
        damping = self.tether.damping_n_s
        if length <= reel_length or damping <= 0.0:
            return 0.0
        strain = (length - reel_length) / reel_length
        excess = brake_force_n - self.tether.stiffness_n * strain
        return max(0.0, reel_length / length * (length_rate - excess * reel_length / damping))

    def tension_n(self, y, reel_rate: float, reel_accel: float) -> float:
        return self.tether.tension_n(y[3], y[4], y[5], reel_rate)

    def initial_state(self, theta0: float, alpha0: float, alpha_rate0: float, reel_length: float):
        """Start with the tether stretched to its quasi-static length, so that the longitudinal
        mode is not kicked at t = 0 (exact at a turning point, alpha_rate0 = 0)."""
        r, _r_dot, theta_dot, _ = self.orbit.kinematics(theta0)
        n2 = self.orbit.mu_m3_s2 / r**3
        length = quasi_static_length_m(self.tether, self.capsule_mass_kg, n2, theta_dot, alpha0,
                                       reel_length)
        return [theta0, alpha0, alpha_rate0, length, 0.0, reel_length]


def make_dynamics(model: str, orbit: KeplerOrbit, tether: Tether, capsule_mass_kg: float):
    """The dynamics object for model "reduced" or "full"."""
    if model == "reduced":
        return ReducedDynamics(orbit, capsule_mass_kg)
    if model == "full":
        return FullDynamics(orbit, tether, capsule_mass_kg)
    raise ValueError(f"model must be 'reduced' or 'full', got {model!r}")
