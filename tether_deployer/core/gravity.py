"""Earth's gravity field of the exact-gravity flight (point mass, J2 optional), in one place.

The field: the potential V = -(mu / r) [1 - J2 (R_E / r)^2 P2(z_p / r)], P2(s) = (3 s^2 - 1) / 2,
z_p = r . p the coordinate along the Earth's polar axis p (a unit vector). Its gradient:

    g(r) = -(mu / r^3) [1 + k (1 - 5 z_p^2 / r^2)] r - 2 (mu / r^3) k z_p p,
    k = (3/2) J2 (R_E / r)^2

`gravity_mps2` evaluates it for floats or numpy arrays, in any frame in which p is given: the
Earth-centred inertial frame (p = z: the coast, core.coast), the Earth-fixed frame (core.descent)
and the mother's radial frame in its orbit plane (core.inertial, p from OrbitPlane.axis).

The orbit plane of an inclined orbit (OrbitPlane). The planar models integrate the motion in a
plane; the in-plane components of g are those of the point of the plane, with p written in the
mother's radial frame (e_r, e_t, e_h) at argument of latitude u (inclination i):

    p = (sin i sin u, sin i cos u, cos i)    (z_p = r sin i sin u: the sine of the latitude)

so that in the plane g_r = -(mu / r^2) [1 + k (1 - 3 sin^2 i sin^2 u)], g_t = -(mu / r^2) 2 k
sin^2 i sin u cos u. The normal component, -(mu / r^3) 2 k z_p cos i, turns the plane (nodal
regression, a small oscillation of the inclination) and does not enter the in-plane motion to
first order in J2: the planar model drops it, and the plane turns at the secular J2 rates

    dOmega/dtheta = -(3/2) J2 (R_E / p)^2 cos i     (p: semi-latus rectum of the mother's orbit)
    du/dtheta     = 1 - cos i dOmega/dtheta        (theta: the in-plane angle the models integrate)

(per radian of the in-plane angle; theta_dot = h / r^2 is the angular rate in the plane, and
u_dot = h / r^2 - Omega_dot cos i). The short-period wobble of the plane (about 7e-4 rad in
inclination at 62.9 deg and 6,645 km) is not modelled. docs/derivation.md has the derivation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .constants import EARTH_J2, EARTH_RADIUS_M, MU_EARTH_M3_S2

#: The polar axis in a frame whose z is the Earth's axis (inertial or Earth-fixed).
POLAR_Z = (0.0, 0.0, 1.0)


def gravity_mps2(x, y, z, mu: float = MU_EARTH_M3_S2, j2: float = 0.0, axis=POLAR_Z):
    """(g_x, g_y, g_z) [m/s^2] at (x, y, z) [m] (floats or arrays of one shape): the point mass
    plus J2 about the polar axis `axis` (a unit vector in the same frame)."""
    r2 = x * x + y * y + z * z
    g = -mu / (r2 * r2**0.5)
    if not j2:
        return g * x, g * y, g * z
    px, py, pz = axis
    k = 1.5 * j2 * EARTH_RADIUS_M**2 / r2
    zp = x * px + y * py + z * pz
    radial = g * (1.0 + k * (1.0 - 5.0 * zp * zp / r2))
    polar = 2.0 * g * k * zp
    return radial * x + polar * px, radial * y + polar * py, radial * z + polar * pz


def j2_radius_departure_m(radius_m: float) -> float:
    """The most J2 moves a near-circular orbit's radius from its conic's at the same true
    anomaly: 3 J2 (R_E / R)^2 R (20 km at 6,645 km; an inclined orbit started from osculating
    elements stays within 10 km there over 10 orbits). What a check of a published orbit
    radius against the conic must allow once the mother flies J2 at an inclination."""
    return 3.0 * EARTH_J2 * (EARTH_RADIUS_M / radius_m) ** 2 * radius_m


@dataclass(frozen=True)
class GravityField:
    """The field a flight is integrated in: mu and J2 (0: the point mass)."""

    mu_m3_s2: float = MU_EARTH_M3_S2
    j2: float = 0.0

    @property
    def name(self) -> str:
        return "exact_j2" if self.j2 else "exact"

    @staticmethod
    def of(cfg) -> GravityField | None:
        """The field of a MissionConfig's gravity key; None for 'linear' (the two-body conic)."""
        if cfg.gravity == "linear":
            return None
        return GravityField(cfg.orbit.mu_m3_s2, EARTH_J2 if cfg.gravity == "exact_j2" else 0.0)


@dataclass(frozen=True)
class OrbitPlane:
    """The mother's orbit plane: inclination, the node and the argument of latitude at the
    in-plane angle theta0 (SI, rad), turning at the secular J2 rates when j2 is set."""

    inclination_rad: float
    raan0_rad: float = 0.0
    u0_rad: float = 0.0  # argument of latitude at theta0
    theta0_rad: float = 0.0
    j2: float = 0.0
    semi_latus_rectum_m: float = 1.0

    @staticmethod
    def of(cfg) -> OrbitPlane:
        """The plane of a MissionConfig (orbit_inclination_deg, orbit_raan_deg,
        initial_argument_of_latitude_deg at initial_true_anomaly_deg; J2 with exact_j2)."""
        return OrbitPlane(math.radians(cfg.orbit_inclination_deg), math.radians(cfg.orbit_raan_deg),
                          math.radians(cfg.initial_argument_of_latitude_deg),
                          math.radians(cfg.initial_true_anomaly_deg),
                          EARTH_J2 if cfg.gravity == "exact_j2" else 0.0,
                          cfg.orbit.semi_latus_rectum_m)

    @property
    def node_rate_per_rad(self) -> float:
        """dOmega/dtheta: the secular nodal regression per radian of the in-plane angle."""
        return (-1.5 * self.j2 * (EARTH_RADIUS_M / self.semi_latus_rectum_m) ** 2
                * math.cos(self.inclination_rad))

    def at(self, theta: float) -> tuple[float, float]:
        """(node, argument of latitude) [rad] of the point at in-plane angle theta."""
        travelled = theta - self.theta0_rad
        node_rate = self.node_rate_per_rad
        return (self.raan0_rad + node_rate * travelled,
                self.u0_rad + travelled * (1.0 - math.cos(self.inclination_rad) * node_rate))

    def axis(self, theta: float) -> tuple[float, float, float]:
        """The polar axis in the radial frame (e_r, e_t, e_h) of the point at theta."""
        u = self.at(theta)[1]
        si = math.sin(self.inclination_rad)
        return si * math.sin(u), si * math.cos(u), math.cos(self.inclination_rad)


def orbit_frame(inclination, raan, u):
    """Unit vectors (radial, along-track) in the inertial frame of a point at argument of
    latitude u on the orbit (inclination, node); arrays or floats."""
    ci, si, co, so, cu, su = (np.cos(inclination), np.sin(inclination), np.cos(raan),
                              np.sin(raan), np.cos(u), np.sin(u))
    radial = np.array([co * cu - so * su * ci, so * cu + co * su * ci, su * si])
    along = np.array([-co * su - so * cu * ci, -so * su + co * cu * ci, cu * si])
    return radial, along
