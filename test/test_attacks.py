"""The attacks of the hardening review, replayed through real rclpy nodes: each would have
fired or latched something before; now each is refused and the capsule is released at most
once, and only at the vertical.

The mission: the default config shortened (reduced model, 1 Hz) with the release logic given a
low target, so that it arms within seconds of simulated time; the lockstep loop is run to the
end by run_mission, with forged messages injected from a probe node on the same domain.
"""

import math

from rclpy.parameter import Parameter
from samples import ARMED_RATE, state_msg, swing

from tether_deployer.nodes.plant import PlantNode
from tether_deployer.nodes.release_logic import ReleaseLogicNode
from tether_deployer.nodes.topics import (
    COMMAND_QOS,
    COMMAND_TOPIC,
    SEPARATION_QOS,
    SEPARATION_TOPIC,
    STATE_QOS,
    STATE_TOPIC,
)
from tether_deployer_msgs.msg import ReelCommand, Separation, TetherState


def realtime_plant(graph, **params):
    values = {"time_mode": "realtime", "control_rate_hz": 10.0, "speedup": 20.0,
              "command_timeout_s": 0.0, **params}
    return graph.add(PlantNode(context=graph.context, parameter_overrides=[
        Parameter(k, value=v) for k, v in values.items()]))


def separation_for(state: dict, stamp_ns: int) -> Separation:
    s = Separation()
    s.header.stamp.sec, s.header.stamp.nanosec = divmod(stamp_ns, 10**9)
    s.true_anomaly_rad = state["true_anomaly_rad"]
    s.alpha_rad, s.alpha_rate_rad_s = state["alpha_rad"], state["alpha_rate_rad_s"]
    s.length_m, s.amplitude_rad = state["length_m"], state["amplitude_estimate_rad"]
    return s


def test_forged_separations_are_refused_by_the_plant_and_spend_nothing(graph):
    plant = realtime_plant(graph)
    sep = graph.probe.create_publisher(Separation, SEPARATION_TOPIC, SEPARATION_QOS)
    assert graph.spin_until(lambda: sep.get_subscription_count() >= 1
                            and plant.sim.step_index > 20)
    # 1. stamped 0 s (the plant has moved on), alpha 0.947 rad: refused
    forged = Separation()
    forged.alpha_rad, forged.alpha_rate_rad_s, forged.length_m = 0.947, 0.0019, 25000.0
    sep.publish(forged)
    assert graph.spin_until(lambda: plant.rejected_separations == 1)
    # 2. copied from a state the plant published a moment ago: it is off the vertical (the
    #    default mission starts at 40 deg): refused
    state = plant.sim.state()
    sep.publish(separation_for(state, round(plant.sim.t * 1e9)))
    assert graph.spin_until(lambda: plant.rejected_separations == 2)
    assert "off the vertical" in plant.interlock.last_reason or "<= 0" in (
        plant.interlock.last_reason)
    # 3. a NaN separation: refused
    nan = Separation()
    nan.alpha_rad = math.nan
    sep.publish(nan)
    assert graph.spin_until(lambda: plant.rejected_separations == 3)
    assert plant.sim.attached and plant.sim.release_info is None
    assert graph.spin_until(lambda: (graph.status("plant: inputs") or (0, 0, {}))[2].get(
        "rejected_separations") == "3", 3.0)


def test_a_separation_at_the_plants_own_vertical_is_carried_out_once(graph):
    """The plant's interlock passes the real thing: a Separation of a state it published at the
    vertical (the plant started there, swinging the releasing way)."""
    plant = realtime_plant(graph, initial_amplitude_deg=40.0, speedup=1.0)
    sep = graph.probe.create_publisher(Separation, SEPARATION_TOPIC, SEPARATION_QOS)
    assert graph.spin_until(lambda: sep.get_subscription_count() >= 1
                            and plant.sim.step_index > 2)
    # Put the plant's own state at the vertical, swinging the releasing way.
    sim = plant.sim
    sim.y[1], sim.y[2] = 0.0, ARMED_RATE
    assert graph.spin_until(lambda: sim.step_index > 0 and abs(sim.alpha_rad) < 1e-3
                            and sim.published_state(sim.step_index) is not None)
    state = sim.state()
    sep.publish(separation_for(state, round(sim.t * 1e9)))
    assert graph.spin_until(lambda: not sim.attached, 3.0)
    assert abs(sim.release_info["alpha_rad"]) <= plant.params["separation_alpha_tolerance_rad"]
    record = dict(sim.release_info)
    sep.publish(separation_for(state, round(record["time_s"] * 1e9)))
    graph.spin_until(lambda: False, 0.3)
    assert sim.release_info == record  # released once


def test_forged_states_never_arm_or_fire_the_release_logic(graph):
    release = graph.add(ReleaseLogicNode(context=graph.context))
    separations = []
    graph.probe.create_subscription(Separation, SEPARATION_TOPIC, separations.append,
                                    SEPARATION_QOS)
    states = graph.probe.create_publisher(TetherState, STATE_TOPIC, STATE_QOS["lockstep"])
    assert graph.spin_until(lambda: states.get_subscription_count() >= 1)
    real = swing(1, 5, -0.5, 0.0005)  # a real, unarmed stream far from the vertical

    def publish(msgs):
        for m in msgs:
            states.publish(m)
        graph.spin_until(lambda: False, 0.2)

    publish(real[:3])
    jump = state_msg(4, -0.5 + 3 * 0.0005 * 0.1, 0.01)  # amplitude jump by the rate
    crossing = state_msg(5, 0.5, 0.01)  # then a one-step "crossing" -0.5 -> +0.5
    wrap = [state_msg(6, -3.1, 0.001), state_msg(7, 3.1, 0.001)]  # wrap-around
    big_step = state_msg(2**64 - 1, -0.49, 0.0005)  # every later state "old"?
    all_nan = state_msg(8, 0.0, 0.0018, attached=False)
    all_nan.alpha_rad = all_nan.alpha_rate_rad_s = all_nan.amplitude_estimate_rad = math.nan
    replayed = state_msg(9, 0.0, ARMED_RATE)
    replayed.header.frame_id = "orbital/replay"
    publish([jump, crossing] + wrap + [big_step, all_nan, replayed])
    assert not release.trigger.armed and not release.fired and separations == []
    assert release.logic.rejected["invalid"] >= 2 and release.logic.rejected["sequence"] >= 4
    # Nothing latched: the real stream goes on, arms and fires at its crossing.
    publish(real[3:])
    good = swing(6, 8, -4.5 * ARMED_RATE * 0.1, ARMED_RATE)
    publish(good)
    assert graph.spin_until(lambda: len(separations) == 1)
    assert abs(separations[0].alpha_rad) < ARMED_RATE * 0.1


def test_a_second_commander_is_refused_and_the_reel_holds(graph):
    plant = realtime_plant(graph, speedup=1.0)
    first = graph.probe.create_publisher(ReelCommand, COMMAND_TOPIC, COMMAND_QOS)
    seq = iter(range(1, 10**6))

    def send(pub, rate):
        c = ReelCommand()
        c.sequence, c.reel_rate_mps = next(seq), rate
        c.header.stamp.sec, c.header.stamp.nanosec = divmod(round(plant.sim.t * 1e9), 10**9)
        pub.publish(c)

    assert graph.spin_until(lambda: first.get_subscription_count() >= 1)
    send(first, 0.5)
    assert graph.spin_until(lambda: plant.sim.reel.command_mps == 0.5)
    second = graph.probe.create_publisher(ReelCommand, COMMAND_TOPIC, COMMAND_QOS)
    assert graph.spin_until(lambda: plant.count_publishers(COMMAND_TOPIC) == 2)
    graph.spin_until(lambda: False, 0.1)
    refused = plant.rejected_commands
    send(second, 1.5)
    assert graph.spin_until(lambda: plant.rejected_commands > refused)
    assert plant.sim.reel.command_mps == 0.5
    assert "one commander" in plant.command_gate.check(0, 0, round(plant.sim.t * 1e9))
    graph.probe.destroy_publisher(second)
    assert graph.spin_until(lambda: plant.count_publishers(COMMAND_TOPIC) == 1)
    graph.spin_until(lambda: False, 0.1)
    send(first, 0.25)
    assert graph.spin_until(lambda: plant.sim.reel.command_mps == 0.25)


def test_replayed_states_are_marked_and_the_release_logic_refuses_them(graph):
    from rclpy.serialization import deserialize_message, serialize_message

    from tether_deployer.nodes.replay import REPLAY_FRAME, mark_replayed

    release = graph.add(ReleaseLogicNode(context=graph.context))
    states = graph.probe.create_publisher(TetherState, STATE_TOPIC, STATE_QOS["lockstep"])
    assert graph.spin_until(lambda: states.get_subscription_count() >= 1)
    recorded = swing(1, 10, -4.5 * ARMED_RATE * 0.1, ARMED_RATE)  # a crossing, armed
    for m in recorded:
        marked = deserialize_message(mark_replayed(serialize_message(m), TetherState),
                                     TetherState)
        assert marked.header.frame_id == REPLAY_FRAME and marked.step == m.step
        states.publish(marked)
    assert graph.spin_until(lambda: release.logic.rejected["invalid"] == len(recorded))
    assert not release.fired and release.last_step is None


def test_the_controller_takes_replayed_states_only_when_told_to(graph):
    from tether_deployer.nodes.controller import ControllerNode
    from tether_deployer.nodes.topics import REPLAY_FRAME

    commands = []
    graph.probe.create_subscription(ReelCommand, COMMAND_TOPIC, commands.append, COMMAND_QOS)
    states = graph.probe.create_publisher(TetherState, STATE_TOPIC, STATE_QOS["lockstep"])
    for accept in (False, True):
        controller = graph.add(ControllerNode(
            context=graph.context, node_name=f"controller_{accept}",
            parameter_overrides=[Parameter("accept_replayed_states", value=accept)]))
        assert graph.spin_until(lambda c=controller: states.get_subscription_count() >= 1
                                and c.active)
        m = swing(1, 1, 0.1, 0.001)[0]
        m.header.frame_id = REPLAY_FRAME
        commands.clear()
        states.publish(m)
        assert graph.spin_until(lambda: len(commands) == 1)
        expected = ReelCommand.MODE_RATE if accept else ReelCommand.MODE_HOLD
        assert commands[0].mode == expected, (accept, controller.hold_reason)
        graph.executor.remove_node(controller)
        graph.nodes.remove(controller)
        controller.destroy_node()
        assert graph.spin_until(lambda: states.get_subscription_count() == 0)


def test_the_new_defence_parameters_refuse_bad_values_and_keep_the_old_ones(graph):
    """The command gate's staleness is changeable at run time: out of range, NaN or the wrong
    type is refused with a reason and the gate keeps its value; the interlock's and the
    release logic's parameters are read-only and out-of-range values stop the node at start
    with a message naming them."""
    import pytest
    from rclpy.exceptions import InvalidParameterValueException

    plant = realtime_plant(graph)
    for bad in (-1.0, math.nan, 1.0e7):
        result = plant.set_parameters([Parameter("command_stale_periods", value=bad)])[0]
        assert not result.successful and "command_stale_periods" in result.reason
    assert plant.command_gate.stale_periods == 3.0
    assert plant.set_parameters([Parameter("command_stale_periods", value=5.0)])[0].successful
    assert plant.command_gate.stale_periods == 5.0
    for name, value in (("separation_alpha_tolerance_rad", 1.0),
                        ("separation_max_age_steps", 1000)):
        with pytest.raises((InvalidParameterValueException, ValueError), match=name):
            PlantNode(context=graph.context, node_name=f"bad_{name}",
                      parameter_overrides=[Parameter(name, value=value)])
    for name, value in (("arm_confirm_samples", 0), ("release_confirm_steps", 0),
                        ("evidence_alpha_tolerance_rad", -1.0)):
        with pytest.raises((InvalidParameterValueException, ValueError), match=name):
            ReleaseLogicNode(context=graph.context, node_name=f"bad_{name}",
                             parameter_overrides=[Parameter(name, value=value)])
