"""Parameter files: one file for every node and the command line (docs/interfaces.md), read
safely (no YAML anchors or aliases, bounded nesting and size), with the nodes' own keys under
`/**` or in a node's section; `mission` passes them to its nodes, `simulate` ignores them."""

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tether_deployer import cli
from tether_deployer.core import config

ROOT = Path(__file__).resolve().parents[1]


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def refused(path, *needles, node_keys=None):
    with pytest.raises(ValueError) as exc:
        config.load(path, node_keys=node_keys)
    text = str(exc.value)
    assert text.startswith(f"{path}: ") and "\n" not in text, text
    for needle in needles:
        assert needle in text, text
    return text


# -- YAML that is not a flat parameter map --------------------------------------------------------
def test_an_alias_bomb_is_refused_at_once(tmp_path):
    """A 590-byte bomb took 1.5 GB and ended in MemoryError; this one has six levels (half a
    million strings if expanded)."""
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, 6)]
    path = write(tmp_path, "bomb.yaml", "\n".join(lines) + "\n")
    start = time.perf_counter()
    refused(path, "anchors and aliases are not allowed", "line 1")
    assert time.perf_counter() - start < 1.0


def test_anchors_aliases_and_merge_keys_are_refused(tmp_path):
    refused(write(tmp_path, "anchor.yaml", "/**:\n  ros__parameters: &p\n    lambda_m: 700\n"),
            "anchors and aliases")
    refused(write(tmp_path, "merge.yaml", "base: &b {lambda_m: 700}\n/**:\n  ros__parameters:\n"
                                          "    <<: *b\n"), "anchors and aliases")


@pytest.mark.parametrize("text", ["[" * 100_000 + "]" * 100_000,
                                  "{a: " * 50_000 + "1" + "}" * 50_000,
                                  "".join("  " * i + f"k{i}:\n" for i in range(500)) + "x: 1\n"])
def test_deep_nesting_is_refused_by_its_depth(tmp_path, text):
    """100,000 levels ended in RecursionError (a traceback)."""
    refused(write(tmp_path, "deep.yaml", text), f"nested deeper than {config.MAX_DEPTH} levels")


def test_a_file_larger_than_a_parameter_file_is_refused(tmp_path):
    path = write(tmp_path, "big.yaml", "# " + "x" * config.MAX_FILE_BYTES + "\nlambda_m: 700\n")
    refused(path, "bytes, more than")


# -- node-level keys ----------------------------------------------------------------------------
NODE_KEYS = {"plant": {"time_mode", "speedup", "command_timeout_periods"},
             "controller": {"time_mode", "speedup", "ros2_control_controller_name"},
             "release_logic": {"time_mode", "auto_arm"}}
ONE_FILE = """\
/**:
  ros__parameters:
    lambda_m: 600.0
    time_mode: realtime
    speedup: 50.0
controller:
  ros__parameters:
    ros2_control_controller_name: reel_velocity_controller
/plant:
  ros__parameters:
    speedup: 20.0
    command_timeout_periods: 5.0
"""


def test_one_file_splits_into_the_mission_and_each_nodes_keys(tmp_path):
    cfg, nodes = config.load_file(write(tmp_path, "one.yaml", ONE_FILE), node_keys=NODE_KEYS)
    assert cfg == config.MissionConfig(lambda_m=600.0)
    assert nodes == {
        "plant": {"time_mode": "realtime", "speedup": 20.0, "command_timeout_periods": 5.0},
        "controller": {"time_mode": "realtime", "speedup": 50.0,
                       "ros2_control_controller_name": "reel_velocity_controller"},
        "release_logic": {"time_mode": "realtime"}}


def test_a_file_of_mission_keys_needs_no_node_knowledge(tmp_path):
    """core stays ROS-free: the nodes' keys are asked for only when the file has other keys."""
    def ask():
        pytest.fail("asked for the nodes' keys")

    assert config.load(ROOT / "config" / "aslanov2015.yaml", node_keys=ask) == \
        config.MissionConfig()
    code = ("import sys; from tether_deployer.core import config; "
            "config.load('config/yes2.yaml'); print('rclpy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT).stdout
    assert out.strip() == "False"


@pytest.mark.parametrize("text, needles", [
    ("/**:\n  ros__parameters:\n    bogus_key: 1\n", ["bogus_key: unknown parameter"]),
    ("contoller:\n  ros__parameters:\n    speedup: 2.0\n", ["section 'contoller'", "no node"]),
    ("controller:\n  ros__parameters:\n    lambda_m: 500.0\n",
     ["controller: lambda_m: a mission key", "/**"]),
    ("plant:\n  ros__parameters:\n    ros2_control_controller_name: x\n",
     ["plant: ros2_control_controller_name: not a parameter of the plant node"]),
    ("/**:\n  ros__parameters:\n    lambda_m: 700\nlambda_m: 3\n",
     ["lambda_m: not a node section"]),
])
def test_what_no_node_takes_is_refused_by_name(tmp_path, text, needles):
    refused(write(tmp_path, "bad.yaml", text), *needles, node_keys=NODE_KEYS)


def test_without_the_nodes_a_node_key_is_named_as_the_nodes_key(tmp_path):
    """config.load without node keys takes mission keys only: a node key is refused, named as
    the table's key of those nodes (it was 'unknown parameter')."""
    refused(write(tmp_path, "n.yaml", "/**:\n  ros__parameters:\n    time_mode: realtime\n"),
            "time_mode: a key of the nodes plant, controller", "not a mission key")


def test_simulate_takes_a_file_with_node_keys_and_still_names_an_unknown_one(tmp_path, capsys):
    """mission and simulate refused time_mode and ros2_control_controller_name in the file."""
    path = write(tmp_path, "one.yaml", ONE_FILE)
    assert cli.main(["simulate", "--config", str(path), "--model", "reduced",
                     "--set", "time_limit_orbits=0.2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["model"] == "reduced"
    bad = write(tmp_path, "bad.yaml", ONE_FILE + "    bogus_node_key: 1\n")
    assert cli.main(["simulate", "--config", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "bogus_node_key" in err and str(bad) in err


# -- mission: the nodes get their keys ----------------------------------------------------------
def test_mission_passes_the_files_node_keys_to_the_nodes_it_builds(tmp_path, capsys, monkeypatch):
    from tether_deployer.nodes import runner

    got = {}

    def fake_run_mission(cfg, **kwargs):
        got.update(kwargs, cfg=cfg)
        return {"status": "released"}

    monkeypatch.setattr(runner, "run_mission", fake_run_mission)
    text = ONE_FILE.replace("    speedup: 20.0\n", "").replace(  # (the nodes must agree)
        "/plant:", "release_logic:\n  ros__parameters:\n    auto_arm: false\n/plant:")
    path = write(tmp_path, "one.yaml", text)
    assert cli.main(["mission", "--config", str(path), "--json"]) == 0, capsys.readouterr().err
    assert got["cfg"].lambda_m == 600.0
    assert got["time_mode"] == "realtime" and got["speedup"] == 50.0
    assert got["ros2_control_controller_name"] == "reel_velocity_controller"
    assert got["plant_parameters"] == {"command_timeout_periods": 5.0}
    assert got["release_parameters"] == {"auto_arm": False}
    assert "controller_parameters" not in got


@pytest.mark.parametrize("text, needles", [
    ("plant:\n  ros__parameters:\n    command_timeout_periods: 1e9\n",  # PyYAML: a string
     ["plant: command_timeout_periods: must be in [1, 1e6]"]),
    ("plant:\n  ros__parameters:\n    publish_clock: 1\n",
     ["plant: publish_clock: expected a bool"]),
    ("/**:\n  ros__parameters:\n    time_mode: fast\n", ["time_mode: must be one of"]),
    ("/**:\n  ros__parameters:\n    speedup: 50.0\nplant:\n  ros__parameters:\n"
     "    speedup: 20.0\n", ["speedup: the nodes must agree"]),
    ("release_logic:\n  ros__parameters:\n    autostart: false\n", ["release_logic: autostart"]),
    ("plant:\n  ros__parameters:\n    reel_source: joint_states\n",
     ["plant: reel_source: 'joint_states' needs the reel driver", "hil"]),
    ("/**:\n  ros__parameters:\n    deployment: dynamic\n"
     "    ros2_control_controller_name: reel_velocity_controller\n",
     ["ros2_control_controller_name: the ros2_control output is a velocity command"]),
])
def test_mission_refuses_node_values_the_nodes_would_refuse_before_they_start(
        tmp_path, capsys, monkeypatch, text, needles):
    from tether_deployer.nodes import runner

    monkeypatch.setattr(runner, "run_mission", lambda *_a, **_k: pytest.fail("ran"))
    path = write(tmp_path, "bad.yaml", text)
    assert cli.main(["mission", "--config", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(path) in err, err
    for needle in needles:
        assert needle in err, err


def test_mission_warns_of_a_key_it_sets_itself_and_runs(tmp_path, capsys, monkeypatch):
    """`plant: lockstep_wait_subscribers` (in hil's own file) was refused: the plant takes it,
    `mission` sets it for its nodes in one process."""
    from tether_deployer.nodes import runner

    got = {}
    monkeypatch.setattr(runner, "run_mission", lambda cfg, **kw: got.update(kw) or {"s": 1})
    path = write(tmp_path, "hil.yaml", "plant:\n  ros__parameters:\n"
                                       "    lockstep_wait_subscribers: 4\n"
                                       "    halt_on_release: true\n")
    assert cli.main(["mission", "--config", str(path), "--json"]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "plant: lockstep_wait_subscribers: not taken" in err, err
    assert got["plant_parameters"] == {"halt_on_release": True}


def test_a_real_mission_takes_the_controllers_section(tmp_path):
    """Through the nodes (a real process: rclpy's logging wants real file descriptors): the
    controller's section turns its ros2_control output on; `/**` sets the time mode."""
    path = write(tmp_path, "short.yaml", """\
/**:
  ros__parameters:
    model: reduced
    control_rate_hz: 1.0
    time_limit_orbits: 0.05
    time_mode: lockstep
controller:
  ros__parameters:
    ros2_control_controller_name: reel_velocity_controller
""")
    proc = subprocess.run([sys.executable, "-m", "tether_deployer", "mission", "--config",
                           str(path), "--json"], capture_output=True, text=True, timeout=300,
                          cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["time_mode"] == "lockstep"
    assert summary["messages_by_topic"]["ros2_control"] == summary["messages_by_topic"]["command"]
    assert summary["messages_by_topic"]["command"] > 0



# -- one file for every command ------------------------------------------------------------------
# mission keys, node-level keys under /** and node sections (with and without the slash) of
# every node: hil and montecarlo refused the /** node keys (`time_mode: unknown parameter`)
# and the sections (`section '/plant': no node 'plant' takes parameters from this file`)
EVERY_COMMAND = """\
/**:
  ros__parameters:
    model: reduced
    control_rate_hz: 1.0
    time_limit_orbits: 0.05
    time_mode: lockstep
    command_timeout_periods: 5.0
{extra}/plant:
  ros__parameters:
    publish_clock: false
controller:
  ros__parameters:
    state_timeout_periods: 5.0
release_logic:
  ros__parameters:
    auto_arm: true
reel_driver:
  ros__parameters:
    counts_per_rev: 4096
estimator:
  ros__parameters:
    diagnostics_period_s: 2.0
"""


def _commands(path, out):
    return {
        "simulate": ["simulate", "--config", str(path), "--json"],
        "sweep": ["sweep", "--config", str(path), "--vary", "lambda_m=600:700:2", "--out",
                  str(out / "sweep"), "--json"],
        "montecarlo": ["montecarlo", "--config", str(path), "--dispersions",
                       str(ROOT / "config" / "dispersions.yaml"), "--samples", "2",
                       "--workers", "1", "--no-figures", "--out", str(out / "mc"), "--json"],
        "mission": ["mission", "--config", str(path), "--json"],
        "hil": ["hil", "--config", str(path), "--logs", str(out / "hil"), "--json"]}


def _run(args):
    return subprocess.run([sys.executable, "-m", "tether_deployer", *args], capture_output=True,
                          text=True, timeout=300, cwd=ROOT)


def test_one_file_runs_every_command(tmp_path, capsys):
    path = write(tmp_path, "every.yaml", EVERY_COMMAND.format(extra=""))
    commands = _commands(path, tmp_path)
    for name in ("simulate", "sweep", "montecarlo"):  # no ROS: in this process
        assert cli.main(commands[name]) == 0, (name, capsys.readouterr().err)
        assert json.loads(capsys.readouterr().out)
    mission = _run(commands["mission"])  # the nodes: real processes (rclpy's logging)
    assert mission.returncode == 0, mission.stderr[-3000:]
    assert json.loads(mission.stdout)["control_steps"] > 0
    hil = _run(commands["hil"])
    assert hil.returncode == 0, hil.stderr[-3000:]
    got = json.loads(hil.stdout)
    assert got["time_mode"] == "lockstep" and got["hil"]["exit_codes"] == {
        "plant": 0, "controller": 0, "release_logic": 0, "reel_driver": 0}
    import yaml

    written = yaml.safe_load((tmp_path / "hil" / "hil_params.yaml").read_text())
    assert written["/reel_driver"]["ros__parameters"] == {  # /** and its own section
        "command_timeout_periods": 5.0, "counts_per_rev": 4096}
    assert written["/plant"]["ros__parameters"]["publish_clock"] is False
    assert written["/plant"]["ros__parameters"]["reel_source"] == "joint_states"  # hil's
    # the file hil wrote for its nodes is a config hil takes (its own summary files: warned)
    again = _run(["hil", "--config", str(tmp_path / "hil" / "hil_params.yaml"), "--logs",
                  str(tmp_path / "hil2"), "--json"])
    assert again.returncode == 0, again.stderr[-3000:]
    assert json.loads(again.stdout)["control_steps"] == got["control_steps"]
    warned = [line for line in again.stderr.splitlines() if "warning: hil" in line]
    assert warned and all("summary_file: set by hil" in line for line in warned), again.stderr


@pytest.mark.parametrize("command", ["simulate", "sweep", "montecarlo", "mission", "hil"])
def test_a_key_no_node_takes_is_refused_by_every_command(tmp_path, capsys, command):
    path = write(tmp_path, "bad.yaml", EVERY_COMMAND.format(extra="    nobody_takes_this: 1\n"))
    assert cli.main(_commands(path, tmp_path)[command]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nobody_takes_this: unknown parameter" in err, err
    assert str(path) in err, err


def test_every_node_takes_the_same_file(tmp_path, graph, monkeypatch):
    """`--ros-args --params-file` of the one file: each node starts on it and takes its section
    and the /** keys it declares."""
    import importlib

    from rclpy.parameter import Parameter

    from tether_deployer.nodes.params import NODE_MODULES

    monkeypatch.chdir(tmp_path)  # (the recorder's bag, below)

    path = write(tmp_path, "every.yaml", EVERY_COMMAND.format(extra=""))
    expect = {"plant": ("publish_clock", False), "controller": ("state_timeout_periods", 5.0),
              "release_logic": ("auto_arm", True), "reel_driver": ("counts_per_rev", 4096),
              "estimator": ("diagnostics_period_s", 2.0), "recorder": ("time_mode", "lockstep")}
    for module_name, class_name in NODE_MODULES:
        cls = getattr(importlib.import_module(f"tether_deployer.nodes.{module_name}"), class_name)
        bag = [Parameter("bag", value=str(tmp_path / "bag"))] if module_name == "recorder" else []
        node = graph.add(cls(context=graph.context, parameter_overrides=bag,
                             cli_args=["--ros-args", "--params-file", str(path)]))
        key, value = expect[cls.NODE_NAME]
        assert node.get_parameter(key).value == value, cls.NODE_NAME
        assert node.get_parameter("control_rate_hz").value == 1.0, cls.NODE_NAME
