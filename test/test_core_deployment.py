"""Static deployment before the final phase and its hand-over to the swing law."""

import math

import numpy as np
import pytest

from tether_deployer.core.config import MissionConfig, load
from tether_deployer.core.deployment import equilibrium_angle_rad, handover_weight
from tether_deployer.core.simulate import simulate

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
        MissionConfig(deployment="dynamic")


def test_batch_refuses_a_deployment_rather_than_ignore_it():
    from tether_deployer.core.batch import simulate_batch

    with pytest.raises(ValueError, match="deployment"):
        simulate_batch([MissionConfig(**STATIC)])
