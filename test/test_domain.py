"""`mission` and `hil` run on the user's ROS_DOMAIN_ID when it is set (an rclpy node of the test
on that domain sees their nodes), pick a free one only when it is unset, say which in --json,
and refuse a bad ROS_DOMAIN_ID in one line (exit 2). They ran on random domains before (the
user's 231 ran on 144 and 116)."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node

from tether_deployer import cli
from tether_deployer.nodes.runner import free_domain

ROOT = Path(__file__).resolve().parents[1]
MISSION_NODES = {"plant", "controller", "release_logic"}
# realtime at 40x: about 7 wall seconds of mission, for the listener to see its nodes (on a
# loaded machine discovery took longer than the 2.7 s of 100x once)
SHORT = """\
/**:
  ros__parameters:
    model: reduced
    control_rate_hz: 1.0
    time_limit_orbits: 0.05
    time_mode: realtime
    speedup: 40.0
"""


def _run_seen(command, domain, timeout_s=240.0):
    """Run command with ROS_DOMAIN_ID=domain while a node of this process on that domain
    collects the node names it sees; (completed process's stdout, stderr, rc, names seen)."""
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain),
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    env.pop("ROS_LOCALHOST_ONLY", None)
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    seen = set()
    try:
        node = Node("domain_listener", context=context)
        proc = subprocess.Popen(command, env=env, cwd=ROOT, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + timeout_s
        while proc.poll() is None and time.monotonic() < deadline:
            seen.update(node.get_node_names())
            time.sleep(0.05)
        if proc.poll() is None:
            proc.kill()
        out, err = proc.communicate(timeout=30)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    return out, err, proc.returncode, seen - {"domain_listener"}


def test_mission_runs_on_the_users_domain_and_says_so(tmp_path):
    domain = free_domain()
    config = tmp_path / "short.yaml"
    config.write_text(SHORT)
    out, err, rc, seen = _run_seen([sys.executable, "-m", "tether_deployer", "mission",
                                    "--config", str(config), "--json"], domain)
    assert rc == 0, err[-3000:]
    summary = json.loads(out)
    assert summary["domain_id"] == domain and summary["domain_source"] == "ROS_DOMAIN_ID"
    assert summary["discovery_range"] == "LOCALHOST"  # the user's, as set
    assert MISSION_NODES <= seen, seen


def test_hil_runs_on_the_users_domain_and_says_so(tmp_path):
    domain = free_domain()
    out, err, rc, seen = _run_seen(
        [sys.executable, "-m", "tether_deployer", "hil", "--set", "model=reduced",
         "--set", "control_rate_hz=1.0", "--set", "time_limit_orbits=0.05",
         # real time at x40 (about 7 s): a lockstep run of 0.05 orbits was over before the
         # listener had discovered the plant (CI, under load)
         "--time-mode", "realtime", "--speedup", "40", "--json"], domain)
    assert rc == 0, err[-3000:]
    summary = json.loads(out)
    assert summary["domain_id"] == domain and summary["domain_source"] == "ROS_DOMAIN_ID"
    assert MISSION_NODES | {"reel_driver"} <= seen, seen


def test_without_ros_domain_id_the_domain_is_picked(monkeypatch):
    from tether_deployer.core.config import MissionConfig
    from tether_deployer.nodes.runner import DOMAIN_RANGE, run_mission

    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    got = run_mission(MissionConfig(model="reduced", control_rate_hz=1.0,
                                    time_limit_orbits=0.01))
    assert got["domain_source"] == "picked"
    assert DOMAIN_RANGE[0] <= got["domain_id"] <= DOMAIN_RANGE[1]


@pytest.mark.parametrize("command", ["mission", "hil"])
@pytest.mark.parametrize("value", ["abc", "233", "-1", "1.5"])
def test_a_bad_ros_domain_id_is_one_line_and_exit_2(monkeypatch, capsys, command, value):
    from tether_deployer import hil
    from tether_deployer.nodes import runner

    monkeypatch.setenv("ROS_DOMAIN_ID", value)
    # nothing may start: the domain is checked before any node or process
    monkeypatch.setattr(runner, "free_domain", lambda *_a: pytest.fail("picked a domain"))
    monkeypatch.setattr(hil.subprocess, "Popen", lambda *_a, **_k: pytest.fail("started"))
    assert cli.main([command, "--set", "model=reduced", "--set", "time_limit_orbits=0.01"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "ROS_DOMAIN_ID" in err and repr(value) in err, err


def test_two_runs_on_one_host_never_take_the_same_free_domain(monkeypatch):
    """free_domain leases its domain host-wide: a domain another process holds is passed over
    even though no node is on it yet (both runs listening at the same moment found it empty
    and ran on it together: two controllers for each plant, both missions stalled)."""
    from tether_deployer.nodes import runner

    holder = subprocess.Popen(
        [sys.executable, "-c",
         "import random, sys, time\n"
         "random.randint = lambda a, b: 150\n"
         "from tether_deployer.nodes.runner import free_domain\n"
         "print(free_domain(), flush=True)\n"
         "time.sleep(30)\n"],
        stdout=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        assert holder.stdout.readline().strip() == "150"  # it holds 150 now, no node on it
        picks, randint = iter([150, 150]), runner.random.randint  # 150 twice, then any other
        monkeypatch.setattr(runner.random, "randint", lambda a, b: next(picks, None)
                            or randint(a, b))
        assert runner.free_domain() != 150
    finally:
        holder.kill()
        holder.wait()
