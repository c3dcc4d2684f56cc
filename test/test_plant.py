"""core.reel and flight.plant (ROS-free): the sampled plant against the reference integrator.

The reference is flight.simulate.simulate (adaptive DOP853 / LSODA, continuous-time swing law,
events located exactly). The plant is a fixed-step RK4 with the command held over each control
period; at 1 Hz (dt = 1 s against a libration period of about 3,100 s) the tolerances below are
those stated in docs/interfaces.md.
"""

import math

import numpy as np
import pytest

from tether_deployer.core.config import MissionConfig
from tether_deployer.core.reel import MODE_HOLD, Reel, ReelLimits, braking_rate_mps
from tether_deployer.flight.plant import (
    LONGITUDINAL_STEP_LIMIT,
    STATUS_RUNNING,
    PlantSimulator,
    _rk4,
    _rk4_6,
    run_sampled_mission,
)
from tether_deployer.flight.simulate import STATUS_REEL_LIMIT, STATUS_RELEASED, simulate

LIMITS = ReelLimits(rate_max_mps=3.0, accel_max_mps2=0.05, length_min_m=100.0,
                    length_max_m=60000.0)


# -- reel --------------------------------------------------------------------------------------
def test_reel_clamps_the_commanded_rate_and_ramps_at_its_acceleration_limit():
    reel = Reel(LIMITS)
    assert reel.command(5.0) is True  # clamped to 3 m/s
    length = 25000.0
    steps = [reel.advance(1.0, length) for _ in range(3)]
    assert [s.rate_end_mps for s in steps] == pytest.approx([0.05, 0.10, 0.15])
    assert all(s.rate_limited and s.accel_limited and s.saturated for s in steps)
    assert steps[0].rate_mps == pytest.approx(0.025)  # mean of the ramp: exact length change
    for _ in range(200):
        step = reel.advance(1.0, length)
    assert step.rate_end_mps == pytest.approx(3.0)
    assert not step.accel_limited and step.rate_limited


def test_reel_reaches_a_small_change_within_the_interval_without_saturating():
    reel = Reel(LIMITS, rate_mps=1.0)
    assert reel.command(1.01) is False
    step = reel.advance(1.0, 25000.0)
    assert step.rate_end_mps == pytest.approx(1.01)
    # 0.2 s of ramp then 0.8 s at the new rate.
    assert step.rate_mps == pytest.approx(1.005 * 0.2 + 1.01 * 0.8)
    assert not step.saturated


def test_reel_hold_brakes_like_control_braking_rate_and_stays_at_rest():
    reel = Reel(LIMITS, rate_mps=1.46)
    reel.command(1.46)
    reel.hold()
    assert reel.mode == MODE_HOLD
    length, elapsed = 25000.0, 0.0
    for _ in range(50):  # 35 s: the brake needs 1.46 / 0.05 = 29.2 s
        step = reel.advance(0.7, length)
        length += step.rate_mps * 0.7
        elapsed += 0.7
        assert step.rate_end_mps == pytest.approx(braking_rate_mps(1.46, 0.05, elapsed))
    assert reel.rate_mps == 0.0
    # Paid out while braking: v0^2 / (2 a).
    assert length - 25000.0 == pytest.approx(1.46**2 / (2 * 0.05), rel=1e-12)
    reel.hold()  # a repeated hold does not restart the brake
    assert reel.advance(1.0, length).rate_end_mps == 0.0


@pytest.mark.parametrize("direction", [+1, -1])
def test_reel_never_leaves_its_length_limits(direction):
    limits = ReelLimits(3.0, 0.05, 24000.0, 26000.0)
    reel = Reel(limits)
    reel.command(3.0 * direction)
    length, limited = 25000.0, False
    for _ in range(3000):
        step = reel.advance(1.0, length)
        length += step.rate_mps * 1.0
        limited = limited or step.length_limited
        assert limits.length_min_m - 1e-9 <= length <= limits.length_max_m + 1e-9
    assert limited
    assert length == pytest.approx(limits.length_max_m if direction > 0 else limits.length_min_m,
                                   abs=1e-6)
    assert reel.rate_mps == 0.0


def test_reel_refuses_non_finite_commands_and_bad_limits():
    reel = Reel(LIMITS)
    with pytest.raises(ValueError, match="finite"):
        reel.command(math.nan)
    with pytest.raises(ValueError, match="length_max_m"):
        ReelLimits(3.0, 0.05, 100.0, 50.0)
    with pytest.raises(ValueError, match="accel_max_mps2"):
        ReelLimits(3.0, 0.0, 100.0, 500.0)


# -- plant ---------------------------------------------------------------------------------------
def test_substeps_resolve_the_longitudinal_mode():
    cfg = MissionConfig(control_rate_hz=0.25)  # dt = 4 s
    plant = PlantSimulator(cfg)
    n = plant.substeps()
    omega = math.sqrt(cfg.tether_stiffness_n / (cfg.capsule_mass_kg * plant.length_m))
    assert plant.dt / n * omega <= LONGITUDINAL_STEP_LIMIT
    assert plant.dt / (n - 1) * omega > LONGITUDINAL_STEP_LIMIT  # and no more than needed
    assert PlantSimulator(MissionConfig(control_rate_hz=10.0)).substeps() == 1


def test_substeps_fast_path_equals_the_formula_at_every_length():
    """One substep from _one_substep_length_m up: the same count as the formula, whose
    minimal-count property the test above checks, at lengths around the threshold and far off."""
    plant = PlantSimulator(MissionConfig(control_rate_hz=1.0))
    threshold = plant._one_substep_length_m
    for length in [1.0, 50.0, threshold * 0.999, threshold, threshold * 1.001, 25000.0, 6.0e4]:
        plant.length_m = length
        omega = math.sqrt(plant._stiffness_per_mass / max(length, 1.0))
        expected = max(1, math.ceil(plant.dt * omega / LONGITUDINAL_STEP_LIMIT - 1e-12))
        assert plant.substeps() == expected, length


def test_rk4_written_out_for_six_states_equals_the_loop_bit_for_bit():
    plant = PlantSimulator(MissionConfig(model="full"))
    rng = np.random.default_rng(7)
    for _ in range(200):
        y = list(plant.y + rng.normal(0.0, 1.0, 6) * [1.0, 0.5, 1e-3, 10.0, 0.1, 10.0])
        rate, h = rng.uniform(-3.0, 3.0), rng.uniform(0.01, 1.0)
        assert _rk4_6(plant.dyn.derivatives, y, rate, h) == _rk4(plant.dyn.derivatives, y,
                                                                  rate, h)


@pytest.mark.parametrize("model", ["reduced", "full"])
def test_free_libration_matches_the_reference_integrator(model):
    """No control (lambda = 0): only the integrators differ. Turning points to 1e-3 s, 1e-4 deg."""
    cfg = MissionConfig(model=model, control_rate_hz=1.0, lambda_m=0.0, time_limit_orbits=1.0)
    ref = simulate(cfg)
    plant = PlantSimulator(cfg, record=True)
    while plant.t < plant.time_limit_s:
        plant.command_rate(0.0)
        plant.step()
    got = plant.result()
    assert len(got.turning_points) == len(ref.turning_points) == 3
    for a, b in zip(got.turning_points, ref.turning_points, strict=True):
        assert a["time_s"] == pytest.approx(b["time_s"], abs=1e-3)
        assert a["alpha_deg"] == pytest.approx(b["alpha_deg"], abs=1e-4)
    alpha = np.interp(ref.time_s, got.time_s, got.alpha_rad)
    assert np.max(np.abs(alpha - ref.alpha_rad)) < 1e-5


@pytest.mark.parametrize("model", ["reduced", "full"])
def test_sampled_mission_agrees_with_simulate(model):
    """The swing law held over 1 s periods against the continuous law: release within 0.01 rad
    of true anomaly (measured 1e-4 reduced, 1.1e-3 full), amplitude within 0.5 deg (measured
    0.01 deg), the same turning points within 0.01 deg and 0.5 s (measured 0.004 deg, 0.11 s)."""
    cfg = MissionConfig(model=model, control_rate_hz=1.0)
    ref = simulate(cfg).summary()
    got = run_sampled_mission(cfg).summary()
    assert got["status"] == ref["status"] == STATUS_RELEASED
    rel, rref = got["release"], ref["release"]
    assert rel["theta_rad"] == pytest.approx(rref["theta_rad"], abs=0.01)
    assert rel["amplitude_deg"] == pytest.approx(rref["amplitude_deg"], abs=0.5)
    assert rel["perigee_altitude_m"] == pytest.approx(rref["perigee_altitude_m"], abs=100.0)
    assert 0.0 <= rel["alpha_rad"] <= rel["alpha_rate_rad_s"] * 1.0  # within one step after
    assert rel["alpha_rate_rad_s"] > 0.0
    assert len(got["turning_points"]) == len(ref["turning_points"])
    for a, b in zip(got["turning_points"], ref["turning_points"], strict=True):
        assert a["alpha_deg"] == pytest.approx(b["alpha_deg"], abs=0.01)
        assert a["time_s"] == pytest.approx(b["time_s"], abs=0.5)
    assert got["hold"]["amplitude_deg"] >= cfg.target_amplitude_deg
    assert got["hold"]["time_s"] == pytest.approx(ref["hold"]["time_s"], abs=2.0)
    assert got["length_min_m"] == pytest.approx(ref["length_min_m"], abs=5.0)
    assert got["length_max_m"] == pytest.approx(ref["length_max_m"], abs=5.0)
    assert got["orbits"] == pytest.approx(ref["orbits"], abs=0.01 / (2 * math.pi))


def test_rate_limit_clamps_the_reel_in_the_plant():
    cfg = MissionConfig(model="reduced", control_rate_hz=1.0, reel_rate_max_mps=0.5,
                        time_limit_orbits=0.5)
    result = run_sampled_mission(cfg)
    assert np.max(np.abs(result.reel_rate_mps)) == pytest.approx(0.5, abs=1e-12)
    unclamped = run_sampled_mission(cfg.replace(reel_rate_max_mps=3.0))
    assert np.max(np.abs(unclamped.reel_rate_mps)) > 1.0  # the law wanted more


def test_reel_length_limit_stops_the_mission_like_simulate():
    cfg = MissionConfig(model="reduced", control_rate_hz=1.0, reel_length_min_m=24900.0,
                        reel_length_max_m=25100.0)
    got = run_sampled_mission(cfg)
    assert got.status == simulate(cfg).status == STATUS_REEL_LIMIT
    assert 24900.0 - 1e-9 <= got.reel_length_m.min() and got.reel_length_m.max() <= 25100.0 + 1e-9


def test_release_from_history_gives_the_same_record_as_releasing_then():
    cfg = MissionConfig(model="full", control_rate_hz=1.0)
    a, b = PlantSimulator(cfg, record=True), PlantSimulator(cfg, record=True)
    for plant in (a, b):
        for _ in range(100):
            plant.command_rate(0.3)
            plant.step()
    rec_now = a.release()
    for _ in range(5):  # b goes on for five more steps before it hears of the release
        b.command_rate(0.3)
        b.step()
    rec_late = b.release(at_step=100)
    assert rec_late == rec_now and rec_now["step"] == 100
    assert b.result().time_s[-1] == a.result().time_s[-1] == 100.0
    # After release: libration frozen, tension zero, capsule detached, time goes on.
    b.step()
    state = b.state()
    assert state["capsule_attached"] is False and state["tension_n"] == 0.0
    assert state["alpha_rad"] == rec_now["alpha_rad"] and b.t == 106.0
    assert b.status != STATUS_RUNNING
    assert b.release() is rec_late  # a second release changes nothing


@pytest.mark.parametrize("late_release", [False, True])
def test_summary_mode_keeps_bounded_memory_and_the_same_summary(late_release):
    """record="summary" (what the nodes use) keeps the extrema and a short window instead of
    every sample, and gives the summary of record=True exactly, also when a release decided
    on an earlier sample cuts samples off."""
    from tether_deployer.flight.plant import PlantSimulator

    cfg = MissionConfig(control_rate_hz=1.0, time_limit_orbits=0.6)
    full, lean = PlantSimulator(cfg, record=True), PlantSimulator(cfg, record="summary",
                                                                   history=64)
    for plant in (full, lean):
        for _ in range(3000):
            plant.command_rate(-cfg.lambda_m * plant.alpha_rate_rad_s)
            plant.step()
        if late_release:
            plant.release(at_step=plant.step_index - 20)
    assert len(lean._window) <= 2 * 64 and not lean._samples  # folded in halves
    assert lean.summary() == full.summary()
    assert full.summary() == full.result().summary()


def test_a_length_limit_moved_past_the_reel_stops_it_at_its_acceleration_limit_no_jump():
    """Lowering reel_length_max_m below the current length (a parameter change at run time)
    used to snap the reel back onto the limit in one interval; now it brakes at accel_max and
    stays where it stopped, and it may still reel in."""
    reel = Reel(LIMITS, rate_mps=3.0)
    reel.command(3.0)
    length = 30000.0
    reel.limits = ReelLimits(3.0, 0.05, 100.0, 20000.0)
    rates = []
    for _ in range(100):
        step = reel.advance(1.0, length)
        assert step.rate_mps >= 0.0  # never pulled back toward the limit
        length += step.rate_mps
        rates.append(step.rate_end_mps)
    assert rates[:3] == pytest.approx([2.95, 2.90, 2.85])  # braking at 0.05 m/s^2
    assert rates[-1] == 0.0
    assert length == pytest.approx(30000.0 + 3.0**2 / (2 * 0.05))  # stopped, 90 m on
    reel.command(-1.0)  # reeling in toward the limit is allowed
    assert reel.advance(1.0, length).rate_mps < 0.0
