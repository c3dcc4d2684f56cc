"""Fault relay: a test / HIL node that passes tether/state on with faults injected.

Put it between the plant and its consumers by remapping them (`-r tether/state:=tether/state_
faulty` on the controller and the release logic; the relay reads `in_topic`, default
tether/state, and writes `out_topic`, default tether/state_faulty). Parameters (all read-only,
the fault pattern is fixed for a run; seeded, so a run is reproducible in lockstep):

- drop_probability: each state is lost with this probability;
- delay_messages: each state is passed on only after this many newer ones have arrived (at a
  constant plant rate: a delay of that many control periods); 0 = none;
- duplicate_probability: a passed state is sent twice;
- reorder_probability: a passed state is held back and sent after the next one;
- nan_from_step, nan_steps: states with from <= step < from + steps get NaN in alpha, alpha_rate
  and the amplitude estimate (a burst of bad sensor data); nan_steps 0 = none;
- seed: of the random choices.

Counts of what it did are in `counts` and on /diagnostics. This is not a mock of anything: the
real nodes run on the far side of it. In one process, mission_relay(params) puts it into
tether_deployer.nodes.runner.run_mission (its state_relay); run alone, from the repository root
(faultlab is test tooling, not installed with the package): python -m faultlab.relay.
"""

from __future__ import annotations

import random
from collections import deque

from rclpy.node import Node
from rclpy.parameter import Parameter

from tether_deployer.core import schema
from tether_deployer.core.schema import Param
from tether_deployer.nodes.diagnostics import OK, WARN, Diagnostics, diagnostic_status
from tether_deployer.nodes.params import ParameterSet
from tether_deployer.nodes.runtime import run_node
from tether_deployer.nodes.topics import STATE_QOS, STATE_TOPIC
from tether_deployer_msgs.msg import TetherState

FAULTY_STATE_TOPIC = "tether/state_faulty"


def _number(name, kind, unit, default, low, high, description) -> Param:
    return Param(name, kind, unit, default, description, True, float(low), float(high),
                 mission=False, nodes=("fault_relay",))


def relay_specs() -> dict[str, Param]:
    """The relay's parameters (faultlab is not installed: its rows are here, not in
    tether_deployer/parameters.yaml, whose time_mode and diagnostics_period_s it takes)."""
    rows = [schema.NODE_BY_NAME["time_mode"], schema.NODE_BY_NAME["diagnostics_period_s"],
            Param("in_topic", "str", "", STATE_TOPIC, "TetherState topic read", not_empty=True,
                  mission=False),
            Param("out_topic", "str", "", FAULTY_STATE_TOPIC, "TetherState topic written",
                  not_empty=True, mission=False),
            _number("drop_probability", "float", "1", 0.0, 0, 1,
                    "probability that a state is lost"),
            _number("delay_messages", "int", "1", 0, 0, 10000,
                    "pass each state on after this many newer ones"),
            _number("duplicate_probability", "float", "1", 0.0, 0, 1,
                    "probability that a state is sent twice"),
            _number("reorder_probability", "float", "1", 0.0, 0, 1,
                    "probability that a state is sent after the next one"),
            _number("nan_from_step", "int", "1", 0, 0, 10**12, "first step of the NaN burst"),
            _number("nan_steps", "int", "1", 0, 0, 10**12,
                    "length of the NaN burst in steps; 0 = none"),
            _number("seed", "int", "1", 1, 0, 2**31 - 1, "seed of the random faults")]
    return {p.name: p for p in rows}


class FaultRelayNode(Node):
    NODE_NAME = "fault_relay"

    def __init__(self, *, node_name: str = NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = ParameterSet(self, relay_specs(), node_name=self.NODE_NAME)
        p = self.params
        self._rng = random.Random(p["seed"])
        self._delayed: deque = deque()
        self._held: TetherState | None = None
        self.counts = {"received": 0, "sent": 0, "dropped": 0, "duplicated": 0, "reordered": 0,
                       "nan": 0}
        self.out_topic = p["out_topic"]
        qos = STATE_QOS[p["time_mode"]]
        self._pub = self.create_publisher(TetherState, p["out_topic"], qos)
        self.create_subscription(TetherState, p["in_topic"], self._on_state, qos)
        self.diagnostics_pub = Diagnostics(self, p["diagnostics_period_s"])
        self.get_logger().info(
            f"fault relay {p['in_topic']} -> {p['out_topic']}: drop {p['drop_probability']:g}, "
            f"delay {p['delay_messages']}, duplicate {p['duplicate_probability']:g}, reorder "
            f"{p['reorder_probability']:g}, NaN steps {p['nan_from_step']}.."
            f"{p['nan_from_step'] + p['nan_steps']}")

    def diagnostics(self) -> list:
        faults = sum(v for k, v in self.counts.items() if k not in ("received", "sent"))
        return [diagnostic_status(f"{self.get_name()}: faults", WARN if faults else OK,
                                  f"{faults} faults injected", dict(self.counts))]

    def _on_state(self, msg: TetherState) -> None:
        p = self.params
        self.counts["received"] += 1
        if p["nan_steps"] and p["nan_from_step"] <= msg.step < p["nan_from_step"] + p["nan_steps"]:
            msg.alpha_rad = msg.alpha_rate_rad_s = msg.amplitude_estimate_rad = float("nan")
            self.counts["nan"] += 1
        # Random draws in a fixed order per message, so a seed gives one fault pattern.
        drop = self._rng.random() < p["drop_probability"]
        duplicate = self._rng.random() < p["duplicate_probability"]
        reorder = self._rng.random() < p["reorder_probability"]
        if drop:
            self.counts["dropped"] += 1
            return
        self._delayed.append((msg, duplicate, reorder))
        if len(self._delayed) <= p["delay_messages"]:
            return
        msg, duplicate, reorder = self._delayed.popleft()
        if reorder and self._held is None:
            self._held = msg
            self.counts["reordered"] += 1
            return
        self._send(msg)
        if duplicate:
            self.counts["duplicated"] += 1
            self._send(msg)
        if self._held is not None:
            held, self._held = self._held, None
            self._send(held)

    def _send(self, msg: TetherState) -> None:
        self._pub.publish(msg)
        self.counts["sent"] += 1


def mission_relay(params: dict):
    """run_mission's state_relay: a FaultRelayNode with these parameters (name -> value, e.g.
    {"drop_probability": 0.2}) in the mission's context and time mode."""
    def make(context, time_mode: str) -> FaultRelayNode:
        return FaultRelayNode(context=context, parameter_overrides=(
            [Parameter("time_mode", value=time_mode)]
            + [Parameter(k, value=v) for k, v in params.items()]))

    return make


def main(args=None) -> int:
    return run_node(FaultRelayNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
