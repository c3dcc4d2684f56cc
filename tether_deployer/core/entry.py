"""The released capsule's two-body flight from the release to the entry interface.

From the inertial state at release (perigee.capsule_inertial_state) the capsule flies a Keplerian
conic until its radius falls to the entry interface r_EI = R_E + 120 km. In closed form, with
p = h^2/mu and the capsule's own true anomaly nu:

    r = p / (1 + e cos nu)              -> cos nu_EI = (p / r_EI - 1) / e, on the descending leg
    speed        v_EI = sqrt(mu (2 / r_EI - 1 / a))                 (vis-viva)
    flight path  gamma_EI = atan(e sin nu / (1 + e cos nu)) < 0     (below the local horizontal)
    time         from Kepler's equation, M = E - e sin E, between nu_release and nu_EI

The range angle is the central angle travelled from release to entry.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .constants import EARTH_RADIUS_M, ENTRY_INTERFACE_ALTITUDE_M, MU_EARTH_M3_S2


@dataclass(frozen=True)
class EntryInterface:
    """Conditions at the entry interface (SI; angles in rad)."""

    altitude_m: float
    speed_mps: float
    flight_path_angle_rad: float  # negative: descending
    time_from_release_s: float
    true_anomaly_rad: float  # the capsule's own true anomaly at entry, in (pi, 2 pi)
    range_angle_rad: float  # central angle from release to entry

    def as_dict(self) -> dict:
        return asdict(self)


def _eccentric_anomaly(nu: float, e: float) -> float:
    """Eccentric anomaly E in [0, 2 pi) for true anomaly nu in [0, 2 pi)."""
    big_e = 2.0 * math.atan2(math.sqrt(1.0 - e) * math.sin(nu / 2.0),
                             math.sqrt(1.0 + e) * math.cos(nu / 2.0))
    return big_e % (2.0 * math.pi)


def entry_interface(pos: np.ndarray, vel: np.ndarray, mu: float = MU_EARTH_M3_S2,
                    altitude_m: float = ENTRY_INTERFACE_ALTITUDE_M,
                    earth_radius_m: float = EARTH_RADIUS_M) -> EntryInterface | None:
    """Entry conditions of the conic through (pos, vel) [orbital or inertial frame, planar],
    or None when its perigee stays above the entry interface (or it starts inside it)."""
    r_ei = earth_radius_m + altitude_m
    r0 = float(np.linalg.norm(pos))
    h = float(np.cross(pos, vel)[2])
    energy = 0.5 * float(vel @ vel) - mu / r0
    if energy >= 0.0 or r0 <= r_ei:
        return None
    a = -mu / (2.0 * energy)
    p = h * h / mu
    e_vec = (np.cross(vel, [0.0, 0.0, h]) / mu - pos / r0)[:2]
    e = float(np.hypot(*e_vec))
    if p / (1.0 + e) >= r_ei or e < 1e-12:
        return None  # perigee above the entry interface
    sense = math.copysign(1.0, h)  # the direction of motion
    # true anomalies measured in the sense of motion from the perigee direction
    nu0 = (sense * (math.atan2(pos[1], pos[0]) - math.atan2(e_vec[1], e_vec[0]))) % (2 * math.pi)
    nu_ei = 2.0 * math.pi - math.acos(max(-1.0, min(1.0, (p / r_ei - 1.0) / e)))
    if nu0 > nu_ei:  # released past the entry point of this revolution (on the way down)
        nu_ei += 2.0 * math.pi
    n = math.sqrt(mu / a**3)

    def mean_anomaly(nu: float) -> float:
        turns, rest = divmod(nu, 2.0 * math.pi)
        big_e = _eccentric_anomaly(rest, e)
        return 2.0 * math.pi * turns + big_e - e * math.sin(big_e)

    dt = (mean_anomaly(nu_ei) - mean_anomaly(nu0)) / n
    speed = math.sqrt(mu * (2.0 / r_ei - 1.0 / a))
    gamma = math.atan2(e * math.sin(nu_ei), 1.0 + e * math.cos(nu_ei))
    return EntryInterface(altitude_m, speed, gamma, dt, nu_ei % (2.0 * math.pi), nu_ei - nu0)
