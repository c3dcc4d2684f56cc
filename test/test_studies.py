"""Trade studies: the perturbation hooks of the sampled loop, and the tether-length claim."""

import math
import random

import pytest

from tether_deployer.core.config import MissionConfig
from tether_deployer.flight.plant import run_sampled_mission
from tether_deployer.reports.studies import length_for_perigee_change

CFG = MissionConfig(model="reduced", control_rate_hz=1.0)


def test_command_delay_of_one_period_barely_moves_the_release():
    nominal = run_sampled_mission(CFG).summary()["release"]
    delayed = run_sampled_mission(CFG, delay_steps=1).summary()["release"]
    assert delayed["theta_rad"] == pytest.approx(nominal["theta_rad"], abs=0.01)
    assert delayed["amplitude_deg"] == pytest.approx(nominal["amplitude_deg"], abs=0.5)


def test_noisy_rate_trips_the_amplitude_estimate_early():
    omega = CFG.orbit.mean_motion_rad_s
    rng = random.Random(1)

    def measure(alpha, alpha_rate, _amplitude):
        rate = alpha_rate + rng.gauss(0.0, 1e-4)
        x = math.sin(alpha) ** 2 + (rate / omega) ** 2 / 3.0
        return alpha, rate, math.asin(math.sqrt(min(1.0, x)))

    nominal = run_sampled_mission(CFG).summary()
    noisy = run_sampled_mission(CFG, measure=measure).summary()
    assert noisy["status"] == "released"
    assert noisy["orbits"] < nominal["orbits"]
    assert noisy["release"]["amplitude_deg"] < nominal["release"]["amplitude_deg"] - 5.0


def test_swing_law_saves_about_5_km_of_tether_against_yes2():
    _text, data = length_for_perigee_change(-330e3)
    saved = data["free_40_deg_m"] - data["swing_lambda_750_m"]["release_m"]
    assert 4e3 < saved < 6e3  # the paper: about 5 km


def test_deployment_study_compares_the_three_configs(tmp_path):
    from tether_deployer.reports.studies import deployment_study

    text, data = deployment_study(tmp_path)
    assert (tmp_path / "deployment.png").stat().st_size > 10_000
    none, static, dynamic = (data[name] for name in data)
    assert none["deployed"] is None and static["stage1"] is None and dynamic["stage1"]
    # the brake stage pays out far beyond the motor's limit and swings the tether ahead
    assert dynamic["fastest_mps"] > 2.0 * 3.0 and dynamic["ahead_deg"] > 25.0
    # it leaves a larger swing than the static law, so the final phase is shorter
    assert dynamic["deployed"]["amplitude_deg"] > 3.0 * static["deployed"]["amplitude_deg"]
    assert dynamic["orbits"] < static["orbits"]
    for case in data.values():
        assert case["release"]["amplitude_deg"] >= 74.5 and "|" in text
