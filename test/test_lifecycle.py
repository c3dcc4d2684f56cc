"""Lifecycle: the standard graph (nodes.lifecycle_graph, pure) and GuardedLifecycleNode (real
rclpy, in this process): every transition request, valid or not, is answered and never kills
the node; the tracked state follows the graph and rcl's own state machine.
"""

import itertools

import lifecycle_msgs.msg
import pytest
from lifecycle_msgs.msg import TransitionEvent
from lifecycle_msgs.srv import ChangeState, GetAvailableStates, GetAvailableTransitions, GetState
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from tether_deployer.nodes import lifecycle_graph as lg
from tether_deployer.nodes.controller import ControllerNode
from tether_deployer.nodes.lifecycle import GuardedLifecycleNode
from tether_deployer.nodes.release_logic import ReleaseLogicNode

T = lifecycle_msgs.msg.Transition
S = lifecycle_msgs.msg.State

# Written out (not taken from lifecycle_graph): the operator's transitions from each primary
# state as (id, label, goal after success, state after failure).
VALID = {
    "unconfigured": {(T.TRANSITION_CONFIGURE, "configure", "inactive", "unconfigured"),
                     (T.TRANSITION_UNCONFIGURED_SHUTDOWN, "shutdown", "finalized", "finalized")},
    "inactive": {(T.TRANSITION_CLEANUP, "cleanup", "unconfigured", "inactive"),
                 (T.TRANSITION_ACTIVATE, "activate", "active", "inactive"),
                 (T.TRANSITION_INACTIVE_SHUTDOWN, "shutdown", "finalized", "finalized")},
    "active": {(T.TRANSITION_DEACTIVATE, "deactivate", "inactive", "active"),
               (T.TRANSITION_ACTIVE_SHUTDOWN, "shutdown", "finalized", "finalized")},
    "finalized": set(),
}
LABELS = ("configure", "cleanup", "activate", "deactivate", "shutdown", "transition_success",
          "transition_failure", "transition_error", "create", "destroy", "bogus", "Activate",
          "activate ")
ID_LABELS = {v[0]: v[1] for valid in VALID.values() for v in valid}
CASES = [(state, *v) for state, valid in VALID.items() for v in sorted(valid)]


# -- the pure state machine -----------------------------------------------------------------------
def test_ids_and_labels_are_those_of_lifecycle_msgs():
    for label, state_id in lg.STATE_IDS.items():
        assert getattr(S, ("PRIMARY_STATE_" if label in lg.PRIMARY_STATES + (lg.UNKNOWN,)
                           else "TRANSITION_STATE_") + label.upper()) == state_id
    for t in lg.GRAPH:
        if t.requestable:
            name = t.label.upper() if t.label != "shutdown" else f"{t.start.upper()}_SHUTDOWN"
        else:
            verb = {lg.CONFIGURING: "CONFIGURE", lg.CLEANINGUP: "CLEANUP",
                    lg.ACTIVATING: "ACTIVATE", lg.DEACTIVATING: "DEACTIVATE",
                    lg.SHUTTINGDOWN: "SHUTDOWN", lg.ERRORPROCESSING: "ERROR"}[t.start]
            name = f"ON_{verb}_{t.label.removeprefix('transition_').upper()}"
        assert getattr(T, f"TRANSITION_{name}") == t.id, t
    assert len({(t.start, t.id) for t in lg.GRAPH}) == len(lg.GRAPH)


@pytest.mark.parametrize("state,tid,label,goal,failed", CASES)
def test_every_valid_transition_by_id_and_by_label(state, tid, label, goal, failed):
    for key in ({"transition_id": tid}, {"label": label}, {"transition_id": 200, "label": label}):
        m = lg.LifecycleMachine(state)
        t = m.request(**key)
        assert t is not None and (t.id, t.label, t.start) == (tid, label, state), key
        assert m.state == state  # a request alone changes nothing
    m = lg.LifecycleMachine(state)
    assert m.run(m.request(tid), lg.SUCCESS) == goal
    m = lg.LifecycleMachine(state)
    assert m.run(m.request(tid), lg.FAILURE) == failed
    m = lg.LifecycleMachine(state)
    assert m.run(m.request(tid), lg.ERROR, lg.SUCCESS) == "unconfigured"
    for error_outcome in (lg.FAILURE, lg.ERROR):
        m = lg.LifecycleMachine(state)
        assert m.run(m.request(tid), lg.ERROR, error_outcome) == "finalized"


def test_a_transition_goes_through_its_transition_state():
    m = lg.LifecycleMachine()
    m.step(m.request(label="configure"))
    assert m.state == "configuring" and m.busy and m.state_id == S.TRANSITION_STATE_CONFIGURING
    assert {t.label for t in m.available()} == set(lg.RESULTS)
    m.step(m.result(lg.ERROR))
    assert m.state == "errorprocessing" and m.busy
    m.step(m.result(lg.SUCCESS))
    assert m.state == "unconfigured" and not m.busy


@pytest.mark.parametrize("state", list(VALID))
def test_every_invalid_id_and_label_is_refused(state):
    valid_ids = {v[0] for v in VALID[state]}
    valid_labels = {v[1] for v in VALID[state]}
    m = lg.LifecycleMachine(state)
    for tid in range(256):  # lifecycle_msgs/Transition.id is a uint8
        assert (m.request(tid) is None) == (tid not in valid_ids), tid
    for label in LABELS:
        assert (m.request(label=label) is None) == (label not in valid_labels), label
    # an unknown label is refused even with a valid id: the label takes precedence
    for tid in valid_ids:
        assert m.request(tid, "bogus") is None
    assert m.state == state
    assert {(t.id, t.label) for t in m.available()} == {v[:2] for v in VALID[state]}


@pytest.mark.parametrize("state", lg.TRANSITION_STATES)
def test_nothing_is_requestable_while_a_transition_is_under_way(state):
    m = lg.LifecycleMachine(state)
    assert m.busy
    for tid, label in itertools.product(range(256), ("", *LABELS)):
        assert m.request(tid, label) is None


def test_a_step_must_start_at_the_current_state():
    m = lg.LifecycleMachine("active")
    with pytest.raises(ValueError):
        m.step(lg.LifecycleMachine().request(label="configure"))
    with pytest.raises(ValueError):
        m.result(lg.SUCCESS)  # not in a transition state
    with pytest.raises(ValueError):
        lg.LifecycleMachine("bogus")
    assert m.state == "active"


# -- the nodes, real rclpy ------------------------------------------------------------------------
class Lifecycle:
    """Clients of a node's lifecycle services on the graph's probe node."""

    def __init__(self, graph, name):
        self.graph = graph
        self.change = graph.probe.create_client(ChangeState, f"/{name}/change_state")
        self.get = graph.probe.create_client(GetState, f"/{name}/get_state")
        self.available = graph.probe.create_client(GetAvailableTransitions,
                                                   f"/{name}/get_available_transitions")
        self.graph_client = graph.probe.create_client(GetAvailableTransitions,
                                                      f"/{name}/get_transition_graph")
        self.states_client = graph.probe.create_client(GetAvailableStates,
                                                       f"/{name}/get_available_states")
        self.events = []
        self.event_sub = graph.probe.create_subscription(
            TransitionEvent, f"/{name}/transition_event", self.events.append, 10)

    def set(self, tid=0, label=""):
        request = ChangeState.Request()
        request.transition.id, request.transition.label = tid, label
        return self.graph.call(self.change, request, 5.0).success

    def state(self):
        s = self.graph.call(self.get, GetState.Request(), 5.0).current_state
        assert lg.STATE_IDS[s.label] == s.id
        return s.label

    def transitions(self):
        return {(d.transition.id, d.transition.label, d.start_state.label, d.goal_state.label)
                for d in self.graph.call(self.available, GetAvailableTransitions.Request(),
                                         5.0).available_transitions}

    def transition_graph(self):
        return [(d.transition.id, d.transition.label, d.start_state.id, d.start_state.label,
                 d.goal_state.id, d.goal_state.label)
                for d in self.graph.call(self.graph_client, GetAvailableTransitions.Request(),
                                         5.0).available_transitions]

    def states(self):
        return [(s.id, s.label) for s in self.graph.call(
            self.states_client, GetAvailableStates.Request(), 5.0).available_states]


TRANSITION_STATE = {"configure": "configuring", "cleanup": "cleaningup", "activate": "activating",
                    "deactivate": "deactivating", "shutdown": "shuttingdown"}


@pytest.mark.parametrize("node_class", [ControllerNode, ReleaseLogicNode],
                         ids=lambda c: c.__name__)
def test_every_change_state_request_is_answered_and_never_kills_the_node(graph, node_class):
    node = graph.add(node_class(context=graph.context, parameter_overrides=[
        Parameter("diagnostics_period_s", value=60.0)]))
    lc = Lifecycle(graph, node_class.NODE_NAME)
    assert node.lifecycle_state == "active" and node.active  # autostart, in-process triggers
    assert lc.state() == "active"
    assert graph.spin_until(lambda: lc.event_sub.get_publisher_count() == 1)  # rcl's
    expected_events = []
    # (transition id, label, answer, state afterwards)
    steps = [
        (T.TRANSITION_ACTIVATE, "", False, "active"),      # already active
        (T.TRANSITION_CONFIGURE, "", False, "active"),     # configure when active
        (200, "", False, "active"),                        # unknown id
        (0, "", False, "active"),                          # id 0, no label
        (T.TRANSITION_INACTIVE_SHUTDOWN, "", False, "active"),  # shutdown of another state
        (0, "bogus", False, "active"),                     # unknown label
        (T.TRANSITION_DEACTIVATE, "bogus", False, "active"),  # the label takes precedence
        (0, "transition_success", False, "active"),        # a callback result, not requestable
        (T.TRANSITION_DEACTIVATE, "", True, "inactive"),
        (T.TRANSITION_DEACTIVATE, "", False, "inactive"),  # again
        (T.TRANSITION_ACTIVATE, "", True, "active"),       # activate again
        (T.TRANSITION_CLEANUP, "", False, "active"),       # cleanup from active
        (0, "deactivate", True, "inactive"),
        (T.TRANSITION_CLEANUP, "", True, "unconfigured"),  # cleanup from inactive
        (T.TRANSITION_ACTIVATE, "", False, "unconfigured"),
        (T.TRANSITION_CONFIGURE, "", True, "inactive"),
        (0, "activate", True, "active"),
        (200, "", False, "active"),
        (0, "shutdown", True, "finalized"),                # id 7 from active, by its label
        (T.TRANSITION_CONFIGURE, "", False, "finalized"),
        (0, "shutdown", False, "finalized"),
        (255, "", False, "finalized"),
    ]
    for tid, label, answer, after in steps:
        before = lc.state()
        assert lc.set(tid, label) is answer, (tid, label, before)
        assert lc.state() == after == node.lifecycle_state, (tid, label)
        assert node.active == (after == "active"), (tid, label)  # the node's callbacks ran
        assert lc.transitions() == {(v[0], v[1], after, TRANSITION_STATE[v[1]])
                                    for v in VALID[after]}, (tid, label)
        if answer:
            expected_events += [(before, TRANSITION_STATE[label or ID_LABELS[tid]]),
                                (TRANSITION_STATE[label or ID_LABELS[tid]], after)]
    # rcl's own events: one per edge it took, none for a refused request, in order (so rcl's
    # state machine went where the tracked state did).
    assert graph.spin_until(lambda: len(lc.events) >= len(expected_events), 5.0)
    graph.spin_until(lambda: False, 0.2)
    assert [(e.start_state.label, e.goal_state.label) for e in lc.events] == expected_events
    # Still answering, after all that (its parameter services too).
    assert lc.state() == "finalized"
    assert len(lc.transition_graph()) == len(lg.GRAPH)
    params = AsyncParameterClient(graph.probe, node_class.NODE_NAME)
    assert graph.spin_until(params.services_are_ready, 5.0)
    future = params.get_parameters(["time_mode"])
    assert graph.spin_until(future.done, 5.0)
    assert future.result().values[0].string_value == "lockstep"


def test_the_services_answer_as_a_stock_rclpy_lifecycle_node(graph):
    graph.add(LifecycleNode("stock", context=graph.context))
    graph.add(ControllerNode(context=graph.context, parameter_overrides=[
        Parameter("autostart", value=False)]))
    ours, theirs = Lifecycle(graph, "controller"), Lifecycle(graph, "stock")

    def lifecycle_services(name):  # as `ros2 lifecycle nodes / list` find them: in the graph
        return {(n.removeprefix(f"/{name}/"), tuple(t)) for n, t in
                graph.probe.get_service_names_and_types_by_node(name, "/")
                if "parameter" not in n and "type_description" not in n}

    assert graph.spin_until(lambda: len(lifecycle_services("stock")) == 5
                            and len(lifecycle_services("controller")) == 5)
    assert lifecycle_services("controller") == lifecycle_services("stock")
    assert ours.transition_graph() == theirs.transition_graph()
    assert ours.states() == theirs.states()
    for tid in (T.TRANSITION_CONFIGURE, T.TRANSITION_ACTIVATE, T.TRANSITION_DEACTIVATE,
                T.TRANSITION_CLEANUP, T.TRANSITION_CONFIGURE):
        assert ours.state() == theirs.state()
        assert ours.transitions() == theirs.transitions()
        assert ours.set(tid) and theirs.set(tid)
    assert ours.state() == theirs.state() == "inactive"


class Flaky(GuardedLifecycleNode):
    """A node whose callbacks give the results it is told to (or raise)."""

    def __init__(self, context):
        super().__init__("flaky", context=context)
        self.results = {}
        self.calls = []

    def _result(self, name):
        self.calls.append(name)
        result = self.results.pop(name, TransitionCallbackReturn.SUCCESS)
        if isinstance(result, Exception):
            raise result
        return result

    def on_configure(self, state):
        return self._result("configure")

    def on_activate(self, state):
        return self._result("activate")

    def on_deactivate(self, state):
        return self._result("deactivate")

    def on_cleanup(self, state):
        return self._result("cleanup")

    def on_shutdown(self, state):
        return self._result("shutdown")

    def on_error(self, state):
        return self._result("error")


def test_callback_results_failures_and_errors_move_the_state_as_rcl_does(graph):
    node = graph.add(Flaky(graph.context))
    lc = Lifecycle(graph, "flaky")
    R = TransitionCallbackReturn
    # (callback results, request, answer, state afterwards)
    # A successful transition after a failure shows rcl's state machine agrees with the tracked
    # state: had it not, rclpy would raise (answered False, logged).
    steps = [
        ({"configure": R.FAILURE}, "configure", False, "unconfigured"),
        ({}, "configure", True, "inactive"),
        ({"activate": R.FAILURE}, "activate", False, "inactive"),
        ({"activate": RuntimeError("boom")}, "activate", False, "unconfigured"),  # on_error ok
        ({"configure": None}, "configure", False, "unconfigured"),  # not a result: ERROR
        ({}, "configure", True, "inactive"),
        ({}, "activate", True, "active"),
        ({"deactivate": R.FAILURE}, "deactivate", False, "active"),
        ({"deactivate": R.ERROR, "error": R.SUCCESS}, "deactivate", False, "unconfigured"),
        ({}, "configure", True, "inactive"),
        ({"cleanup": R.FAILURE}, "cleanup", False, "inactive"),
        ({"shutdown": R.ERROR, "error": ValueError("again")}, "shutdown", False, "finalized"),
    ]
    assert graph.spin_until(lambda: lc.event_sub.get_publisher_count() == 1)
    for results, label, answer, after in steps:
        node.results = dict(results)
        n = len(lc.events)
        assert lc.set(label=label) is answer, (results, label)
        assert lc.state() == after == node.lifecycle_state, (results, label)
        assert not node.results, (results, label)  # every callback given a result was called
        # rcl's own state machine ended there too: its last transition event (those before
        # go to transition states) goes to this state
        assert graph.spin_until(lambda n=n, a=after: len(lc.events) > n
                                and lc.events[-1].goal_state.label == a, 5.0), (results, label)
    assert lc.set(label="configure") is False and lc.state() == "finalized"


def test_in_process_triggers_track_the_state_and_refuse_without_raising(graph):
    node = graph.add(Flaky(graph.context))
    R = TransitionCallbackReturn
    assert node.lifecycle_state == "unconfigured"
    assert node.trigger_activate() == R.FAILURE and node.calls == []  # refused, no callback
    assert node.trigger_configure() == R.SUCCESS and node.lifecycle_state == "inactive"
    assert node.trigger_configure() == R.FAILURE and node.lifecycle_state == "inactive"
    assert node.trigger_activate() == R.SUCCESS and node.lifecycle_state == "active"
    assert node.trigger_cleanup() == R.FAILURE and node.lifecycle_state == "active"
    assert node.trigger_shutdown() == R.SUCCESS and node.lifecycle_state == "finalized"
    assert node.trigger_shutdown() == R.FAILURE and node.lifecycle_state == "finalized"
    assert node.calls == ["configure", "activate", "shutdown"]


class Reentrant(GuardedLifecycleNode):
    """A node whose on_configure asks for another transition."""

    def __init__(self, context):
        super().__init__("reentrant", context=context)
        self.inner = []

    def on_configure(self, state):
        self.inner.append((self.lifecycle_state, self.trigger_activate()))
        return TransitionCallbackReturn.SUCCESS


def test_a_trigger_while_a_transition_is_under_way_is_refused(graph):
    node = graph.add(Reentrant(graph.context))
    assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
    assert node.inner == [("configuring", TransitionCallbackReturn.FAILURE)]
    assert node.lifecycle_state == "inactive"
    assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS  # rcl agrees


def test_a_node_without_autostart_starts_unconfigured_and_is_brought_up_by_the_operator(graph):
    node = graph.add(ReleaseLogicNode(context=graph.context, parameter_overrides=[
        Parameter("autostart", value=False)]))
    lc = Lifecycle(graph, "release_logic")
    assert lc.state() == "unconfigured" and not node.active
    assert lc.set(T.TRANSITION_ACTIVATE) is False and lc.state() == "unconfigured"
    assert lc.set(T.TRANSITION_CONFIGURE) and lc.set(T.TRANSITION_ACTIVATE)
    assert lc.state() == "active" and node.active
    assert lc.set(label="shutdown") and lc.state() == "finalized"
    assert not node.active  # shut down while active: it decides no more
