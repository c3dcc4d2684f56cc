"""The bound of issue 26 (tether_deployer.optimal): its objective and dynamics bound to core,
the bound against the paper's law, and the optimal profile flown again independently."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from tether_deployer import cli
from tether_deployer.core.config import MissionConfig
from tether_deployer.core.models import ReducedDynamics
from tether_deployer.core.perigee import release_outcome
from tether_deployer.flight.simulate import simulate
from tether_deployer.optimal.bound import (
    BoundProblem,
    WarmStart,
    reduced_rhs_scaled,
    reduced_tension_scaled,
    reflight,
)
from tether_deployer.optimal.objective import perigee_radius_sym

CFG = MissionConfig(model="reduced")
ORBITS = 3.0  # the paper's law releases after 2.8 orbits at 65 to 74.5 deg
MESH = 90  # 30 intervals per orbit: each solve well under a second


@pytest.fixture(scope="module")
def problem():
    return BoundProblem(CFG, MESH)


def test_objective_is_core_perigee():
    """The CasADi objective is core.perigee's two-body perigee radius (radial velocity in)."""
    rng = np.random.default_rng(26)
    mu, r = CFG.orbit.mu_m3_s2, CFG.orbit_radius_m
    n = CFG.orbit.mean_motion_rad_s
    for _ in range(6):
        alpha = rng.uniform(-0.5, 0.5)
        alpha_rate = rng.uniform(0.0, 2.5) * n
        length = rng.uniform(5e3, 6e4)
        length_rate = rng.uniform(-3.0, 3.0)
        r_dot = rng.uniform(-20.0, 20.0)
        ours = float(perigee_radius_sym(r, r_dot, n, alpha, alpha_rate, length, length_rate,
                                        mu))
        core = release_outcome(r, r_dot, n, alpha, alpha_rate, length, length_rate, mu)
        assert ours == pytest.approx(core.perigee_radius_m, rel=1e-12, abs=1e-4)


def test_scaled_dynamics_are_core_reduced_model():
    """The collocation's equations and tension are ReducedDynamics' (circular orbit)."""
    dyn = ReducedDynamics(CFG.orbit, CFG.capsule_mass_kg)
    n, l_s = CFG.orbit.mean_motion_rad_s, CFG.initial_length_m
    x, a = ca.SX.sym("x", 4), ca.SX.sym("a")
    f = ca.Function("f", [x, a], [reduced_rhs_scaled(x, a), reduced_tension_scaled(x, a)])
    rng = np.random.default_rng(7)
    for _ in range(6):
        alpha, rate = rng.uniform(-1.4, 1.4), rng.uniform(-2e-3, 2e-3)
        length, v, accel = rng.uniform(1e3, 6e4), rng.uniform(-3, 3), rng.uniform(-0.05, 0.05)
        y = [0.3, alpha, rate, length]
        dx, tension = f([alpha, rate / n, length / l_s, v / (n * l_s)], accel / (n * n * l_s))
        core = dyn.derivatives(y, v)
        dx = np.asarray(dx).ravel()
        assert dx[1] * n * n == pytest.approx(core[2], rel=1e-12, abs=1e-18)
        assert dx[2] * n * l_s == pytest.approx(v, rel=1e-12)
        assert float(tension) * CFG.capsule_mass_kg * n * n * l_s == pytest.approx(
            dyn.tension_n(y, v, accel), rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("target_deg", [55.0, 65.0, 74.5])
def test_bound_beats_the_paper_law(problem, target_deg):
    """With tension >= 0 the bound equals or beats the paper's law (flight.simulate, reduced) at
    each target, within the time the law takes (rounded up to the 3 orbits allowed here);
    tolerance 3 km, the mesh's error at 30 intervals per orbit (docs/studies/bound.md: 1.2 to
    2.9 km below the mesh limit)."""
    law = simulate(replace(CFG, target_amplitude_deg=target_deg))
    law_dh = law.release["delta_h_two_body_m"]
    orbits = max(ORBITS, law.release["time_s"] / CFG.orbit.period_s)
    result = problem.bound(0.0, CFG.reel_length_max_m, orbits,
                           [WarmStart(f"law {target_deg:g}", CFG.lambda_m, target_deg)])
    best = result.best
    assert best is not None, [s.status for s in result.solutions]
    assert best.delta_h_two_body_m <= law_dh + 3e3, (best.delta_h_two_body_m, law_dh)
    assert best.tension_min_n >= -1e-6


def test_optimal_profile_reflown(problem):
    """The optimum at tension >= 0.15 N, length <= 30 km, flown again by solve_ivp of core's
    ReducedDynamics with the profile interpolated: it reaches the vertical rising at the
    solution's final time (1 s), with the same dh (0.5 km), the floor kept between the
    collocation points within 0.03 N, and the reel within its length limits up to the overshoot
    a quadratic l0 can make between the points of an interval h (a_max h^2 / 8, 200 m here;
    4.8 m measured)."""
    cap = 30000.0
    result = problem.bound(0.15, cap, ORBITS, [WarmStart("2 librations", 500.0, 85.0, 2)])
    best = result.best
    assert best is not None
    assert best.tension_min_n >= 0.15 - 1e-6
    assert np.all(np.abs(best.reel_rate_mps) <= CFG.reel_rate_max_mps + 1e-9)
    assert np.all(np.abs(best.reel_accel_mps2) <= CFG.reel_accel_max_mps2 + 1e-9)
    check = reflight(CFG, best)
    assert check.released
    assert check.release_time_s == pytest.approx(best.final_time_s, abs=1.0)
    assert check.delta_h_two_body_m == pytest.approx(best.delta_h_two_body_m, abs=500.0)
    assert check.tension_min_n >= 0.15 - 0.03
    overshoot = CFG.reel_accel_max_mps2 * (best.final_time_s / MESH) ** 2 / 8.0
    assert CFG.reel_length_min_m - overshoot <= check.reel_length_min_m
    assert check.reel_length_max_m <= cap + overshoot
    assert abs(check.alpha_release_rad) < 1e-9


def test_tension_floor_costs_drop(problem):
    """A higher floor can only shrink the drop, and the length cap binds: a real trade."""
    warm = [WarmStart("2 librations", 500.0, 85.0, 2)]
    free = problem.bound(0.0, 30000.0, ORBITS, warm).best
    floored = problem.bound(0.3, 30000.0, ORBITS, warm).best
    capped = problem.bound(0.0, 26400.0, ORBITS, warm).best
    assert free.delta_h_two_body_m < floored.delta_h_two_body_m - 10e3
    assert free.delta_h_two_body_m < capped.delta_h_two_body_m - 10e3
    assert capped.reel_length_m.max() <= 26400.0 + 1e-6


def test_cli_bound_json_and_bad_flag(capsys):
    assert cli.main(["bound", "--orbits", "2", "--mesh", "40", "--length-cap-m", "30000",
                     "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["feasible"] and out["intervals"] == 40
    assert out["delta_h_two_body_m"] == out["best"]["delta_h_two_body_m"] < -300e3
    assert math.isclose(out["reflight"]["delta_h_two_body_m"], out["delta_h_two_body_m"],
                        abs_tol=2e3)
    for flag, value in (("--tension-min-n", "-1"), ("--orbits", "0"), ("--mesh", "2"),
                        ("--length-cap-m", "1000")):
        assert cli.main(["bound", flag, value]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and flag in err[0], (flag, err)


def test_full_model_bound_agrees_with_reduced():
    """On the full model (elastic tether, two more states) the bound is the reduced one's within
    0.1 km (the stretch is about 0.5 m), and the full re-flight (LSODA of FullDynamics) gives
    the same dh within 0.1 km and stays taut; its tension dips below the floor between the
    collocation points (the 17 s axial mode, rung by the acceleration's steps, is far below
    this mesh's 170 s: the docs give the dip)."""
    cfg = MissionConfig(model="full")
    warm = [WarmStart("2 librations", 500.0, 85.0, 2)]
    full = BoundProblem(cfg, 60, model="full").bound(0.15, 30000.0, 2.2, warm).best
    reduced = BoundProblem(cfg, 60).bound(0.15, 30000.0, 2.2, warm).best
    assert full is not None and reduced is not None
    assert full.delta_h_two_body_m == pytest.approx(reduced.delta_h_two_body_m, abs=100.0)
    assert full.tension_min_n >= 0.15 - 1e-6
    check = reflight(cfg, full, model="full")
    assert check.released
    assert check.delta_h_two_body_m == pytest.approx(full.delta_h_two_body_m, abs=100.0)
    assert check.tension_min_n > 0.0


def test_no_profile_keeps_half_a_newton():
    """From 40 deg at 25 km (0.359 N at rest) no reel profile keeps the tension above about
    0.31 N over the first quarter orbit, so a 0.5 N floor is infeasible for any time allowed;
    the 0.3 N floor of the grid is not."""
    problem = BoundProblem(CFG, 40)
    floor, status = problem.max_floor_n(0.25 * CFG.orbit.period_s)
    assert status == "Solve_Succeeded"
    assert 0.3 < floor < 0.33


def test_the_study_table_prints_the_bound_to_the_km_its_mesh_supports():
    """The grid's mesh (60 intervals per orbit) is within about 1 km of its limit (the mesh
    study): its table prints whole km, not tenths (before: -385.1)."""
    from tether_deployer.reports.bound_study import bound_table

    grid = [{"orbits": 3.0, "length_cap_m": 30000.0, "tension_min_n": 0.1,
             "best": {"librations": 2}, "delta_h_two_body_m": -385123.0},
            {"orbits": 3.0, "length_cap_m": 30000.0, "tension_min_n": 0.5, "best": None,
             "delta_h_two_body_m": None}]
    table = bound_table(grid, [0.1, 0.5], [30000.0], [3.0])
    assert "| 3 | 30 | -385 (2 lib) | infeasible |" in table
