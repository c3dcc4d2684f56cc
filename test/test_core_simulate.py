"""Whole missions with the core: hold, release at the vertical, both models agreeing."""

import math

import pytest

from tether_deployer.core.config import MissionConfig
from tether_deployer.core.simulate import simulate


@pytest.fixture(scope="module")
def missions():
    cfg = MissionConfig()
    return {model: simulate(cfg, model) for model in ("reduced", "full")}


@pytest.mark.parametrize("model", ["reduced", "full"])
def test_mission_holds_at_target_and_releases_at_the_vertical(missions, model):
    result = missions[model]
    s = result.summary()
    assert s["status"] == "released"
    assert s["hold"]["amplitude_deg"] == pytest.approx(74.5, abs=1e-3)
    release = s["release"]
    assert abs(release["alpha_rad"]) < 1e-6  # event located on the Hermite interpolant
    assert release["alpha_rate_rad_s"] > 0.0  # the crossing that slows the capsule
    assert release["theta_rad"] > s["hold"]["theta_rad"]
    assert release["amplitude_deg"] >= 74.5
    # turning points alternate in sign and the swing grows
    signs = [math.copysign(1.0, p["alpha_deg"]) for p in s["turning_points"]]
    assert all(a != b for a, b in zip(signs[:-1], signs[1:], strict=True))
    assert abs(s["turning_points"][-1]["alpha_deg"]) > 60.0


def test_reduced_and_full_models_agree(missions):
    red, full = missions["reduced"].summary(), missions["full"].summary()
    assert full["release"]["theta_rad"] == pytest.approx(red["release"]["theta_rad"], abs=0.05)
    assert full["release"]["delta_h_m"] == pytest.approx(red["release"]["delta_h_m"], rel=0.01)


def test_swing_law_keeps_l0_plus_lambda_alpha_constant(missions):
    """dl0/dt = -lambda dalpha/dt integrates to l0 + lambda alpha = const while pumping."""
    result = missions["reduced"]
    cfg = result.config
    hold_t = result.hold["time_s"]
    pumping = result.time_s < hold_t
    invariant = result.reel_length_m[pumping] + cfg.lambda_m * result.alpha_rad[pumping]
    assert invariant.max() - invariant.min() < 1e-6 * invariant.mean()


def test_free_libration_is_released_at_the_first_crossing():
    result = simulate(MissionConfig(model="reduced", lambda_m=0.0, target_amplitude_deg=40.0,
                                    initial_length_m=30e3))
    s = result.summary()
    assert s["status"] == "released"
    # from alpha = +40 deg at rest: down to -40 deg, up through the vertical at 3/4 period
    assert s["release"]["theta_rad"] == pytest.approx(0.75 * 4.1155, rel=0.01)
    assert s["release"]["delta_h_m"] == pytest.approx(-332.8e3, rel=1e-3)


def test_time_limit_and_over_the_top_are_reported():
    assert simulate(MissionConfig(model="reduced", time_limit_orbits=0.5)).status == "time_limit"
    over = simulate(MissionConfig(model="reduced", target_amplitude_deg=89.99))
    assert over.status == "over_the_top"
    assert over.release is None


def test_the_release_is_a_crossing_of_the_vertical_not_a_turning_point_above_it():
    """On an eccentric orbit a small libration can turn (alpha_dot - -> +) while alpha > 0;
    an event function with the rate in it (g = alpha if alpha_dot > 0 else -1) jumped from -1
    to alpha there and released at t = 617 s with alpha = 0.0077 rad. The release is the rise
    of alpha through zero (mission.release.is_release_crossing): 8093.6 s here, as the sampled
    loop (core.plant.run_sampled_mission) and the batch integrator find it."""
    from tether_deployer.core.plant import run_sampled_mission

    cfg = MissionConfig(model="reduced", eccentricity=0.05, orbit_radius_m=9.0e6,
                        initial_amplitude_deg=0.5, target_amplitude_deg=0.4)
    release = simulate(cfg).release
    assert abs(release["alpha_rad"]) < 1e-12 and release["alpha_rate_rad_s"] > 0.0
    sampled = run_sampled_mission(cfg).release
    assert release["time_s"] == pytest.approx(sampled["time_s"], abs=1.0)
