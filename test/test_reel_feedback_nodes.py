"""Issue 23, forged reel feedback, through real nodes in real time (the attack's mode): the plant
with reel_source 'joint_states', the reel driver, the controller and the release logic (real
rclpy, Fast DDS), on the short mission (0.5 Hz control, 60 -> 65 deg). Before, two forged
/joint_states samples 20 km below the reel that continued each other re-anchored the plant's
reel: its stretched length went to -1e6 m, it kept stepping, and nothing was ever released."""

import math

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.parameter import Parameter

from faultlab.joint_relay import DRIVER_JOINT_REMAP, ForgedJointStatesNode, JointFaultRelayNode
from tether_deployer.core.config import MissionConfig
from tether_deployer.flight.plant import run_sampled_mission
from tether_deployer.nodes.diagnostics import WARN
from tether_deployer.nodes.params import mission_overrides
from tether_deployer.nodes.reel_driver import DRIVER_KEYS, ReelDriverNode
from tether_deployer.nodes.runner import run_mission
from tether_deployer.nodes.topics import DIAGNOSTICS_QOS

SHORT = MissionConfig(model="full", control_rate_hz=0.5, initial_amplitude_deg=60.0,
                      target_amplitude_deg=65.0)
DT = 1.0 / SHORT.control_rate_hz
SPEEDUP = 400.0
FEEDBACK_STATUS = "plant: reel feedback"


def realtime_hil(extra, remap=None):
    """The mission in real time with the driver in the loop and extra(context) -> node beside
    it; (summary, plant, extra node, the states (step, reel length), the plant's feedback
    statuses (level, message))."""
    nodes, states, statuses = {}, [], []

    def on_diagnostics(msg):
        statuses.extend((s.level, s.message) for s in msg.status if s.name == FEEDBACK_STATUS)

    def on_nodes(plant, _controller, _release, context):
        nodes["plant"] = plant
        driver = ReelDriverNode(
            context=context, cli_args=["--ros-args", *remap] if remap else None,
            parameter_overrides=mission_overrides(SHORT, DRIVER_KEYS) + [
                Parameter("time_mode", value="realtime"), Parameter("speedup", value=SPEEDUP)])
        nodes["extra"] = extra(context)
        listener = Node("diagnostics_listener", context=context)
        listener.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics,
                                     DIAGNOSTICS_QOS)
        return [driver, nodes["extra"], listener]

    got = run_mission(SHORT, time_mode="realtime", speedup=SPEEDUP, on_nodes=on_nodes,
                      wall_timeout_s=120.0, plant_parameters={"reel_source": "joint_states"},
                      record_callback=lambda m: states.append((m.step, m.reel_length_m)))
    return got, nodes["plant"], nodes["extra"], states, statuses


def assert_released_at_the_nominal_crossing(got):
    """Released once, at the crossing the mission without faults releases at (real time:
    within a few control periods of it)."""
    nominal = run_sampled_mission(SHORT).release
    assert got["status"] == "released" and got["messages_by_topic"]["separation"] == 1
    rel = got["release"]
    assert abs(rel["time_s"] - nominal["time_s"]) <= 4 * DT
    assert got["separation"]["alpha_rate_rad_s"] > 0.0


def assert_the_reel_never_moved_with_them(plant, states):
    steps = [k for k, _ in states]
    lengths = [length for _, length in states]
    jumps = [abs(b - a) for a, b in zip(lengths, lengths[1:], strict=False)]
    assert max(jumps) < 3.0 * DT * 10  # never more than ten steps at the rate limit
    assert min(lengths) > SHORT.initial_length_m - 1000.0
    assert steps == sorted(steps)
    assert plant.feedback_figures()["reanchors"] == 0
    assert plant.sim.violation is None


def test_two_forged_samples_20_km_below_the_reel_that_continue_each_other_move_nothing():
    """A fault relay between the driver and the plant (the same publisher: its sequence
    numbers continue) puts the reel's samples of step 600 and the next 20 km below it: both
    refused as beyond the reel's reach, and the mission goes on to the nominal crossing."""
    got, plant, relay, states, _ = realtime_hil(
        lambda context: JointFaultRelayNode(context=context, dt_s=DT, jump_at_step=600,
                                            jump_m=-20000.0, jump_messages=2),
        remap=DRIVER_JOINT_REMAP)
    assert relay.counts["jumped"] == 2
    assert_the_reel_never_moved_with_them(plant, states)
    fb = plant.feedback_figures()
    assert 1 <= fb["refused"]["implausible"] <= 2  # (one may be lost on the best-effort link)
    assert "beyond the reel's reach" in fb["last_refusal"] or "off what its rates" in (
        fb["last_refusal"])
    assert_released_at_the_nominal_crossing(got)


def test_a_second_publisher_on_joint_states_is_detected_refused_and_reported():
    """An intruder publishes on /joint_states beside the driver from step 300: ten samples,
    in pairs 20 km below the reel, stamped 1 and 2 ms after the reel's, continuing each other. The
    plant counts the second publisher, reports it (WARN), refuses its samples as another
    source and releases at the nominal crossing."""
    got, plant, intruder, states, statuses = realtime_hil(
        lambda context: ForgedJointStatesNode(context=context, dt_s=DT, from_step=300,
                                              forged=10, offset_m=-20000.0))
    assert intruder.counts["sent"] == 10
    assert_the_reel_never_moved_with_them(plant, states)
    fb = plant.feedback_figures()
    assert fb["publishers_max"] == 2
    assert 1 <= fb["refused"]["source"] <= 10 and fb["refused"]["implausible"] == 0
    assert "another publisher" in fb["last_refusal"]
    warned = [m for level, m in statuses if level == WARN and "2 publishers" in m]
    assert warned, statuses[-3:]
    assert_released_at_the_nominal_crossing(got)
    assert math.isfinite(got["release"]["theta_rad"])
