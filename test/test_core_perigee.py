"""Perigee after release: the paper's formula against exact two-body motion."""

import math

import numpy as np
import pytest

from tether_deployer.core.constants import EARTH_RADIUS_M, MU_EARTH_M3_S2
from tether_deployer.core.perigee import (
    capsule_inertial_state,
    free_libration_release,
    release_outcome,
    two_body_orbit,
)


def test_yes2_formula_and_two_body_agree_and_match_the_paper():
    out = free_libration_release(30e3, math.radians(40.0), 6645e3)
    # horizontal release: the formula is the exact two-body perigee, to rounding (< 1 mm)
    assert out.delta_h_m == pytest.approx(out.delta_h_two_body_m, abs=1e-3)
    # the paper quotes "about -330 km"; the formula gives -332.8 km (1 percent)
    assert out.delta_h_m == pytest.approx(-330e3, rel=0.01)
    assert out.perigee_altitude_m == pytest.approx(6645e3 + out.delta_h_m - EARTH_RADIUS_M)


def test_circular_orbit_has_its_radius_as_perigee():
    r = 6645e3
    v = math.sqrt(MU_EARTH_M3_S2 / r)
    orbit = two_body_orbit(np.array([r, 0.0, 0.0]), np.array([0.0, v, 0.0]))
    assert orbit.perigee_radius_m == pytest.approx(r, rel=1e-12)
    assert orbit.eccentricity < 1e-9


def test_radial_velocity_at_release_lowers_the_perigee_the_formula_ignores_it():
    omega = math.sqrt(MU_EARTH_M3_S2 / 6645e3**3)
    alpha_rate = math.sqrt(3.0) * math.sin(math.radians(74.5)) * omega
    still = release_outcome(6645e3, 0.0, omega, 0.0, alpha_rate, 25e3, 0.0)
    reeling = release_outcome(6645e3, 0.0, omega, 0.0, alpha_rate, 25e3, -1.5)
    assert reeling.delta_h_m == still.delta_h_m  # the paper's formula has no radial term
    assert reeling.perigee_radius_m < still.perigee_radius_m
    # energy rises by v_r^2/2 at the same angular momentum h: with p = h^2/mu,
    # de = (v_r^2/2) (p/mu) / e and dr_p = -p de / (1 + e)^2, a few metres for 1.5 m/s
    pos, vel = capsule_inertial_state(6645e3, 0.0, omega, 0.0, alpha_rate, 25e3, 0.0)
    orbit = two_body_orbit(pos, vel)
    p = orbit.perigee_radius_m * (1.0 + orbit.eccentricity)
    de = 0.5 * 1.5**2 * p / MU_EARTH_M3_S2 / orbit.eccentricity
    expected = p * de / (1.0 + orbit.eccentricity) ** 2
    assert still.perigee_radius_m - reeling.perigee_radius_m == pytest.approx(expected, rel=0.02)


def test_inertial_state_geometry():
    pos, vel = capsule_inertial_state(7e6, 10.0, 1e-3, 0.3, 2e-4, 20e3, 1.0)
    assert np.linalg.norm(pos - np.array([7e6, 0.0, 0.0])) == pytest.approx(20e3)
    rho = pos - np.array([7e6, 0.0, 0.0])
    # the capsule trails for alpha > 0 and hangs below
    assert rho[0] < 0.0 and rho[1] < 0.0
    # velocity relative to the mother, in the inertial frame: d|rho|/dt = l_dot
    rel_v = vel - np.array([10.0, 7e6 * 1e-3, 0.0])
    assert rho @ rel_v / 20e3 == pytest.approx(1.0)


def test_bad_release_inputs_are_refused_by_name():
    with pytest.raises(ValueError, match="length_m"):
        free_libration_release(-1.0, 0.5, 6645e3)
    with pytest.raises(ValueError, match="amplitude"):
        free_libration_release(1e3, math.radians(95.0), 6645e3)
