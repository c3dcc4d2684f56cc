"""The full model at exact gravity (core.inertial) against independent references: the
inertial two-body integration of test_core_models (same physics, other coordinates: agreement
to the integrators' tolerance), the linearised model (differs by O(l/R)), the conservation laws
of two bodies of finite mass, and the release time the audit of issue 15 found."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from test_core_models import _inertial_reference

from tether_deployer.core.config import MissionConfig
from tether_deployer.core.inertial import ExactFullDynamics
from tether_deployer.core.models import FullDynamics
from tether_deployer.flight.simulate import simulate
from tether_deployer.mission.swing import swing_law_rate_mps


def _run(dyn, cfg, t_end, t_eval, reel=True):
    y0 = dyn.initial_state(cfg.initial_true_anomaly_rad, cfg.initial_amplitude_rad, 0.0,
                           cfg.initial_length_m)

    def rhs(_t, y):
        rate = swing_law_rate_mps(y[2], cfg.lambda_m, cfg.reel_rate_max_mps) if reel else 0.0
        return dyn.derivatives(y, rate)

    return solve_ivp(rhs, (0.0, t_end), y0, method="LSODA", rtol=1e-11, atol=1e-10,
                     t_eval=t_eval).y


@pytest.mark.parametrize("eccentricity", [0.0, 0.03])
def test_exact_model_matches_the_inertial_two_body_integration(eccentricity):
    """Same physics as the Cartesian reference, other coordinates: alpha to 1e-6 rad and the
    stretch to 1e-4 (the linearised model is off by 1e-2 here: test_core_models)."""
    cfg = MissionConfig(eccentricity=eccentricity, initial_true_anomaly_deg=30.0,
                        orbit_radius_m=6900e3)
    t_end = 0.6 * cfg.orbit.period_s
    t_eval = np.linspace(0.0, t_end, 61)
    model = _run(ExactFullDynamics(cfg.orbit, cfg.tether, cfg.capsule_mass_kg), cfg, t_end,
                 t_eval)
    ref = _inertial_reference(cfg, t_end, t_eval)
    stretch_ref = ref[:, 2] - ref[:, 4]
    assert np.ptp(ref[:, 0]) > math.radians(60)
    assert np.max(np.abs(model[1] - ref[:, 0])) < 1e-6
    assert np.max(np.abs((model[3] - model[5]) - stretch_ref)) < 1e-4 * np.max(stretch_ref)


def test_exact_and_linear_models_differ_by_order_l_over_r():
    """The right-hand sides differ by the tidal field's second order: the difference relative
    to the tidal term falls in proportion to l/R (ten times shorter: ten times smaller)."""
    cfg = MissionConfig()
    exact = ExactFullDynamics(cfg.orbit, cfg.tether, cfg.capsule_mass_kg)
    linear = FullDynamics(cfg.orbit, cfg.tether, cfg.capsule_mass_kg)
    n2 = cfg.orbit.mean_motion_rad_s ** 2
    ratios = {}
    for length in (25e3, 2.5e3):
        worst = 0.0
        for alpha in np.radians([10.0, 40.0, 70.0]):
            y = linear.initial_state(0.0, alpha, 1e-4, length)
            y_exact = exact.initial_state(0.0, alpha, 1e-4, length)
            f_lin, f_ex = linear.derivatives(y, 1.0), exact.derivatives(y_exact, 1.0)
            worst = max(worst, abs(f_ex[2] - f_lin[2]) / (3.0 * n2),
                        abs(f_ex[4] - f_lin[4]) / (3.0 * n2 * length))
        ratios[length] = worst
    l_over_r = 25e3 / cfg.orbit_radius_m
    assert 0.1 * l_over_r < ratios[25e3] < 3.0 * l_over_r
    assert ratios[2.5e3] == pytest.approx(ratios[25e3] / 10.0, rel=0.05)


def test_finite_mother_mass_conserves_energy_and_angular_momentum():
    """Two bodies of finite mass, no damping, no reeling: total energy and angular momentum
    about the Earth's centre (central gravity, tension internal) conserved to 1e-10 over an
    orbit; the mother's orbit is perturbed (its R moves by metres)."""
    cfg = MissionConfig(tether_damping_n_s=0.0, mother_mass_kg=60.0, gravity="exact")
    dyn = ExactFullDynamics(cfg.orbit, cfg.tether, cfg.capsule_mass_kg, mother_mass_kg=60.0)
    t_end = cfg.orbit.period_s
    ys = _run(dyn, cfg, t_end, np.linspace(0.0, t_end, 41), reel=False).T
    mu, big, m = cfg.orbit.mu_m3_s2, 60.0, cfg.capsule_mass_kg

    def integrals(y):
        r_m, v_m, r_c, v_c = (np.array(v) for v in dyn.bodies(y))
        stretch = max(0.0, y[3] - y[5])
        e = (0.5 * big * v_m @ v_m + 0.5 * m * v_c @ v_c - mu * big / np.linalg.norm(r_m)
             - mu * m / np.linalg.norm(r_c) + 0.5 * cfg.tether_stiffness_n * stretch**2 / y[5])
        h = (big * (r_m[0] * v_m[1] - r_m[1] * v_m[0])
             + m * (r_c[0] * v_c[1] - r_c[1] * v_c[0]))
        return e, h

    e0, h0 = integrals(ys[0])
    kinetic_scale = 0.5 * (big + m) * (cfg.orbit.mean_motion_rad_s * cfg.orbit_radius_m) ** 2
    for y in ys[1:]:
        e, h = integrals(y)
        assert abs(e - e0) < 1e-10 * kinetic_scale
        assert abs(h - h0) < 1e-10 * abs(h0)
    assert np.ptp(ys[:, 6]) > 1.0  # the tension moved the mother


def test_release_comes_earlier_at_exact_gravity():
    """The audit (issue 15): exact gravity releases tens of seconds earlier on the default
    mission, 0.6 to 1.0 l/R of the elapsed true anomaly. Measured here: 33 s, 0.58 l/R;
    asserted: earlier, by 10 to 100 s and 0.3 to 1.2 l/R; amplitude and delta_h within 0.1 %."""
    linear = simulate(MissionConfig()).summary()["release"]
    exact = simulate(MissionConfig(gravity="exact")).summary()["release"]
    assert 10.0 < linear["time_s"] - exact["time_s"] < 100.0
    l_over_r = 25e3 / 6645e3
    share = (linear["theta_rad"] - exact["theta_rad"]) / (l_over_r * linear["theta_rad"])
    assert 0.3 < share < 1.2
    assert exact["amplitude_deg"] == pytest.approx(linear["amplitude_deg"], rel=1e-3)
    assert exact["delta_h_m"] == pytest.approx(linear["delta_h_m"], rel=1e-3)
