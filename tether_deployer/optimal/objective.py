"""The two-body perigee of a release, written with CasADi symbols: the objective of the bound.

The same formula as core.perigee (capsule_inertial_state, then two_body_orbit): position and
inertial velocity of the capsule in the orbital frame, its specific energy and angular momentum,
the eccentricity and the perigee radius p / (1 + e). test_bound.py binds it to
core.perigee.release_outcome at a few states. It accepts floats too (casadi.DM out).
"""

from __future__ import annotations

import casadi as ca


def capsule_inertial_state_sym(r, r_dot, theta_dot, alpha, alpha_rate, length, length_rate):
    """(x, y, vx, vy) of core.perigee.capsule_inertial_state, in CasADi operations."""
    ca_, sa = ca.cos(alpha), ca.sin(alpha)
    w = alpha_rate + theta_dot
    x = r - length * ca_
    y = -length * sa
    vx = r_dot - length_rate * ca_ + length * w * sa
    vy = r * theta_dot - length_rate * sa - length * w * ca_
    return x, y, vx, vy


def perigee_radius_sym(r, r_dot, theta_dot, alpha, alpha_rate, length, length_rate, mu):
    """Two-body perigee radius [m] of the capsule released from this state (core.perigee's
    two_body_orbit: radial velocity included). The eccentricity's radicand, never negative for
    a real orbit, is taken as it is (no max(0, .): smooth for the optimizer)."""
    x, y, vx, vy = capsule_inertial_state_sym(r, r_dot, theta_dot, alpha, alpha_rate, length,
                                              length_rate)
    radius = ca.sqrt(x * x + y * y)
    energy = 0.5 * (vx * vx + vy * vy) - mu / radius
    h = x * vy - y * vx
    ecc = ca.sqrt(1.0 + 2.0 * energy * h * h / mu**2)
    return h * h / mu / (1.0 + ecc)
