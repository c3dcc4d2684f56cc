"""The ROS 2 nodes with real rclpy (Fast DDS), in this process.

Each test uses its own rclpy context on a random DDS domain (101..199, discovery on this host), so
tests do not see each other or other ROS graphs. Missions run at control_rate_hz = 1 (or 0.5):
dt = 1-2 s against a libration period of about 3,100 s, about 15,000 (7,500) lockstep steps.
"""

import ast
import math
from pathlib import Path

import numpy as np
import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from samples import ARMED_RATE, UNARMED_RATE, state_msg, vertical_crossing
from std_msgs.msg import Float64MultiArray

from tether_deployer.core import schema
from tether_deployer.core.config import MissionConfig
from tether_deployer.core.reel import MODE_HOLD
from tether_deployer.flight.plant import run_sampled_mission
from tether_deployer.flight.simulate import simulate
from tether_deployer.nodes.controller import CONTROLLER_KEYS, ControllerNode
from tether_deployer.nodes.params import mission_overrides
from tether_deployer.nodes.plant import PlantNode
from tether_deployer.nodes.release_logic import RELEASE_KEYS, ReleaseLogicNode
from tether_deployer.nodes.runner import run_mission
from tether_deployer.nodes.topics import (
    COMMAND_QOS,
    COMMAND_TOPIC,
    SEPARATION_QOS,
    SEPARATION_TOPIC,
    STATE_QOS,
    STATE_TOPIC,
)
from tether_deployer_msgs.msg import ReelCommand, Separation, TetherState

ROOT = Path(__file__).resolve().parents[1]
TIMING_KEYS = {"wall_time_s", "real_time_factor", "steps_per_s", "executor", "domain_id"}




# -- the whole mission -----------------------------------------------------------------------------
def test_mission_through_the_nodes_releases_once_at_the_vertical_and_agrees_with_simulate():
    cfg = MissionConfig(model="full", control_rate_hz=1.0)
    separations, states = [], []

    def observer(_plant, _controller, _release, context):
        node = Node("observer", context=context)
        node.create_subscription(Separation, SEPARATION_TOPIC, separations.append,
                                 SEPARATION_QOS)
        return [node]

    def record(msg):
        states.append((msg.step, msg.capsule_attached, msg.alpha_rad, msg.alpha_rate_rad_s))

    got = run_mission(cfg, record_callback=record, on_nodes=observer)
    print({k: got[k] for k in ("control_steps", "messages", "wall_time_s", "steps_per_s")})
    assert got["status"] == "released"
    assert got["state_resends"] == 0 and got["rejected_commands"] == 0
    rel = got["release"]
    # At the vertical, swinging the slowing way, above the target amplitude.
    assert rel["alpha_rate_rad_s"] > 0.0
    assert 0.0 <= rel["alpha_rad"] <= rel["alpha_rate_rad_s"] * 1.0  # at most one step past
    assert rel["amplitude_deg"] >= cfg.target_amplitude_deg
    # Exactly once: one Separation published and received; the plant reports the detachment.
    assert got["messages_by_topic"]["separation"] == 1 and len(separations) == 1
    sep = separations[0]
    assert sep.true_anomaly_rad == rel["theta_rad"]
    assert sep.perigee_altitude_m == pytest.approx(rel["perigee_altitude_m"], rel=1e-12)
    assert sep.delta_h_m == pytest.approx(rel["delta_h_m"], rel=1e-12)
    # The plant reports the detachment from the first state it publishes after the Separation
    # reached it (a state or two after the one the release was decided on: those in between are
    # superseded, the release itself is applied at its state, see docs/interfaces.md).
    first = next(i for i, s in enumerate(states) if not s[1])
    assert all(not s[1] for s in states[first:])
    assert rel["step"] < states[first][0] <= rel["step"] + 5
    # The mission agrees with the reference integrator ...
    ref = simulate(cfg).summary()
    assert rel["theta_rad"] == pytest.approx(ref["release"]["theta_rad"], abs=0.01)
    assert rel["amplitude_deg"] == pytest.approx(ref["release"]["amplitude_deg"], abs=0.5)
    assert len(got["turning_points"]) == len(ref["turning_points"])
    # ... and is exactly the ROS-free closed loop on the same samples (lockstep is deterministic).
    sampled = run_sampled_mission(cfg).summary()
    assert {k: got[k] for k in sampled} == sampled
    assert got["control_steps"] == states[-1][0] == states[first][0]
    assert got["rmw"].startswith("rmw_")


@pytest.mark.parametrize("model", ["beads", "full"])
def test_tether_shape_marker_runs_from_the_mother_to_the_published_capsule(model):
    """tether/shape: a LINE_STRIP from the origin through the beads' nodes (the straight line
    of the other models) to the capsule, whose last point is the capsule position published
    with the same stamp; deleted once released."""
    from geometry_msgs.msg import PointStamped
    from visualization_msgs.msg import Marker

    from tether_deployer.nodes.topics import CAPSULE_POSITION_TOPIC, SHAPE_QOS, TETHER_SHAPE_TOPIC

    cfg = MissionConfig(model=model, tether_segments=5, control_rate_hz=0.5,
                        initial_amplitude_deg=60.0, target_amplitude_deg=65.0,
                        initial_out_of_plane_deg=5.0 if model == "beads" else 0.0)
    shapes, positions = [], {}

    def viewer(_plant, _controller, _release, context):
        node = Node("viewer", context=context)
        node.create_subscription(Marker, TETHER_SHAPE_TOPIC, shapes.append, SHAPE_QOS)
        node.create_subscription(
            PointStamped, CAPSULE_POSITION_TOPIC,
            lambda m: positions.__setitem__((m.header.stamp.sec, m.header.stamp.nanosec),
                                            (m.point.x, m.point.y, m.point.z)),
            STATE_QOS["lockstep"])
        return [node]

    got = run_mission(cfg, on_nodes=viewer)
    assert got["status"] == "released"
    drawn = [m for m in shapes if m.action == Marker.ADD]
    assert len(drawn) > 100 and shapes[-1].action == Marker.DELETE
    compared, bow = 0, []
    for m in drawn:
        assert m.type == Marker.LINE_STRIP and m.header.frame_id == "orbital"
        xyz = np.array([(p.x, p.y, p.z) for p in m.points])
        assert (len(xyz) == 2 if model == "full" else len(xyz) >= 3) and np.all(xyz[0] == 0.0)
        segments = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
        assert np.all(segments > 0.0)
        bow.append(segments.sum() / np.linalg.norm(xyz[-1]) - 1.0)
        capsule = positions.get((m.header.stamp.sec, m.header.stamp.nanosec))
        if capsule is not None:
            assert tuple(xyz[-1]) == capsule  # the same state, to the bit
            compared += 1
    assert compared > 100
    # The strip is never shorter than the chord; taut, the beads' tether is nearly straight
    # (its sag under the small transverse loads: measured 7e-5 of the length here).
    assert min(bow) >= -1e-12 and max(bow) < (1e-3 if model == "beads" else 1e-12)
    if model == "beads":  # in 3-D: out of the orbit plane, the tether's nodes off the chord
        assert max(abs(p.z) for m in drawn for p in m.points) > 100.0


def test_the_same_mission_on_both_executors_and_repeatedly_in_one_process():
    cfg = MissionConfig(model="reduced", control_rate_hz=0.5)
    events = run_mission(cfg, executor="events")
    single = run_mission(cfg, executor="single")
    assert events["status"] == single["status"] == "released"
    assert {k: v for k, v in events.items() if k not in TIMING_KEYS} == {
        k: v for k, v in single.items() if k not in TIMING_KEYS}
    print("steps/s events", round(events["steps_per_s"]), "single", round(single["steps_per_s"]))
    ref = simulate(cfg).summary()
    assert events["release"]["theta_rad"] == pytest.approx(ref["release"]["theta_rad"], abs=0.01)
    assert events["release"]["amplitude_deg"] == pytest.approx(ref["release"]["amplitude_deg"],
                                                               abs=0.5)


def test_time_limit_ends_a_mission_that_never_arms():
    cfg = MissionConfig(model="reduced", control_rate_hz=0.5, target_amplitude_deg=89.0,
                        time_limit_orbits=0.2)
    got = run_mission(cfg)
    assert got["status"] == "time_limit" and got["release"] is None
    assert got["mission_time_s"] >= 0.2 * cfg.orbit.period_s - 2.0


# -- controller ------------------------------------------------------------------------------------
def test_controller_refuses_bad_parameters_with_a_reason_and_keeps_running(graph):
    controller = graph.add(ControllerNode(context=graph.context))
    commands = []
    graph.probe.create_subscription(ReelCommand, COMMAND_TOPIC, commands.append, COMMAND_QOS)
    state_pub = graph.probe.create_publisher(TetherState, STATE_TOPIC, STATE_QOS["lockstep"])
    client = AsyncParameterClient(graph.probe, "controller")
    assert graph.spin_until(lambda: client.services_are_ready(), 10.0)

    def set_remote(name, value):
        future = client.set_parameters([Parameter(name, value=value)])
        assert graph.spin_until(future.done, 10.0)
        return future.result().results[0]

    for name, value in [("lambda_m", -1.0), ("lambda_m", math.nan),
                        ("target_amplitude_deg", 95.0), ("reel_rate_max_mps", 0.0),
                        ("control_rate_hz", 5.0), ("lambda_m", "fast")]:
        result = set_remote(name, value)
        assert not result.successful, (name, value)
        assert result.reason, (name, value)
    assert "reel_rate_max_mps" in set_remote("reel_rate_max_mps", 0.0).reason  # MissionConfig's
    assert controller.law.lambda_m == 750.0 and controller.law.rate_limit_mps == 3.0
    assert set_remote("lambda_m", 500).successful  # an integer is taken as the float
    assert controller.get_parameter("lambda_m").value == 500.0
    # Still running, on the new gain: one command answers one state, state_step = its step.
    assert graph.spin_until(lambda: state_pub.get_subscription_count() >= 1
                            and controller._command_pub.get_subscription_count() >= 1)
    state_pub.publish(state_msg(7))
    assert graph.spin_until(lambda: len(commands) == 1)
    assert commands[0].state_step == 7 and commands[0].mode == ReelCommand.MODE_RATE
    assert commands[0].reel_rate_mps == pytest.approx(-0.5)
    assert set_remote("enabled", False).successful
    state_pub.publish(state_msg(8))
    assert graph.spin_until(lambda: len(commands) == 2)
    assert commands[1].mode == ReelCommand.MODE_HOLD and commands[1].sequence > commands[0].sequence


def test_an_integer_for_a_float_parameter_is_taken_as_the_float(graph, tmp_path):
    """`--ros-args -p lambda_m:=600`, a parameter file's `eccentricity: 0` and an int in
    parameter_overrides all give DOUBLE parameters (rclpy alone would refuse them), and the
    parameters stay statically typed."""
    params = tmp_path / "ints.yaml"
    params.write_text("/**:\n  ros__parameters:\n    eccentricity: 0\n"
                      "    orbit_radius_m: 6645000\n")
    controller = graph.add(ControllerNode(context=graph.context, cli_args=[
        "--ros-args", "-p", "lambda_m:=600", "--params-file", str(params)],
        parameter_overrides=[Parameter("capsule_mass_kg", value=7)]))
    for name, value in (("lambda_m", 600.0), ("eccentricity", 0.0),
                        ("orbit_radius_m", 6645000.0), ("capsule_mass_kg", 7.0)):
        got = controller.get_parameter(name)
        assert got.type_ == Parameter.Type.DOUBLE and got.value == value, name
        descriptor = controller.describe_parameter(name)
        assert descriptor.type == ParameterType.PARAMETER_DOUBLE, name
        assert not descriptor.dynamic_typing, name
    assert controller.law.lambda_m == 600.0
    assert not controller.set_parameters([Parameter("lambda_m", value="fast")])[0].successful
    assert controller.set_parameters([Parameter("lambda_m", value=500)])[0].successful
    assert controller.get_parameter("lambda_m").value == 500.0
    assert mission_overrides(MissionConfig(lambda_m=600), ["lambda_m"])[0].type_ == (
        Parameter.Type.DOUBLE)


def test_descriptors_and_start_up_checks_come_from_the_schema(graph):
    controller = graph.add(ControllerNode(context=graph.context))
    release = graph.add(ReleaseLogicNode(context=graph.context))
    for node, keys in ((controller, CONTROLLER_KEYS), (release, RELEASE_KEYS)):
        for name in keys:
            p, d = schema.BY_NAME[name], node.describe_parameter(name)
            assert d.description == p.long_description() and d.read_only == p.read_only, name
            ranges = {"float": d.floating_point_range, "int": d.integer_range}.get(p.kind, [])
            assert [(r.from_value, r.to_value) for r in ranges] == (
                [(p.low, p.high)] if p.numeric else []), name
    assert release.describe_parameter("release_after_librations").integer_range[0].to_value == (
        100000)
    # An exclusive bound is within the descriptor's (inclusive) range: the on-set check refuses it.
    result = controller.set_parameters([Parameter("target_amplitude_deg", value=90.0)])[0]
    assert not result.successful
    assert result.reason.startswith("target_amplitude_deg: must be in (0, 90) deg, got 90.0")
    assert controller.set_parameters([Parameter("lambda_m", value=1.0e6)])[0].successful
    # At start: out of the descriptor's range (rclpy), or on an exclusive bound (the schema).
    with pytest.raises(InvalidParameterValueException, match="control_rate_hz"):
        ControllerNode(context=graph.context, node_name="c2",
                       cli_args=["--ros-args", "-p", "control_rate_hz:=1000000.0"])
    with pytest.raises(ValueError, match=r"^control_rate_hz: must be in \(0, 10000\] Hz"):
        ControllerNode(context=graph.context, node_name="c3",
                       cli_args=["--ros-args", "-p", "control_rate_hz:=0.0"])


def test_controller_ros2_control_output_publishes_the_same_rate(graph):
    controller = graph.add(ControllerNode(context=graph.context, parameter_overrides=[
        Parameter("ros2_control_controller_name", value="reel_velocity_controller")]))
    arrays, commands = [], []
    graph.probe.create_subscription(Float64MultiArray, "/reel_velocity_controller/commands",
                                    arrays.append, COMMAND_QOS)
    graph.probe.create_subscription(ReelCommand, COMMAND_TOPIC, commands.append, COMMAND_QOS)
    state_pub = graph.probe.create_publisher(TetherState, STATE_TOPIC, STATE_QOS["lockstep"])
    assert graph.spin_until(lambda: state_pub.get_subscription_count() >= 1
                            and controller._command_pub.get_subscription_count() >= 1
                            and controller._array_pub.get_subscription_count() >= 1)
    # Just below the 74.5 deg target at the vertical, then (one step on) just above it: hold.
    r1, r2 = 1.9440e-3, 1.9470e-3
    state_pub.publish(state_msg(1, -1e-4, r1))
    state_pub.publish(state_msg(2, -1e-4 + 0.5 * (r1 + r2) * 0.1, r2))
    assert graph.spin_until(lambda: len(arrays) == 2 and len(commands) == 2)
    assert list(arrays[0].data) == [pytest.approx(-750.0 * r1)]
    assert commands[0].reel_rate_mps == arrays[0].data[0]
    assert list(arrays[1].data) == [0.0] and commands[1].mode == ReelCommand.MODE_HOLD


# -- release logic ---------------------------------------------------------------------------------
def test_release_logic_fires_once_at_the_vertical_and_ignores_repeated_states(graph):
    graph.add(ReleaseLogicNode(context=graph.context))
    separations = []
    state_pub = graph.probe.create_publisher(TetherState, STATE_TOPIC, STATE_QOS["lockstep"])
    assert graph.spin_until(lambda: state_pub.get_subscription_count() >= 1)
    unarmed = vertical_crossing(1, alpha_rate=UNARMED_RATE)  # a crossing while not armed
    armed = vertical_crossing(10)  # armed on its 2nd and 3rd states, crosses at its 5th
    samples = unarmed + armed[:3] + [armed[2]] + armed[3:] + vertical_crossing(20)
    for m in samples:
        state_pub.publish(m)
    graph.spin_until(lambda: False, 0.5)
    graph.probe.create_subscription(Separation, SEPARATION_TOPIC, separations.append,
                                    SEPARATION_QOS)  # late joiner: transient local delivers
    assert graph.spin_until(lambda: len(separations) == 1)
    graph.spin_until(lambda: False, 0.3)
    assert len(separations) == 1
    sep = separations[0]
    assert sep.header.stamp == armed[4].header.stamp
    assert sep.alpha_rad == armed[4].alpha_rad and sep.alpha_rate_rad_s == ARMED_RATE
    assert sep.delta_h_m < 0.0 and sep.perigee_altitude_m < 6645.0e3 - 6378137.0


# -- plant as a reel driver (real-time mode) -------------------------------------------------------
def test_plant_rejects_stale_commands_and_holds_on_timeout(graph):
    plant = graph.add(PlantNode(context=graph.context, parameter_overrides=[
        Parameter("time_mode", value="realtime"), Parameter("control_rate_hz", value=20.0),
        Parameter("command_timeout_s", value=0.3)]))
    states = []
    graph.probe.create_subscription(TetherState, STATE_TOPIC,
                                    lambda m: states.append((m.step, m.reel_rate_mps)),
                                    STATE_QOS["realtime"])
    pub = graph.probe.create_publisher(ReelCommand, COMMAND_TOPIC, COMMAND_QOS)
    assert graph.spin_until(lambda: pub.get_subscription_count() >= 1 and len(states) > 2)

    def send(sequence, rate, mode=ReelCommand.MODE_RATE, brake_force_n=0.0, stamp_ns=None):
        c = ReelCommand()
        c.sequence, c.reel_rate_mps, c.mode = sequence, rate, mode
        c.brake_force_n = brake_force_n
        stamp_ns = round(plant.sim.t * 1e9) if stamp_ns is None else stamp_ns
        c.header.stamp.sec, c.header.stamp.nanosec = divmod(stamp_ns, 10**9)
        pub.publish(c)
        return stamp_ns

    first = send(5, 1.0)
    assert graph.spin_until(lambda: plant.sim.reel.command_mps == 1.0)
    send(6, 2.0, stamp_ns=first - 10**9)  # stale: answers a state 20 periods old
    send(5, 2.0, stamp_ns=first)  # repeated
    send(7, 2.0, stamp_ns=first + 10**10)  # from the future
    assert graph.spin_until(lambda: plant.rejected_commands == 3)
    assert plant.sim.reel.command_mps == 1.0
    send(6, math.nan)  # invalid: hold
    assert graph.spin_until(lambda: plant.sim.reel.mode == MODE_HOLD)
    send(7, 0.5)
    assert graph.spin_until(lambda: plant.sim.reel.command_mps == 0.5
                            and plant.sim.reel.mode != MODE_HOLD)
    # MODE_BRAKE: the motor idles, the tether slips off against the brake force
    send(8, 0.0, ReelCommand.MODE_BRAKE, 0.2)
    assert graph.spin_until(lambda: plant.sim.reel.braking and plant.sim.reel.brake_force_n == 0.2)
    invalid = plant.invalid_commands
    send(9, 0.0, ReelCommand.MODE_BRAKE, -1.0)  # a brake cannot push: refused, hold
    assert graph.spin_until(lambda: plant.sim.reel.mode == MODE_HOLD
                            and plant.invalid_commands == invalid + 1)
    send(10, 0.0, ReelCommand.MODE_BRAKE, math.inf)
    assert graph.spin_until(lambda: plant.invalid_commands == invalid + 2)
    send(11, 0.5)
    assert graph.spin_until(lambda: plant.sim.reel.command_mps == 0.5
                            and plant.sim.reel.mode != MODE_HOLD)
    # No command for command_timeout_s (wall): the reel holds.
    assert graph.spin_until(lambda: plant.sim.reel.mode == MODE_HOLD, 3.0)
    steps = [s[0] for s in states]
    assert steps == sorted(steps) and len(set(steps)) == len(steps)
    assert max(abs(s[1]) for s in states) <= 3.0


def test_launch_file_is_valid_python_with_the_three_nodes():
    source = (ROOT / "launch" / "mission.launch.py").read_text()
    tree = ast.parse(source)
    compile(tree, "mission.launch.py", "exec")
    functions = {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in functions
    for executable in ("plant", "controller", "release_logic"):
        assert f'"{executable}"' in source
    assert "aslanov2015.yaml" in source


def _changed(p: schema.Param, value):
    """Another valid value of the key: the next choice, or a number moved inside its range."""
    if p.kind == "choice":
        return p.choices[(p.choices.index(value) + 1) % len(p.choices)]
    moved = value * 1.1 + (1 if p.kind == "int" else 0.01 * (p.high - p.low) if
                           math.isfinite(p.high - p.low) else 1.0)
    moved = min(moved, p.high) if p.high_inclusive else min(moved, (value + p.high) / 2)
    return int(moved) if p.kind == "int" else moved


@pytest.mark.parametrize("base", [{"model": "full"}, {"model": "full", "gravity": "exact_j2"},
                                  {"model": "beads", "tether_segments": 4}],
                         ids=["full", "full-exact_j2", "beads"])
def test_a_mission_key_the_plant_node_does_not_declare_leaves_its_dynamics_unchanged(base):
    """PLANT_KEYS is what the plant node is given: every other key must be one the plant's
    simulation never reads (else a config would be silently ignored by the nodes)."""
    from tether_deployer.flight.plant import PlantSimulator
    from tether_deployer.nodes.plant import PLANT_KEYS

    def trajectory(cfg):
        sim = PlantSimulator(cfg)
        for _ in range(20):
            sim.command_rate(0.5)
            sim.step()
        return list(sim.y)

    cfg = MissionConfig(**base, control_rate_hz=1.0)
    reference = trajectory(cfg)
    others = [p for name, p in schema.BY_NAME.items() if name not in PLANT_KEYS]
    for p in others:
        value = _changed(p, getattr(cfg, p.name))
        assert value != getattr(cfg, p.name), p.name
        other = cfg.replace(**{p.name: value})
        assert trajectory(other) == reference, f"{p.name} changes the plant but is not a plant key"
    assert len(others) >= 10
