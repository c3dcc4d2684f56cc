"""The batch integrator: the same missions as simulate(cfg, "reduced"), many at once.

Its vectorised forms are bound to the scalar rules one by one in test_batch_bindings.py."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tether_deployer.core import models
from tether_deployer.core.averaging import amplitude_estimate_rad
from tether_deployer.core.config import MissionConfig
from tether_deployer.core.reel import braking_rate_mps
from tether_deployer.flight import batch
from tether_deployer.flight.simulate import simulate
from tether_deployer.mission.swing import swing_law_rate_mps

TOL_RAD = 1e-6


# Missions whose events simulate locates to its integration's accuracy (no hold inside a step):
# the free libration armed from the start, arming after N librations while pumping (eccentric),
# and the time limit.
EXACT = {
    "free libration, held from the start": MissionConfig(
        lambda_m=0.0, target_amplitude_deg=40.0, initial_length_m=30e3),
    "free libration, eccentric": MissionConfig(
        lambda_m=0.0, target_amplitude_deg=35.0, initial_amplitude_deg=35.0, eccentricity=0.03,
        orbit_radius_m=7000e3, initial_true_anomaly_deg=40.0),
    "armed after 2 librations, eccentric": MissionConfig(
        target_amplitude_deg=89.0, release_after_librations=2, eccentricity=0.03,
        orbit_radius_m=7000e3, lambda_m=400.0),
    "time limit": MissionConfig(time_limit_orbits=0.5),
}


@pytest.fixture(scope="module")
def exact():
    cfgs = list(EXACT.values())
    return batch.simulate_batch(cfgs, workers=1), [simulate(c, "reduced") for c in cfgs]


@pytest.mark.parametrize("i, name", list(enumerate(EXACT)))
def test_batch_matches_simulate(exact, i, name):
    result, sims = exact
    sim = sims[i].summary()
    assert result.status[i] == sim["status"], name
    assert result.turning_points[i] == len(sim["turning_points"])
    assert result.orbits[i] == pytest.approx(sim["orbits"], abs=TOL_RAD)
    if sim["release"] is None:
        assert math.isnan(result.release_theta_rad[i])
        return
    rel = sim["release"]
    assert abs(result.release_theta_rad[i] - rel["theta_rad"]) < TOL_RAD
    assert abs(math.radians(result.release_amplitude_deg[i] - rel["amplitude_deg"])) < TOL_RAD
    assert result.release_time_s[i] == pytest.approx(rel["time_s"], abs=1e-3)
    assert result.release_length_m[i] == pytest.approx(rel["length_m"], abs=1e-3)
    assert result.delta_h_m[i] == pytest.approx(rel["delta_h_m"], abs=0.01)
    assert result.perigee_altitude_m[i] == pytest.approx(rel["perigee_altitude_m"], abs=0.01)


def test_statuses_cover_the_cases(exact):
    assert set(exact[0].status) == {"released", "time_limit"}


def reference(cfg: MissionConfig, rtol: float = 1e-12) -> dict:
    """A mission with a hold by solve_ivp DOP853 and terminal events: pump until the amplitude
    estimate reaches the target, then brake until the release crossing or over the top."""
    orbit = cfg.orbit
    dyn = models.ReducedDynamics(orbit, cfg.capsule_mass_kg)

    def amplitude(y):
        return amplitude_estimate_rad(y[1], y[2], orbit.radius_m(y[0]), orbit.mu_m3_s2)

    def hold(_t, y):
        return amplitude(y) - cfg.target_amplitude_rad

    def crossing(_t, y):
        return y[1]

    def over(_t, y):
        return abs(y[1]) - 0.5 * math.pi

    for fn in (hold, crossing, over):
        fn.terminal, fn.direction = True, 1.0
    kw = {"method": "DOP853", "rtol": rtol, "atol": rtol * 1e-2}
    t_end = cfg.time_limit_orbits * orbit.period_s
    y0 = [cfg.initial_true_anomaly_rad, cfg.initial_amplitude_rad, 0.0, cfg.initial_length_m]
    sol = solve_ivp(lambda _t, y: dyn.derivatives(y, swing_law_rate_mps(
        y[2], cfg.lambda_m, cfg.reel_rate_max_mps)), (0.0, t_end), y0, events=hold, **kw)
    t_hold, y_hold = sol.t_events[0][0], sol.y_events[0][0]
    rate = swing_law_rate_mps(y_hold[2], cfg.lambda_m, cfg.reel_rate_max_mps)
    sol = solve_ivp(lambda t, y: dyn.derivatives(y, braking_rate_mps(
        rate, cfg.reel_accel_max_mps2, t - t_hold)), (t_hold, t_end), y_hold,
        events=[crossing, over], **kw)
    released = sol.t_events[0].size > 0
    y = sol.y_events[0 if released else 1][0]
    return {"status": "released" if released else "over_the_top", "hold_theta": y_hold[0],
            "end_theta": y[0], "amplitude": amplitude(y)}


# Missions with a hold (and a switch of the law inside a step): checked against a tight DOP853
# reference and against simulate, whose terminal events are Newton-refined on the integrated
# trajectory.
HOLDS = {
    "the paper's mission": MissionConfig(),
    "eccentric": MissionConfig(eccentricity=0.02, initial_true_anomaly_deg=30.0, lambda_m=600.0),
    "rate limit reached": MissionConfig(reel_rate_max_mps=0.8),
    "over the top": MissionConfig(target_amplitude_deg=89.99),
}


@pytest.fixture(scope="module")
def holds():
    cfgs = list(HOLDS.values())
    return (batch.simulate_batch(cfgs, workers=1), [simulate(c, "reduced") for c in cfgs],
            [reference(c) for c in cfgs])


@pytest.mark.parametrize("i, name", list(enumerate(HOLDS)))
def test_hold_missions_match_a_tight_reference(holds, i, name):
    result, sims, refs = holds
    cfg = result.configs[i]
    sim = sims[i].summary()
    ref = refs[i]
    assert result.status[i] == sim["status"] == ref["status"], name
    assert result.hold_amplitude_deg[i] == pytest.approx(cfg.target_amplitude_deg, abs=1e-6)
    assert abs(result.hold_theta_rad[i] - ref["hold_theta"]) < TOL_RAD
    assert abs(result.end_theta_rad[i] - ref["end_theta"]) < TOL_RAD
    assert result.turning_points[i] == len(sim["turning_points"])
    assert abs(result.end_theta_rad[i] - sims[i].theta_rad[-1]) < TOL_RAD
    if ref["status"] == "released":
        assert result.release_theta_rad[i] == result.end_theta_rad[i]
        assert abs(math.radians(result.release_amplitude_deg[i]) - ref["amplitude"]) < TOL_RAD
        assert abs(math.radians(result.release_amplitude_deg[i]
                                - sim["release"]["amplitude_deg"])) < TOL_RAD


def test_the_rate_limit_is_reached(holds):
    """The clamped mission really runs into the limit (otherwise the case tests nothing)."""
    result, sims, _ = holds
    i = list(HOLDS).index("rate limit reached")
    assert np.max(np.abs(sims[i].reel_rate_mps)) == pytest.approx(0.8)
    assert result.orbits[i] > result.orbits[0]  # pumps more slowly than the paper's mission


def test_parts_and_processes_give_the_same_results(monkeypatch):
    cfgs = batch.missions(MissionConfig(), {"lambda_m": [300, 400, 500, 600, 700, 750],
                                            "initial_amplitude_deg": [50, 45, 40, 35, 30, 25]})
    one = batch.simulate_batch(cfgs, workers=1)
    two = batch.simulate_batch(cfgs, workers=2)
    monkeypatch.setattr(batch, "CHUNK_MISSIONS", 4)  # two parts, one after the other
    parts = batch.simulate_batch(cfgs, workers=1)
    for other in (two, parts):
        assert other.configs == cfgs
        assert other.status.tolist() == one.status.tolist()
        assert other.release_theta_rad == pytest.approx(one.release_theta_rad, abs=1e-12)
    # a mission alone gives what it gives among others (frozen once released, own clock)
    alone = batch.simulate_batch(cfgs[3:4])
    assert alone.release_theta_rad[0] == pytest.approx(one.release_theta_rad[3], abs=1e-12)
    assert len(set(one.release_theta_rad.round(3))) == 6


@pytest.mark.parametrize("columns, names", [
    ({"bogus_key": [1.0]}, "bogus_key"),
    ({"lambda_m": [300.0, -1.0]}, "lambda_m"),
    ({"initial_amplitude_deg": ["forty"]}, "initial_amplitude_deg"),
    ({"release_after_librations": [1.5]}, "release_after_librations"),
    ({"initial_length_m": [70000.0]}, "initial_length_m"),
    ({"lambda_m": 300.0}, "lambda_m"),
    ({"lambda_m": [300.0, 400.0], "initial_amplitude_deg": [30.0]}, "lengths"),
])
def test_bad_keys_and_values_are_refused_naming_them(columns, names):
    with pytest.raises(ValueError, match=names):
        batch.simulate_batch(MissionConfig(), columns)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="step_s"):
        batch.simulate_batch([MissionConfig()], step_s=0.0)
    with pytest.raises(ValueError, match="mission 1"):
        batch.simulate_batch([MissionConfig(), {"lambda_m": 3.0}])
    with pytest.raises(ValueError, match="no missions"):
        batch.simulate_batch([])


def test_the_release_waits_for_a_crossing_of_the_vertical():
    """mission.release.is_release_crossing: alpha from < 0 to >= 0 with alpha_dot > 0. On an
    eccentric orbit a small libration turns above the vertical (alpha_dot from < 0 to > 0 at
    alpha ~ +0.44 deg, 617 s in); the batch used to release there (its event function jumps
    from -1 to alpha > 0). Now it releases at the first upward zero of alpha, which a tight
    DOP853 reference finds as a direction +1 event of alpha (reel at rest: held from the start,
    lambda 0)."""
    cfg = MissionConfig(lambda_m=0.0, eccentricity=0.05, orbit_radius_m=9000e3,
                        initial_amplitude_deg=0.5, target_amplitude_deg=0.5, time_limit_orbits=3)
    result = batch.simulate_batch([cfg], workers=1)
    assert result.hold_time_s[0] == 0.0 and result.status[0] == "released"
    dyn = models.ReducedDynamics(cfg.orbit, cfg.capsule_mass_kg)

    def upward(_t, y):
        return y[1]

    upward.terminal, upward.direction = True, 1.0
    y0 = [cfg.initial_true_anomaly_rad, cfg.initial_amplitude_rad, 0.0, cfg.initial_length_m]
    sol = solve_ivp(lambda _t, y: dyn.derivatives(y, 0.0), (0.0, 3 * cfg.orbit.period_s), y0,
                    method="DOP853", rtol=1e-12, atol=1e-14, events=upward)
    t_ref, y_ref = sol.t_events[0][0], sol.y_events[0][0]
    assert t_ref > 8000.0  # not the turning point above the vertical
    assert abs(result.release_alpha_rad[0]) < 1e-12 and result.release_alpha_rate_rad_s[0] > 0.0
    assert result.release_time_s[0] == pytest.approx(t_ref, abs=1e-3)
    assert abs(result.release_theta_rad[0] - y_ref[0]) < TOL_RAD
    assert result.turning_points[0] == 3
