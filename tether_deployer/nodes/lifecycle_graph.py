"""The standard ROS 2 lifecycle graph as a small pure state machine (no rclpy, no ROS context).

The graph is rcl_lifecycle's default state machine, the one `~/get_transition_graph` of an rclpy
or rclcpp lifecycle node lists: the primary states unconfigured, inactive, active, finalized;
from each of the first three an operator may request the transitions configure (from
unconfigured), cleanup (inactive), activate (inactive), deactivate (active) and shutdown (all
three, with a transition id of its own from each: 5, 6, 7). A requested transition leads into a
transition state (configuring, ...), in which the node's callback runs; its result
(transition_success / transition_failure / transition_error) leads on to a primary state or to
errorprocessing, whose on_error result leads to unconfigured (success) or finalized.

State and transition ids and labels are those of lifecycle_msgs/msg/State and
lifecycle_msgs/msg/Transition and of rcl_lifecycle (test_lifecycle compares them with a stock
rclpy LifecycleNode's graph). nodes.lifecycle.GuardedLifecycleNode tracks its state with this.
"""

from __future__ import annotations

from dataclasses import dataclass

# -- states (lifecycle_msgs/msg/State) ----------------------------------------------------------
UNKNOWN = "unknown"
UNCONFIGURED = "unconfigured"
INACTIVE = "inactive"
ACTIVE = "active"
FINALIZED = "finalized"
CONFIGURING = "configuring"
CLEANINGUP = "cleaningup"
SHUTTINGDOWN = "shuttingdown"
ACTIVATING = "activating"
DEACTIVATING = "deactivating"
ERRORPROCESSING = "errorprocessing"

STATE_IDS = {UNKNOWN: 0, UNCONFIGURED: 1, INACTIVE: 2, ACTIVE: 3, FINALIZED: 4,
             CONFIGURING: 10, CLEANINGUP: 11, SHUTTINGDOWN: 12, ACTIVATING: 13,
             DEACTIVATING: 14, ERRORPROCESSING: 15}
PRIMARY_STATES = (UNCONFIGURED, INACTIVE, ACTIVE, FINALIZED)
TRANSITION_STATES = (CONFIGURING, CLEANINGUP, SHUTTINGDOWN, ACTIVATING, DEACTIVATING,
                     ERRORPROCESSING)

# -- transition labels (rcl_lifecycle) ----------------------------------------------------------
CONFIGURE = "configure"
CLEANUP = "cleanup"
ACTIVATE = "activate"
DEACTIVATE = "deactivate"
SHUTDOWN = "shutdown"
# the results of a transition's callback (rclpy: TransitionCallbackReturn.to_label())
SUCCESS = "transition_success"
FAILURE = "transition_failure"
ERROR = "transition_error"
RESULTS = (SUCCESS, FAILURE, ERROR)


@dataclass(frozen=True)
class Transition:
    """One edge of the graph: lifecycle_msgs/msg/TransitionDescription."""

    id: int
    label: str
    start: str
    goal: str

    @property
    def requestable(self) -> bool:
        """An operator's transition (from a primary state), not a callback's result."""
        return self.start in PRIMARY_STATES


def _results(state: str, first_id: int, success: str, failure: str) -> tuple[Transition, ...]:
    return (Transition(first_id, SUCCESS, state, success),
            Transition(first_id + 1, FAILURE, state, failure),
            Transition(first_id + 2, ERROR, state, ERRORPROCESSING))


# In rcl_lifecycle's order (that of `ros2 lifecycle list --all`).
GRAPH: tuple[Transition, ...] = (
    Transition(1, CONFIGURE, UNCONFIGURED, CONFIGURING),
    *_results(CONFIGURING, 10, INACTIVE, UNCONFIGURED),
    Transition(2, CLEANUP, INACTIVE, CLEANINGUP),
    *_results(CLEANINGUP, 20, UNCONFIGURED, INACTIVE),
    Transition(3, ACTIVATE, INACTIVE, ACTIVATING),
    *_results(ACTIVATING, 30, ACTIVE, INACTIVE),
    Transition(4, DEACTIVATE, ACTIVE, DEACTIVATING),
    *_results(DEACTIVATING, 40, INACTIVE, ACTIVE),
    Transition(5, SHUTDOWN, UNCONFIGURED, SHUTTINGDOWN),
    Transition(6, SHUTDOWN, INACTIVE, SHUTTINGDOWN),
    Transition(7, SHUTDOWN, ACTIVE, SHUTTINGDOWN),
    *_results(SHUTTINGDOWN, 50, FINALIZED, FINALIZED),
    Transition(60, SUCCESS, ERRORPROCESSING, UNCONFIGURED),
    Transition(61, FAILURE, ERRORPROCESSING, FINALIZED),
    Transition(62, ERROR, ERRORPROCESSING, FINALIZED),
)


class LifecycleMachine:
    """The current state of a node on GRAPH.

    request(id, label) finds the operator's transition from the current primary state (None if
    there is none: unknown, not valid from here, or the node is in a transition state); step()
    takes one edge. A whole transition is request, step into the transition state, then step on
    with the callback's result (and on_error's after an error): run() does that with given
    results.
    """

    def __init__(self, state: str = UNCONFIGURED):
        if state not in STATE_IDS or state == UNKNOWN:
            raise ValueError(f"not a lifecycle state: {state!r}")
        self.state = state

    @property
    def state_id(self) -> int:
        return STATE_IDS[self.state]

    @property
    def busy(self) -> bool:
        """In a transition state: a transition is under way."""
        return self.state in TRANSITION_STATES

    def available(self) -> tuple[Transition, ...]:
        """The edges out of the current state (`~/get_available_transitions`)."""
        return tuple(t for t in GRAPH if t.start == self.state)

    def request(self, transition_id: int = 0, label: str = "") -> Transition | None:
        """The requestable transition of this label (if one is given: it takes precedence over
        the id, as in rclcpp and rclpy) or else of this id from the current state; None if
        there is none."""
        for t in self.available():
            if t.requestable and (t.label == label if label else t.id == transition_id):
                return t
        return None

    def step(self, transition: Transition) -> str:
        """Take this edge (it must start at the current state); the new state."""
        if transition.start != self.state:
            raise ValueError(f"transition {transition.label} ({transition.id}) starts at "
                             f"{transition.start}, the state is {self.state}")
        self.state = transition.goal
        return self.state

    def result(self, outcome: str) -> Transition:
        """The edge out of the current transition state for a callback's outcome (SUCCESS,
        FAILURE or ERROR)."""
        for t in self.available():
            if not t.requestable and t.label == outcome:
                return t
        raise ValueError(f"no {outcome!r} out of state {self.state}")

    def run(self, transition: Transition, outcome: str, error_outcome: str = SUCCESS) -> str:
        """The whole of a requested transition whose callback gave outcome (and on_error, after
        ERROR, error_outcome); the primary state it ends in."""
        self.step(transition)
        self.step(self.result(outcome))
        if self.state == ERRORPROCESSING:
            self.step(self.result(error_outcome))
        return self.state
