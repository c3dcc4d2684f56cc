"""The command line: outputs, and one-line errors with exit status 2 on bad input."""

import json
import math

import pytest

from tether_deployer import cli
from tether_deployer.core import config


def run(capsys, *argv):
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_perigee_json(capsys):
    code, out, _ = run(capsys, "perigee", "--length-m", "30000", "--amplitude-deg", "40", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["delta_h_m"] == pytest.approx(-332.76e3, rel=1e-4)
    assert data["perigee_altitude_m"] == pytest.approx(6645e3 - 332.76e3 - 6378137.0, rel=1e-4)


def test_simulate_json_has_the_summary_fields(capsys):
    code, out, _ = run(capsys, "simulate", "--config", "config/aslanov2015.yaml", "--model",
                       "reduced", "--set", "lambda_m=500", "--json")
    assert code == 0
    data = json.loads(out)
    for key in ("turning_points", "release", "length_min_m", "length_max_m", "tension_min_n",
                "tension_max_n", "orbits"):
        assert key in data
    assert set(data["turning_points"][0]) >= {"theta_rad", "alpha_deg", "length_m"}
    assert set(data["release"]) >= {"theta_rad", "time_s", "alpha_rate_rad_s", "length_m",
                                    "delta_h_m", "perigee_altitude_m"}
    # lambda = 500 m pumps more slowly than the file's 750 m
    assert data["librations"] >= 4


@pytest.mark.parametrize("argv, names", [
    (["simulate", "--set", "bogus_key=1"], "bogus_key"),
    (["simulate", "--set", "initial_length_m=-5"], "initial_length_m"),
    (["simulate", "--set", "lambda_m=-1"], "lambda_m"),
    (["simulate", "--set", "initial_amplitude_deg=95"], "initial_amplitude_deg"),
    (["simulate", "--set", "initial_amplitude_deg=0"], "initial_amplitude_deg"),
    (["simulate", "--set", "capsule_mass_kg=nan"], "capsule_mass_kg"),
    (["simulate", "--set", "lambda_m"], "lambda_m"),
    # the schema's ranges, the same for simulate and for the nodes (mission)
    *[([command, "--set", item], item.partition("=")[0])
      for command in ("simulate", "mission")
      for item in ("control_rate_hz=1e6", "lambda_m=2e6", "time_limit_orbits=2e5")],
    (["simulate", "--config", "/nonexistent/mission.yaml"], "/nonexistent/mission.yaml"),
    (["perigee", "--length-m", "nan", "--amplitude-deg", "40"], "--length-m"),
    (["perigee", "--length-m", "1000", "--amplitude-deg", "90"], "--amplitude-deg"),
    (["perigee", "--length-m", "-1", "--amplitude-deg", "40"], "--length-m"),
])
def test_bad_input_gives_one_line_naming_it_and_status_2(capsys, argv, names):
    with pytest.raises(SystemExit) as exc:
        code = cli.main(argv)
        raise SystemExit(code)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert names in err


def test_bad_config_file_names_file_and_key(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("/**:\n  ros__parameters:\n    lambda_m: -3.0\n")
    code, _, err = run(capsys, "simulate", "--config", str(path))
    assert code == 2 and str(path) in err and "lambda_m" in err
    path.write_text("lambda_m: [unclosed\n")
    code, _, err = run(capsys, "simulate", "--config", str(path))
    assert code == 2 and "YAML" in err


def test_api_raises_value_error_naming_the_parameter():
    for key, value in (("lambda_m", -1.0), ("eccentricity", 1.0), ("target_amplitude_deg", 90.0),
                       ("capsule_mass_kg", math.inf), ("release_after_librations", 1.5)):
        with pytest.raises(ValueError, match=key):
            config.MissionConfig(**{key: value})


def test_config_files_load_and_match_the_defaults():
    assert config.load("config/aslanov2015.yaml") == config.MissionConfig()
    yes2 = config.load("config/yes2.yaml")
    assert yes2.lambda_m == 0.0 and yes2.initial_length_m == 30000.0


@pytest.mark.parametrize("item", ["control_rate_hz=1e6", "lambda_m=2e6", "time_limit_orbits=2e5"])
def test_mission_refuses_a_value_out_of_the_nodes_ranges_in_one_line(item):
    """Once an rclpy InvalidParameterValueException traceback from a node's descriptor: the
    schema's range is MissionConfig's, so the command refuses it before any node starts."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "tether_deployer", "mission", "--set", item],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"tether-deployer: error: {item.split('=')[0]}:")


def test_mission_through_the_nodes_refuses_a_brake_deployment_without_tension():
    """A dynamic deployment needs the full model (the brake acts through the tension): the
    reduced one is refused by name, in one line, before any node starts.
    (A real process: rclpy's logging wants real file descriptors, which capsys replaces.)"""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "tether_deployer", "mission", "--config",
                           "config/dynamic_then_swing.yaml", "--set", "model=reduced"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("tether-deployer:")]
    assert len(errors) == 1 and "model" in errors[0] and "dynamic" in errors[0]
