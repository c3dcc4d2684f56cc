"""Hardware in the loop, in one process: the plant with reel_source 'joint_states' and the reel
driver node (nodes.reel_driver) in the loop, real rclpy (Fast DDS), on the short mission
(0.5 Hz control, 60 -> 65 deg, about 1,575 steps)."""

import math
import time

import pytest
from builtin_interfaces.msg import Time
from rclpy.parameter import Parameter
from std_msgs.msg import Header

from tether_deployer.core.config import MissionConfig
from tether_deployer.nodes.params import mission_overrides
from tether_deployer.nodes.reel_driver import DRIVER_KEYS, ReelDriverNode
from tether_deployer.nodes.runner import run_mission

SHORT = MissionConfig(model="full", control_rate_hz=0.5, initial_amplitude_deg=60.0,
                      target_amplitude_deg=65.0)


class FlakyDriver(ReelDriverNode):
    """A driver whose /joint_states samples are lost for drop_wall_s of wall time once the
    model reaches drop_from_s (simulated): a cable pulled and put back."""

    drop_from_s = 1000.0
    drop_wall_s = 1.2

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.dropped = 0
        self._drop_until = None

    def _publish(self):
        if self.core.t_ns * 1e-9 >= self.drop_from_s and self._drop_until is None:
            self._drop_until = time.monotonic() + self.drop_wall_s
        if self._drop_until is not None and time.monotonic() < self._drop_until:
            self.dropped += 1
            return
        super()._publish()


def hil(cfg=SHORT, time_mode="lockstep", driver=ReelDriverNode, driver_params=None,
        plant_params=None, **kwargs):
    nodes = {}

    def on_nodes(plant, controller, release, context):
        nodes["plant"] = plant
        params = {"time_mode": time_mode, "speedup": kwargs.get("speedup", 100.0),
                  **(driver_params or {})}
        nodes["driver"] = driver(context=context, parameter_overrides=(
            mission_overrides(cfg, DRIVER_KEYS) + [Parameter(k, value=v)
                                                   for k, v in params.items()]))
        return [nodes["driver"]]

    summary = run_mission(cfg, time_mode=time_mode, on_nodes=on_nodes, wall_timeout_s=120.0,
                          plant_parameters={"reel_source": "joint_states",
                                            **(plant_params or {})}, **kwargs)
    return summary, nodes["plant"], nodes["driver"]


@pytest.fixture(scope="module")
def reference():
    return run_mission(SHORT)


def test_lockstep_with_the_driver_in_the_loop_agrees_with_the_mission(reference):
    got, plant, driver = hil()
    assert got["status"] == "released"
    ref, rel = reference["release"], got["release"]
    assert rel["step"] == ref["step"]
    assert rel["theta_rad"] == pytest.approx(ref["theta_rad"], abs=1e-9)
    assert rel["amplitude_deg"] == pytest.approx(ref["amplitude_deg"], abs=1e-3)
    assert got["hold"]["theta_rad"] == pytest.approx(reference["hold"]["theta_rad"], abs=1e-9)
    fb = plant.feedback_figures()
    assert fb["samples_used"] == got["control_steps"]
    assert sum(fb["refused"].values()) == 0 and not fb["lost_now"]
    assert driver.counts["refused"] == driver.counts["invalid"] == 0
    assert driver.watchdog.trips == 0 and plant.watchdog_trips == 0
    assert len(driver.latencies) >= got["control_steps"]


def test_the_forward_command_controller_input_gives_the_same_mission(reference):
    got, _plant, driver = hil(driver_params={"command_source": "ros2_control"},
                              ros2_control_controller_name="reel_velocity_controller")
    assert got["release"]["step"] == reference["release"]["step"]
    assert got["release"]["theta_rad"] == pytest.approx(reference["release"]["theta_rad"],
                                                        abs=1e-9)
    assert driver.counts["accepted"] >= got["control_steps"]


def test_realistic_lags_move_the_release_little(reference):
    got, plant, _driver = hil(driver_params={"time_constant_s": 0.05, "latency_s": 0.01,
                                             "counts_per_rev": 4096})
    rel, ref = got["release"], reference["release"]
    assert got["status"] == "released"
    assert abs(rel["theta_rad"] - ref["theta_rad"]) < 0.01
    assert abs(rel["amplitude_deg"] - ref["amplitude_deg"]) < 0.5
    assert sum(plant.feedback_figures()["refused"].values()) == 0


def test_lockstep_waits_through_lost_feedback_and_the_mission_is_unchanged(reference):
    got, plant, driver = hil(driver=FlakyDriver, plant_params={"reel_feedback_timeout_s": 0.3})
    assert driver.dropped > 0
    fb = plant.feedback_figures()
    assert fb["gaps"] == 1 and fb["gap_max_s"] > 0.3 and not fb["lost_now"]
    assert got["release"]["step"] == reference["release"]["step"]
    assert got["release"]["theta_rad"] == pytest.approx(reference["release"]["theta_rad"],
                                                        abs=1e-9)


def test_realtime_lost_feedback_withholds_states_the_controller_holds_and_it_resumes():
    states = []
    FlakyDriver.drop_from_s = 600.0
    got, plant, driver = hil(time_mode="realtime", driver=FlakyDriver, speedup=400.0,
                             record_callback=lambda m: states.append(
                                 (m.step, m.reel_rate_mps, m.capsule_attached)),
                             plant_params={"reel_feedback_timeout_s": 0.1})
    assert driver.dropped > 0
    fb = plant.feedback_figures()
    assert fb["gaps"] >= 1
    gap = fb["gap_episodes"][0]
    steps = [s[0] for s in states]
    # no tether/state for the steps of the gap, and the stream resumes after it
    assert not any(gap["from_step"] < k <= gap["to_step"] for k in steps)
    assert steps[-1] > gap["to_step"]
    assert got["status"] == "released" and got["release"]["step"] > gap["to_step"]
    assert got["faults"]["controller_safety_holds"] > 0
    assert abs(gap["resync_m"]) < 50.0
    assert math.isfinite(got["release"]["theta_rad"])


def test_the_realtime_start_up_switches_refuse_a_value_of_the_wrong_type_by_name():
    """realtime_wait_for_command (plant) and publish_on_command (reel driver) are read-only
    booleans: anything else stops the node at start with a message naming the parameter."""
    import rclpy
    from rclpy.context import Context
    from rclpy.exceptions import InvalidParameterTypeException

    from tether_deployer.nodes.plant import PlantNode

    context = Context()
    rclpy.init(context=context)
    try:
        for cls, name in ((PlantNode, "realtime_wait_for_command"),
                          (ReelDriverNode, "publish_on_command")):
            for bad in ("yes", 1.5):
                with pytest.raises(InvalidParameterTypeException, match=name):
                    cls(context=context, parameter_overrides=[Parameter(name, value=bad)])
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.parametrize("time_mode, first", [("realtime", "state"), ("realtime", "clock"),
                                              ("lockstep", "state")])
def test_a_command_before_the_driver_syncs_to_the_plant_trips_no_watchdog(graph, time_mode,
                                                                           first):
    """A command that reaches a starting driver before the plant's time (its first state or
    /clock, here at t = 100 s) released the brake at t = 0 and the sync then counted the
    1,000 periods from 0 to 100 s as periods without a command: a trip at start-up. The
    watchdog counts from the plant's time on: it still trips when the commands stop."""
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock

    from tether_deployer.nodes.topics import (
        CLOCK_QOS,
        CLOCK_TOPIC,
        COMMAND_QOS,
        COMMAND_TOPIC,
        STATE_QOS,
        STATE_TOPIC,
    )
    from tether_deployer_msgs.msg import ReelCommand, TetherState

    cfg = MissionConfig(control_rate_hz=10.0)
    driver = graph.add(ReelDriverNode(context=graph.context, parameter_overrides=(
        mission_overrides(cfg, DRIVER_KEYS) + [Parameter("time_mode", value=time_mode),
                                               Parameter("speedup", value=1.0)])))
    node = graph.add(Node("plant_and_controller", context=graph.context))
    commands = node.create_publisher(ReelCommand, COMMAND_TOPIC, COMMAND_QOS)
    states = node.create_publisher(TetherState, STATE_TOPIC, STATE_QOS[time_mode])
    clock = node.create_publisher(Clock, CLOCK_TOPIC, CLOCK_QOS)
    assert graph.spin_until(lambda: commands.get_subscription_count() > 0
                            and states.get_subscription_count() > 0
                            and (first != "clock" or clock.get_subscription_count() > 0))
    command = ReelCommand(mode=ReelCommand.MODE_RATE, reel_rate_mps=0.1, sequence=1)
    commands.publish(command)  # stamped 0: the driver's own time, it knows no other yet
    assert graph.spin_until(lambda: driver.counts["accepted"] == 1)

    def plant_at(t_s):
        if first == "clock":
            clock.publish(Clock(clock=Time(sec=t_s)))
        else:
            states.publish(TetherState(header=Header(stamp=Time(sec=t_s)), reel_length_m=25000.0,
                                       tension_n=0.1, capsule_attached=True))

    plant_at(100)
    assert graph.spin_until(lambda: driver.core.clock_anchor is not None or driver.core.synced)
    graph.spin_until(lambda: False, 0.5)
    assert driver.watchdog.trips == 0 and not driver.motor.brake_engaged
    if time_mode == "lockstep":  # the answer to t = 0, taken before the sync, is not applied
        # at 100 s: the driver waits there for the answer to the state at 100 s
        assert driver.counts["late"] == 1 and driver.motor.t_s == 100.0
    if time_mode == "realtime":  # the plant goes on for 2 s (20 periods) without a command
        plant_at(102)
        assert graph.spin_until(lambda: driver.watchdog.trips == 1, 5.0)


def test_a_lockstep_driver_joins_the_loop_only_once_it_hears_a_commander(graph):
    """A command published before the driver's subscription has matched the commander is lost
    for the driver (volatile), though the plant got it: the driver then stepped state 0 without
    it on the plant's resends (brake on: the reel started late, and the hand-over came that
    many steps late on a loaded machine). Until a commander is matched the driver publishes no
    sample (the plant does not start) and steps no state unanswered; then it answers as before."""
    from rclpy.node import Node

    from tether_deployer.nodes.topics import COMMAND_QOS, COMMAND_TOPIC, STATE_QOS, STATE_TOPIC
    from tether_deployer_msgs.msg import ReelCommand, TetherState

    cfg = MissionConfig(control_rate_hz=10.0)
    driver = graph.add(ReelDriverNode(context=graph.context, parameter_overrides=(
        mission_overrides(cfg, DRIVER_KEYS) + [Parameter("time_mode", value="lockstep")])))
    node = graph.add(Node("plant_and_controller", context=graph.context))
    states = node.create_publisher(TetherState, STATE_TOPIC, STATE_QOS["lockstep"])
    assert graph.spin_until(lambda: states.get_subscription_count() > 0)
    state = TetherState(header=Header(stamp=Time(sec=0)), reel_length_m=cfg.deploy_start_length_m,
                        tension_n=0.1, capsule_attached=True)
    for _ in range(3):  # the state and the plant's two resends, no commander to answer
        states.publish(state)
    assert graph.spin_until(lambda: driver.core.receipts == 3)
    graph.spin_until(lambda: False, 0.3)  # 30 publish periods of the waiting driver
    assert driver.counts["samples"] == 0 and driver.counts["unanswered_steps"] == 0
    assert driver.motor.t_s == 0.0

    commands = node.create_publisher(ReelCommand, COMMAND_TOPIC, COMMAND_QOS)
    assert graph.spin_until(lambda: commands.get_subscription_count() > 0
                            and driver.counts["samples"] > 0)  # the plant may start now
    commands.publish(ReelCommand(mode=ReelCommand.MODE_RATE, reel_rate_mps=0.1, sequence=1))
    assert graph.spin_until(lambda: driver.motor.t_s == pytest.approx(0.1))  # one step
    assert driver.counts["accepted"] == 1 and driver.counts["unanswered_steps"] == 0
