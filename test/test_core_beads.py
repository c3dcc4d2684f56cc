"""The lumped-mass tether (core.beads) against independent references: its numpy form, the
exact-gravity full model in the massless limit, the rigid body's libration frequencies
(sqrt(3) n in the plane, 2 n out of it), the Jacobi integral, and the mesh's conservation of
mass and momentum."""

import math

import numpy as np
import pytest

from tether_deployer.core.beads import BeadsDynamics, node_count
from tether_deployer.core.beads_kernel import beads_jacobian
from tether_deployer.core.config import MissionConfig
from tether_deployer.core.fidelity import dynamics_for
from tether_deployer.flight.simulate import simulate


def _beads(**changes):
    return dynamics_for(MissionConfig(model="beads", **changes))


def _state(dyn, alpha=0.7, length=25600.0, seed=1):
    y = np.array(dyn.initial_state(0.3, alpha, 1e-4, length))
    y[11:] += np.random.default_rng(seed).normal(0.0, 1.0, len(y) - 11)
    y[4] = 0.2
    return y


@pytest.mark.parametrize("changes", [
    {}, {"gravity": "exact_j2", "mother_mass_kg": 100.0, "initial_out_of_plane_deg": 10.0,
         "initial_out_of_plane_rate_deg_s": 0.01}, {"tether_segments": 1}])
def test_compiled_kernel_equals_the_numpy_form(changes):
    dyn = _beads(**changes)
    y = _state(dyn, length=25000.0 * 1.3 if changes.get("tether_segments") == 1 else 25600.0)
    fast, slow = dyn.derivatives(y, 0.7), dyn.derivatives_numpy(y, 0.7)
    assert np.allclose(fast, slow, rtol=1e-11, atol=1e-14 * np.max(np.abs(slow)))


@pytest.mark.parametrize("gravity", ["exact", "exact_j2"])
def test_one_massless_segment_is_the_exact_full_model(gravity):
    """In the plane; with J2 at 62.9 deg too (issue 22: one field, the same polar axis)."""
    cfg = MissionConfig(model="beads", tether_segments=1, tether_linear_density_kg_m=0.0,
                        gravity=gravity, initial_argument_of_latitude_deg=30.0)
    beads = dynamics_for(cfg)
    full = dynamics_for(cfg.replace(model="full"))
    yb, yf = beads.initial_state(0.0, 0.7, 1e-4, 25e3), full.initial_state(0.0, 0.7, 1e-4, 25e3)
    yb[4] = yf[4] = 0.3
    assert np.allclose(beads.derivatives(yb, 1.0)[:9], full.derivatives(yf, 1.0), rtol=1e-12,
                       atol=1e-18)


def _free(dyn, y, t_end, h=1.0):
    out = [np.asarray(y, float)]
    for _ in range(int(round(t_end / h))):
        out.append(dyn.advance(out[-1], 0.0, h))
    return np.array([row[:11] for row in out])


def test_the_tether_mass_going_to_zero_tends_to_the_full_model():
    """A free libration of 1,500 s (N = 4, no reeling): the difference in alpha from the
    massless full model at exact gravity falls in proportion to the tether's mass."""
    full = dynamics_for(MissionConfig(gravity="exact", tether_damping_n_s=1e4))
    y_full = np.array(full.initial_state(0.0, 0.7, 0.0, 25e3))
    from scipy.integrate import solve_ivp
    ref = solve_ivp(lambda _t, y: full.derivatives(y, 0.0), (0, 1500.0), y_full,
                    t_eval=np.arange(0.0, 1500.1, 1.0), rtol=1e-10, atol=1e-9, method="LSODA").y
    errors = []
    for rho in (1e-4, 1e-5):
        dyn = _beads(tether_segments=4, tether_linear_density_kg_m=rho)
        run = _free(dyn, dyn.initial_state(0.0, 0.7, 0.0, 25e3), 1500.0)
        errors.append(np.max(np.abs(run[:, 1] - ref[1])))
    assert errors[0] < 2e-3  # rad, with 10 % of the capsule's mass in the tether
    assert errors[1] < errors[0] / 5.0


def _crossing_periods(t, x):
    """Periods from the upward zero crossings of x(t) (linear interpolation)."""
    idx = np.nonzero((x[:-1] < 0.0) & (x[1:] >= 0.0))[0]
    times = t[idx] - x[idx] * (t[idx + 1] - t[idx]) / (x[idx + 1] - x[idx])
    return np.diff(times)


def test_stiff_tether_librates_at_sqrt3_n_in_plane_and_2n_out_of_plane():
    """A rigid slender body librates at sqrt(3) n in the orbit plane and 2 n out of it, whatever
    its mass distribution, to first order in l/R: the realistic tether mass (N = 4), 20 times
    stiffer than Dyneema, small angles (2 deg), no reeling. The mean frequency over two orbits
    within 1.5 l/R (measured: +0.33 % and +0.31 % at l/R = 0.38 %; at 5 km +0.04 % and +0.09 %);
    single periods scatter by a few 1e-3 (the tether's transverse modes beat with it)."""
    dyn = _beads(tether_segments=4, tether_stiffness_n=4e5, tether_damping_n_s=2e4,
                 initial_out_of_plane_deg=2.0, initial_amplitude_deg=2.0)
    n = dyn.orbit.mean_motion_rad_s
    y0 = dyn.initial_state(0.0, math.radians(2.0), 0.0, 25e3)
    run = _free(dyn, y0, 2.2 * dyn.orbit.period_s, h=2.0)
    t = 2.0 * np.arange(len(run))
    in_plane = _crossing_periods(t, run[:, 1])
    out_of_plane = _crossing_periods(t, run[:, 9])
    assert len(in_plane) >= 2 and len(out_of_plane) >= 3
    l_over_r = 25e3 / dyn.orbit.semi_major_axis_m
    assert 2.0 * math.pi / np.mean(in_plane) == pytest.approx(math.sqrt(3.0) * n,
                                                             rel=1.5 * l_over_r)
    assert 2.0 * math.pi / np.mean(out_of_plane) == pytest.approx(2.0 * n, rel=1.5 * l_over_r)
    assert abs(2.0 * math.pi / np.mean(in_plane) / (2.0 * n) - 1.0) > 0.1  # two distinct modes


def test_jacobi_integral_is_conserved_without_damping_and_reeling():
    """Circular orbit, the mother infinitely heavy (at rest in the orbital frame), no damping,
    no reeling: J = sum m (|v|^2 / 2 - n^2 (X^2 + Y^2) / 2 - mu / |R|) + elastic energy is
    conserved (X, Y from the Earth's centre, v in the rotating frame). Over an orbit at N = 5
    to 1e-6 of the libration's energy scale m n^2 l^2 (measured 3.4e-7, a monotone loss: RK4
    near its stability limit damps the fastest axial modes a little; 2e-12 of J itself)."""
    dyn = _beads(tether_segments=5, tether_damping_n_s=0.0, initial_out_of_plane_deg=5.0)
    n, mu = dyn.orbit.mean_motion_rad_s, dyn.orbit.mu_m3_s2
    y0 = np.array(dyn.initial_state(0.0, 0.6, 2e-4, 25e3))
    ys = [y0]
    for _ in range(54):
        ys.append(dyn.advance(ys[-1], 0.0, 100.0))

    def jacobi(y):
        pos, vel = dyn.nodes(y)
        pos, vel = pos[1:], vel[1:]
        earth = pos + np.array([y[6], 0.0, 0.0])
        m = dyn.masses(y)
        kinetic = 0.5 * m @ np.einsum("ij,ij->i", vel, vel)
        potential = m @ (-0.5 * n * n * (earth[:, 0] ** 2 + earth[:, 1] ** 2)
                         - mu / np.linalg.norm(earth, axis=1))
        _t, _u, lengths = dyn.segment_tensions(y, 0.0)
        rest = dyn.rest_lengths(y)
        stretch = np.maximum(lengths - rest, 0.0)
        return kinetic + potential + 0.5 * dyn.stiffness_n * np.sum(stretch**2 / rest)

    j = np.array([jacobi(y) for y in ys])
    scale = 6.0 * n * n * 25e3**2
    assert np.ptp([y[1] for y in ys]) > 0.5  # it librated
    assert np.max(np.abs(j - j[0])) < 1e-6 * scale


@pytest.mark.parametrize("reel_in", [False, True])
def test_node_insertion_and_removal_conserve_mass_and_insertion_momentum(reel_in):
    """Both conserve mass; an insertion conserves momentum; a removal keeps the second node's
    velocity (the same material point), and the momentum changes by what the reel takes: the
    lump of rho ls / 2 that joins the mother's share gives up its velocity relative to the
    mother, and the reel segment's half that joins the second node moves at its velocity:
    dp = -(rho ls / 2)(v1 - v_m) - (rho l1 / 2)(v1 - v2), inertial velocities."""
    dyn = _beads(tether_segments=10)
    ls = dyn.segment_length_m
    y = _state(dyn, length=25e3)
    k = node_count(len(y))
    y[5] = k * ls + (0.5 * ls if reel_in else 2.0 * ls)
    assert dyn.g_remesh(y) == pytest.approx(0.0, abs=1e-12)
    after = dyn.remesh(y)
    assert node_count(len(after)) == k + (-1 if reel_in else 1)
    assert dyn.g_remesh(after) < -0.4  # away from both set lengths
    mass = np.sum(dyn.masses(y)) + 0.5 * dyn.rho * dyn.rest_lengths(y)[0]
    mass_after = np.sum(dyn.masses(after)) + 0.5 * dyn.rho * dyn.rest_lengths(after)[0]
    assert mass_after == pytest.approx(mass, rel=1e-14)
    p, p_after = dyn.momentum(y), dyn.momentum(after)
    if reel_in:
        pos, vel = dyn.nodes(y)
        r, _r_dot, w = dyn.mother_kinematics(y)
        rel = vel + w * np.stack([-pos[:, 1], pos[:, 0], 0.0 * pos[:, 0]], axis=1)  # less v_m
        l1 = 0.5 * ls
        p = p - 0.5 * dyn.rho * ls * rel[1] - 0.5 * dyn.rho * l1 * (rel[1] - rel[2])
        pos_a, vel_a = dyn.nodes(after)
        assert np.array_equal(vel_a[1], vel[2]) and np.array_equal(pos_a[1], pos[2])
    assert np.allclose(p_after, p, rtol=0.0, atol=1e-12 * np.linalg.norm(p))
    assert np.array_equal(after[:FIXED_HEAD], y[:FIXED_HEAD])


FIXED_HEAD = 11


@pytest.mark.parametrize("reel_rate", [0.0, 2.0, -1.0])
def test_an_inserted_node_moves_with_the_payout_so_the_tension_does_not_jump(reel_rate):
    """The node inserted at the reel is the reel segment's material point: both new segments
    keep the old reel segment's strain and strain rate, so its tension (the load cell's) does
    not step at the insertion (before: about C reel_rate / (2 ls) lower, a one-step slack)."""
    dyn = _beads(tether_segments=10)
    ls = dyn.segment_length_m
    y = _state(dyn, length=25e3)
    y[5] = node_count(len(y)) * ls + 2.0 * ls
    before = dyn.segment_tensions(y, reel_rate)[0][0]
    after = dyn.remesh(y, reel_rate)
    tensions = dyn.segment_tensions(after, reel_rate)[0]
    assert tensions[0] == pytest.approx(before, rel=1e-9, abs=1e-9)
    assert tensions[1] == pytest.approx(before, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("reel_rate", [-3.0, -1.0])
def test_a_removed_node_leaves_the_reel_segment_with_the_tension_it_had(reel_rate):
    """Reeling in, the node removed at the reel leaves the merged reel segment (1.5 ls) with
    the strain and strain rate of the two it replaces, so the load cell's tension does not
    step (before: the second node took the first's momentum too, 1.4 times its velocity, and
    the reel's tension fell by about 6 N, to zero, at 3 m/s)."""
    dyn = _beads(tether_segments=10)
    ls = dyn.segment_length_m
    reel = 9.5 * ls  # nine inner nodes, the reel segment at ls / 2: the removal's set length
    y = np.array(dyn.initial_state(0.0, 0.5, 3e-4, reel))[:FIXED_HEAD]  # its head: k = 8
    length, stretch = y[3], y[3] / reel
    e_l = dyn._frame(y[1], y[9])[0]
    s = length * (0.5 * ls + ls * np.arange(9)) / reel  # the material points of nine nodes
    pos = -s[:, None] * e_l
    swing = np.array([-y[2] * pos[:, 1], y[2] * pos[:, 0], 0.0 * s]).T  # the rigid swing
    vel = swing - reel_rate * stretch * e_l  # every node moves in with the reel
    y[4] = reel_rate * stretch
    y = np.concatenate([y, pos.ravel(), vel.ravel()])
    assert node_count(len(y)) == 9 and dyn.g_remesh(y) == pytest.approx(0.0, abs=1e-12)
    before = dyn.segment_tensions(y, reel_rate)[0]
    assert np.ptp(before) < 1e-6 * before[0] and before[0] > 0.5
    after = dyn.segment_tensions(dyn.remesh(y, reel_rate), reel_rate)[0]
    assert len(after) == len(before) - 1
    assert after == pytest.approx(before[1:], rel=1e-9)


def test_substeps_keep_rk4_inside_its_stability_region():
    """rk4_substeps' step times the Jacobian's largest eigenvalue stays inside RK4's region
    (|h lambda| < 2.78 on the real axis), at the shortest reel segment too."""
    for segments in (5, 20, 40):
        dyn = _beads(tether_segments=segments)
        ls = dyn.segment_length_m
        for l1 in (0.5 * ls, ls, 1.99 * ls):
            y = np.array(dyn.initial_state(0.0, 0.7, 0.0, 19 * ls + l1 if segments == 20
                                           else (segments - 1) * ls + l1))
            args = dyn._kernel_args()
            lam = np.max(np.abs(np.linalg.eigvals(beads_jacobian(y, 0.0, *args))))
            h = 1.0 / dyn.rk4_substeps(y, 1.0)
            assert h * lam < 2.78


def test_simulate_releases_on_the_beads_model():
    """The mission machinery (swing law, hold, release at the vertical) on beads, N = 4."""
    result = simulate(MissionConfig(model="beads", tether_segments=4))
    summary = result.summary()
    assert summary["status"] == "released" and summary["model"] == "beads"
    assert abs(summary["release"]["alpha_rad"]) < 1e-6
    assert summary["release"]["delta_h_m"] < -2e5
    assert isinstance(BeadsDynamics.from_config(result.config), BeadsDynamics)


def test_a_failed_beads_integration_is_one_line_naming_the_config(capsys, monkeypatch):
    """A state gone non-finite stops the run (RuntimeError), which the CLI reports in one line
    naming the config, exit status 1."""
    from test_cli import one_line_error

    from tether_deployer.core import beads

    def blow_up(y, *_args):
        return np.full_like(y, np.nan)

    monkeypatch.setattr(beads, "beads_advance", blow_up)
    line = one_line_error(capsys, ["simulate", "--config", "config/aslanov2015.yaml", "--set",
                                   "model=beads", "--set", "tether_segments=2"], code=1)
    assert line.startswith("tether-deployer: error: simulate: config config/aslanov2015.yaml "
                           "--set model=beads --set tether_segments=2: beads: the state is not "
                           "finite after a step of 0.5 s")


def test_the_plant_steps_beads_and_publishes_its_3d_state():
    """flight.plant on beads: the capsule's published position is the beads' own (3-D, at
    distance length_m, out of the plane by -l sin beta), the tension vector is its segment's
    pull toward the tether, the orbit radius the mother's."""
    from tether_deployer.flight.plant import PlantSimulator

    plant = PlantSimulator(MissionConfig(model="beads", tether_segments=5,
                                         initial_out_of_plane_deg=5.0))
    for _ in range(100):
        plant.command_rate(0.5)
        plant.step()
    pos = np.array(plant.capsule_position_m())
    assert np.linalg.norm(pos) == pytest.approx(plant.length_m, rel=1e-12)
    beta = plant.y[9]
    assert pos[2] == pytest.approx(-plant.length_m * math.sin(beta), rel=1e-12)
    assert abs(math.degrees(beta)) > 4.0
    force = np.array(plant.tension_vector_n())
    dyn = plant.dyn
    tensions, _u, _l = dyn.segment_tensions(np.array(plant.y), plant.reel.rate_mps)
    assert tensions[-1] > 0.0
    assert np.linalg.norm(force) == pytest.approx(tensions[-1], rel=1e-12)
    assert force @ pos <= 0.0  # toward the mother's side
    assert plant.orbit_radius_m == plant.y[6]


def _straight_chain(dyn, y):
    """The axial stiffness, damping and mass matrices of the straight chain of y, linearised
    about its taut state: node i (after the mother, held fixed) between segments i and i + 1,
    each a spring EA / L_i and dashpot C / L_i."""
    rest = dyn.rest_lengths(y)
    m = dyn.masses(y)
    n = len(m)
    k_seg, c_seg = dyn.stiffness_n / rest, dyn.damping_n_s / rest
    stiff, damp = np.zeros((n, n)), np.zeros((n, n))
    for i in range(n):  # segment i joins node i - 1 (the mother for i = 0) and node i
        for mat, s in ((stiff, k_seg[i]), (damp, c_seg[i])):
            mat[i, i] += s
            if i:
                mat[i - 1, i - 1] += s
                mat[i, i - 1] -= s
                mat[i - 1, i] -= s
    return stiff, damp, np.diag(m)


@pytest.mark.parametrize("segments", [2, 10, 20, 40])
@pytest.mark.parametrize("reel_share", [0.5, 1.0, 1.99])
def test_the_step_formula_bounds_the_chains_largest_eigenvalue(segments, reel_share):
    """fastest_modes' omega = 2 sqrt(EA sum(1/L) / m) and rate = 2 C sum(1/L) / m at the worst
    node against numpy's eigenvalues of M^-1 K and M^-1 C of the straight chain: never below
    (RK4 stays stable) and at most 2x above (one light node between the mother and the heavy
    capsule, N = 2: measured 1.80 to 2.00); on a chain of 10 or more segments omega is
    sqrt(2) above to 2 % (measured 1.415 to 1.439) and the rate exact to 4 % (1.002 to
    1.035): the steps are not needlessly short."""
    dyn = _beads(tether_segments=segments)
    ls = dyn.segment_length_m
    y = np.array(dyn.initial_state(0.0, 0.0, 0.0, (segments - 1) * ls + reel_share * ls))
    stiff, damp, mass = _straight_chain(dyn, y)
    omega_exact = math.sqrt(np.max(np.linalg.eigvals(np.linalg.solve(mass, stiff)).real))
    rate_exact = np.max(np.linalg.eigvals(np.linalg.solve(mass, damp)).real)
    rate, omega = dyn.fastest_modes(y)
    assert 1.0 <= omega / omega_exact <= 2.0 + 1e-9, (omega, omega_exact)
    assert 1.0 <= rate / rate_exact <= 2.0 + 1e-9, (rate, rate_exact)
    if segments >= 10:
        assert omega / omega_exact == pytest.approx(math.sqrt(2.0), rel=0.02)
        assert rate / rate_exact == pytest.approx(1.0, rel=0.04)
    assert dyn.rk4_substep_s(y) == pytest.approx(0.8 * min(2.785 / rate, 2.828 / omega),
                                                 rel=1e-15)


def test_a_near_massless_beads_tether_is_refused_at_once_naming_its_keys():
    """Issue 25: 1e-9 kg/m on 10 segments ran for 11 minutes without output (an RK4 step of
    ~3e-7 s). Now one line naming the keys that make it stiff and the estimate, exit 2, in
    seconds (the old code did not end within the timeout)."""
    import subprocess
    import sys
    import time
    from pathlib import Path

    start = time.monotonic()
    run = subprocess.run([sys.executable, "-m", "tether_deployer", "simulate", "--config",
                          "config/aslanov2015.yaml", "--set", "model=beads", "--set",
                          "tether_segments=10", "--set", "tether_linear_density_kg_m=1e-9"],
                         capture_output=True, text=True, timeout=60,
                         cwd=Path(__file__).resolve().parent.parent)
    elapsed = time.monotonic() - start
    lines = run.stderr.strip().splitlines()
    assert run.returncode == 2 and len(lines) == 1, run.stderr
    for key in ("tether_linear_density_kg_m 1e-09", "tether_segments 10",
                "tether_stiffness_n 19635", "beads_wall_budget_s 600 s", " min,"):
        assert key in lines[0], lines[0]
    assert elapsed < (15.0 if _loaded() else 5.0), elapsed  # measured 2.3 to 2.7 s at load 3


def _loaded() -> bool:
    """The machine busier than its cores (the 5 s of the issue are then given 10 more)."""
    import os

    return os.getloadavg()[0] > (os.cpu_count() or 1)


def test_a_budget_too_small_refuses_a_normal_beads_run():
    with pytest.raises(ValueError, match=r"tether_segments 4, .* more than "
                                         r"beads_wall_budget_s 0.001 s"):
        simulate(MissionConfig(model="beads", tether_segments=4, beads_wall_budget_s=1e-3))


@pytest.mark.parametrize("value", ["0", "-5", "nan", "1e7"])
def test_a_bad_budget_is_refused_by_name(capsys, value):
    from test_cli import one_line_error

    line = one_line_error(capsys, ["simulate", "--config", "config/aslanov2015.yaml", "--set",
                                   "model=beads", "--set", f"beads_wall_budget_s={value}"])
    assert ("beads_wall_budget_s: must be in (0, 1e6] s, got " in line
            or "beads_wall_budget_s: must be finite, got nan" in line), line


def test_a_long_beads_run_moves_the_progress_bar(monkeypatch):
    """simulate enters progress(time limit) for a beads run estimated longer than
    PROGRESS_AFTER_S (here 0) and moves it by simulated time to the release."""
    from contextlib import contextmanager

    from tether_deployer.flight import simulate as flight

    monkeypatch.setattr(flight, "PROGRESS_AFTER_S", 0.0)
    seen, totals = [], []

    @contextmanager
    def progress(total_s):
        totals.append(total_s)
        yield seen.append

    cfg = MissionConfig(model="beads", tether_segments=4)
    result = flight.simulate(cfg, progress=progress)
    assert totals == [cfg.time_limit_orbits * cfg.orbit.period_s]
    assert len(seen) > 1000 and seen == sorted(seen)
    assert seen[-1] == pytest.approx(result.release["time_s"], abs=1.0)


def test_the_exit_angle_sensor_reads_the_reel_segments_angle_on_the_beads_tether():
    """core.sensors.plant_truth's exit angle on beads is the reel segment's own in-plane angle:
    a taut chain paying out bows a little (its chord is shorter than its rest length), and the
    chord formula for a shapeless tether (core.sensors.exit_angle_rad) read that as a bow of
    about 2 deg, flipping side at every turning point (the taut mission's estimator diverged on
    it: no exit-angle reading passed its gate)."""
    from tether_deployer.core.sensors import exit_angle_rad, plant_truth
    from tether_deployer.flight.plant import PlantSimulator

    p = PlantSimulator(MissionConfig(model="beads", tether_segments=10,
                                     tether_linear_density_kg_m=1.9e-4,
                                     initial_out_of_plane_deg=5.0))
    assert plant_truth(p)["exit_angle"] == pytest.approx(p.alpha_rad, abs=1e-12)  # straight
    for _ in range(300):  # 30 s paying out
        p.command_rate(1.5)
        p.step()
    assert p.length_m < p.reel_length_m  # taut, but the chord is short of the rest length
    chord = exit_angle_rad(p.alpha_rad, p.alpha_rate_rad_s, p.length_m, p.reel_length_m)
    assert abs(chord - p.alpha_rad) > math.radians(1.0)
    reading = plant_truth(p)["exit_angle"]
    pos, _vel = p.dyn.nodes(p.y)
    assert reading == pytest.approx(math.atan2(-pos[1, 1], -pos[1, 0]), abs=1e-12)
    assert abs(reading - p.alpha_rad) < math.radians(0.1)
