"""The estimator node in the loop (nodes.estimator, nodes.sensors): the mission through the
nodes on the plant's sensors against the same mission of flight.plant.run_sampled_mission."""

from __future__ import annotations

import math

import pytest
from sensor_msgs.msg import JointState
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
    # nobody in the mission reads the covariance: it is not built and sent for nobody (the
    # recorded mission of test_bag_topics has it, one per estimate)
    assert est["published"]["state_estimate"] > 1000 and est["published"]["covariance"] == 0
    assert nodes["faults"]["rejected_separations"] == 0  # named a state the plant published
    # The hold is the swing law's latch, not the controller's holds before the estimate is
    # ready (those read t = 0 before the plant kept only the hold that lasts).
    hold = nodes["hold"]
    assert hold["time_s"] > 1000.0 and hold["amplitude_deg"] >= cfg.target_amplitude_deg
    assert hold["time_s"] == pytest.approx(sampled_summary["hold"]["time_s"], abs=2.0)


def test_25_forged_exit_angles_at_one_stamp_leave_the_mission_releasing():
    """Issue 23's attack through the real nodes: at step 300 a probe node puts 25 exit-angle
    readings 0.5 rad off onto the sensor topic, all with one stamp. The estimator refuses each
    by the gate and counts it, and that is all: it does not diverge (it did, and latched NaN
    estimates to the time limit), and the mission releases at the step it releases without
    them (the sampled loop's, which the nodes match within a step)."""
    from rclpy.node import Node

    from faultlab.campaign import short_config
    from faultlab.forgery import BURST, burst
    from tether_deployer.nodes.sensors import EXIT_ANGLE_TOPIC, to_message
    from tether_deployer.nodes.topics import LOCKSTEP, STATE_QOS
    from tether_deployer.reports.sensing import sensor_suite

    cfg = short_config(state_source="estimate")
    cfg = cfg.replace(**sensor_suite(cfg))
    nominal = run_sampled_mission(cfg).release
    latest, sent, probe = {}, [], {}

    def on_nodes(plant, controller, release, context):
        probe["node"] = node = Node("attacker", context=context)
        probe["pub"] = node.create_publisher(JointState, EXIT_ANGLE_TOPIC, STATE_QOS[LOCKSTEP])
        suite = plant.sensors.suite
        sample = suite.sample

        def sampled(t, truth):  # the plant's genuine readings, as it publishes them
            readings = sample(t, truth)
            latest.update((m.channel, m) for m in readings)
            return readings

        suite.sample = sampled
        return [node]

    def on_state(msg):
        if msg.step == 300:
            now = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            for m in burst("same_stamp", latest["exit_angle"], now, 1.0)[1]:
                probe["pub"].publish(to_message(m))
                sent.append(m)

    got = run_mission(cfg, record_callback=on_state, on_nodes=on_nodes)
    assert len(sent) == BURST and len({m.stamp_s for m in sent}) == 1
    est = got["estimator"]
    assert est["rejected"]["gate"] >= BURST and not est["diverged"]
    assert got["status"] == "released" and got["messages_by_topic"]["separation"] == 1
    assert got["release"]["step"] == pytest.approx(nominal["step"], abs=1)
    assert abs(got["release"]["alpha_rad"]) <= got["separation"]["alpha_rate_rad_s"] / \
        cfg.control_rate_hz
