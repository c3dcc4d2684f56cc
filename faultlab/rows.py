"""What the fault campaign's rows share (faultlab.campaign, faultlab.sensing): the short
mission, the Row a scenario returns, and the in-process mission with an attacker's probe."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from tether_deployer.core.config import MissionConfig

SHORT = {"model": "full", "control_rate_hz": 0.5, "initial_amplitude_deg": 60.0,
         "target_amplitude_deg": 65.0}
REALTIME_SPEEDUP = 400.0


@dataclass
class Row:
    name: str
    mode: str
    injected: str
    expected: str
    outcome: str = ""
    checks: list = field(default_factory=list)  # (description, bool)
    wall_s: float = 0.0
    data: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return bool(self.checks) and all(ok for _, ok in self.checks)

    def check(self, description: str, ok: bool) -> None:
        self.checks.append((description, bool(ok)))

    def failed(self) -> list[str]:
        return [d for d, ok in self.checks if not ok]


def short_config(**changes) -> MissionConfig:
    return MissionConfig(**{**SHORT, **changes})


def row_mission(row: Row, cfg: MissionConfig, **kwargs) -> dict:
    from tether_deployer.nodes.runner import run_mission

    start = time.monotonic()
    got = run_mission(cfg, **kwargs)
    row.wall_s = time.monotonic() - start
    row.data["summary"] = got
    return got


@dataclass
class Probe:
    """The mission's nodes and the attacker node, for a scenario's callbacks; notes: what the
    scenario did and saw, for its checks and outcome."""

    plant: object = None
    controller: object = None
    release: object = None
    node: object = None
    notes: dict = field(default_factory=dict)


def attacked_mission(row: Row, cfg: MissionConfig, on_state, setup=None,
                     time_mode: str = "lockstep", **kwargs) -> tuple[dict, Probe]:
    """run_mission with a Probe: setup(probe) once the nodes exist (publishers, clients),
    on_state(probe, msg) after every state the plant publishes (msg is reused: copy)."""
    from rclpy.node import Node

    probe = Probe()

    def on_nodes(plant, controller, release, context):
        probe.plant, probe.controller, probe.release = plant, controller, release
        probe.node = Node("attacker", context=context)
        if setup is not None:
            setup(probe)
        return [probe.node]

    if time_mode != "lockstep":
        kwargs.update(time_mode=time_mode, speedup=REALTIME_SPEEDUP, wall_timeout_s=60)
    got = row_mission(row, cfg, on_nodes=on_nodes,
                      record_callback=lambda m: on_state(probe, m), **kwargs)
    return got, probe
