"""The three nodes as separate processes (`python -m tether_deployer.nodes.<node>`), real DDS.

Each test picks a random ROS_DOMAIN_ID in 100..200 with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
(and ROS_LOCALHOST_ONLY=1), reads config/aslanov2015.yaml and overrides it for a short mission:
1 Hz control, start at 60 deg, target 65 deg, released after about 3,150 simulated seconds.
The processes are stopped with SIGINT (and must exit 0) or killed on teardown.
"""

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node

from tether_deployer.core.config import load
from tether_deployer.flight.plant import run_sampled_mission
from tether_deployer.nodes.runner import free_domain
from tether_deployer.nodes.topics import SEPARATION_QOS, SEPARATION_TOPIC, STATE_QOS, STATE_TOPIC
from tether_deployer_msgs.msg import Separation, TetherState

ROOT = Path(__file__).resolve().parents[1]
PARAMS_FILE = ROOT / "config" / "aslanov2015.yaml"
SHORT = {"control_rate_hz": 1.0, "initial_amplitude_deg": 60.0, "target_amplitude_deg": 65.0}
NODES = ("plant", "controller", "release_logic")


def _value(v) -> str:
    return repr(float(v)) if isinstance(v, float) else str(v)


class Mission:
    def __init__(self, tmp_path, extra: dict[str, dict]):
        self.domain = free_domain()
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain),
                        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_LOCALHOST_ONLY="1")
        self.tmp_path = tmp_path
        self.extra = extra
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs = {}

    def start(self):
        for name in NODES:
            params = {**SHORT, **self.extra.get("all", {}), **self.extra.get(name, {})}
            args = [sys.executable, "-m", f"tether_deployer.nodes.{name}", "--ros-args",
                    "--params-file", str(PARAMS_FILE)]
            for key, value in params.items():
                args += ["-p", f"{key}:={_value(value)}"]
            self.logs[name] = open(self.tmp_path / f"{name}.log", "w")  # noqa: SIM115
            self.procs[name] = subprocess.Popen(args, env=self.env, stdout=self.logs[name],
                                                stderr=subprocess.STDOUT, cwd=ROOT)

    def log_text(self) -> str:
        for f in self.logs.values():
            f.flush()
        return "\n".join(f"--- {n}\n" + (self.tmp_path / f"{n}.log").read_text()
                         for n in self.logs)

    def interrupt(self, timeout_s=10.0) -> dict[str, int]:
        for p in self.procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        codes = {}
        for name, p in self.procs.items():
            try:
                codes[name] = p.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                codes[name] = None
        return codes

    def kill(self):
        for p in self.procs.values():
            if p.poll() is None:
                p.kill()
                p.wait(timeout=5)
        for f in self.logs.values():
            f.close()


class Watcher:
    """A node on the mission's domain that collects Separations and the newest states."""

    def __init__(self, domain: int, time_mode: str):
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node("watcher", context=self.context)
        self.separations: list[Separation] = []
        self.detached_states = 0
        self.attached_after_separation = 0
        self.node.create_subscription(Separation, SEPARATION_TOPIC, self.separations.append,
                                      SEPARATION_QOS)
        self.node.create_subscription(TetherState, STATE_TOPIC, self._on_state,
                                      STATE_QOS[time_mode])
        from tether_deployer.nodes.runtime import make_executor

        self.executor = make_executor("events", context=self.context)
        self.executor.add_node(self.node)

    def _on_state(self, msg: TetherState):
        if not msg.capsule_attached:
            self.detached_states += 1
        elif self.detached_states:
            self.attached_after_separation += 1

    def spin_until(self, predicate, timeout_s):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not predicate():
            self.executor.spin_once(timeout_sec=0.05)
        return predicate()

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def mission_factory(tmp_path):
    made = []

    def make(time_mode, extra):
        m = Mission(tmp_path, {"all": {"time_mode": time_mode}, **extra})
        made.append(m)
        return m

    yield make
    for m in made:
        m.kill()


def _run(mission, time_mode, timeout_s):
    watcher = Watcher(mission.domain, time_mode)
    try:
        mission.start()
        released = watcher.spin_until(
            lambda: watcher.separations and watcher.detached_states > 0, timeout_s)
        assert released, mission.log_text()
        watcher.spin_until(lambda: False, 1.0)  # a second Separation would arrive by now
        return watcher.separations, watcher.attached_after_separation, watcher.detached_states
    finally:
        watcher.close()


def test_three_processes_in_real_time_release_the_capsule_once_at_the_vertical(mission_factory):
    speedup = 250.0
    mission = mission_factory("realtime", {"plant": {"speedup": speedup},
                                           "controller": {"speedup": speedup}})
    start = time.monotonic()
    separations, attached_after, detached = _run(mission, "realtime", 55.0)
    codes = mission.interrupt()
    print(f"released after {time.monotonic() - start:.1f} s wall; exit codes {codes}")
    assert len(separations) == 1
    sep = separations[0]
    # At the vertical with alpha_rate > 0, above the target: the first received state past
    # alpha = 0 (one step, 1 s; allow two lost BEST_EFFORT samples: 3 steps = 0.3 deg).
    assert sep.alpha_rate_rad_s > 0.0
    assert 0.0 <= sep.alpha_rad <= 3.0 * sep.alpha_rate_rad_s * 1.0
    assert sep.amplitude_rad >= math.radians(SHORT["target_amplitude_deg"])
    assert sep.perigee_altitude_m < 6645.0e3 - 6378137.0  # the capsule goes down
    assert detached > 0 and attached_after == 0
    assert codes == {name: 0 for name in NODES}, mission.log_text()
    log = mission.log_text()
    assert log.count("separation at step") == 1 and log.count("capsule released") == 1


def test_three_processes_in_lockstep_reproduce_the_sampled_mission(mission_factory):
    # The plant starts once controller, release logic and the watcher subscribe.
    mission = mission_factory("lockstep", {"plant": {"lockstep_wait_subscribers": 3}})
    separations, _attached_after, _detached = _run(mission, "lockstep", 55.0)
    codes = mission.interrupt()
    assert codes == {name: 0 for name in NODES}, mission.log_text()
    assert len(separations) == 1
    expected = run_sampled_mission(load(PARAMS_FILE, SHORT)).release
    sep = separations[0]
    assert sep.true_anomaly_rad == expected["theta_rad"]
    assert sep.alpha_rad == expected["alpha_rad"]
    assert sep.perigee_altitude_m == pytest.approx(expected["perigee_altitude_m"], rel=1e-12)
