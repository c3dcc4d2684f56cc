"""The released capsule: its inertial state at release and the perigee of its two-body orbit.

Release happens at a crossing of the local vertical (alpha = 0). There the capsule's along-track
inertial speed is R theta_dot - l (alpha_dot + theta_dot), lowest when alpha_dot > 0: that is the
crossing the release logic waits for (see control.release_crossing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .constants import EARTH_RADIUS_M, MU_EARTH_M3_S2
from .schema import BY_NAME


def paper_delta_h_m(r_a: float, v_a: float, r0: float, mu: float = MU_EARTH_M3_S2) -> float:
    """The paper's perigee change: dh = (R_A V_A)^2 / (2 mu - R_A V_A^2) - R0.

    Exact two-body perigee radius for a purely horizontal release at R_A with speed V_A, minus
    the mother satellite's radius R0. It drops any radial velocity at release.
    """
    return (r_a * v_a) ** 2 / (2.0 * mu - r_a * v_a**2) - r0


def paper_release_speed_mps(r0: float, length: float, alpha_prime: float, omega: float) -> float:
    """The paper's V_A = omega (R0 - l_A (alpha'_A + 1)), alpha' = dalpha/dtheta."""
    return omega * (r0 - length * (alpha_prime + 1.0))


def capsule_inertial_state(r: float, r_dot: float, theta_dot: float, alpha: float,
                           alpha_rate: float, length: float, length_rate: float
                           ) -> tuple[np.ndarray, np.ndarray]:
    """Capsule position [m] and inertial velocity [m/s] in the orbital frame (x radial, y along).

    Origin at Earth's centre; rho = -l (cos a, sin a) relative to the mother satellite at (R, 0),
    velocity = mother's (R_dot, R theta_dot) + d(rho)/dt in the frame + theta_dot z x rho.
    """
    ca, sa = math.cos(alpha), math.sin(alpha)
    w = alpha_rate + theta_dot
    pos = np.array([r - length * ca, -length * sa, 0.0])
    vel = np.array([r_dot - length_rate * ca + length * w * sa,
                    r * theta_dot - length_rate * sa - length * w * ca, 0.0])
    return pos, vel


@dataclass(frozen=True)
class TwoBodyOrbit:
    """Osculating two-body orbit of the released capsule."""

    perigee_radius_m: float
    apogee_radius_m: float
    eccentricity: float
    semi_major_axis_m: float
    specific_energy_j_kg: float

    @property
    def perigee_altitude_m(self) -> float:
        return self.perigee_radius_m - EARTH_RADIUS_M


def two_body_orbit(pos: np.ndarray, vel: np.ndarray, mu: float = MU_EARTH_M3_S2) -> TwoBodyOrbit:
    """Perigee and apogee of the Keplerian orbit through (pos, vel), radial velocity included."""
    r = float(np.linalg.norm(pos))
    v2 = float(vel @ vel)
    h = float(np.cross(pos, vel)[2])
    energy = 0.5 * v2 - mu / r
    ecc = math.sqrt(max(0.0, 1.0 + 2.0 * energy * h * h / mu**2))
    p = h * h / mu
    a = -mu / (2.0 * energy) if energy < 0.0 else math.inf
    apogee = p / (1.0 - ecc) if ecc < 1.0 else math.inf
    return TwoBodyOrbit(p / (1.0 + ecc), apogee, ecc, a, energy)


@dataclass(frozen=True)
class ReleaseOutcome:
    """What a release at the local vertical gives, by the paper's formula and by two-body motion."""

    delta_h_m: float  # paper's formula, relative to the mother's radius at release
    perigee_radius_m: float  # two-body
    perigee_altitude_m: float  # two-body, above EARTH_RADIUS_M
    delta_h_two_body_m: float  # two-body perigee radius minus the mother's radius at release
    position_m: tuple[float, float, float]
    velocity_mps: tuple[float, float, float]


def release_outcome(r: float, r_dot: float, theta_dot: float, alpha: float, alpha_rate: float,
                    length: float, length_rate: float,
                    mu: float = MU_EARTH_M3_S2) -> ReleaseOutcome:
    """Perigee of a capsule released from this state (both the paper's and the two-body way).

    The paper's formula takes R_A = R - l and V_A = omega (R - l (alpha' + 1)) with
    alpha' = alpha_dot / theta_dot (on a circular orbit theta_dot = omega, its own definition).
    """
    pos, vel = capsule_inertial_state(r, r_dot, theta_dot, alpha, alpha_rate, length, length_rate)
    orbit = two_body_orbit(pos, vel, mu)
    v_a = paper_release_speed_mps(r, length, alpha_rate / theta_dot, theta_dot)
    dh = paper_delta_h_m(r - length, v_a, r, mu)
    return ReleaseOutcome(dh, orbit.perigee_radius_m, orbit.perigee_altitude_m,
                          orbit.perigee_radius_m - r, tuple(pos), tuple(vel))


def free_libration_release(length_m: float, amplitude_rad: float, orbit_radius_m: float,
                           mu: float = MU_EARTH_M3_S2) -> ReleaseOutcome:
    """Release at the vertical from a free libration of amplitude alpha_m, fixed length, circular.

    From the energy integral, alpha'^2 = nu^2 sin^2(alpha_m) at alpha = 0 (alpha' > 0 there).
    """
    # the mission's own ranges (core.schema, MissionConfig): the orbit above the Earth and
    # within the Earth's two-body field, the tether much shorter than the orbit radius
    radius = BY_NAME["orbit_radius_m"]
    if not (math.isfinite(orbit_radius_m) and radius.low < orbit_radius_m <= radius.high):
        raise ValueError(f"orbit_radius_m must be in {radius.range_text()} m, got "
                         f"{orbit_radius_m}")
    longest = min(0.1 * orbit_radius_m, orbit_radius_m - EARTH_RADIUS_M)
    if not (math.isfinite(length_m) and 0.0 < length_m < longest):
        raise ValueError(f"length_m must be in (0, {longest:g}) m (10 percent of orbit_radius_m, "
                         f"the capsule above the Earth), got {length_m}")
    if not (math.isfinite(amplitude_rad) and 0.0 <= amplitude_rad < math.pi / 2):
        raise ValueError(f"amplitude must be in [0, 90) deg, got {math.degrees(amplitude_rad)}")
    omega = math.sqrt(mu / orbit_radius_m**3)
    alpha_prime = math.sqrt(3.0) * math.sin(amplitude_rad)
    return release_outcome(orbit_radius_m, 0.0, omega, 0.0, alpha_prime * omega, length_m, 0.0, mu)
