"""core.reel_motor: the reel driver's motor and spool model, without ROS."""

import math
import random

import pytest

from tether_deployer.core.config import MissionConfig
from tether_deployer.core.reel import Reel, ReelLimits, braking_rate_mps
from tether_deployer.core.reel_motor import MotorParams, ReelMotor
from tether_deployer.flight.plant import PlantSimulator, apply_command
from tether_deployer.mission.evidence import Sample
from tether_deployer.mission.phases import MissionSequencer
from tether_deployer.mission.release import FIRE, ReleaseLogic

LIMITS = ReelLimits(3.0, 0.05, 100.0, 60000.0)


def _commands(seed: int, n: int):
    rng = random.Random(seed)
    for k in range(n):
        kind = rng.random()
        if kind < 0.1:
            yield k, None
        else:
            yield k, rng.uniform(-4.0, 4.0) if kind < 0.9 else rng.choice([0.0, 3.0, -3.0])


@pytest.mark.parametrize("dt", [0.1, 1.0, 2.0])
def test_without_lags_the_motor_moves_exactly_as_the_reel(dt):
    reel = Reel(LIMITS)
    motor = ReelMotor(LIMITS, MotorParams(), length_m=25000.0)
    length = 25000.0
    for k, command in _commands(7, 3000):
        t = k * dt
        if command is None:
            reel.hold()
            motor.command_hold(t)
        else:
            assert reel.command(command) == motor.command_rate(command, t)
        step = reel.advance(dt, length)
        length += step.rate_mps * dt
        out = motor.advance(dt)
        assert out.rate_mps == step.rate_end_mps
        assert out.length_m == pytest.approx(length, abs=1e-9)


def test_without_lags_near_the_length_limits_too():
    limits = ReelLimits(3.0, 0.05, 100.0, 120.0)
    reel, motor, length = Reel(limits), ReelMotor(limits, length_m=110.0), 110.0
    for k in range(400):
        rate = 3.0 if (k // 100) % 2 == 0 else -3.0
        reel.command(rate)
        motor.command_rate(rate, k * 1.0)
        step = reel.advance(1.0, length)
        length += step.rate_mps
        out = motor.advance_to(k + 1.0)
        assert out.rate_mps == step.rate_end_mps
        assert out.length_m == pytest.approx(length, abs=1e-9)
        assert 100.0 <= out.length_m <= 120.0


def test_plant_stepped_with_the_motor_releases_where_the_plant_alone_does():
    """The plant's external-reel seam (PlantSimulator.step(reel_motion)) driven by a lag-free
    motor gives the plant's own mission: the same release step, theta within 1e-9 rad.

    Not bit for bit: the seam takes a length, so the step's mean rate is a difference of two
    lengths of 25 km (float64 resolution 4e-12 m, 2e-12 m/s over a 2 s step); the swing law
    keeps that 1e-12 rad/s difference of alpha_rate, and the amplitude at the release differs
    by about 2e-4 deg."""
    cfg = MissionConfig(model="full", control_rate_hz=0.5, initial_amplitude_deg=60.0,
                        target_amplitude_deg=65.0)
    releases = []
    for external in (False, True):
        plant = PlantSimulator(cfg, record="summary")
        sequencer = MissionSequencer(cfg)
        logic = ReleaseLogic.from_config(cfg)
        motor = ReelMotor(ReelLimits.from_config(cfg), length_m=cfg.initial_length_m)
        while plant.status == "running" and plant.t < plant.time_limit_s:
            if logic.on_sample(Sample(plant.step_index, plant.t, plant.alpha_rad,
                                      plant.alpha_rate_rad_s,
                                      plant.amplitude_estimate_rad)) == FIRE:
                plant.release()
                break
            command = sequencer.command(
                plant.t, plant.reel_length_m, plant.reel_rate_mps, plant.alpha_rad,
                plant.alpha_rate_rad_s, plant.length_m, plant.length_rate_mps,
                plant.true_anomaly_rate_rad_s, plant.orbit_radius_m,
                plant.amplitude_estimate_rad)
            apply_command(plant, command)
            if external:
                if command.hold:
                    motor.command_hold(plant.t)
                else:
                    motor.command_rate(command.reel_rate_mps, plant.t)
                out = motor.advance_to(plant.t + plant.dt)
                plant.step(reel_motion=(out.length_m, out.rate_mps))
            else:
                plant.step()
        releases.append(plant.release_info)
    model, measured = releases
    assert model is not None and measured is not None
    assert measured["step"] == model["step"]
    assert measured["theta_rad"] == pytest.approx(model["theta_rad"], abs=1e-9)
    assert measured["amplitude_deg"] == pytest.approx(model["amplitude_deg"], abs=1e-3)


def test_first_order_lag_reaches_63_percent_in_one_time_constant():
    params = MotorParams(time_constant_s=0.05, max_step_s=1e-3)
    limits = ReelLimits(3.0, 1000.0, 100.0, 60000.0)  # the ramp is no limit here
    motor = ReelMotor(limits, params, length_m=1000.0)
    motor.command_rate(1.0, 0.0)
    motor.advance_to(0.05)
    # the setpoint reaches 1 m/s in 1 ms, so the response is a step's within a ms
    assert motor.rate_mps == pytest.approx(1.0 - math.exp(-1.0), abs=0.02)
    motor.advance_to(0.5)
    assert motor.rate_mps == pytest.approx(1.0, abs=1e-4)


def test_lag_behind_a_ramp_is_accel_times_tau():
    tau = 0.05
    motor = ReelMotor(LIMITS, MotorParams(time_constant_s=tau), length_m=1000.0)
    motor.command_rate(3.0, 0.0)
    motor.advance_to(20.0)  # on the ramp (60 s to 3 m/s)
    assert motor.setpoint.rate_mps == pytest.approx(1.0)
    assert motor.rate_mps == pytest.approx(1.0 - 0.05 * tau, abs=1e-9)
    # the length lags by the integral of that (a tau^2 / 2 ... + a tau t): about a tau * t
    ideal = 0.5 * 0.05 * 20.0**2 + 1000.0
    assert ideal - motor.length_m == pytest.approx(0.05 * tau * (20.0 - tau), rel=1e-3)


def test_latency_delays_the_command():
    motor = ReelMotor(LIMITS, MotorParams(latency_s=0.3), length_m=1000.0)
    motor.command_rate(1.0, 0.0)
    motor.advance_to(0.3)
    assert motor.rate_mps == 0.0 and motor.length_m == 1000.0
    motor.advance_to(1.3)
    assert motor.rate_mps == pytest.approx(0.05)
    assert motor.length_m == pytest.approx(1000.0 + 0.5 * 0.05 * 1.0**2)


def test_deadband_takes_small_commands_as_zero():
    motor = ReelMotor(LIMITS, MotorParams(deadband_mps=0.01), length_m=1000.0)
    motor.command_rate(0.009, 0.0)
    motor.advance_to(10.0)
    assert motor.rate_mps == 0.0
    motor.command_rate(0.02, 10.0)
    motor.advance_to(20.0)
    assert motor.rate_mps == pytest.approx(0.02)


def test_encoder_quantization():
    params = MotorParams(spool_radius_m=0.1, counts_per_rev=4096)
    motor = ReelMotor(LIMITS, params, length_m=1000.0)
    quantum = 2.0 * math.pi / 4096
    assert motor.angle_rad() == pytest.approx(math.floor(10000.0 / quantum) * quantum)
    assert 0.0 <= motor.length_m - motor.measured_length_m() < quantum * 0.1
    assert ReelMotor(LIMITS, MotorParams(), length_m=1000.0).angle_rad() == 10000.0


def test_brake_decelerates_at_the_limit_holds_and_ignores_commands():
    motor = ReelMotor(LIMITS, MotorParams(time_constant_s=0.05), length_m=1000.0,
                      rate_mps=2.0)
    motor.setpoint.command(2.0)
    motor.setpoint.rate_mps = 2.0
    motor.engage_brake()
    motor.command_rate(3.0, 0.0)  # ignored while braked
    motor.advance_to(10.0)
    assert motor.rate_mps == pytest.approx(braking_rate_mps(2.0, 0.05, 10.0))
    motor.advance_to(100.0)
    assert motor.rate_mps == 0.0
    held = motor.length_m
    assert held == pytest.approx(1000.0 + 2.0**2 / (2 * 0.05))
    motor.advance_to(200.0)
    assert motor.length_m == held
    motor.release_brake()
    motor.command_rate(1.0, 200.0)
    motor.advance_to(210.0)
    assert motor.rate_mps > 0.0


def test_torque_limit_lets_a_strong_pull_back_drive_the_spool():
    # 10 N on a 0.1 m spool against a 0.5 N m motor (J = 1 kg m^2): a = 0.1 (1 - 0.5) = 0.05
    params = MotorParams(torque_max_n_m=0.5, inertia_kg_m2=1.0, spool_radius_m=0.1)
    motor = ReelMotor(LIMITS, params, length_m=1000.0)
    motor.command_rate(0.0, 0.0)
    out = motor.advance_to(1.0, tension_n=10.0)
    assert out.torque_limited
    assert motor.rate_mps == pytest.approx(0.05, rel=1e-9)
    # a weak pull: the motor holds
    motor2 = ReelMotor(LIMITS, params, length_m=1000.0)
    motor2.command_rate(0.0, 0.0)
    out2 = motor2.advance_to(1.0, tension_n=2.0)
    assert not out2.torque_limited and motor2.rate_mps == 0.0


@pytest.mark.parametrize("bad", [{"spool_radius_m": 0.0}, {"time_constant_s": -1.0},
                                 {"latency_s": math.nan}, {"counts_per_rev": -1},
                                 {"torque_max_n_m": 0.0}])
def test_bad_parameters_are_refused(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        MotorParams(**bad)


def test_non_finite_command_is_refused():
    with pytest.raises(ValueError):
        ReelMotor(LIMITS).command_rate(math.nan, 0.0)


def test_the_lag_in_exact_pieces_agrees_with_fine_substeps():
    def run(**kw):
        rng = random.Random(3)
        motor = ReelMotor(LIMITS, MotorParams(time_constant_s=0.05, latency_s=0.01, **kw),
                          length_m=25000.0)
        for k in range(200):
            motor.command_rate(rng.uniform(-3.0, 3.0) if rng.random() < 0.9 else 0.0, k * 2.0)
            motor.advance(2.0)
        return motor
    exact = run()
    fine = run(max_step_s=1e-3, torque_max_n_m=1e12)  # a torque limit forces the substeps
    assert exact.length_m == pytest.approx(fine.length_m, abs=1e-6)
    assert exact.rate_mps == pytest.approx(fine.rate_mps, abs=1e-6)
