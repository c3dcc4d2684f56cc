"""simulate's speed work (issue 25) changes no number it should not: the Hermite interpolant on
lists of floats, the reel rate bound once a run, the full model's sparse samples of a quiet
tension (bench/bench_simulate.py times them)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import ode

from tether_deployer.core.config import MissionConfig
from tether_deployer.flight import simulate as simulate_module
from tether_deployer.flight.simulate import _hermite, simulate
from tether_deployer.mission.machine import MissionMachine


def test_the_hermite_interpolant_on_lists_is_the_arrays_bit_for_bit():
    rng = np.random.default_rng(25)
    for _ in range(200):
        y0, f0, y1, f1 = (rng.standard_normal(6) * 10.0 ** rng.integers(-6, 6, 6)
                          for _ in range(4))
        t0, t1 = sorted(rng.uniform(0.0, 1e4, 2))
        tt = rng.uniform(t0, t1)
        on_lists = _hermite(t0, y0.tolist(), f0.tolist(), t1, y1.tolist(), f1.tolist(), tt)
        assert isinstance(on_lists, list)
        assert np.array_equal(np.array(on_lists), _hermite(t0, y0, f0, t1, y1, f1, tt))


@pytest.mark.parametrize("cfg", [MissionConfig(), MissionConfig(reel_rate_max_mps=0.5),
                                 MissionConfig(deployment="static")])
def test_the_reel_rate_bound_for_a_run_is_the_machines(cfg):
    """MissionMachine.reel_rate_function: the phase's reel rate bound once, the same numbers as
    reel_rate_mps (swinging, clamped, deploying, held) on floats and on arrays."""
    m = MissionMachine(cfg, length_of=lambda y: y[3])
    rng = np.random.default_rng(3)
    for phase in ("start", "hold"):
        if phase == "hold":
            m.enter_hold(10.0, [0.1, 0.2, 1e-3, 25e3])
        rate = m.reel_rate_function()
        for _ in range(50):
            y = np.array([rng.uniform(0, 6), rng.uniform(-1, 1), rng.uniform(-3e-3, 3e-3),
                          rng.uniform(1e3, 3e4)])
            t = rng.uniform(10.0, 500.0)
            assert rate(t, y.tolist()) == m.reel_rate_mps(t, y)
            assert rate(t, y) == m.reel_rate_mps(t, y.tolist())


def test_the_full_models_quiet_tension_is_sampled_sparsely(monkeypatch):
    """The full model's tension track samples LSODA's trajectory at most 2 s apart only where the
    tension is not quiet (_TensionTrack._longest): on the default mission (2.8 orbits, nine
    slack episodes) fewer samples than one every 2 s (it took 8,544 integrate calls before,
    4,272 now), with the same release and slack episodes."""
    calls = [0]
    integrate = ode.integrate

    def counted(self, *args, **kwargs):
        calls[0] += 1
        return integrate(self, *args, **kwargs)

    monkeypatch.setattr(ode, "integrate", counted)
    result = simulate(MissionConfig(), "full")
    summary = result.summary()
    every_2_s = summary["mission_time_s"] / simulate_module._TensionTrack.SPACING_S
    assert calls[0] < 0.7 * every_2_s
    assert summary["status"] == "released" and summary["slack"]["episodes"] == 9
    assert math.isfinite(summary["tension_max_n"]) and summary["tension_min_n"] == 0.0
