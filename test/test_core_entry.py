"""Entry interface of the released capsule: closed-form Kepler against numerical two-body flight."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tether_deployer.core.constants import EARTH_RADIUS_M, MU_EARTH_M3_S2
from tether_deployer.core.entry import entry_interface
from tether_deployer.core.perigee import capsule_inertial_state

R_EI = EARTH_RADIUS_M + 120e3


def numerical_entry(pos, vel):
    def rhs(_t, s):
        r = s[:2]
        return np.concatenate([s[2:], -MU_EARTH_M3_S2 * r / np.linalg.norm(r) ** 3])

    def reach(_t, s):
        return np.linalg.norm(s[:2]) - R_EI

    reach.terminal, reach.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 2e4), np.concatenate([pos[:2], vel[:2]]), method="DOP853",
                    rtol=1e-12, atol=1e-6, events=reach)
    t = sol.t_events[0][0]
    s = sol.y_events[0][0]
    r, v = s[:2], s[2:]
    gamma = math.asin(r @ v / (np.linalg.norm(r) * np.linalg.norm(v)))
    angle = math.atan2(pos[0] * r[1] - pos[1] * r[0], pos[:2] @ r) % (2 * math.pi)
    return t, float(np.linalg.norm(v)), gamma, angle


@pytest.mark.parametrize("amplitude_deg, length_m, radial_mps", [(40.0, 30e3, 0.0),
                                                                 (74.5, 25e3, 1.5),
                                                                 (60.0, 20e3, -2.0)])
def test_closed_form_entry_matches_numerical_flight(amplitude_deg, length_m, radial_mps):
    omega = math.sqrt(MU_EARTH_M3_S2 / 6645e3**3)
    alpha_rate = math.sqrt(3.0) * math.sin(math.radians(amplitude_deg)) * omega
    pos, vel = capsule_inertial_state(6645e3, 0.0, omega, 0.0, alpha_rate, length_m,
                                      -radial_mps)
    entry = entry_interface(pos, vel)
    t, speed, gamma, angle = numerical_entry(pos, vel)
    assert entry.time_from_release_s == pytest.approx(t, rel=1e-7)
    assert entry.speed_mps == pytest.approx(speed, rel=1e-9)
    assert entry.flight_path_angle_rad == pytest.approx(gamma, abs=1e-7)
    assert entry.range_angle_rad == pytest.approx(angle, abs=1e-7)
    assert entry.flight_path_angle_rad < 0.0
    assert math.pi < entry.true_anomaly_rad < 2 * math.pi


def test_no_entry_when_perigee_stays_above_the_interface():
    omega = math.sqrt(MU_EARTH_M3_S2 / 6645e3**3)
    pos, vel = capsule_inertial_state(6645e3, 0.0, omega, 0.0, 0.0, 1e3, 0.0)
    assert entry_interface(pos, vel) is None
