"""GuardedLifecycleNode: an rclpy LifecycleNode that answers every lifecycle request.

rclpy's own `~/change_state` handler hands any request to rcl_lifecycle, which raises
RCLError ("Transition is not registered") for a transition that is not valid from the current
state (activate when active, configure when active, an unknown id or label): the exception
leaves the service callback and the executor, and the node dies. Here rclpy's lifecycle
services are off (enable_communication_interface=False) and this class provides the same
services itself, under the names and types of rclcpp and rclpy, so
`ros2 lifecycle get / set / list / nodes` work as before:

    ~/change_state               lifecycle_msgs/srv/ChangeState
    ~/get_state                  lifecycle_msgs/srv/GetState
    ~/get_available_states       lifecycle_msgs/srv/GetAvailableStates
    ~/get_available_transitions  lifecycle_msgs/srv/GetAvailableTransitions
    ~/get_transition_graph       lifecycle_msgs/srv/GetAvailableTransitions

~/transition_event (lifecycle_msgs/msg/TransitionEvent) stays rcl's: rcl_lifecycle creates
that publisher and publishes one event per edge taken with or without the communication
interface.

The state is tracked by a lifecycle_graph.LifecycleMachine (the standard graph). A request
that is not valid from the current state, or unknown, or comes while a transition is under
way, is answered success=False with a warning naming it, and nothing changes. A valid one runs
through rclpy's public trigger_configure() / ... / trigger_shutdown(); the tracked state
follows the callback's TransitionCallbackReturn on the graph (success: the goal; failure: back,
or finalized from shutdown; error: errorprocessing, then on_error's result: unconfigured or
finalized). The public trigger_*() methods are overridden too, so in-process callers
(runtime.autostart, the fault campaign) keep the tracked state right; a refused one returns
TransitionCallbackReturn.FAILURE instead of raising.

The transition callbacks (on_configure, ..., on_error) are wrapped per instance before rclpy
registers them: an exception is logged with its traceback (rclpy drops it silently) and
becomes ERROR, a return value that is not a TransitionCallbackReturn becomes ERROR (rclpy
would fail on it half-way through the transition), and on_error's result is recorded for the
tracked state. Subclasses override on_configure() etc. as with LifecycleNode.
"""

from __future__ import annotations

import functools
import threading
import traceback

import lifecycle_msgs.msg
from lifecycle_msgs.srv import ChangeState, GetAvailableStates, GetAvailableTransitions, GetState
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

from . import lifecycle_graph as lg

_CALLBACKS = ("on_configure", "on_cleanup", "on_shutdown", "on_activate", "on_deactivate",
              "on_error")
_OUTCOMES = {TransitionCallbackReturn.SUCCESS: lg.SUCCESS,
             TransitionCallbackReturn.FAILURE: lg.FAILURE,
             TransitionCallbackReturn.ERROR: lg.ERROR}
# rclpy's public triggers, by the label of the transition they take.
_TRIGGERS = {lg.CONFIGURE: LifecycleNode.trigger_configure,
             lg.CLEANUP: LifecycleNode.trigger_cleanup,
             lg.ACTIVATE: LifecycleNode.trigger_activate,
             lg.DEACTIVATE: LifecycleNode.trigger_deactivate,
             lg.SHUTDOWN: LifecycleNode.trigger_shutdown}


def _state_msg(label: str) -> lifecycle_msgs.msg.State:
    return lifecycle_msgs.msg.State(id=lg.STATE_IDS[label], label=label)


def _description(t: lg.Transition) -> lifecycle_msgs.msg.TransitionDescription:
    return lifecycle_msgs.msg.TransitionDescription(
        transition=lifecycle_msgs.msg.Transition(id=t.id, label=t.label),
        start_state=_state_msg(t.start), goal_state=_state_msg(t.goal))


class GuardedLifecycleNode(LifecycleNode):
    """A LifecycleNode whose lifecycle services answer every request and never raise."""

    def __init__(self, node_name: str, **kwargs):
        self._lc_machine = lg.LifecycleMachine()
        self._lc_lock = threading.Lock()
        self._lc_error_outcome: str | None = None
        # Instance attributes shadow the methods, so rclpy registers the guarded callbacks.
        for name in _CALLBACKS:
            setattr(self, name, self._lc_guard(name, getattr(self, name)))
        super().__init__(node_name, enable_communication_interface=False, **kwargs)
        self.create_service(ChangeState, "~/change_state", self._lc_on_change_state)
        self.create_service(GetState, "~/get_state", self._lc_on_get_state)
        self.create_service(GetAvailableStates, "~/get_available_states",
                            self._lc_on_get_available_states)
        self.create_service(GetAvailableTransitions, "~/get_available_transitions",
                            self._lc_on_get_available_transitions)
        self.create_service(GetAvailableTransitions, "~/get_transition_graph",
                            self._lc_on_get_transition_graph)

    @property
    def lifecycle_state(self) -> str:
        """The label of the current lifecycle state ('unconfigured', 'active', ...)."""
        return self._lc_machine.state

    # -- the public triggers, guarded ------------------------------------------------------------
    def trigger_configure(self) -> TransitionCallbackReturn:
        return self._lc_trigger(label=lg.CONFIGURE)

    def trigger_cleanup(self) -> TransitionCallbackReturn:
        return self._lc_trigger(label=lg.CLEANUP)

    def trigger_activate(self) -> TransitionCallbackReturn:
        return self._lc_trigger(label=lg.ACTIVATE)

    def trigger_deactivate(self) -> TransitionCallbackReturn:
        return self._lc_trigger(label=lg.DEACTIVATE)

    def trigger_shutdown(self) -> TransitionCallbackReturn:
        return self._lc_trigger(label=lg.SHUTDOWN)

    def _lc_trigger(self, transition_id: int = 0, label: str = "") -> TransitionCallbackReturn:
        """Run the transition of this label (else id) if it is valid now; FAILURE if refused."""
        with self._lc_lock:
            machine = self._lc_machine
            t = machine.request(transition_id, label)
            if t is None:
                what = f"'{label}'" if label else f"id {transition_id}"
                why = (f"a transition is under way (state {machine.state})" if machine.busy
                       else f"not a transition from state {machine.state} (valid: "
                       + (", ".join(f"{v.label} ({v.id})" for v in machine.available()
                                    if v.requestable) or "none") + ")")
                self.get_logger().warning(f"lifecycle transition {what} refused: {why}")
                return TransitionCallbackReturn.FAILURE
            start = machine.state
            machine.step(t)
        self._lc_error_outcome = None
        try:
            ret = _TRIGGERS[t.label](self)
        except Exception:  # noqa: BLE001 - rcl refused: its state is not ours
            with self._lc_lock:
                machine.state = start
            self.get_logger().error(f"lifecycle transition {t.label} ({t.id}) failed in rclpy, "
                                    f"state kept as {start}: {traceback.format_exc()}")
            return TransitionCallbackReturn.ERROR
        with self._lc_lock:
            machine.step(machine.result(_OUTCOMES.get(ret, lg.ERROR)))
            if machine.state == lg.ERRORPROCESSING:
                machine.step(machine.result(self._lc_error_outcome or lg.SUCCESS))
        if ret != TransitionCallbackReturn.SUCCESS:
            self.get_logger().warning(f"lifecycle transition {t.label} ({t.id}): "
                                      f"{_OUTCOMES.get(ret, ret)}, now {machine.state}")
        return ret

    def _lc_guard(self, name: str, callback):
        @functools.wraps(callback)
        def guarded(state):
            try:
                ret = callback(state)
            except Exception:  # noqa: BLE001 - a callback's exception is its ERROR
                self.get_logger().error(f"lifecycle {name}() raised: {traceback.format_exc()}")
                ret = TransitionCallbackReturn.ERROR
            if not isinstance(ret, TransitionCallbackReturn):
                self.get_logger().error(f"lifecycle {name}() returned {ret!r}, not a "
                                        "TransitionCallbackReturn: taken as ERROR")
                ret = TransitionCallbackReturn.ERROR
            if name == "on_error":
                self._lc_error_outcome = _OUTCOMES[ret]
            return ret

        return guarded

    # -- the lifecycle services ------------------------------------------------------------------
    def _lc_on_change_state(self, request, response):
        try:
            ret = self._lc_trigger(request.transition.id, request.transition.label)
            response.success = ret == TransitionCallbackReturn.SUCCESS
        except Exception:  # noqa: BLE001 - every request is answered
            self.get_logger().error(f"lifecycle change_state: {traceback.format_exc()}")
            response.success = False
        return response

    def _lc_on_get_state(self, _request, response):
        response.current_state = _state_msg(self._lc_machine.state)
        return response

    def _lc_on_get_available_states(self, _request, response):
        response.available_states = [_state_msg(label) for label in lg.STATE_IDS]
        return response

    def _lc_on_get_available_transitions(self, _request, response):
        with self._lc_lock:
            available = self._lc_machine.available()
        response.available_transitions = [_description(t) for t in available]
        return response

    def _lc_on_get_transition_graph(self, _request, response):
        response.available_transitions = [_description(t) for t in lg.GRAPH]
        return response
