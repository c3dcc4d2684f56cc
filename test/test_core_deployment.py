"""Static and dynamic deployment before the final phase and the hand-over to the swing law."""

import math

import numpy as np
import pytest

from tether_deployer.core.config import MissionConfig, load
from tether_deployer.core.deployment import equilibrium_angle_rad, handover_weight
from tether_deployer.flight.simulate import simulate

STATIC = dict(deployment="static", deploy_start_length_m=500.0, deploy_rate_gain=0.3,
              deploy_approach_gain=0.5, handover_length_m=50.0, handover_s=600.0)


@pytest.fixture(scope="module")
def deployed():
    return simulate(MissionConfig(model="reduced", time_limit_orbits=40.0, **STATIC))


def test_exponential_stage_settles_at_the_coriolis_angle(deployed):
    """sin(2 alpha_e) = -(4/3) c while dl0/dt = c omega l0: derived from the angular equation;
    the integration knows nothing of it. The stage ends when the approach law takes over."""
    cfg = deployed.config
    omega = cfg.orbit.mean_motion_rad_s
    rate_over_l = deployed.reel_rate_mps / deployed.reel_length_m / omega
    exponential = np.isclose(rate_over_l, cfg.deploy_rate_gain, rtol=1e-9)
    t = deployed.time_s[exponential]
    late = exponential & (deployed.time_s > t[0] + 0.6 * (t[-1] - t[0]))
    alpha_e = equilibrium_angle_rad(cfg.deploy_rate_gain)
    assert np.mean(deployed.alpha_rad[late]) == pytest.approx(alpha_e, rel=0.1)
    assert alpha_e == pytest.approx(math.radians(-11.79), abs=1e-3)


def test_hand_over_has_no_jump_in_the_commanded_rate(deployed):
    d = deployed.deployed
    assert d is not None and d["reel_length_m"] == pytest.approx(25000.0 - 50.0, abs=1e-6)
    window = (deployed.time_s >= d["time_s"] - 200.0) & (deployed.time_s <= d["time_s"] + 900.0)
    rates, times = deployed.reel_rate_mps[window], deployed.time_s[window]
    jumps = np.abs(np.diff(rates)) / np.maximum(np.diff(times), 1e-9)
    # bounded by the reel's acceleration scale, no step at the switch
    assert np.max(jumps) < 0.01
    assert handover_weight(0.0, 600.0) == 0.0 and handover_weight(600.0, 600.0) == 1.0


def test_static_then_swing_mission_releases_at_the_vertical(deployed):
    s = deployed.summary()
    assert s["status"] == "released"
    assert s["release"]["alpha_rate_rad_s"] > 0.0 and abs(s["release"]["alpha_rad"]) < 1e-9
    assert s["release"]["amplitude_deg"] >= 74.5
    # after a static deployment the swing starts small: many more orbits than from 40 deg
    assert s["orbits"] > 2.0 * simulate(MissionConfig(model="reduced")).summary()["orbits"]


def test_static_then_swing_config_loads_and_bad_gains_are_refused():
    cfg = load("config/static_then_swing.yaml")
    assert cfg.deployment == "static" and cfg.deploy_start_length_m == 500.0
    with pytest.raises(ValueError, match="deploy_rate_gain"):
        MissionConfig(deployment="static", deploy_rate_gain=0.9)
    with pytest.raises(ValueError, match="deployment"):
        MissionConfig(deployment="sideways")


def test_batch_refuses_a_deployment_rather_than_ignore_it():
    from tether_deployer.flight.batch import simulate_batch

    with pytest.raises(ValueError, match="deployment"):
        simulate_batch([MissionConfig(**STATIC)])


# -- dynamic (YES2-like) deployment: a brake-driven reel --------------------------------------
DYNAMIC = dict(deployment="dynamic", deploy_start_length_m=500.0, time_limit_orbits=40.0)


def _full(**tether):
    from tether_deployer.core.models import FullDynamics, Tether

    cfg = MissionConfig()
    return FullDynamics(cfg.orbit, Tether(**tether), cfg.capsule_mass_kg)


def test_brake_payout_keeps_the_tension_at_the_brake_force_or_sticks():
    dyn = _full(stiffness_n=19635.0, damping_n_s=1.0e4)
    y = [0.0, 0.1, 1e-4, 10000.3, 2.0, 10000.0]  # stretched 0.3 m, moving out at 2 m/s
    for force in (0.05, 0.3, 0.6):
        rate = dyn.brake_payout_rate_mps(y, force)
        assert rate > 0.0
        assert dyn.tension_n(y, rate, 0.0) == pytest.approx(force, rel=1e-9)
    # a brake stronger than the tension the tether has when the spool stands still: it sticks
    assert dyn.brake_payout_rate_mps(y, dyn.tension_n(y, 0.0, 0.0) + 0.01) == 0.0
    assert dyn.brake_payout_rate_mps([0.0, 0.0, 0.0, 9999.0, 2.0, 10000.0], 0.0) == 0.0  # slack


def test_brake_driven_full_model_tends_to_the_inextensible_constant_tension_deployment():
    """Independent reference: an inextensible tether pulled off against a constant brake force
    F has T = F exactly, so l_ddot = l ((alpha_dot + w)^2 + w^2 (3 cos^2 alpha - 1)) - F / m
    (circular orbit, written out here). The full model with a brake converges to it as the
    tether stiffens (error ~ stretch F / EA)."""
    from scipy.integrate import solve_ivp

    cfg = MissionConfig()
    w2 = cfg.orbit.mean_motion_rad_s ** 2
    w = math.sqrt(w2)
    m, force, t_end = cfg.capsule_mass_kg, 0.08, 2000.0
    y0 = [0.0, 0.0, 0.0, 3400.0, 1.0]  # theta, alpha, alpha_dot, l, l_dot

    def inextensible(_t, y):
        _th, a, ad, length, ld = y
        add = -2.0 * ld / length * (ad + w) - 3.0 * w2 * math.sin(a) * math.cos(a)
        ldd = length * ((ad + w) ** 2 + w2 * (3.0 * math.cos(a) ** 2 - 1.0)) - force / m
        return [w, ad, add, ld, ldd]

    ref = solve_ivp(inextensible, (0.0, t_end), y0, rtol=1e-11, atol=1e-12).y[:, -1]
    errors = []
    for stiffness in (2.0e4, 2.0e5, 2.0e6):
        dyn = _full(stiffness_n=stiffness, damping_n_s=stiffness * 0.05)
        stretch = force / stiffness * y0[3]
        start = [0.0, 0.0, 0.0, y0[3] + stretch, y0[4], y0[3]]
        # the spool starts at the rate that keeps T = F (consistent start)
        sol = solve_ivp(lambda _t, y, dyn=dyn: dyn.derivatives(
            y, dyn.brake_payout_rate_mps(y, force)), (0.0, t_end), start, method="LSODA",
            rtol=1e-10, atol=1e-10)
        errors.append((abs(sol.y[1, -1] - ref[1]), abs(sol.y[3, -1] - ref[3])))
    assert ref[3] > 8000.0  # the gravity gradient pulled out 5.5 km against the brake
    assert errors[-1][0] < 1e-6 and errors[-1][1] < 0.01
    for coarse, fine in zip(errors, errors[1:], strict=False):  # first order in F / EA
        assert 8.0 < coarse[0] / fine[0] < 12.0 and 8.0 < coarse[1] / fine[1] < 12.0


@pytest.fixture(scope="module")
def dynamic():
    return simulate(MissionConfig(**DYNAMIC), output_interval_s=10.0)


def test_dynamic_deployment_follows_the_brake_and_swings_ahead(dynamic):
    s = dynamic.summary()
    cfg = dynamic.config
    stage1, deployed = s["stage1"], s["deployed"]
    assert stage1["reel_length_m"] == pytest.approx(cfg.deploy_stage1_length_m
                                                    - cfg.handover_length_m, abs=1e-6)
    brake = (dynamic.time_s > stage1["time_s"]) & (dynamic.time_s < deployed["time_s"])
    # the speed profile is the brake's: up to the cruise speed, far above the motor's 3 m/s
    assert dynamic.reel_rate_mps[brake].max() == pytest.approx(cfg.deploy_speed_max_mps, rel=0.02)
    assert dynamic.tension_n[brake].min() >= cfg.brake_force_min_n - 1e-6
    assert dynamic.tension_n[brake].max() <= cfg.brake_force_max_n + 1e-6
    # the fast stage carries the tether well ahead of the vertical (Coriolis, alpha < 0)
    assert math.degrees(dynamic.alpha_rad[brake].min()) < -25.0
    # the first stage stays near the vertical (within the exponential law's Coriolis angle and
    # its approach transient)
    first = dynamic.time_s < stage1["time_s"]
    assert np.max(np.abs(np.degrees(dynamic.alpha_rad[first]))) < 25.0
    assert s["status"] == "released" and s["release"]["amplitude_deg"] >= 74.5


def test_dynamic_hand_over_has_no_jump_in_the_reel_rate(dynamic):
    d = dynamic.deployed
    window = (dynamic.time_s >= d["time_s"] - 200.0) & (dynamic.time_s <= d["time_s"] + 900.0)
    rates, times = dynamic.reel_rate_mps[window], dynamic.time_s[window]
    jumps = np.abs(np.diff(rates)) / np.maximum(np.diff(times), 1e-9)
    assert np.max(jumps) < 0.02  # m/s^2: the brake's and the motor's scale, no step
    assert d["reel_rate_mps"] > 0.0


def test_sampled_dynamic_mission_agrees_with_simulate(dynamic):
    """The node suite's loop without ROS (10 Hz RK4 plant, MissionSequencer) against the
    adaptive reference: the same release to 0.01 rad and 0.5 deg."""
    from tether_deployer.flight.plant import run_sampled_mission

    sampled = run_sampled_mission(dynamic.config).summary()
    ref = dynamic.summary()
    assert sampled["status"] == "released"
    assert sampled["release"]["theta_rad"] == pytest.approx(ref["release"]["theta_rad"], abs=0.01)
    assert sampled["release"]["amplitude_deg"] == pytest.approx(ref["release"]["amplitude_deg"],
                                                                abs=0.5)


def test_reel_brake_mode_refuses_bad_forces_and_the_reduced_model():
    from tether_deployer.core.reel import Reel, ReelLimits
    from tether_deployer.flight.plant import PlantSimulator

    reel = Reel(ReelLimits(3.0, 0.05, 100.0, 60000.0))
    for bad in (-0.1, math.nan, math.inf):
        with pytest.raises(ValueError, match="brake force"):
            reel.brake(bad)
    assert not reel.braking
    with pytest.raises(ValueError, match="full model"):
        PlantSimulator(MissionConfig(model="reduced")).command_brake(0.1)


def test_dynamic_deployment_refuses_what_it_cannot_model():
    with pytest.raises(ValueError, match="model"):
        MissionConfig(model="reduced", **DYNAMIC)
    with pytest.raises(ValueError, match="tether_damping_n_s"):
        MissionConfig(tether_damping_n_s=0.0, **DYNAMIC)
    with pytest.raises(ValueError, match="release_after_librations"):
        MissionConfig(release_after_librations=2, **DYNAMIC)
    with pytest.raises(ValueError, match="deploy_stage1_length_m"):
        MissionConfig(deploy_stage1_length_m=24990.0, **DYNAMIC)
    with pytest.raises(ValueError, match="brake_force_max_n"):
        MissionConfig(brake_force_max_n=0.001, **DYNAMIC)
    with pytest.raises(ValueError, match="model"):
        simulate(MissionConfig(**DYNAMIC), "reduced")
