"""The full model at exact gravity: inverse-square field (J2 optional), mother's mass optional.

Same two bodies and Kelvin-Voigt tether as models.FullDynamics, without its l << R expansion.
Both bodies are moved in an Earth-centred inertial frame; the state is written in coordinates
that make the libration angle a state variable, so that the mission machinery (flight.simulate,
flight.plant) reads it exactly as it reads the linearised model's:

    y = [theta, alpha, alpha_dot, l, l_dot, l0, R, R_dot, h]

The mother satellite is at R (cos theta, sin theta) with h = R^2 theta_dot; the capsule at
mother - l u, u = (cos phi, sin phi), phi = theta + alpha (the inertial direction of the tether).
Each evaluation takes the inertial accelerations of both bodies,

    a_c = g(r_c) + (T / m_c) u,        a_m = g(r_m) - (T / M) u   (M infinite by default),

and turns them into the coordinates' second derivatives. With A = a_c - a_m (inertial, relative):
rho = -l u gives  A.u = -(l_ddot - l phi_dot^2),  A.u_perp = -(2 l_dot phi_dot + l phi_ddot);
the mother's polar equations R_ddot = R theta_dot^2 + a_m.e_r, h_dot = R a_m.e_t; and
alpha_ddot = phi_ddot - theta_ddot with theta_ddot = (h_dot - 2 R R_dot theta_dot) / R^2.

g(r) = -mu r / |r|^3, plus with J2 the zonal term (core.gravity.gravity_mps2) at the inclination
of the orbit: its in-plane components at each body's point of the plane, the Earth's axis written
in the mother's radial frame at the argument of latitude of theta (core.gravity.OrbitPlane). The
normal component turns the plane and is left out of the planar motion (docs/derivation.md).
Without a plane (or inclination 0) the orbit is equatorial: -(3/2) J2 mu Re^2 r / |r|^5 more.

Expanding g(r_c) - g(r_m) to first order in l/R gives back models.FullDynamics term for term
(n2 l (3 cos^2 alpha - 1) radially, -3 n2 sin alpha cos alpha on alpha): test_core_inertial
checks the difference is O(l/R).
"""

from __future__ import annotations

import math

import numpy as np

from .constants import EARTH_RADIUS_M
from .gravity import POLAR_Z, GravityField, OrbitPlane, gravity_mps2
from .models import ElasticStateAccessors, FullDynamics, Tether, quasi_static_length_m
from .orbit import KeplerOrbit

#: Earth's second zonal harmonic (EGM96 / WGS-84, unnormalised).
J2_EARTH = 1.08262668e-3

def mother_initial_state(orbit: KeplerOrbit, theta0: float, j2: float,
                         plane: OrbitPlane | None = None) -> tuple[float, float, float]:
    """(R, R_dot, h) of the mother at true anomaly theta0: the Keplerian state, i.e. the
    config's elements taken as osculating elements at the start (the usual convention). One
    exception: with J2 on a circular equatorial orbit (no plane, or inclination 0) the speed of
    the circular orbit of that field, which exists there (so it stays circular). An inclined
    orbit has no circular orbit in J2; from the osculating circular state its radius varies
    by about +-8 km over the orbit (6,645 km, 62.9 deg), as a real near-circular orbit's does
    (docs/derivation.md: the choice moves the default landing by about 50 km)."""
    r, r_dot, theta_dot, _ = orbit.kinematics(theta0)
    equatorial = plane is None or plane.inclination_rad == 0.0
    if j2 and orbit.eccentricity == 0.0 and equatorial:
        theta_dot *= math.sqrt(1.0 + 1.5 * j2 * (EARTH_RADIUS_M / r) ** 2)
    return r, r_dot, r * r * theta_dot


def mother_radius_m(dyn, y) -> float:
    """The mother's actual orbit radius in state y: its own (exact gravity, mother_kinematics)
    or the Keplerian orbit's at y[0] (the linearised models, whose mother flies the conic).
    What the hold and the arming read (the amplitude estimate's R) in every integrator."""
    if hasattr(dyn, "mother_kinematics"):
        return dyn.mother_kinematics(y)[0]
    return dyn.orbit.radius_m(y[0])


def radial_rate_from_radii(times_s, radii_m, t_s: float) -> float:
    """dR/dt at t_s from published radii at times_s (about five states around t_s): the
    derivative of the interpolating polynomial (a five-point stencil; 3e-10 m/s at 2 s apart
    for an inclined J2 orbit's radius). For a record without the mother's R_dot (a bag)."""
    times = np.asarray(times_s, float) - t_s
    coeffs = np.polyfit(times, np.asarray(radii_m, float), len(times) - 1)
    return float(np.polyval(np.polyder(coeffs), 0.0))


class MotherInField:
    """The mother's field and plane, shared by the exact-gravity plants (ExactFullDynamics,
    core.beads): it needs _mu, _j2, _inv_mm and plane (an OrbitPlane or None: equatorial)."""

    def polar_axis(self, theta: float) -> tuple[float, float, float]:
        """The Earth's axis in the mother's radial frame at theta (equatorial: the normal)."""
        return self.plane.axis(theta) if self._j2 and self.plane is not None else POLAR_Z

    @property
    def field(self) -> GravityField:
        """The field the mother flies, so the released capsule's coast (core.coast) too."""
        return GravityField(self._mu, self._j2)

    @property
    def radial_rate_is_conic(self) -> bool:
        """Whether the mother's R_dot is the conic's at its true anomaly (point mass with an
        infinitely heavy mother, or J2 on the equator): not for J2 at an inclination."""
        inclined = self.plane is not None and self.plane.inclination_rad != 0.0
        return not (self._j2 and inclined) and self._inv_mm == 0.0

    @property
    def plane_or_equator(self) -> OrbitPlane:
        """The orbit plane (the equator when none was given)."""
        return self.plane if self.plane is not None else OrbitPlane(0.0)


class ExactFullDynamics(MotherInField, ElasticStateAccessors):
    """models.FullDynamics at exact gravity (see the module docstring). Same interface, plus
    mother_kinematics(y) for the release (the mother's own R, R_dot, theta_dot)."""

    name = "full"
    n_states = 9
    REEL = 5

    def __init__(self, orbit: KeplerOrbit, tether: Tether, capsule_mass_kg: float,
                 j2: bool = False, mother_mass_kg: float = 0.0, plane: OrbitPlane | None = None):
        self.orbit = orbit
        # the orbit plane (inclination, argument of latitude): where J2 pulls; None: equatorial
        self.plane = plane
        self.tether = tether
        self.capsule_mass_kg = capsule_mass_kg
        self.mother_mass_kg = mother_mass_kg  # 0: infinitely heavy (the linearised model's)
        self._mu = orbit.mu_m3_s2
        self._j2 = J2_EARTH if j2 else 0.0
        self._inv_mc = 1.0 / capsule_mass_kg
        self._inv_mm = 1.0 / mother_mass_kg if mother_mass_kg > 0.0 else 0.0

    def _g(self, x: float, y: float, axis=POLAR_Z) -> tuple[float, float]:
        """In-plane gravity at (x, y) of the mother's radial frame (axis: the Earth's there)."""
        gx, gy, _gz = gravity_mps2(x, y, 0.0, self._mu, self._j2, axis)
        return gx, gy

    def derivatives(self, y, reel_rate: float) -> list[float]:
        theta, alpha, alpha_rate, length, length_rate, reel_length, r, r_dot, h = y
        axis = self.polar_axis(theta)
        theta_dot = h / (r * r)
        tension = self.tether.tension_n(length, length_rate, reel_length, reel_rate)
        # in the mother's radial frame (e_r, e_t): u = (cos alpha, sin alpha)
        c, s = math.cos(alpha), math.sin(alpha)
        gmx, gmy = self._g(r, 0.0, axis)
        gcx, gcy = self._g(r - length * c, -length * s, axis)
        amx, amy = gmx - tension * self._inv_mm * c, gmy - tension * self._inv_mm * s
        ax = gcx + tension * self._inv_mc * c - amx
        ay = gcy + tension * self._inv_mc * s - amy
        a_u = ax * c + ay * s
        a_perp = -ax * s + ay * c
        phi_dot = alpha_rate + theta_dot
        length_ddot = length * phi_dot * phi_dot - a_u
        phi_ddot = -(a_perp + 2.0 * length_rate * phi_dot) / length
        r_ddot = r * theta_dot * theta_dot + amx
        h_dot = r * amy
        theta_ddot = (h_dot - 2.0 * r * r_dot * theta_dot) / (r * r)
        return [theta_dot, alpha_rate, phi_ddot - theta_ddot, length_rate, length_ddot,
                reel_rate, r_dot, r_ddot, h_dot]

    def mother_kinematics(self, y) -> tuple[float, float, float]:
        """(R, R_dot, theta_dot) of the mother in state y."""
        return y[6], y[7], y[8] / (y[6] * y[6])

    def bodies(self, y) -> tuple[tuple, tuple, tuple, tuple]:
        """Inertial (x, y) position [m] and velocity [m/s] of the mother and of the capsule:
        (r_m, v_m, r_c, v_c)."""
        theta, alpha, alpha_rate, length, length_rate, _l0, r, r_dot, h = y
        theta_dot = h / (r * r)
        ct, st = math.cos(theta), math.sin(theta)
        r_m = (r * ct, r * st)
        v_m = (r_dot * ct - r * theta_dot * st, r_dot * st + r * theta_dot * ct)
        phi, phi_dot = theta + alpha, alpha_rate + theta_dot
        cp, sp = math.cos(phi), math.sin(phi)
        r_c = (r_m[0] - length * cp, r_m[1] - length * sp)
        v_c = (v_m[0] - length_rate * cp + length * phi_dot * sp,
               v_m[1] - length_rate * sp - length * phi_dot * cp)
        return r_m, v_m, r_c, v_c

    def tension_n(self, y, reel_rate: float, reel_accel: float) -> float:
        return self.tether.tension_n(y[3], y[4], y[5], reel_rate)

    # the same tether law as the linearised model's (it reads only self.tether and y[3:6])
    brake_payout_rate_mps = FullDynamics.brake_payout_rate_mps

    def initial_state(self, theta0: float, alpha0: float, alpha_rate0: float, reel_length: float):
        """The mother on its orbit (mother_initial_state), the tether at the linearised model's
        quasi-static stretch (the longitudinal mode is hardly kicked)."""
        r, r_dot, h = mother_initial_state(self.orbit, theta0, self._j2, self.plane)
        theta_dot = h / (r * r)
        n2 = self._mu / r**3
        length = quasi_static_length_m(self.tether, self.capsule_mass_kg, n2, theta_dot, alpha0,
                                       reel_length)
        return [theta0, alpha0, alpha_rate0, length, 0.0, reel_length, r, r_dot, h]
