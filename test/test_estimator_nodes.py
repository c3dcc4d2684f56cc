"""The estimator node in the loop (nodes.estimator, nodes.sensors): the mission through the
nodes on the plant's sensors against the same mission of flight.plant.run_sampled_mission."""

from __future__ import annotations

import math

import pytest
from test_estimation import SUITE

from tether_deployer.core.config import MissionConfig
from tether_deployer.flight.plant import run_sampled_mission
from tether_deployer.nodes.runner import run_mission


def test_mission_through_the_estimator_node_releases_as_the_sampled_loop():
    cfg = MissionConfig(model="reduced", control_rate_hz=1.0, initial_amplitude_deg=60.0,
                        state_source="estimate", sensor_seed=3, **SUITE)
    nodes = run_mission(cfg)
    sampled_summary = run_sampled_mission(cfg).summary()
    sampled = sampled_summary["release"]
    truth = run_sampled_mission(cfg.replace(state_source="truth")).summary()["release"]
    release = nodes["release"]
    assert nodes["status"] == "released"
    assert release["step"] == pytest.approx(sampled["step"], abs=1)
    assert release["amplitude_deg"] == pytest.approx(sampled["amplitude_deg"], abs=0.05)
    assert abs(math.degrees(release["alpha_rad"])) < 0.5
    assert release["amplitude_deg"] == pytest.approx(truth["amplitude_deg"], abs=1.0)
    est = nodes["estimator"]
    assert not est["diverged"] and est["accepted"] > 1000
    assert est["readings"] == est["sensor_messages"]  # every reading arrived, none lost
    assert nodes["faults"]["rejected_separations"] == 0  # named a state the plant published
    # The hold is the swing law's latch, not the controller's holds before the estimate is
    # ready (those read t = 0 before the plant kept only the hold that lasts).
    hold = nodes["hold"]
    assert hold["time_s"] > 1000.0 and hold["amplitude_deg"] >= cfg.target_amplitude_deg
    assert hold["time_s"] == pytest.approx(sampled_summary["hold"]["time_s"], abs=2.0)
