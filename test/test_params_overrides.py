"""A parameter the node does not declare, given on its command line (`-p typo:=1`, a
--params-file section for the node or for every node), stops the node at start with one line
naming the key and the node (rclpy would drop it silently): onboard.overrides reads the
arguments, nodes.runtime.run_node refuses."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tether_deployer.core import schema
from tether_deployer.nodes.runner import free_domain
from tether_deployer.onboard.overrides import (
    EVERY_NODE,
    Override,
    parameter_overrides,
    ros_arguments,
    undeclared_message,
    undeclared_override,
)

ROOT = Path(__file__).resolve().parents[1]
SHARED = {*schema.KEYS, *schema.NODE_BY_NAME}


def declared_by(node):
    names = set(schema.node_parameters(node)) | {"use_sim_time"}
    return names.__contains__


def bad(argv, node="plant", files=None):
    read = None if files is None else files.__getitem__
    return undeclared_override(parameter_overrides(argv, read), f"/{node}", declared_by(node),
                               SHARED)


def test_the_ros_arguments_are_the_sections_after_ros_args_up_to_the_end_marker():
    argv = ["plant", "--x", "--ros-args", "-p", "a:=1", "--", "-p", "b:=2", "--ros-args",
            "--params-file", "f.yaml"]
    assert ros_arguments(argv) == ["-p", "a:=1", "--params-file", "f.yaml"]
    got = parameter_overrides(argv, {"f.yaml": "/**:\n  ros__parameters:\n    c: 3\n"}.get)
    assert [(o.name, o.node, o.shared) for o in got] == [("a", EVERY_NODE, True),
                                                        ("c", EVERY_NODE, True)]
    # other flags' values are no parameters; -p NODE:NAME is for that node only
    got = parameter_overrides(["--ros-args", "-r", "__node:=p2", "--log-level", "debug",
                               "--param", "controller:lambda_m:=1.0", "-p", "x:=a:=b"])
    assert [(o.name, o.node, o.shared) for o in got] == [("lambda_m", "/controller", False),
                                                        ("x", EVERY_NODE, True)]


def test_a_typo_is_refused_wherever_the_command_line_gives_it():
    typo = bad(["--ros-args", "-p", "typo:=1"])
    assert typo == Override("typo", EVERY_NODE, True, "-p typo:=1")
    assert undeclared_message(typo, "plant") == \
        "typo: not a parameter of the plant node (given by -p typo:=1)"
    for section in ("/**", "plant", "/plant", "/**/plant", "/*"):
        files = {"p.yaml": f"{section}:\n  ros__parameters:\n    time_mode: lockstep\n"
                           "    typo: 1\n"}
        got = bad(["--ros-args", "--params-file", "p.yaml"], "controller" if "plant" not in
                  section else "plant", files)
        assert got is not None and got.name == "typo", section
        assert got.source == f"--params-file p.yaml, section {section}"
    nested = {"p.yaml": "/**:\n  ros__parameters:\n    qos:\n      depth: 3\n"}
    assert bad(["--ros-args", "--params-file", "p.yaml"], files=nested).name == "qos.depth"


def test_a_section_for_the_node_must_name_its_own_keys_one_for_every_node_any_nodes():
    # the plant does not take target_amplitude_deg (the controller does)
    assert "target_amplitude_deg" not in schema.node_parameters("plant")
    shared = {"p.yaml": "/**:\n  ros__parameters:\n    target_amplitude_deg: 70.0\n"}
    own = {"p.yaml": "/plant:\n  ros__parameters:\n    target_amplitude_deg: 70.0\n"}
    other = {"p.yaml": "/controller:\n  ros__parameters:\n    typo: 1\n"}
    argv = ["--ros-args", "--params-file", "p.yaml"]
    assert bad(argv, files=shared) is None
    assert bad(argv, files=own).name == "target_amplitude_deg"
    assert bad(argv, files=other) is None  # another node's section: not the plant's business
    assert bad(["--ros-args", "-p", "target_amplitude_deg:=70.0"]) is None  # -p: every node
    assert bad(["--ros-args", "-p", "plant:target_amplitude_deg:=70.0"]).name == \
        "target_amplitude_deg"


@pytest.mark.parametrize("node", schema.NODES)
def test_every_mission_file_passes_every_node(node):
    for path in sorted((ROOT / "config").glob("*.yaml")):
        if path.name.startswith("dispersions"):  # montecarlo's dispersions, no ROS parameter file
            continue
        assert bad(["--ros-args", "--params-file", str(path)], node) is None, path.name


def _node_process(node, *ros_args):
    env = {**os.environ, "ROS_DOMAIN_ID": str(free_domain()),
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    return subprocess.run([sys.executable, "-m", f"tether_deployer.nodes.{node}", "--ros-args",
                           *ros_args], env=env, cwd=ROOT, capture_output=True, text=True,
                          timeout=120)


def test_a_real_node_refuses_an_undeclared_parameter_at_start(tmp_path):
    got = _node_process("plant", "-p", "typo:=1")
    assert got.returncode != 0
    assert got.stderr.strip().splitlines()[-1] == \
        "plant: typo: not a parameter of the plant node (given by -p typo:=1)"
    assert "Traceback" not in got.stderr + got.stdout
    params = tmp_path / "p.yaml"
    params.write_text("/**:\n  ros__parameters:\n    lambda_m: 600.0\n    lamda_m: 600.0\n")
    got = _node_process("controller", "--params-file", str(params))
    assert got.returncode != 0 and "Traceback" not in got.stderr + got.stdout
    assert got.stderr.strip().splitlines()[-1] == (
        f"controller: lamda_m: not a parameter of the controller node (given by --params-file "
        f"{params}, section /**)")
