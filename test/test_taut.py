"""The taut-tether law (mission.taut, control_law: taut_swing): its kernels against the reduced
model and the out-of-plane phase rule, the guard against the swing law, and a short beads
mission converged in the number of segments with no segment ever below tension_min_n."""

import functools
import math

import numpy as np
import pytest

from tether_deployer.core import beads
from tether_deployer.core.config import MissionConfig
from tether_deployer.core.fidelity import dynamics_for
from tether_deployer.core.models import reduced_tension_n
from tether_deployer.core.schema import BY_NAME
from tether_deployer.flight import batch
from tether_deployer.flight.plant import run_sampled_mission
from tether_deployer.flight.simulate import simulate
from tether_deployer.mission import rules
from tether_deployer.mission.machine import MissionMachine
from tether_deployer.mission.phases import MissionSequencer
from tether_deployer.mission.swing import SwingController
from tether_deployer.mission.taut import (
    TautInputs,
    TautSwingController,
    TautSwingLaw,
    guard_accel_mps2,
    length_cap_rate_mps,
    out_of_plane_amplitude_rad,
    out_of_plane_frequency_sq,
    out_of_plane_rate_mps,
    predicted_tension_min_n,
)

CFG = MissionConfig()
W = CFG.orbit.mean_motion_rad_s
N2 = W * W


def test_the_prediction_without_tether_mass_is_the_reduced_models_tension():
    for alpha, rate, accel in ((0.3, -1e-3, 0.02), (1.1, -5e-4, -0.01), (-0.8, 2e-3, 0.0)):
        assert predicted_tension_min_n(6.0, 0.0, N2, W, alpha, rate, 25000.0, accel) == (
            pytest.approx(reduced_tension_n(6.0, N2, W, alpha, rate, 25000.0, accel),
                          rel=1e-12))


def test_the_tether_mass_adds_to_the_tension_at_the_reel_and_the_least_is_the_capsules():
    args = (N2, W, 0.3, -1e-3, 25000.0, 0.0)
    light = predicted_tension_min_n(6.0, 0.0, *args)
    heavy = predicted_tension_min_n(6.0, 1.9e-4, *args)
    assert heavy == pytest.approx(light, rel=1e-12)  # with a = 0 the capsule's segment
    # a reel accelerating the payout cuts the tension at the reel by (m_c + rho l) a
    pulled = predicted_tension_min_n(6.0, 1.9e-4, N2, W, 0.3, -1e-3, 25000.0, 0.04)
    assert pulled < light - 6.0 * 0.04 + 1e-12


def test_the_guard_caps_the_reel_acceleration_where_the_tension_nears_the_floor():
    # 60 deg on the swing toward the vertical: the free tension is about zero
    alpha, rate = math.radians(60.0), -0.5 * W
    free = predicted_tension_min_n(6.0, 1.9e-4, N2, W, alpha, rate, 25000.0, 0.0)
    allowed = guard_accel_mps2(6.0, 1.9e-4, N2, W, alpha, rate, 25000.0, 0.15, 0.05)
    assert allowed < 0.0  # it must reel in (accelerate inward) to keep 0.15 N
    assert predicted_tension_min_n(6.0, 1.9e-4, N2, W, alpha, rate, 25000.0,
                                   allowed) == pytest.approx(0.15, abs=1e-6)
    assert free < 0.15
    # where the tension is ample the reel keeps its whole acceleration
    assert guard_accel_mps2(6.0, 1.9e-4, N2, W, 0.0, 1.5e-3, 25000.0, 0.15, 0.05) == 0.05


def _law(**changes):
    cfg = MissionConfig(model="beads", control_law="taut_swing", tension_min_n=0.1,
                        taut_out_of_plane_gain_mps=0.0, taut_payout_bias_mps=0.0, **changes)
    return TautSwingController.from_config(cfg, MissionMachine(cfg)), cfg


def test_the_taut_law_stops_accelerating_the_payout_where_the_swing_law_would_slacken():
    law, cfg = _law()
    swing = SwingController(cfg.lambda_m, cfg.target_amplitude_rad, cfg.reel_rate_max_mps,
                            machine=MissionMachine(cfg))
    alpha, rate = math.radians(60.0), -0.5 * W
    reel_rate = 0.3  # paying out, as the swing law does here
    rates = []
    for k in range(50):
        x = TautInputs(0.1 * k, alpha, rate, 25000.0, reel_rate, W, N2, 0.12)
        _hold, command = law.command(rate, math.radians(60.0), None, x)
        rates.append(command)
        reel_rate = command
    _hold, paper = swing.command(rate, math.radians(60.0))
    assert paper > 0.3 + 0.05  # the swing law pays out faster: tension falls
    assert rates[-1] < 0.3  # the taut law has turned to reeling in
    assert law.guarding
    # in steps no larger than the jerk limit allows
    accel = np.diff([0.3, *rates]) / 0.1
    assert np.max(np.abs(np.diff(accel))) <= 0.05 / 60.0 * 1.0001


def test_out_of_plane_rule_pays_out_through_the_vertical_and_reels_in_at_the_turning_points():
    w2 = out_of_plane_frequency_sq(N2, W, 0.0, 0.0)
    assert w2 == pytest.approx(4.0 * N2)
    amp = math.radians(5.0)
    phase = np.linspace(0.0, 2.0 * math.pi, 4001)[:-1]
    beta, beta_rate = amp * np.sin(phase), amp * math.sqrt(w2) * np.cos(phase)
    assert np.allclose(out_of_plane_amplitude_rad(beta, beta_rate, w2), amp)
    u = out_of_plane_rate_mps(beta, beta_rate, w2, 1.0)
    assert u[0] == pytest.approx(1.0, rel=1e-3)  # beta = 0: pay out
    assert u[1000] == pytest.approx(-1.0, rel=1e-3)  # a turning point: reel in
    assert abs(np.mean(u)) < 1e-9  # no net length over a cycle
    # and it damps: d(A^2)/dt = -4 (l_dot / l) beta_dot^2 / W^2 < 0 on average
    assert np.mean(-4.0 * u / 25000.0 * beta_rate**2 / w2) < 0.0


def test_the_payout_stops_short_of_the_length_cap_with_a_fading_deceleration():
    lengths = np.array([20000.0, 29500.0, 29890.0, 29900.0, 29950.0])
    capped = length_cap_rate_mps(lengths, 3.0, 100.0, 30000.0, 0.05)
    assert capped[0] == 3.0 and 0.0 < capped[2] < capped[1] < 3.0
    assert capped[3] == 0.0 and capped[4] == 0.0
    assert capped[2] == pytest.approx(10.0 / 300.0)


def test_the_sequencer_flies_the_law_control_law_names():
    taut = MissionSequencer(MissionConfig(control_law="taut_swing"))
    swing = MissionSequencer(MissionConfig())
    assert isinstance(taut.swing, TautSwingController)
    assert type(swing.swing) is SwingController
    args = (0.0, 25000.0, 0.0, 0.2, -1e-3, 25000.0, 0.0, W, CFG.orbit_radius_m, 0.7)
    assert swing.command(*args).reel_rate_mps == pytest.approx(0.75)
    # the taut law starts from the reel's rate within its jerk limit, not at the swing's
    assert 0.0 < taut.command(*args, tension_n=0.4).reel_rate_mps < 1e-3


#: A short beads mission for the convergence test: the goal's mission (issue 26: 5 deg out of
#: plane, the 30 km cap, 0.1 N floor) released after one libration instead of four orbits: a
#: 39.5 deg target (latched at once), a 1 m/s final reel-in, the release at the first crossing
#: the separation allows (alpha_dot > 0, at about 2,620 s). The same law, guard and damping on
#: a smaller swing. The tether's strain-rate damping is half the default's (5e3 N s): the RK4
#: substeps follow the damping's eigenvalue C / (m ls), which sets the cost at N = 40 (25
#: substeps a control period at 1e4 N s, 13 at 5e3), and a less damped tether rings more, so
#: its tension is the harder test. About 60 s of wall time (N = 40 most of it).
SHORT = dict(model="beads", tether_linear_density_kg_m=1.9e-4, gravity="exact",
             reel_length_max_m=30000.0, tension_min_n=0.1, initial_out_of_plane_deg=5.0,
             control_law="taut_swing", target_amplitude_deg=39.5, taut_final_reel_in_mps=1.0,
             time_limit_orbits=0.65, tether_damping_n_s=5e3)


@functools.cache
def _short_mission(segments):
    """(MissionResult, least tension of any segment [N]) of SHORT on N segments."""
    cfg = MissionConfig(**SHORT, tether_segments=segments)
    dyn = dynamics_for(cfg)
    least = [math.inf]
    rate = [0.0]

    def watch(y):  # every segment's tension at the reel rate of the step (a node inserted at
        # the reel moves with the payout: core.beads remesh; no step is left out)
        least[0] = min(least[0], float(dyn.segment_tensions(y, rate[0])[0].min()))
    plant_advance = beads.BeadsDynamics.advance

    def advance(self, y, reel_rate, h):
        rate[0] = reel_rate
        return plant_advance(self, y, reel_rate, h)
    beads.observers.append(watch)
    beads.BeadsDynamics.advance = advance
    try:
        result = run_sampled_mission(cfg)
    finally:
        beads.observers.remove(watch)
        beads.BeadsDynamics.advance = plant_advance
    return result, least[0]


def test_a_short_taut_beads_mission_is_converged_in_the_segments_and_never_slack():
    runs = {n: _short_mission(n) for n in (10, 20, 40)}
    releases = {n: r.release for n, (r, _least) in runs.items()}
    assert all(rel is not None for rel in releases.values())
    for n, (_r, least) in runs.items():
        assert least >= 0.1, (n, least)
    ref = releases[20]
    for n in (10, 40):
        rel = releases[n]
        assert abs(rel["time_s"] - ref["time_s"]) < 1.0
        assert abs(rel["amplitude_deg"] - ref["amplitude_deg"]) < 0.1
        assert abs(rel["delta_h_two_body_m"] - ref["delta_h_two_body_m"]) < 500.0


def test_simulate_flies_the_taut_law_as_a_zero_order_hold_as_the_sampled_loop_does():
    """flight.simulate samples the law at the control period and holds its rate (model beads):
    the same release as the sampled loop, and its summary's segments (every segment's least
    tension, slack, out-of-plane amplitude at release)."""
    cfg = MissionConfig(**SHORT, tether_segments=10)
    result = simulate(cfg)
    loop, least = _short_mission(10)
    got, ref = result.release, loop.release
    assert got is not None and result.status == "released"
    assert abs(got["time_s"] - ref["time_s"]) < 0.5
    assert abs(got["amplitude_deg"] - ref["amplitude_deg"]) < 0.01
    assert abs(got["delta_h_two_body_m"] - ref["delta_h_two_body_m"]) < 100.0
    seg = result.summary()["segments"]
    assert seg["segment_tension_min_n"] == pytest.approx(least, abs=0.02)
    assert seg["slack_episodes"] == [] and seg["below_floor_s"] == 0.0
    assert 0.0 < seg["out_of_plane_release_deg"] < 5.0  # damped from the 5 deg start


def test_a_law_an_integrator_cannot_fly_is_refused_not_replaced_by_the_swing_law():
    taut = MissionConfig(control_law="taut_swing")
    with pytest.raises(ValueError, match="control_law: taut_swing is a sampled law"):
        simulate(taut.replace(model="reduced"))
    with pytest.raises(ValueError, match="control_law: taut_swing is a sampled law.*the batch"):
        batch.simulate_batch([MissionConfig(), taut])


def test_the_tables_control_laws_are_the_registrys():
    assert set(BY_NAME["control_law"].choices) == set(rules.CONTROL_LAWS)
    assert type(rules.control_law_of(MissionConfig(control_law="taut_swing"))) is TautSwingLaw
