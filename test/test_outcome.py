"""The perigee release rule (mission.outcome) and its prediction (core.prediction)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from scipy.special import ellipk

from tether_deployer.core.config import MissionConfig
from tether_deployer.core.config import load as load_config
from tether_deployer.core.perigee import free_libration_release
from tether_deployer.core.prediction import crossings_ahead, next_crossing, predicted_release
from tether_deployer.flight.plant import run_sampled_mission
from tether_deployer.flight.simulate import simulate
from tether_deployer.mission.outcome import (
    PerigeeRule,
    crossing_perigee_m,
    nearest_index,
    perigee_reached,
)

CONFIG = Path(__file__).resolve().parents[1] / "config"
TARGET_M = -72000.0


@pytest.mark.parametrize("amplitude_deg", [20.0, 40.0, 75.0])
def test_prediction_against_the_free_libration_in_closed_form(amplitude_deg):
    """Circular orbit, reel held, from the turning point at -alpha_m: the crossing comes a
    quarter period later, (1 / nu n) K(sin^2 alpha_m), with alpha_dot = sqrt(3) n sin(alpha_m)
    (the energy integral); the perigee is core.perigee.free_libration_release's."""
    cfg = MissionConfig()
    orbit, amp = cfg.orbit, math.radians(amplitude_deg)
    n = orbit.mean_motion_rad_s
    dt, _theta, rate = next_crossing(orbit, 0.0, -amp, 0.0, 25000.0, orbit.period_s)
    assert dt == pytest.approx(ellipk(math.sin(amp) ** 2) / (math.sqrt(3.0) * n), abs=0.05)
    assert rate == pytest.approx(math.sqrt(3.0) * n * math.sin(amp), rel=1e-7)
    got = predicted_release(orbit, 0.0, -amp, 0.0, 25000.0).perigee_altitude_m
    ref = free_libration_release(25000.0, amp, cfg.orbit_radius_m).perigee_altitude_m
    assert got == pytest.approx(ref, abs=1.0)


def test_no_crossing_ahead_never_arms():
    cfg = MissionConfig()
    assert predicted_release(cfg.orbit, 0.0, -0.5, 0.0, 25000.0, horizon_s=60.0) is None
    rule = PerigeeRule(cfg.orbit, 1e9, cfg.target_amplitude_rad)
    assert rule.update(0.0, 0.0, -0.5, 0.0, 25000.0) is True  # any perigee is below 1e9 m
    rule = PerigeeRule(cfg.orbit, TARGET_M, cfg.target_amplitude_rad, period_s=10.0)
    assert rule.update(0.0, 0.0, -0.1, 0.0, 25000.0) is False  # 6 deg: a shallow swing
    assert perigee_reached(TARGET_M, TARGET_M) and not perigee_reached(TARGET_M + 1, TARGET_M)


@pytest.mark.parametrize("e", [0.01, 0.02])
def test_eccentric_orbits_the_perigee_rule_enters_where_the_amplitude_rule_misses(e):
    """The amplitude rule (study 3): e = 0.01 releases at 62.5 deg, 20 km short of the
    circular mission's perigee; e = 0.02 releases with the capsule below the entry interface
    (no entry). The perigee rule releases at a crossing whose perigee is at the target or
    lower, from above the entry interface, and the entry is reported."""
    base = MissionConfig(eccentricity=e)
    amplitude = simulate(base).summary()["release"]
    perigee = simulate(base.replace(release_rule="perigee", target_perigee_altitude_m=TARGET_M,
                                    target_amplitude_deg=80.0)).summary()
    assert perigee["status"] == "released"
    release = perigee["release"]
    # the nearest crossing within the horizon (issue 22), not the first past the target
    assert abs(release["perigee_altitude_m"] - TARGET_M) <= 45e3
    assert release["entry"] is not None and release["entry"]["flight_path_angle_rad"] < 0.0
    if e == 0.01:
        assert amplitude["perigee_altitude_m"] > TARGET_M + 15e3
    else:
        assert amplitude["entry"] is None


def test_circular_orbit_the_perigee_rule_reaches_the_nominal_perigee_with_less_swing():
    """On e = 0 a target of the nominal mission's perigee arms earlier in the same libration
    and releases at the same crossing at 65 deg instead of 75 deg: the tether is 0.8 km longer
    there (the amplitude rule ignores the length)."""
    nominal = simulate(MissionConfig()).summary()
    rule = simulate(MissionConfig(release_rule="perigee", target_perigee_altitude_m=TARGET_M,
                                  target_amplitude_deg=80.0)).summary()
    assert rule["release"]["perigee_altitude_m"] == pytest.approx(TARGET_M, abs=500.0)
    assert rule["release"]["time_s"] == pytest.approx(nominal["release"]["time_s"], abs=100.0)
    assert rule["hold"]["time_s"] < nominal["hold"]["time_s"] - 600.0
    assert rule["release"]["amplitude_deg"] < nominal["release"]["amplitude_deg"] - 5.0
    assert rule["release"]["length_m"] > nominal["release"]["length_m"] + 500.0


def test_sampled_loop_and_the_continuous_reference_release_at_the_same_crossing():
    cfg = load_config(CONFIG / "eccentric.yaml").replace(control_rate_hz=1.0,
                                                         eccentricity=0.01)
    continuous = simulate(cfg).summary()["release"]
    sampled = run_sampled_mission(cfg).summary()["release"]
    assert sampled["time_s"] == pytest.approx(continuous["time_s"], abs=10.0)
    assert sampled["perigee_altitude_m"] == pytest.approx(continuous["perigee_altitude_m"],
                                                          abs=500.0)


def test_eccentric_config_releases_by_the_perigee_rule_and_enters():
    cfg = load_config(CONFIG / "eccentric.yaml")
    assert (cfg.eccentricity, cfg.release_rule) == (0.02, "perigee")
    release = simulate(cfg).summary()["release"]
    assert abs(release["perigee_altitude_m"] - cfg.target_perigee_altitude_m) < 45e3
    assert release["entry"]["altitude_m"] == 120e3


def test_eccentric_perigee_rule_releases_at_the_crossing_nearest_the_target():
    """config/eccentric.yaml: the first crossing flown with a forced release (the amplitude
    rule, holding and armed at the start) gives -130 km; the perigee rule releases at the
    crossing whose predicted perigee (reel held, crossings within two orbits of the start) is
    nearest the target, and its flown perigee is nearer the target than the first's."""
    cfg = load_config(CONFIG / "eccentric.yaml")
    first = simulate(cfg.replace(release_rule="amplitude", target_amplitude_deg=40.0)
                     ).summary()["release"]
    ahead = crossings_ahead(cfg.orbit, 0.0, cfg.initial_amplitude_rad, 0.0,
                            cfg.initial_length_m, 2.0 * cfg.orbit.period_s)
    perigees = [crossing_perigee_m(cfg.orbit, c, cfg.initial_length_m) for c in ahead]
    k = nearest_index(perigees, cfg.target_perigee_altitude_m)
    assert k > 0 and first["time_s"] == pytest.approx(ahead[0][0], abs=5.0)
    got = simulate(cfg).summary()["release"]
    assert got["time_s"] == pytest.approx(ahead[k][0], abs=10.0)
    target = cfg.target_perigee_altitude_m
    assert abs(got["perigee_altitude_m"] - target) < abs(first["perigee_altitude_m"] - target)
    assert got["perigee_altitude_m"] == pytest.approx(perigees[k], abs=5e3)
