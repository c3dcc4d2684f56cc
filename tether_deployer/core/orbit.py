"""The mother satellite's Keplerian orbit, as functions of its true anomaly theta.

The mother satellite is far heavier than the capsule (m_c << m_m, as in the paper), so its orbit
is taken as unperturbed by the tether. With p = a (1 - e^2) and h = sqrt(mu p):

    R(theta)        = p / (1 + e cos theta)
    dR/dt           = (h / p) e sin theta
    dtheta/dt       = h / R^2
    d2theta/dt2     = -2 (h / R^2) (dR/dt) / R

For e = 0 these reduce exactly to R = a, dtheta/dt = sqrt(mu / a^3) = const.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .constants import MU_EARTH_M3_S2


@dataclass(frozen=True)
class KeplerOrbit:
    """Keplerian orbit given by its semi-major axis [m] and eccentricity [-]."""

    semi_major_axis_m: float
    eccentricity: float = 0.0
    mu_m3_s2: float = MU_EARTH_M3_S2

    def __post_init__(self) -> None:
        if not (math.isfinite(self.semi_major_axis_m) and self.semi_major_axis_m > 0.0):
            raise ValueError(f"orbit_radius_m must be finite and > 0, got {self.semi_major_axis_m}")
        if not (math.isfinite(self.eccentricity) and 0.0 <= self.eccentricity < 1.0):
            raise ValueError(f"eccentricity must be in [0, 1), got {self.eccentricity}")
        # derived once: kinematics() runs in every right-hand side evaluation
        p = self.semi_major_axis_m * (1.0 - self.eccentricity**2)
        object.__setattr__(self, "semi_latus_rectum_m", p)
        object.__setattr__(self, "angular_momentum_m2_s", math.sqrt(self.mu_m3_s2 * p))
        a = self.semi_major_axis_m
        circular = ((a, 0.0, math.sqrt(self.mu_m3_s2 / a**3), 0.0) if self.eccentricity == 0.0
                    else None)
        object.__setattr__(self, "_circular", circular)

    @property
    def mean_motion_rad_s(self) -> float:
        return math.sqrt(self.mu_m3_s2 / self.semi_major_axis_m**3)

    @property
    def period_s(self) -> float:
        return 2.0 * math.pi / self.mean_motion_rad_s

    def radius_m(self, theta: float) -> float:
        return self.semi_latus_rectum_m / (1.0 + self.eccentricity * math.cos(theta))

    semi_latus_rectum_m: float = field(init=False, repr=False, compare=False)
    angular_momentum_m2_s: float = field(init=False, repr=False, compare=False)
    _circular: tuple | None = field(init=False, repr=False, compare=False)

    def kinematics(self, theta: float) -> tuple[float, float, float, float]:
        """(R, dR/dt, dtheta/dt, d2theta/dt2) at true anomaly theta."""
        if self._circular is not None:  # e = 0: exactly R = a, theta_dot = n (a fast path)
            return self._circular
        e = self.eccentricity
        p = self.semi_latus_rectum_m
        h = self.angular_momentum_m2_s
        r = p / (1.0 + e * math.cos(theta))
        r_dot = h / p * e * math.sin(theta)
        theta_dot = h / (r * r)
        theta_ddot = -2.0 * theta_dot * r_dot / r
        return r, r_dot, theta_dot, theta_ddot
