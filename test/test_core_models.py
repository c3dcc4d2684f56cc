"""The equations of motion against independent references: energy integral, small-amplitude
period, an inertial-frame two-body integration, the stiff-tether limit and the circular limit."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import ellipk

from tether_deployer.core.averaging import energy
from tether_deployer.core.config import MissionConfig
from tether_deployer.core.constants import MU_EARTH_M3_S2
from tether_deployer.core.models import FullDynamics, Tether, paper_eq6_tension_n, reduced_tension_n
from tether_deployer.core.orbit import KeplerOrbit
from tether_deployer.flight.simulate import simulate
from tether_deployer.mission.swing import swing_law_rate_mps

FREE = dict(model="reduced", lambda_m=0.0, target_amplitude_deg=89.0)


def test_energy_integral_holds_to_1e9_over_ten_orbits():
    cfg = MissionConfig(**FREE, time_limit_orbits=10.0)
    result = simulate(cfg)
    assert result.status == "time_limit"
    assert result.theta_rad[-1] == pytest.approx(20.0 * math.pi, rel=1e-9)
    omega = cfg.orbit.mean_motion_rad_s
    w = energy(result.alpha_rad, result.alpha_rate_rad_s / omega)
    assert np.max(np.abs(w - w[0]) / abs(w[0])) < 1e-9


def test_small_amplitude_period_is_2pi_over_sqrt3():
    result = simulate(MissionConfig(**FREE, initial_amplitude_deg=0.5, time_limit_orbits=3.0))
    theta = np.array([p["theta_rad"] for p in result.turning_points])
    periods = theta[2:] - theta[:-2]
    # exact finite-amplitude period (4/nu) K(sin^2 alpha_m) to 1e-8; the small-amplitude limit
    # differs from it by m/4 = 1.9e-5 at 0.5 deg
    exact = 4.0 / math.sqrt(3.0) * ellipk(math.sin(math.radians(0.5)) ** 2)
    assert np.allclose(periods, exact, rtol=1e-8)
    assert np.allclose(periods, 2.0 * math.pi / math.sqrt(3.0), rtol=3e-5)


def _inertial_reference(cfg, t_end, t_eval):
    """Mother and capsule as two point masses in Earth's exact (not linearised) gravity, in an
    inertial frame, the tether force along the line between them, the reel on the swing law
    with alpha and its rate taken from the geometry. Independent of core.models."""
    orbit = cfg.orbit
    tether = cfg.tether
    m = cfg.capsule_mass_kg
    mu = MU_EARTH_M3_S2
    theta0 = cfg.initial_true_anomaly_rad
    r0, r_dot0, th_dot0, _ = orbit.kinematics(theta0)
    er = np.array([math.cos(theta0), math.sin(theta0)])
    et = np.array([-math.sin(theta0), math.cos(theta0)])
    rm = r0 * er
    vm = r_dot0 * er + r0 * th_dot0 * et
    y_model = FullDynamics(orbit, tether, m).initial_state(theta0, cfg.initial_amplitude_rad,
                                                           0.0, cfg.initial_length_m)
    length = y_model[3]
    a0 = cfg.initial_amplitude_rad
    u = -(math.cos(a0) * er + math.sin(a0) * et)
    rc = rm + length * u
    # alpha_dot = 0 and l_dot = 0: the capsule turns with the frame about the mother
    omega_vec = th_dot0
    rel = rc - rm
    vc = vm + omega_vec * np.array([-rel[1], rel[0]])

    def geometry(s):
        rm, vm, rc, vc, l0 = s[0:2], s[2:4], s[4:6], s[6:8], s[8]
        rho, rho_dot = rc - rm, vc - vm
        length = math.hypot(*rho)
        length_rate = rho @ rho_dot / length
        phi_dot = (rho[0] * rho_dot[1] - rho[1] * rho_dot[0]) / length**2
        theta = math.atan2(rm[1], rm[0])
        theta_dot = (rm[0] * vm[1] - rm[1] * vm[0]) / (rm @ rm)
        phi = math.atan2(rho[1], rho[0])
        alpha = (phi - theta - math.pi + math.pi) % (2 * math.pi) - math.pi
        return alpha, phi_dot - theta_dot, length, length_rate, l0

    def rhs(_t, s):
        rm, vm, rc, vc, l0 = s[0:2], s[2:4], s[4:6], s[6:8], s[8]
        alpha, alpha_rate, length, length_rate, _ = geometry(s)
        reel_rate = swing_law_rate_mps(alpha_rate, cfg.lambda_m, cfg.reel_rate_max_mps)
        tension = tether.tension_n(length, length_rate, l0, reel_rate)
        am = -mu * rm / np.linalg.norm(rm) ** 3
        ac = -mu * rc / np.linalg.norm(rc) ** 3 + tension / m * (rm - rc) / length
        return np.concatenate([vm, am, vc, ac, [reel_rate]])

    s0 = np.concatenate([rm, vm, rc, vc, [cfg.initial_length_m]])
    sol = solve_ivp(rhs, (0.0, t_end), s0, method="DOP853", rtol=1e-12, atol=1e-9, t_eval=t_eval)
    return np.array([geometry(s) for s in sol.y.T])


def _model_vs_inertial(cfg):
    dyn = FullDynamics(cfg.orbit, cfg.tether, cfg.capsule_mass_kg)
    t_end = 0.6 * cfg.orbit.period_s
    t_eval = np.linspace(0.0, t_end, 61)
    y0 = dyn.initial_state(cfg.initial_true_anomaly_rad, cfg.initial_amplitude_rad, 0.0,
                           cfg.initial_length_m)

    def rhs(_t, y):
        return dyn.derivatives(y, swing_law_rate_mps(y[2], cfg.lambda_m, cfg.reel_rate_max_mps))

    model = solve_ivp(rhs, (0.0, t_end), y0, method="LSODA", rtol=1e-10, atol=1e-10,
                      t_eval=t_eval).y
    ref = _inertial_reference(cfg, t_end, t_eval)
    alpha_error = np.max(np.abs(model[1] - ref[:, 0]))
    stretch_ref = ref[:, 2] - ref[:, 4]
    stretch_error = np.max(np.abs((model[3] - model[5]) - stretch_ref)) / np.max(stretch_ref)
    # the swing actually moved and stretched the tether, so the comparison means something
    assert np.ptp(ref[:, 0]) > math.radians(60) and np.ptp(stretch_ref) > 0.2 * np.max(stretch_ref)
    return alpha_error, stretch_error


@pytest.mark.parametrize("eccentricity", [0.0, 0.03])
def test_full_model_matches_inertial_two_body_integration(eccentricity):
    """The derived equations (Coriolis, 3 cos^2 alpha, the eccentric-orbit terms) against exact
    gravity in an inertial frame: the only difference is the linearised gravity gradient, so the
    error is small and falls in proportion to l/R (a wrong term would leave an O(1) error)."""
    errors = {}
    for length in (25e3, 5e3):
        cfg = MissionConfig(eccentricity=eccentricity, initial_true_anomaly_deg=30.0,
                            orbit_radius_m=6900e3, initial_length_m=length,
                            lambda_m=750.0 * length / 25e3)
        errors[length] = _model_vs_inertial(cfg)
    alpha_25, stretch_25 = errors[25e3]
    alpha_5, stretch_5 = errors[5e3]
    assert alpha_25 < 0.02 and stretch_25 < 0.02  # rad, relative: O(l/R) = 0.0036
    assert alpha_5 < alpha_25 / 3.5 and stretch_5 < stretch_25 / 3.5  # l/R five times smaller


def test_stiff_full_model_converges_to_reduced():
    base = dict(target_amplitude_deg=60.0, initial_amplitude_deg=30.0)
    reduced = simulate(MissionConfig(model="reduced", **base)).summary()
    errors = []
    for stiffness in (2e4, 2e5, 2e6):
        full = simulate(MissionConfig(model="full", tether_stiffness_n=stiffness,
                                      tether_damping_n_s=stiffness / 2.0, **base)).summary()
        errors.append(abs(full["release"]["theta_rad"] - reduced["release"]["theta_rad"]))
        assert len(full["turning_points"]) == len(reduced["turning_points"])
    # the difference shrinks with the compliance (first order in 1/EA) and ends below 1e-3 rad
    assert errors[2] < errors[1] < errors[0]
    assert errors[2] < 1e-3
    assert errors[0] / errors[2] > 20


def test_zero_eccentricity_is_exactly_circular():
    orbit = KeplerOrbit(6645e3, 0.0)
    for theta in (0.0, 1.0, 2.5, 4.0):
        r, r_dot, theta_dot, theta_ddot = orbit.kinematics(theta)
        assert r == 6645e3 and r_dot == 0.0 and theta_ddot == 0.0
        assert theta_dot == pytest.approx(math.sqrt(MU_EARTH_M3_S2 / 6645e3**3), rel=1e-15)


def test_eccentric_orbit_kinematics_match_kepler_integration():
    orbit = KeplerOrbit(7000e3, 0.1)
    r0, r_dot0, th_dot0, _ = orbit.kinematics(0.3)

    def rhs(_t, s):
        r, r_dot, theta, theta_dot = s
        return [r_dot, r * theta_dot**2 - MU_EARTH_M3_S2 / r**2, theta_dot,
                -2.0 * r_dot * theta_dot / r]

    sol = solve_ivp(rhs, (0, 4000.0), [r0, r_dot0, 0.3, th_dot0], rtol=1e-12, atol=1e-6)
    r, r_dot, theta_dot, _ = orbit.kinematics(sol.y[2, -1])
    assert r == pytest.approx(sol.y[0, -1], rel=1e-9)
    assert r_dot == pytest.approx(sol.y[1, -1], rel=1e-6)
    assert theta_dot == pytest.approx(sol.y[3, -1], rel=1e-9)


def test_tension_limits_hanging_at_rest_and_printed_eq6():
    """Hanging at rest on the vertical: T = 3 m w^2 l (the classical gravity-gradient tension);
    the printed eq. [6] gives 2 m w^2 l."""
    omega = KeplerOrbit(6645e3).mean_motion_rad_s
    t = reduced_tension_n(6.0, omega**2, omega, 0.0, 0.0, 25e3, 0.0)
    assert t == pytest.approx(3.0 * 6.0 * omega**2 * 25e3, rel=1e-12)
    printed = paper_eq6_tension_n(6.0, omega, 0.0, 0.0, 0.0, 25e3, 750.0)
    assert printed == pytest.approx(2.0 * 6.0 * omega**2 * 25e3, rel=1e-12)


def test_viscoelastic_tension_never_negative_and_zero_when_slack():
    tether = Tether(2e4, 1e4)
    assert tether.tension_n(25000.0, 0.0, 25001.0, 0.0) == 0.0  # slack
    assert tether.tension_n(25001.0, -5.0, 25000.0, 0.0) == 0.0  # shortening fast: no push
    t = tether.tension_n(25001.0, 0.0, 25000.0, 0.0)
    assert t == pytest.approx(2e4 / 25000.0, rel=1e-12)


def test_free_libration_goes_slack_above_65_9_deg():
    """From the corrected tension: a taut in-plane libration needs alpha_m <= 65.9 deg. The full
    (viscoelastic) model, which knows nothing of that formula, agrees on both sides."""
    def free(amplitude):
        cfg = MissionConfig(lambda_m=0.0, initial_amplitude_deg=amplitude,
                            target_amplitude_deg=89.0, time_limit_orbits=1.0)
        return simulate(cfg, "full").summary()

    taut, slack = free(64.0), free(68.0)
    assert taut["tension_min_n"] > 0.01
    assert slack["tension_min_n"] == 0.0
    # the reduced model's (inextensible) tension changes sign between the two
    assert simulate(MissionConfig(model="reduced", lambda_m=0.0, initial_amplitude_deg=64.0,
                                  target_amplitude_deg=89.0, time_limit_orbits=1.0)
                    ).tension_n.min() > 0.0
    assert simulate(MissionConfig(model="reduced", lambda_m=0.0, initial_amplitude_deg=68.0,
                                  target_amplitude_deg=89.0, time_limit_orbits=1.0)
                    ).tension_n.min() < 0.0


@pytest.mark.parametrize("eccentricity", [0.0, 0.05])
def test_full_derivatives_equal_the_readable_equations_term_for_term(eccentricity):
    """FullDynamics.derivatives is written out for speed; it must be the module's equations
    (libration_acceleration, radial_tidal_and_centripetal, Tether.tension_n) exactly."""
    import random

    from tether_deployer.core.models import (
        FullDynamics,
        Tether,
        libration_acceleration,
        radial_tidal_and_centripetal,
    )
    from tether_deployer.core.orbit import KeplerOrbit

    orbit, tether, mass = KeplerOrbit(6645e3, eccentricity), Tether(19635.0, 1.0e4), 6.0
    dyn = FullDynamics(orbit, tether, mass)
    rng = random.Random(3)
    for _ in range(200):
        l0 = rng.uniform(500.0, 30000.0)
        y = [rng.uniform(-7.0, 7.0), rng.uniform(-1.5, 1.5), rng.uniform(-3e-3, 3e-3),
             l0 + rng.uniform(-2.0, 2.0), rng.uniform(-5.0, 5.0), l0]
        rate = rng.uniform(-3.0, 3.0)
        add, theta_dot, n2 = libration_acceleration(orbit, y[0], y[1], y[2], y[3], y[4])
        ldd = (radial_tidal_and_centripetal(n2, theta_dot, y[1], y[2], y[3])
               - tether.tension_n(y[3], y[4], y[5], rate) / mass)
        expected = [theta_dot, y[2], add, y[4], ldd, rate]
        assert dyn.derivatives(y, rate) == pytest.approx(expected, rel=1e-12, abs=1e-18)


def test_the_elastic_prediction_finds_the_full_models_crossing_the_rigid_one_misses():
    """core.prediction with the elastic tether (core.models.elastic_libration_acceleration: the
    stretch on its slow manifold) against the full model itself (DOP853, the reel held) from a
    turning point at 65 deg: the second release crossing (5,700 s on) within
    0.01 s and its stretched length within 0.05 m; the rigid tether of the unstretched length
    is 0.2 s or more off (measured: 0.003 s against 0.27 s; the stretch breathes with the
    tension and its Coriolis term moves the libration)."""
    from tether_deployer.core.models import quasi_static_length_m
    from tether_deployer.core.prediction import crossings_ahead

    cfg = MissionConfig()
    orbit, mass, reel = cfg.orbit, cfg.capsule_mass_kg, 25000.0
    tether = Tether(cfg.tether_stiffness_n, cfg.tether_damping_n_s)
    dyn = FullDynamics(orbit, tether, mass)
    y0 = dyn.initial_state(0.0, math.radians(-65.0), 0.0, reel)

    def crossing(t, y):
        return y[1]
    crossing.direction = 1.0
    sol = solve_ivp(lambda t, y: dyn.derivatives(y, 0.0), (0.0, 6000.0), y0, method="DOP853",
                    rtol=1e-11, atol=1e-12, events=crossing)
    t_full, y_full = sol.t_events[0][1], sol.y_events[0][1]
    horizon = 6000.0
    elastic = crossings_ahead(orbit, 0.0, y0[1], 0.0, reel, horizon,
                              elastic=(tether, mass))[1]
    rigid = crossings_ahead(orbit, 0.0, y0[1], 0.0, reel, horizon)[1]
    assert elastic[0] == pytest.approx(t_full, abs=0.01)
    assert abs(rigid[0] - t_full) > 0.2
    n2 = orbit.mu_m3_s2 / orbit.radius_m(elastic[1]) ** 3
    theta_dot = orbit.kinematics(elastic[1])[2]
    length = quasi_static_length_m(tether, mass, n2, theta_dot, 0.0, reel, elastic[2])
    assert length == pytest.approx(y_full[3], abs=0.05)
