"""Sensor models (core.sensors) and the libration EKF (core.estimation, core.observer)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.stats import chi2

from faultlab.forgery import BURST_CHANNELS, BURST_KINDS, DRIFT, burst, forged_reading
from tether_deployer.core.config import MissionConfig
from tether_deployer.core.estimation import EstimatorSettings, LibrationEKF
from tether_deployer.core.observer import Observer
from tether_deployer.core.schema import sensor_key as k
from tether_deployer.core.sensors import (
    Channel,
    ChannelSpec,
    Measurement,
    SensorSuite,
    exit_angle_rad,
    plant_truth,
    specs_from_config,
)
from tether_deployer.flight.plant import PlantSimulator, apply_command, run_sampled_mission
from tether_deployer.mission.phases import MissionSequencer

# a realistic suite (config/sensors.yaml's, at 1 Hz): angle 0.1 deg, 0.01 deg steps, drifting;
# a 1 cm encoder that slips; a 2 m relative GNSS fix every 10 s, 1 s late, 5 % lost
SUITE = {k("exit_angle", "noise"): 1.75e-3, k("exit_angle", "quantum"): 1.745e-4,
         k("exit_angle", "bias_walk"): 1e-5, k("exit_angle", "latency_s"): 0.1,
         k("reel_length", "quantum"): 0.01, k("reel_length", "bias_walk"): 1e-3,
         k("reel_rate", "noise"): 0.005, k("tension", "noise"): 0.01,
         k("gnss", "noise"): 2.0, k("gnss", "rate_hz"): 0.1, k("gnss", "dropout"): 0.05,
         k("gnss", "latency_s"): 1.0}


def channel(seed=0, **spec) -> Channel:
    return Channel("x", ChannelSpec(**spec), np.random.default_rng(seed))


# -- sensors ---------------------------------------------------------------------------------
def test_ideal_channel_reads_the_truth_every_step():
    ch = channel()
    for i in range(5):
        m = ch.sample(0.1 * i, 1.25 + i)
        assert (m.value, m.stamp_s, m.arrival_s, m.sigma) == (1.25 + i, 0.1 * i, 0.1 * i, 0.0)


def test_noise_quantization_saturation_rate_latency():
    ch = channel(noise=0.5)
    values = np.array([ch.sample(float(i), 0.0).value for i in range(20000)])
    assert values.std() == pytest.approx(0.5, rel=0.03)  # 3 % ~ 6 sigma of the estimate
    assert abs(values.mean()) < 6 * 0.5 / math.sqrt(20000)
    q = channel(quantum=0.25).sample(0.0, 1.13).value
    assert q == 1.25
    m = channel(max=2.0).sample(0.0, 3.0)
    assert (m.value, m.saturated) == (2.0, True)
    ch = channel(rate_hz=2.0, latency_s=0.3)
    got = [ch.sample(0.1 * i, 0.0) for i in range(20)]  # 10 Hz calls, a 2 Hz sensor
    stamps = [m.stamp_s for m in got if m is not None]
    assert stamps == pytest.approx([0.0, 0.5, 1.0, 1.5])
    assert all(m.arrival_s == pytest.approx(m.stamp_s + 0.3) for m in got if m is not None)


def test_dropout_fraction_and_bias_walk_variance():
    ch = channel(dropout=0.2)
    lost = sum(ch.sample(float(i), 0.0) is None for i in range(10000))
    assert abs(lost - 2000) < 4 * math.sqrt(10000 * 0.2 * 0.8)  # binomial, 4 sigma
    finals = []
    for seed in range(400):  # the walk after 100 s: variance w^2 t
        ch = channel(seed, bias_walk=0.1)
        for i in range(101):
            m = ch.sample(float(i), 0.0)
        finals.append(m.value)
    var = np.var(finals)
    expected = 0.1**2 * 100.0
    assert chi2.ppf(0.0005, 399) / 399 < var / expected < chi2.ppf(0.9995, 399) / 399


def test_suite_delivers_in_arrival_order_and_is_seeded():
    specs = {"exit_angle": ChannelSpec(noise=0.01, latency_s=0.25),
             "reel_length": ChannelSpec(noise=0.1)}
    truth = {"exit_angle": 0.1, "reel_length": 100.0}
    runs = []
    for _ in range(2):
        suite = SensorSuite(specs, seed=7)
        runs.append([(m.channel, m.stamp_s, m.value) for i in range(10)
                     for m in suite.sample(0.1 * i, truth)])
    assert runs[0] == runs[1]
    first_angle = next(r for r in runs[0] if r[0] == "exit_angle")
    assert first_angle[1] == 0.0  # stamped at its sample time, delivered 0.25 s later
    assert sum(r[0] == "exit_angle" for r in runs[0]) == 7  # 0.0 .. 0.6 delivered by 0.9 s


def test_exit_angle_from_the_geometry():
    assert exit_angle_rad(0.3, 1e-3, 25001.0, 25000.0) == 0.3  # stretched: straight
    l0, dist = 25000.0, 24990.0  # 10 m of slack: a circular arc, beta / sin(beta) = l0 / l
    beta = brentq(lambda b: b / math.sin(b) - l0 / dist, 1e-9, 1.5)
    got = 0.3 - exit_angle_rad(0.3, 1e-3, dist, l0)
    assert got == pytest.approx(beta, rel=1e-3)  # the small-angle form, error O(beta^2)
    assert exit_angle_rad(0.3, -1e-3, dist, l0) == pytest.approx(0.3 + got)


def test_ideal_defaults_and_keys():
    specs = specs_from_config(MissionConfig())
    assert all(s.ideal for name, s in specs.items() if name != "gnss")
    assert specs["gnss"].dropout == 1.0  # off unless configured
    assert k("exit_angle", "noise") == "sensor_exit_angle_noise_rad"
    assert k("reel_rate", "bias_walk") == "sensor_reel_rate_bias_walk_mps_per_sqrt_s"


# -- the filter ------------------------------------------------------------------------------
def test_nees_and_nis_within_their_95_percent_bounds_over_missions():
    """12 independent pumped missions (reduced model: the filter's model is the plant's, so no
    acceleration noise) through the realistic suite. At each of 29 times the NEES of
    (alpha, alpha_dot) averaged over the runs is chi-square(2N)/N if the filter is consistent:
    about 95 % of the times must fall in its 95 % interval (at least 26 of 29: a binomial
    lower tail of 2 %), and the mean NIS of every reading (white: independent) in its own."""
    n_runs, every, steps = 12, 100, 3000
    nees = np.zeros((n_runs, steps // every - 1))
    nis: list[float] = []
    for seed in range(n_runs):
        cfg = MissionConfig(control_rate_hz=1.0, model="reduced", state_source="estimate",
                            sensor_seed=seed, estimator_accel_noise_rad2_s3=0.0, **SUITE)
        plant, observer, controller = PlantSimulator(cfg), Observer(cfg), MissionSequencer(cfg)
        for i in range(steps):
            seen = observer.observe(plant)
            if seen is None:
                plant.command_hold(record=False)
            else:
                apply_command(plant, controller.command(
                    plant.t, plant.reel_length_m, plant.reel_rate_mps, seen[0], seen[1],
                    plant.length_m, plant.length_rate_mps, plant.true_anomaly_rate_rad_s,
                    plant.orbit_radius_m, seen[2]))
            if i and i % every == 0:
                e = observer.last
                err = np.array([e.alpha_rad - plant.alpha_rad,
                                e.alpha_rate_rad_s - plant.alpha_rate_rad_s])
                nees[seed, i // every - 1] = err @ np.linalg.solve(e.covariance[:2, :2], err)
            plant.step()
        nis += observer.ekf.nis
        assert not observer.ekf.diverged
    lo, hi = chi2.ppf([0.025, 0.975], 2 * n_runs) / n_runs
    mean = nees.mean(axis=0)
    assert np.sum((mean >= lo) & (mean <= hi)) >= 26, mean
    lo, hi = chi2.ppf([0.025, 0.975], len(nis)) / len(nis)
    assert lo <= np.mean(nis) <= hi


def ekf_after(n: int = 50) -> LibrationEKF:
    """A filter that has fused n clean angle readings of a libration at rest (1 Hz)."""
    cfg = MissionConfig()
    ekf = LibrationEKF(cfg.orbit, EstimatorSettings(angle=ChannelSpec(noise=1e-3)))
    for i in range(n):
        t = float(i)
        ekf.feed(Measurement("reel_length", t, t, 25000.0, 0.0), t)
        ekf.feed(Measurement("exit_angle", t, t, 0.0, 1e-3), t)
        ekf.advance(t, 0.0)
    return ekf


def test_gate_rejects_an_outlier_and_leaves_the_state():
    ekf = ekf_after()
    x, accepted = ekf.x.copy(), ekf.accepted
    t = 50.0
    ekf.feed(Measurement("reel_length", t, t, 25000.0, 0.0), t)
    ekf.feed(Measurement("exit_angle", t, t, 0.05, 1e-3), t)  # 50 sigma
    ekf.advance(t, 0.0)
    assert ekf.rejected["gate"] == 1 and ekf.accepted == accepted
    assert ekf.x[0] == pytest.approx(x[0], abs=1e-6)


@pytest.mark.parametrize("case, kind", [
    ("nan", "not_finite"), ("old", "out_of_order"), ("stale", "stale"),
    ("saturated", "saturated")])
def test_bad_readings_are_refused_counted_never_fed(case, kind):
    ekf = ekf_after()
    x, p, accepted = ekf.x.copy(), ekf.p.copy(), ekf.accepted
    now = 49.0 + 10.0 if case == "stale" else 49.0
    m = {"nan": Measurement("exit_angle", 49.0, 49.0, math.nan, 1e-3),
         "old": Measurement("exit_angle", 46.0, 49.0, 0.0, 1e-3),
         "stale": Measurement("exit_angle", 49.0, now, 0.0, 1e-3),
         "saturated": Measurement("exit_angle", 49.0, 49.0, 1.4, 1e-3, saturated=True)}[case]
    assert ekf.feed(m, now) is False
    assert ekf.rejected[kind] == 1 and sum(ekf.rejected.values()) == 1
    assert ekf.buffer == [] and ekf.accepted == accepted
    assert np.array_equal(ekf.x, x) and np.array_equal(ekf.p, p)


def test_divergence_declared_on_time_without_an_accepted_reading_and_on_a_bad_covariance():
    """divergence_samples angle periods (1 s here) with every reading gated: diverged, and its
    state dropped; the same number of gated readings at one stamp spans no time: not."""
    ekf = ekf_after()
    for _ in range(5 * ekf.s.divergence_samples):
        ekf.feed(Measurement("exit_angle", 49.5, 49.5, 0.3, 1e-3), 49.5)
    ekf.advance(49.5, 0.0)
    assert ekf.rejected["gate"] == 5 * ekf.s.divergence_samples and not ekf.diverged
    for i in range(ekf.s.divergence_samples):
        t = 50.0 + i
        ekf.feed(Measurement("reel_length", t, t, 25000.0, 0.0), t)
        ekf.feed(Measurement("exit_angle", t, t, 0.3, 1e-3), t)  # the sensor jumped away
        ekf.advance(t, 0.0)
        assert ekf.diverged == (i == ekf.s.divergence_samples - 1)
    assert ekf.x is None and ekf.estimate(70.0) is None
    ekf = ekf_after()
    ekf.p[1, 1] = -1.0  # not positive definite
    ekf.advance(50.0, 0.0)
    assert ekf.diverged


def test_the_estimator_in_the_loop_matches_the_truth_fed_loop():
    """Ideal sensors: the same release to within a step; the realistic suite: the release
    within 0.5 deg of the vertical and the amplitude within 1 deg of the truth-fed loop's,
    where raw readings (today's logic on the measured angle) release at once."""
    base = MissionConfig(control_rate_hz=1.0, model="reduced")
    truth = run_sampled_mission(base).release
    ideal = run_sampled_mission(base.replace(state_source="estimate")).release
    assert ideal["step"] == truth["step"]
    assert ideal["amplitude_deg"] == pytest.approx(truth["amplitude_deg"], abs=0.01)
    noisy = base.replace(**SUITE)
    est = run_sampled_mission(noisy.replace(state_source="estimate")).release
    assert abs(math.degrees(est["alpha_rad"])) < 0.5
    assert est["amplitude_deg"] == pytest.approx(truth["amplitude_deg"], abs=1.0)
    raw = run_sampled_mission(noisy.replace(state_source="measured")).release
    assert raw["amplitude_deg"] < truth["amplitude_deg"] - 20.0  # fires on noise


# -- refused readings are not evidence; a diverged filter recovers ---------------------------
def _paired(cfg, steps: int, attack):
    """A libration at a held reel read by the suite; the twin Observer takes the readings as
    delivered, the attacked one attack(i, now, readings) -> the readings to deliver instead.
    (twin, attacked, steps): steps yields (i, what the attacked one sees, plant) each step."""
    plant, twin, attacked = PlantSimulator(cfg), Observer(cfg), Observer(cfg)

    def run():
        for i in range(steps):
            readings = twin.suite.sample(plant.t, plant_truth(plant))
            at = (plant.t, plant.true_anomaly_rad, plant.orbit_radius_m)
            twin.observe_readings(*at, readings)
            yield i, attacked.observe_readings(*at, attack(i, plant.t, readings)), plant
            plant.command_hold(record=False)
            plant.step()

    return twin, attacked, run()


BURST_AT = 300  # converged by then (the suite at 1 Hz)


@pytest.mark.parametrize("kind", BURST_KINDS)
@pytest.mark.parametrize("channel", BURST_CHANNELS)
def test_a_burst_of_forged_readings_never_latches_the_estimator(channel, kind):
    """Issue 23: forged readings on any channel, in any pattern, are refused and counted (or,
    inside the gate, fused like any reading): the filter never declares itself diverged on
    them and its estimate stays trusted. Refused ones move nothing: the state and covariance
    stay the twin's (that never saw them) to rounding, and each is counted by its kind."""
    cfg = MissionConfig(control_rate_hz=1.0, model="reduced", state_source="estimate",
                        sensor_seed=4, **SUITE)
    sent = []

    def attack(i, now, readings):
        if i < BURST_AT or sent:
            return readings
        m = next((r for r in readings if r.channel == channel), None)
        if m is None:
            return readings
        before, after = burst(kind, m, now, 1.0)
        sent.extend(before + after)
        n = readings.index(m)
        return readings[:n] + before + [m] + after + readings[n + 1:]

    rejected = None
    twin, attacked, steps = _paired(cfg, BURST_AT + 60, attack)
    for i, seen, _plant in steps:
        if not sent:
            rejected = dict(attacked.ekf.rejected)
        assert not attacked.ekf.diverged, (i, attacked.ekf.last_reason)
        if i >= BURST_AT:
            assert seen is not None, i  # trusted throughout
    assert sent, "no reading of the channel to forge"
    got = {k: v - rejected[k] for k, v in attacked.ekf.rejected.items()}
    e, ref = attacked.last, twin.last
    if kind == "slow_drift":
        # the drifting readings inside the gate are fused (a forgery the filter cannot tell),
        # the rest refused: the estimate stays within a tenth of the angle sensor's sigma
        assert e.alpha_rad == pytest.approx(ref.alpha_rad, abs=0.1 * SUITE[k("exit_angle",
                                                                           "noise")])
        if channel in ("exit_angle", "gnss"):
            assert got["gate"] >= DRIFT // 2
        return
    assert np.allclose(attacked.ekf.x, twin.ekf.x, rtol=1e-9, atol=1e-15)
    assert np.allclose(attacked.ekf.p, twin.ekf.p, rtol=1e-9, atol=1e-30)
    assert attacked.ekf.accepted == twin.ekf.accepted
    kind_refused = "gate" if kind == "same_stamp" and channel in ("exit_angle", "gnss") \
        else "repeat"
    assert got == {**dict.fromkeys(got, 0), kind_refused: len(sent)}


@pytest.mark.parametrize("case", ["angle_only", "broken_run", "with_gnss"])
def test_a_diverged_filter_recovers_after_the_run_and_is_not_trusted_meanwhile(case):
    """A filter whose state is genuinely wrong (alpha 0.3 rad off, as after a fault) refuses
    every reading; with none accepted for divergence_samples angle periods it declares itself
    diverged, drops its state and re-initialises; it is trusted again (observe_readings not
    None: the loop's controller acts and its release logic may arm) only once
    divergence_samples consecutive readings of each channel that sees alpha (the angle; the
    GNSS when it is on, every 10 s) agreed, and the new start has converged. A disagreeing
    reading in the run (a forged one) restarts it."""
    gnss = case == "with_gnss"
    cfg = MissionConfig(control_rate_hz=1.0, model="reduced", state_source="estimate",
                        sensor_seed=4, **{**SUITE, **({} if gnss else {k("gnss", "dropout"):
                                                                       1.0})})
    n = cfg.estimator_divergence_samples
    marks: dict[str, int] = {}

    def attack(i, now, readings):
        if case == "broken_run" and marks.get("reinit") is not None and \
                i == marks["reinit"] + n // 2:
            m = next(r for r in readings if r.channel == "exit_angle")
            marks["forged"] = i
            return readings + [forged_reading(m, now, 0.5)]
        return readings

    _twin, attacked, steps = _paired(cfg, BURST_AT + (400 if gnss else 150), attack)
    ekf = attacked.ekf
    for i, seen, plant in steps:
        if i == BURST_AT:
            ekf.x[0] += 0.3  # the filter's own state corrupted: every reading now disagrees
        if ekf.diverged and "diverged" not in marks:
            marks["diverged"] = i
        if "diverged" in marks and "reinit" not in marks and ekf.x is not None:
            marks["reinit"] = i
        if "diverged" in marks and not ekf.diverged and "recovered" not in marks:
            marks["recovered"] = i
        if "recovered" in marks and seen is not None and "trusted" not in marks:
            marks["trusted"] = i
        if "diverged" in marks and "trusted" not in marks:
            assert seen is None, i  # disarmed: nothing to act on while untrusted
        if "trusted" in marks:
            assert seen is not None and not ekf.diverged, i
            e = attacked.last
            assert abs(e.alpha_rad - plant.alpha_rad) < 5.0 * math.sqrt(e.covariance[0, 0])
            assert abs(seen[2] - plant.amplitude_estimate_rad) < 4.0 * e.amplitude_sigma_rad
    assert {"diverged", "reinit", "recovered", "trusted"} <= set(marks), marks
    # declared after divergence_samples angle periods without an accepted reading (the last
    # accepted one is a fusion delay, 2 s, and a latency behind the corruption)
    assert n <= marks["diverged"] - BURST_AT + 3 <= n + 3, marks
    assert ekf.divergences == 1 and ekf.epoch == 1
    run = marks["recovered"] - marks["reinit"]
    if case == "angle_only":  # the n-th agreeing angle reading, 1 s apart
        assert run == n - 1, marks
        assert ekf.restarts == 0
    elif case == "broken_run":  # the run starts again after the forged reading
        assert ekf.restarts >= 1
        assert n - 1 <= marks["recovered"] - marks["forged"] <= n + 2, marks
    else:  # n GNSS fixes, 10 s apart (5 % lost), after the angle's n
        assert run >= 10 * (n - 1), marks


def test_the_evidence_timeout_is_in_the_periods_the_readings_really_come():
    """A channel is read at most once a control step: config/sensors.yaml's 10 Hz angle on a
    0.5 Hz loop comes every 2 s, so divergence_samples of its periods are 40 s (0.1 s periods
    would declare a divergence at every lost reading); with the GNSS on, the faster (angle)."""
    specs = {"exit_angle": ChannelSpec(rate_hz=10.0), "gnss": ChannelSpec(rate_hz=0.1),
             "reel_length": ChannelSpec(), "reel_rate": ChannelSpec(),
             "tension": ChannelSpec()}
    got = EstimatorSettings.from_config(MissionConfig(control_rate_hz=0.5), specs)
    assert (got.alpha_period_s, got.evidence_timeout_s) == (2.0, 40.0)
    assert got.alpha_channels == ("exit_angle", "gnss")
    specs["exit_angle"] = ChannelSpec(dropout=1.0)  # off: the GNSS alone, every 10 s
    got = EstimatorSettings.from_config(MissionConfig(control_rate_hz=10.0), specs)
    assert (got.alpha_period_s, got.alpha_channels) == (10.0, ("gnss",))
