"""Whole missions with the core: hold, release at the vertical, both models agreeing."""

import math

import pytest

from tether_deployer.core.config import MissionConfig
from tether_deployer.flight.simulate import simulate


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
    loop (flight.plant.run_sampled_mission) and the batch integrator find it."""
    from tether_deployer.flight.plant import run_sampled_mission

    cfg = MissionConfig(model="reduced", eccentricity=0.05, orbit_radius_m=9.0e6,
                        initial_amplitude_deg=0.5, target_amplitude_deg=0.4)
    release = simulate(cfg).release
    assert abs(release["alpha_rad"]) < 1e-12 and release["alpha_rate_rad_s"] > 0.0
    sampled = run_sampled_mission(cfg).release
    assert release["time_s"] == pytest.approx(sampled["time_s"], abs=1.0)


def _swing_law_reference(cfg, model, t_stop, dt):
    """The tension along an independent integration of cfg's pumping phase (no hold): solve_ivp
    with dense output (full: LSODA, reduced: DOP853), the swing law written out, sampled every
    dt up to t_stop."""
    import numpy as np
    from scipy.integrate import solve_ivp

    from tether_deployer.core.models import make_dynamics
    from tether_deployer.mission.swing import swing_law_rate_mps

    dyn = make_dynamics(model, cfg.orbit, cfg.tether, cfg.capsule_mass_kg)

    def law(y):
        return swing_law_rate_mps(y[2], cfg.lambda_m, cfg.reel_rate_max_mps)

    y0 = dyn.initial_state(cfg.initial_true_anomaly_rad, cfg.initial_amplitude_rad, 0.0,
                           cfg.initial_length_m)
    tol = (1e-9, 1e-10) if model == "full" else (1e-12, 1e-12)
    sol = solve_ivp(lambda t, y: dyn.derivatives(y, law(y)), (0.0, t_stop), y0,
                    method="LSODA" if model == "full" else "DOP853", rtol=tol[0], atol=tol[1],
                    dense_output=True)
    states = sol.sol(np.arange(0.0, t_stop, dt)).T
    return np.array([dyn.tension_n(y, law(y), -cfg.lambda_m * dyn.derivatives(y, law(y))[2])
                     for y in states])


def test_the_summary_tension_range_is_the_trajectorys_not_the_output_grids(missions):
    """The full model's tension_max_n is the peak of the snap that the trajectory passes
    through between the 20 s samples (LSODA sampled at extra output times), not the largest of
    them (4.71 N, against 7.02 N). Against an independent integration (solve_ivp LSODA, dense
    output sampled every 0.05 s, up to the hold: the peak comes at 12,432 s, the hold at
    15,000 s): within 0.5 % (measured 7.0232 N both). The
    reduced model's tension_min_n (-0.0236 N, at 11,940 s) likewise lies between DOP853's
    steps, which give -0.0229 N: against solve_ivp DOP853 (rtol 1e-12), within 1e-5 N."""
    cfg = MissionConfig()
    full = missions["full"]
    hold = full.hold["time_s"]
    reference = _swing_law_reference(cfg, "full", hold, 0.05)
    assert full.summary()["tension_max_n"] == pytest.approx(reference.max(), rel=5e-3)
    assert full.tension_n.max() < 0.7 * reference.max()  # what the 20 s grid alone gives
    reduced = missions["reduced"]
    reference = _swing_law_reference(cfg, "reduced", reduced.hold["time_s"], 0.5)
    assert reduced.summary()["tension_min_n"] == pytest.approx(reference.min(), abs=1e-5)


@pytest.mark.parametrize("eccentricity", [0.0, 0.02])
def test_tension_range_and_slack_episodes_against_dense_samples(eccentricity):
    """The same mission with 0.5 s samples: tension_max_n not below their largest (to 1e-4:
    LSODA's first step depends on the first output time, so the two trajectories differ by
    about 3e-6 relative at the peak) and within 0.5 % of it (a 0.5 s sample can lie 0.4 % below
    the peak of the 17 s mode). e = 0: 7.0232 N both (4.71 N at 20 s); e = 0.02: 38.918 N
    against 38.902 N at 0.5 s (28.37 N at 20 s). The slack episodes (summary "slack", found
    between the 20 s samples) are the runs of zero tension of the 0.5 s samples: the same
    number, start and end within a sample, the largest slack length (reel length minus
    distance) within 0.1 m (e = 0: 9 episodes, 962 s in all, the longest 632 s, up to
    225.8 m; e = 0.02: 9, 3,702 s, 1,344 s, 3,470 m, the last one lasting to the release)."""
    import numpy as np

    cfg = MissionConfig(eccentricity=eccentricity)
    s = simulate(cfg).summary()
    dense = simulate(cfg, output_interval_s=0.5)
    largest = float(dense.tension_n.max())
    assert largest * (1.0 - 1e-4) <= s["tension_max_n"] <= largest * 1.005
    assert s["tension_min_n"] == 0.0
    slack = dense.tension_n == 0.0
    edges = np.flatnonzero(np.diff(slack.astype(int)))
    starts, ends = edges[::2] + 1, edges[1::2]
    last = len(slack) - 1
    if len(ends) < len(starts):  # slack up to the release
        ends = np.append(ends, last)
    episodes = s["slack"]["each"]
    assert s["slack"]["episodes"] == len(episodes) == len(starts) > 0
    gap = dense.reel_length_m - dense.length_m
    for episode, i, j in zip(episodes, starts, ends, strict=True):
        assert dense.time_s[i - 1] <= episode["start_s"] <= dense.time_s[i]
        if j == last:  # ends with the mission: at the release, which the grids find alike
            assert episode["end_s"] == s["release"]["time_s"]
            assert episode["end_s"] == pytest.approx(dense.time_s[j], abs=1e-2)
        else:
            assert dense.time_s[j] <= episode["end_s"] <= dense.time_s[j + 1]
        assert episode["max_slack_m"] == pytest.approx(gap[i:j + 1].max(), abs=0.1)
    assert s["slack"]["total_s"] == pytest.approx(sum(e["duration_s"] for e in episodes))
    assert s["slack"]["longest_s"] == max(e["duration_s"] for e in episodes)


@pytest.mark.parametrize("model", ["reduced", "full"])
def test_watching_the_integrators_steps_changes_no_sample_and_no_event(model, monkeypatch):
    """Watching the tension between the samples changes nothing of the mission: LSODA asked
    for extra output times (ode.integrate interpolates inside its own steps, whose sizes do not
    depend on them; the first interval is sampled on a solver of its own) and DOP853 watched
    through solout take the steps they take anyway: every sample, turning point, the hold and
    the release are the same, byte for byte, as without."""
    import numpy as np

    from tether_deployer.flight import simulate as simulate_module

    class Unwatched:
        on_internal = None

        def __init__(self, *_args):
            pass

        def finish(self, _t_end):
            return None, None

    cfg = MissionConfig()
    watched = simulate(cfg, model)
    monkeypatch.setattr(simulate_module, "_TensionTrack", Unwatched)
    plain = simulate(cfg, model)
    assert plain.tension_extremes_n is None and watched.tension_extremes_n is not None
    assert np.array_equal(watched.time_s, plain.time_s)
    assert np.array_equal(watched.states, plain.states)
    assert np.array_equal(watched.tension_n, plain.tension_n)
    assert watched.turning_points == plain.turning_points
    assert (watched.hold, watched.release) == (plain.hold, plain.release)


def test_a_deployments_slack_episodes_against_dense_samples():
    """The dynamic deployment's first 400 s (500 m ejected at rest): slack from the start to
    177.56 s, then three episodes, the last 0.30 s long (231.03 to 231.33 s), which the 2 s
    sampling of the full model's trajectory must not step over; the first 20 s are sampled on
    a solver of its own (LSODA's first step depends on the first output time). Against 0.02 s
    samples: the same episodes, each start and end within a sample, the largest slack length
    within 1 mm. The largest tension is the snap's at the end of the first episode, where the
    damping's term jumps (3.267 N; the next 0.02 s sample has 3.201 N)."""
    import numpy as np

    from tether_deployer.core.config import load

    cfg = load("config/dynamic_then_swing.yaml")
    cfg = cfg.replace(time_limit_orbits=400.0 / cfg.orbit.period_s)
    s = simulate(cfg).summary()
    dense = simulate(cfg, output_interval_s=0.02)
    assert s["status"] == dense.status == "time_limit"
    slack = dense.tension_n == 0.0
    assert slack[0] and not slack[-1]
    edges = np.flatnonzero(np.diff(slack.astype(int)))
    starts, ends = np.r_[0, edges[1::2] + 1], edges[::2]
    episodes = s["slack"]["each"]
    assert len(episodes) == len(starts) == len(ends) == 4
    assert episodes[0]["start_s"] == 0.0
    gap = dense.reel_length_m - dense.length_m
    for episode, i, j in zip(episodes, starts, ends, strict=True):
        assert dense.time_s[max(i - 1, 0)] <= episode["start_s"] <= dense.time_s[i]
        assert dense.time_s[j] <= episode["end_s"] <= dense.time_s[j + 1]
        assert episode["max_slack_m"] == pytest.approx(max(0.0, gap[i:j + 1].max()), abs=1e-3)
    assert episodes[-1]["duration_s"] < 0.5
    largest = float(dense.tension_n.max())
    assert largest < s["tension_max_n"] < largest * 1.03
    assert s["tension_max_n"] == pytest.approx(3.267, abs=1e-3)


def test_no_private_scipy_attributes():
    """Project rule: scipy's public API only (LSODA's steps are not: its samples are taken with
    ode.integrate)."""
    import inspect
    import re

    from tether_deployer.flight import simulate as simulate_module

    source = inspect.getsource(simulate_module)
    assert not re.search(r"\._integrator\b|solver\._|\._y\b|scipy[\w.]*\._", source)
