"""Fault tolerance of the nodes, in this process: the fault campaign's in-process scenarios, the
faults and the attacks (faultlab.campaign, the rows of docs/reliability.md), and the checks of
every node on bad input, its diagnostics, the lifecycle transitions and the operator's release
services.

Real rclpy (Fast DDS) on a random isolated domain per test; short missions at 0.5 Hz.
"""

import math

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from samples import (
    ARMED_RATE,
    UNARMED_RATE,
    state_msg,
    swing,
    vertical_crossing,
)
from std_srvs.srv import Trigger

from faultlab import campaign
from tether_deployer.core.reel import MODE_HOLD
from tether_deployer.nodes.controller import ControllerNode
from tether_deployer.nodes.plant import PlantNode
from tether_deployer.nodes.release_logic import ReleaseLogicNode
from tether_deployer.nodes.runner import run_mission
from tether_deployer.nodes.topics import (
    CLOCK_QOS,
    COMMAND_QOS,
    COMMAND_TOPIC,
    DIAGNOSTICS_QOS,
    SEPARATION_QOS,
    SEPARATION_TOPIC,
    STATE_QOS,
    STATE_TOPIC,
)
from tether_deployer_msgs.msg import ReelCommand, Separation, TetherState


# -- the fault campaign (in-process rows of docs/reliability.md) ----------------------------------
@pytest.mark.parametrize("scenario", campaign.FAULTS, ids=lambda f: f.__name__)
def test_fault_scenario(scenario):
    row = scenario()
    print(f"{row.name}: {row.outcome} ({row.wall_s:.1f} s)")
    assert row.ok, (row.failed(), row.outcome)


# -- hardware in the loop (rows of docs/reliability.md): the reel driver in the loop, faults on
# /joint_states and on its commands
@pytest.mark.parametrize("scenario", campaign.HIL, ids=lambda f: f.__name__)
def test_hil_fault_scenario(scenario):
    row = scenario()
    print(f"{row.name}: {row.outcome} ({row.wall_s:.1f} s)")
    assert row.ok, (row.failed(), row.outcome)


# -- the attacks (rows of docs/reliability.md): forged, replayed and intruding messages ----------
@pytest.mark.parametrize("scenario", campaign.ATTACKS, ids=lambda f: f.__name__)
def test_attack_scenario(scenario):
    row = scenario()
    print(f"{row.name}: {row.outcome} ({row.wall_s:.1f} s)")
    assert row.ok, (row.failed(), row.outcome)


def test_the_same_config_gives_the_same_state_stream_in_lockstep():
    streams = []
    for _ in range(2):
        states = []
        run_mission(campaign.short_config(model="reduced"),
                    record_callback=lambda m, s=states: s.append(campaign.state_tuple(m)))
        streams.append(states)
    assert len(streams[0]) > 1000
    assert streams[0] == streams[1]


# -- single nodes on bad input ------------------------------------------------------------------


def test_plant_clamps_refuses_bad_commands_and_separations_and_reports_them(graph):
    plant = graph.add(PlantNode(context=graph.context, parameter_overrides=[
        Parameter("time_mode", value="realtime"), Parameter("control_rate_hz", value=20.0),
        Parameter("diagnostics_period_s", value=0.1)]))
    cmd = graph.probe.create_publisher(ReelCommand, COMMAND_TOPIC, COMMAND_QOS)
    sep = graph.probe.create_publisher(Separation, SEPARATION_TOPIC, SEPARATION_QOS)
    assert graph.spin_until(lambda: cmd.get_subscription_count() >= 1
                            and sep.get_subscription_count() >= 1)
    seq = iter(range(1, 1000))

    def send(rate, mode=ReelCommand.MODE_RATE):
        c = ReelCommand()
        c.sequence, c.reel_rate_mps, c.mode = next(seq), rate, mode
        c.header.stamp.sec, c.header.stamp.nanosec = divmod(round(plant.sim.t * 1e9), 10**9)
        cmd.publish(c)

    send(10.0)  # beyond the reel's 3 m/s: clamped and reported
    assert graph.spin_until(lambda: plant.clamped_commands == 1)
    assert plant.sim.reel.command_mps == 3.0
    send(1.0, mode=7)  # unknown mode: hold
    assert graph.spin_until(lambda: plant.invalid_commands == 1)
    assert plant.sim.reel.mode == MODE_HOLD
    send(math.inf)
    assert graph.spin_until(lambda: plant.invalid_commands == 2)
    send(0.5)
    assert graph.spin_until(lambda: plant.sim.reel.mode != MODE_HOLD)

    def separation(**fields):
        s = Separation()
        s.header.stamp.sec = 0
        s.alpha_rate_rad_s = 0.001
        for k, v in fields.items():
            setattr(s, k, v)
        return s

    future = separation()
    future.header.stamp.sec = 10**6
    # (KEEP_LAST 1: one at a time.) NaN, the wrong swing, a stamp in the future: refused.
    for i, bad in enumerate([separation(alpha_rad=math.nan),
                             separation(alpha_rate_rad_s=-0.0019), future], 1):
        sep.publish(bad)
        assert graph.spin_until(lambda i=i: plant.rejected_separations == i)
    assert plant.sim.attached
    # The watchdog: no command for 3 control periods (0.15 s at 20 Hz) holds the reel ...
    assert graph.spin_until(lambda: plant.watchdog_holding, 3.0)
    assert plant.sim.reel.mode == MODE_HOLD and plant.watchdog_trips == 1
    # ... and a command (sequence restarted at 1, as after a controller restart) resumes it.
    seq = iter(range(1, 1000))
    send(0.25)
    assert graph.spin_until(lambda: not plant.watchdog_holding
                            and plant.sim.reel.command_mps == 0.25)
    # All of it on /diagnostics.
    assert graph.spin_until(lambda: (graph.status("plant: inputs") or (0, 0, {}))[2].get(
        "rejected_separations") == "3", 3.0)
    _level, _msg, reel = graph.status("plant: reel")
    assert reel["clamped_commands"] == "1" and reel["watchdog_trips"] == "1"
    assert graph.status("plant: inputs")[2]["invalid_commands"] == "2"


def test_controller_holds_on_invalid_stale_and_out_of_order_states_and_says_why(graph):
    controller = graph.add(ControllerNode(context=graph.context, parameter_overrides=[
        Parameter("time_mode", value="realtime"), Parameter("control_rate_hz", value=10.0),
        Parameter("state_timeout_s", value=0.3), Parameter("diagnostics_period_s", value=0.1)]))
    commands = []
    graph.probe.create_subscription(ReelCommand, COMMAND_TOPIC, commands.append, COMMAND_QOS)
    states = graph.probe.create_publisher(TetherState, STATE_TOPIC, STATE_QOS["realtime"])
    clock = graph.probe.create_publisher(Clock, "/clock", CLOCK_QOS)
    assert graph.spin_until(lambda: states.get_subscription_count() >= 1
                            and clock.get_subscription_count() >= 1
                            and controller._command_pub.get_subscription_count() >= 1)

    def publish_and_expect(msg, mode):
        states.publish(msg)
        n = len(commands)
        assert graph.spin_until(lambda: len(commands) > n + 2 and commands[-1].mode == mode,
                                3.0), (msg.step, controller.hold_reason)

    publish_and_expect(state_msg(1), ReelCommand.MODE_RATE)
    publish_and_expect(state_msg(2, alpha=math.nan), ReelCommand.MODE_HOLD)
    assert "alpha_rad not finite" in controller.hold_reason
    publish_and_expect(state_msg(3), ReelCommand.MODE_RATE)
    assert controller.hold_reason == ""
    publish_and_expect(state_msg(4, alpha_rate=5.0), ReelCommand.MODE_HOLD)
    assert "alpha_rate_rad_s = 5 outside" in controller.hold_reason
    publish_and_expect(state_msg(5), ReelCommand.MODE_RATE)
    states.publish(state_msg(5))  # repeated
    states.publish(state_msg(4))  # out of order
    assert graph.spin_until(lambda: controller.rejected["repeated"] == 1
                            and controller.rejected["out_of_order"] == 1)
    # No new valid state: stale after state_timeout_s (wall).
    assert graph.spin_until(lambda: commands[-1].mode == ReelCommand.MODE_HOLD, 3.0)
    assert "no valid state" in controller.hold_reason
    # Fresh by wall time but 15 s behind /clock (3 periods = 0.3 s at 10 Hz): stale.
    c = Clock()
    c.clock.sec = 16
    clock.publish(c)
    assert graph.spin_until(lambda: controller.core.clock_ns is not None)
    publish_and_expect(state_msg(6), ReelCommand.MODE_HOLD)
    assert "control periods old" in controller.hold_reason
    # Said on /diagnostics too.
    assert graph.spin_until(lambda: (graph.status("controller: control") or (0, ""))[1]
                            .startswith("holding: stale state"), 3.0)
    values = graph.status("controller: control")[2]
    assert values["rejected_invalid"] == "2" and values["rejected_repeated"] == "1"


def test_controller_is_a_lifecycle_node_and_deactivating_it_holds_the_reel(graph):
    controller = graph.add(ControllerNode(context=graph.context, parameter_overrides=[
        Parameter("autostart", value=False)]))
    commands = []
    graph.probe.create_subscription(ReelCommand, COMMAND_TOPIC, commands.append, COMMAND_QOS)
    states = graph.probe.create_publisher(TetherState, STATE_TOPIC, STATE_QOS["lockstep"])
    change = graph.probe.create_client(ChangeState, "/controller/change_state")
    assert graph.spin_until(lambda: states.get_subscription_count() >= 1
                            and controller._command_pub.get_subscription_count() >= 1)

    def transition(tid):
        request = ChangeState.Request()
        request.transition.id = tid
        return graph.call(change, request).success

    states.publish(state_msg(1))
    graph.spin_until(lambda: False, 0.3)
    assert commands == []  # unconfigured: silent
    assert transition(Transition.TRANSITION_CONFIGURE)
    assert transition(Transition.TRANSITION_ACTIVATE)
    states.publish(state_msg(2))
    assert graph.spin_until(lambda: len(commands) == 1)
    assert commands[0].mode == ReelCommand.MODE_RATE and commands[0].state_step == 2
    assert transition(Transition.TRANSITION_DEACTIVATE)
    assert graph.spin_until(lambda: len(commands) == 2)
    assert commands[1].mode == ReelCommand.MODE_HOLD  # one hold on deactivate
    states.publish(state_msg(3))
    graph.spin_until(lambda: False, 0.3)
    assert len(commands) == 2  # inactive: silent again
    assert transition(Transition.TRANSITION_ACTIVATE)
    states.publish(state_msg(4))
    assert graph.spin_until(lambda: len(commands) == 3 and commands[2].state_step == 4)


def release_graph(graph, **params):
    release = graph.add(ReleaseLogicNode(context=graph.context, parameter_overrides=[
        Parameter(k, value=v) for k, v in params.items()]))
    separations = []
    graph.probe.create_subscription(Separation, SEPARATION_TOPIC, separations.append,
                                    SEPARATION_QOS)
    states = graph.probe.create_publisher(TetherState, STATE_TOPIC, STATE_QOS["lockstep"])
    assert graph.spin_until(lambda: states.get_subscription_count() >= 1)

    def feed(msgs):
        """Publish the states; the number of crossings an interlock kept from firing."""
        n = release.logic.interlocked_crossings
        seen = release.logic.rejected["invalid"] + release.logic.rejected["sequence"]
        for m in msgs:
            states.publish(m)
        graph.spin_until(lambda: release.last_step == msgs[-1].step or (
            release.logic.rejected["invalid"] + release.logic.rejected["sequence"] > seen
            and release.last_step is not None and release.last_step >= msgs[-2].step), 3.0)
        graph.spin_until(lambda: False, 0.05)
        return release.logic.interlocked_crossings - n

    return release, separations, feed


def test_release_logic_interlocks_and_operator_services(graph):
    release, separations, feed = release_graph(graph)
    clients = {n: graph.probe.create_client(Trigger, f"/release_logic/{n}")
               for n in ("arm", "disarm", "abort")}
    # Not armed yet (amplitude below the target): a crossing does not fire.
    feed(vertical_crossing(1, alpha_rate=UNARMED_RATE))
    assert not release.trigger.armed
    # Armed, but disarmed by the operator: the crossing is not taken, and reported.
    assert graph.call(clients["disarm"], Trigger.Request()).success
    assert feed(vertical_crossing(10)) == 1 and release.trigger.armed
    # Permitted again; the wrong sign of the rate, NaN at the crossing: no release either.
    assert graph.call(clients["arm"], Trigger.Request()).success
    feed(swing(20, 4, 0.00015, -ARMED_RATE))
    nan = vertical_crossing(30)
    nan[4].alpha_rad = math.nan
    feed(nan[:5])
    graph.spin_until(lambda: False, 0.3)
    assert separations == [] and not release.fired and release.logic.rejected["invalid"] == 1
    # Armed and permitted: the next good crossing fires, once.
    good = vertical_crossing(40)
    feed(good)
    assert graph.spin_until(lambda: len(separations) == 1)
    assert separations[0].header.stamp == good[4].header.stamp
    assert separations[0].alpha_rate_rad_s > 0
    feed(vertical_crossing(50))
    assert not graph.call(clients["arm"], Trigger.Request()).success  # already fired
    graph.spin_until(lambda: False, 0.3)
    assert len(separations) == 1
    assert graph.spin_until(lambda: (graph.status("release_logic: release") or (0, ""))[1]
                            == "fired: waiting for the plant", 3.0)


def test_release_abort_latches_no_release(graph):
    release, separations, feed = release_graph(graph)
    abort = graph.probe.create_client(Trigger, "/release_logic/abort")
    arm = graph.probe.create_client(Trigger, "/release_logic/arm")
    assert graph.call(abort, Trigger.Request()).success
    reply = graph.call(arm, Trigger.Request())
    assert not reply.success and "aborted" in reply.message
    assert feed(vertical_crossing(1)) == 1
    assert not release.fired and separations == []


def test_the_release_is_confirmed_by_the_plants_states_not_by_a_separation(graph):
    # A restarted node learns from the plant's states that the capsule is gone ...
    release, separations, feed = release_graph(graph)
    gone = swing(1, 3, 0.0, ARMED_RATE)
    for m in gone:
        m.capsule_attached = False
    feed(gone)
    assert graph.spin_until(lambda: release.logic.released)
    feed(vertical_crossing(10))
    assert separations == []
    # ... but not from a separation on the topic (one NaN Separation, say): it still fires.
    sep_pub = graph.probe.create_publisher(Separation, SEPARATION_TOPIC, SEPARATION_QOS)
    s = Separation()
    s.alpha_rad = math.nan
    sep_pub.publish(s)
    second = graph.add(ReleaseLogicNode(context=graph.context, node_name="release_b"))
    assert graph.spin_until(lambda: second.foreign_separations >= 1)
    assert not second.fired
    states = graph.probe.create_publisher(TetherState, STATE_TOPIC, STATE_QOS["lockstep"])
    assert graph.spin_until(lambda: states.get_subscription_count() >= 2)
    for m in vertical_crossing(20):
        states.publish(m)
    assert graph.spin_until(lambda: second.separation is not None)


def test_every_node_publishes_diagnostics_during_a_mission():
    arrays = []

    def observer(_plant, _controller, _release, context):
        node = Node("diag_observer", context=context)
        node.create_subscription(DiagnosticArray, "/diagnostics", arrays.append,
                                 DIAGNOSTICS_QOS)
        return [node]

    got = run_mission(campaign.short_config(), on_nodes=observer)
    assert got["status"] == "released"
    names = {s.name for a in arrays for s in a.status}
    assert {"plant: reel", "plant: tether", "plant: inputs", "plant: release",
            "controller: control", "release_logic: release"} <= names
    final = {s.name: s for a in arrays for s in a.status}
    assert final["release_logic: release"].message in (
        "fired: waiting for the plant", "released (confirmed by the plant)")
    assert final["plant: release"].message == "capsule released"
    # Modest rate: 1 Hz of wall time plus events, not one per step.
    assert len(arrays) < 60


def test_state_check_names_every_field_outside_its_bounds():
    from tether_deployer.nodes.validation import STATE_BOUNDS, check_state

    assert check_state(state_msg(1)) is None
    for name, low, high in STATE_BOUNDS:
        for bad in (low - abs(low) * 1e-6 - 1e-9, high + abs(high) * 1e-6 + 1e-9, math.nan,
                    math.inf):
            m = state_msg(1)
            setattr(m, name, bad)
            reason = check_state(m)
            assert reason is not None and reason.startswith(name), (name, bad, reason)
