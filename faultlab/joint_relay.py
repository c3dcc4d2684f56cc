"""Fault relays for hardware in the loop: /joint_states (the reel driver's samples) and
reel/command (the controller's commands to the driver) passed on with faults injected.

Put JointFaultRelayNode between the reel driver and the plant by remapping the driver's
/joint_states to RAW_JOINT_STATES_TOPIC (`-r /joint_states:=/joint_states_raw`); it reads that
and writes /joint_states. Faults, by the sample's step (its stamp / the control period):
- drop_probability: each sample is lost with this probability (seeded);
- freeze_from_step, freeze_messages: from the first sample of step >= freeze_from_step on, this
  many samples carry the position and velocity of the last sample before (a frozen encoder:
  the stamps go on, the values do not);
- jump_at_step, jump_m, jump_messages: the first jump_messages samples of step >= jump_at_step
  have their position off by jump_m of tether (an encoder glitch; two or more: samples that
  continue each other, off the reel); jump_m 0 = none;
- nan_from_step, nan_messages: this many samples from step >= nan_from_step on get NaN position
  and velocity;
- delay_from_step, delay_steps, delay_s: the samples of steps delay_from_step ..
  delay_from_step + delay_steps - 1 are passed on delay_s of wall time late (a driver or a
  link that stalls; in order).
CommandGapRelayNode between the controller and the driver (the driver's reel/command remapped
to RELAYED_COMMAND_TOPIC) loses every command stamped in steps gap_from_step ..
gap_from_step + gap_steps - 1 (commands stop, then resume). Counts in `counts`.
ForgedJointStatesNode is a second publisher on /joint_states (an intruder): from the first
sample of the reel's own stream of step >= from_step on it answers each with `burst` samples
stamped 1, 2, ... ms later, whose position is off by offset_m of tether and moves on at the
sample's velocity (so they continue each other and are newer than the reel's), `forged` in
all. It reads /diagnostics too: `noticed` holds (level, message) of each report of the plant's
reel feedback that counts more than one publisher (whether it was seen).
"""

from __future__ import annotations

import math
import random
import time
from collections import deque

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import JointState

from tether_deployer.nodes.joint_states import (
    JOINT_STATE_PUB_QOS,
    JOINT_STATES_TOPIC,
)
from tether_deployer.nodes.runtime import stamp_to_ns
from tether_deployer.nodes.topics import COMMAND_QOS, COMMAND_TOPIC, DIAGNOSTICS_QOS
from tether_deployer_msgs.msg import ReelCommand

RAW_JOINT_STATES_TOPIC = "/joint_states_raw"
RELAYED_COMMAND_TOPIC = "reel/command_relayed"
DRIVER_JOINT_REMAP = ["-r", f"{JOINT_STATES_TOPIC}:={RAW_JOINT_STATES_TOPIC}"]
DRIVER_COMMAND_REMAP = ["-r", f"{COMMAND_TOPIC}:={RELAYED_COMMAND_TOPIC}"]


class JointFaultRelayNode(Node):
    def __init__(self, *, dt_s: float, spool_radius_m: float = 0.1, drop_probability=0.0,
                 freeze_from_step=0, freeze_messages=0, jump_at_step=0, jump_m=0.0,
                 jump_messages=1, nan_from_step=0, nan_messages=0, delay_from_step=0, delay_steps=0,
                 delay_s=0.0, seed=1, **kwargs):
        super().__init__("joint_fault_relay", **kwargs)
        self.dt_ns = round(dt_s * 1e9)
        self.scale = spool_radius_m  # m of tether per joint unit (revolute)
        self.drop_probability = drop_probability
        self.freeze = (freeze_from_step, freeze_messages)
        self.jump = (jump_at_step, jump_m)
        self.jump_messages = jump_messages
        self.nan = (nan_from_step, nan_messages)
        self.delay = (delay_from_step, delay_from_step + delay_steps, delay_s)
        self._delayed: deque = deque()  # (wall time due, sample), in order
        self._rng = random.Random(seed)
        self._last: tuple[float, float] | None = None  # (position, velocity) before the freeze
        self.counts = {"received": 0, "sent": 0, "dropped": 0, "frozen": 0, "jumped": 0,
                       "nan": 0, "delayed": 0}
        self._pub = self.create_publisher(JointState, JOINT_STATES_TOPIC, JOINT_STATE_PUB_QOS)
        self.create_subscription(JointState, RAW_JOINT_STATES_TOPIC, self._on_sample,
                                 JOINT_STATE_PUB_QOS)
        if delay_steps:
            self.create_timer(0.005, self._flush)

    def _flush(self) -> None:
        now = time.monotonic()
        while self._delayed and self._delayed[0][0] <= now:
            self._pub.publish(self._delayed.popleft()[1])
            self.counts["sent"] += 1

    def _on_sample(self, msg: JointState) -> None:
        self.counts["received"] += 1
        step = stamp_to_ns(msg.header.stamp) // self.dt_ns
        drop = self._rng.random() < self.drop_probability
        (f_from, f_n), (j_at, j_m), (n_from, n_n) = self.freeze, self.jump, self.nan
        if f_n and step >= f_from and self.counts["frozen"] < f_n and self._last is not None:
            msg.position[0], msg.velocity[0] = self._last
            self.counts["frozen"] += 1
        elif not (f_n and step >= f_from):
            self._last = (msg.position[0], msg.velocity[0])
        if j_m and step >= j_at and self.counts["jumped"] < self.jump_messages:
            msg.position[0] += j_m / self.scale
            self.counts["jumped"] += 1
        if n_n and step >= n_from and self.counts["nan"] < n_n:
            msg.position[0] = msg.velocity[0] = math.nan
            self.counts["nan"] += 1
        if drop:
            self.counts["dropped"] += 1
            return
        d_from, d_to, d_s = self.delay
        if d_from <= step < d_to or self._delayed:  # (in order: behind a delayed one too)
            self.counts["delayed"] += d_from <= step < d_to
            self._delayed.append((time.monotonic() + d_s if d_from <= step < d_to
                                  else self._delayed[-1][0], msg))
            return
        self._pub.publish(msg)
        self.counts["sent"] += 1


class CommandGapRelayNode(Node):
    def __init__(self, *, dt_s: float, gap_from_step: int, gap_steps: int, **kwargs):
        super().__init__("command_gap_relay", **kwargs)
        self.dt_ns = round(dt_s * 1e9)
        self.gap = (gap_from_step, gap_from_step + gap_steps)
        self.counts = {"received": 0, "sent": 0, "lost": 0}
        self._pub = self.create_publisher(ReelCommand, RELAYED_COMMAND_TOPIC, COMMAND_QOS)
        self.create_subscription(ReelCommand, COMMAND_TOPIC, self._on_command, COMMAND_QOS)

    def _on_command(self, msg: ReelCommand) -> None:
        self.counts["received"] += 1
        step = round(stamp_to_ns(msg.header.stamp) / self.dt_ns)
        if self.gap[0] <= step < self.gap[1]:
            self.counts["lost"] += 1
            return
        self._pub.publish(msg)
        self.counts["sent"] += 1


FORGED_DELAY_NS = 1_000_000  # a forged sample is stamped this much after the reel's


class ForgedJointStatesNode(Node):
    def __init__(self, *, dt_s: float, from_step: int, forged: int, offset_m: float,
                 burst: int = 2, spool_radius_m: float = 0.1, **kwargs):
        super().__init__("joint_states_intruder", **kwargs)
        self.from_ns = from_step * round(dt_s * 1e9)
        self.forged, self.offset = forged, offset_m / spool_radius_m  # joint units (revolute)
        self.burst = burst
        self.noticed: list[tuple] = []
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics,
                                 DIAGNOSTICS_QOS)
        self.counts = {"seen": 0, "sent": 0}
        self._own: set[int] = set()  # stamps of its own samples (it hears them too)
        self._pub = self.create_publisher(JointState, JOINT_STATES_TOPIC, JOINT_STATE_PUB_QOS)
        self.create_subscription(JointState, JOINT_STATES_TOPIC, self._on_sample,
                                 JOINT_STATE_PUB_QOS)

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        self.noticed.extend((s.level, s.message) for s in msg.status
                            if s.name.endswith(": reel feedback") and "publishers on" in s.message)

    def _on_sample(self, msg: JointState) -> None:
        stamp = stamp_to_ns(msg.header.stamp)
        if stamp in self._own:
            return
        self.counts["seen"] += 1
        if stamp < self.from_ns:
            return
        position, velocity = msg.position[0] + self.offset, msg.velocity[0]
        for i in range(1, self.burst + 1):
            if self.counts["sent"] >= self.forged:
                return
            forged = stamp + i * FORGED_DELAY_NS
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(forged, 1_000_000_000)
            msg.position[0] = position + velocity * i * FORGED_DELAY_NS * 1e-9
            self._own.add(forged)
            self._pub.publish(msg)
            self.counts["sent"] += 1
