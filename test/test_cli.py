"""The command line: outputs, and one-line errors with exit status 2 on bad input."""

import json
import math

import pytest

from tether_deployer import cli
from tether_deployer.core import config
from tether_deployer.outputs import check_output_dir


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


def one_line_error(capsys, argv, code=2):
    """Run argv in this process; assert the exit status and one line on stderr; return it."""
    got = cli.main(list(argv))
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert got == code, (got, err)
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.fixture
def no_runs(monkeypatch):
    """Nothing may be simulated or flown: a check that should come first, and did not, fails the
    test at once instead of running a mission."""
    def ran(*_a, **_k):
        pytest.fail("the command started its work before refusing its input")

    from tether_deployer.flight import simulate as simulate_module

    monkeypatch.setattr(simulate_module, "simulate", ran)
    for module, names in (("tether_deployer.nodes.runner", ("run_mission",)),
                          ("tether_deployer.nodes.recorded_mission", ("run_recorded_mission",)),
                          ("tether_deployer.reports.sweep", ("sweep",)),
                          ("tether_deployer.reports.reproduce", ("reproduce",)),
                          ("tether_deployer.reports.studies", ("run_studies",)),
                          ("tether_deployer.bag.mission", ("mission_result",))):
        mod = __import__(module, fromlist=["_"])
        for name in names:
            monkeypatch.setattr(mod, name, ran)


# -- extreme values: refused by range (the examples) or by a physical limit ---------------
@pytest.mark.parametrize("argv, key", [
    (["simulate", "--set", "tether_stiffness_n=1e12"], "tether_stiffness_n"),
    (["simulate", "--set", "orbit_radius_m=1e300"], "orbit_radius_m"),
    (["simulate", "--set", "orbit_radius_m=1e12"], "orbit_radius_m"),
    (["simulate", "--set", "capsule_mass_kg=1e-300"], "capsule_mass_kg"),
    (["simulate", "--model", "reduced", "--set", "lambda_m=1e308"], "lambda_m"),
    # inside the ranges, at their corners: refused by the limits between keys
    (["simulate", "--set", "tether_stiffness_n=1e10", "--set", "capsule_mass_kg=0.0011"],
     "tether_stiffness_n"),
    (["simulate", "--set", "capsule_mass_kg=999999"], "tether_stiffness_n"),
    (["simulate", "--set", "tether_damping_n_s=1e10"], "tether_damping_n_s"),
    (["simulate", "--set", "orbit_radius_m=1e9"], "orbit_radius_m"),
    (["simulate", "--set", "time_limit_orbits=1e5"], "time_limit_orbits"),
    (["mission", "--set", "control_rate_hz=1e-6"], "control_rate_hz"),
])
def test_extreme_values_are_refused_in_one_line_before_any_run(capsys, no_runs, argv, key):
    line = one_line_error(capsys, argv)
    assert line.startswith(f"tether-deployer: error: {key}: ")


def test_an_integrator_failure_is_one_line_naming_the_config_and_status_1(capsys, monkeypatch):
    import warnings

    from tether_deployer.flight import simulate as simulate_module

    def failing(cfg, *_a, **_k):
        warnings.warn("lsoda: Excess work done on this call (perhaps wrong Dfun type).",
                      UserWarning, stacklevel=1)
        raise RuntimeError("integrator failed at t = 1234.000 s")

    monkeypatch.setattr(simulate_module, "simulate", failing)
    line = one_line_error(capsys, ["simulate", "--config", "config/aslanov2015.yaml", "--set",
                                   "lambda_m=500"], code=1)
    assert line == ("tether-deployer: error: simulate: config config/aslanov2015.yaml --set "
                    "lambda_m=500: integrator failed at t = 1234.000 s (lsoda: Excess work "
                    "done on this call (perhaps wrong Dfun type))")


# -- perigee ------------------------------------------------------------------------------------
@pytest.mark.parametrize("extra, option", [
    (["--orbit-radius-m", "6000e3"], "--orbit-radius-m"),  # inside the Earth
    (["--orbit-radius-m", "1e308"], "--orbit-radius-m"),  # overflowed in omega
    (["--orbit-radius-m", "6400e3"], "--length-m"),  # the capsule 30 km lower: inside it
    (["--length-m", "1e308"], "--length-m"),
])
def test_perigee_refuses_orbits_and_lengths_inside_the_earth_or_beyond(capsys, extra, option):
    argv = ["perigee", "--length-m", "30000", "--amplitude-deg", "40", *extra]
    assert one_line_error(capsys, argv).startswith(f"tether-deployer: error: {option}: ")


# -- output targets: checked before any work, one line, nothing left behind ---------------------
def _targets(tmp_path):
    (tmp_path / "a_file").write_text("x")
    return {"an existing file": str(tmp_path / "a_file"),
            "under a file": str(tmp_path / "a_file" / "out"),
            "uncreatable": "/proc/tether_deployer_test/out"}


@pytest.mark.parametrize("what", ["an existing file", "under a file", "uncreatable"])
@pytest.mark.parametrize("command", [
    ["sweep", "--vary", "lambda_m=300:900:3", "--out"], ["plot", "no_such_bag", "--out"],
    ["reproduce", "--out"], ["study", "--out"]])
def test_a_bad_output_folder_is_refused_before_any_work(capsys, tmp_path, no_runs, command,
                                                        what):
    target = _targets(tmp_path)[what]
    line = one_line_error(capsys, [*command, target])
    assert line.startswith(f"tether-deployer: error: --out {target}: ")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


@pytest.mark.parametrize("bag, says", [("/proc/tether_deployer_test/b", "cannot be written"),
                                       ("", "empty path"), ("config", "not empty")])
def test_mission_bag_target_is_checked_before_the_mission(capsys, no_runs, bag, says):
    line = one_line_error(capsys, ["mission", "--bag", bag])
    assert line.startswith("tether-deployer: error: --bag") and says in line


def test_check_output_dir_leaves_nothing_behind_and_accepts_what_will_work(tmp_path):
    target = tmp_path / "a" / "b" / "c"
    assert check_output_dir(str(target), "--out") == target
    assert list(tmp_path.iterdir()) == []  # created to try, removed again
    (tmp_path / "empty").mkdir()
    check_output_dir(str(tmp_path / "empty"), "--bag", empty=True)
    assert list((tmp_path / "empty").iterdir()) == []


# -- sweep: the cap on the counts, before any grid is built -------------------------------------
def test_sweep_refuses_a_grid_over_the_cap_before_building_it(capsys, monkeypatch, tmp_path):
    """N = 1e7 took 14 s and 550 MB, 1e9 a MemoryError, building the axis before the check."""
    import numpy as np

    from tether_deployer.reports import sweep

    linspace = np.linspace

    def guarded(start, stop, num, *args, **kwargs):
        assert num <= sweep.MAX_MISSIONS, f"an axis of {num} values was built"
        return linspace(start, stop, num, *args, **kwargs)

    monkeypatch.setattr(np, "linspace", guarded)
    for varies, total in ((["lambda_m=1:2:1000000000"], "1,000,000,000"),
                          (["lambda_m=1:2:1000", "initial_amplitude_deg=10:20:1000"],
                           "1,000,000")):
        argv = ["sweep", *[a for v in varies for a in ("--vary", v)], "--out", str(tmp_path)]
        assert f"the grid has {total} missions" in one_line_error(capsys, argv)


# -- replay, config files -----------------------------------------------------------------------
def test_replay_refuses_a_rate_out_of_range_before_opening_the_bag(capsys):
    for rate in ("1e-300", "0", "-1", "1e9"):
        line = one_line_error(capsys, ["replay", "no_such_bag", "--rate", rate])
        assert line.startswith("tether-deployer: error: --rate: must be a number in")


def test_replay_api_refuses_a_rate_out_of_range():
    from tether_deployer.nodes.replay import replay

    with pytest.raises(ValueError, match="--rate"):
        replay("no_such_bag", 1e-300)


def test_a_config_that_is_not_utf8_or_has_a_huge_integer_is_named(capsys, tmp_path):
    latin = tmp_path / "latin1.yaml"
    latin.write_bytes("/**:\n  ros__parameters:\n    lambda_m: 700.0  # caf\xe9\n"
                      .encode("latin-1"))
    line = one_line_error(capsys, ["simulate", "--config", str(latin)])
    assert str(latin) in line and "UTF-8" in line
    huge = tmp_path / "huge.yaml"
    huge.write_text("lambda_m: " + "9" * 400 + "\n")
    line = one_line_error(capsys, ["simulate", "--config", str(huge)])
    assert str(huge) in line and "lambda_m: must be finite" in line


@pytest.mark.parametrize("argv", [
    ["sweep", "--vary", "lambda_m=300:900:3", "--out", "/proc/tether_deployer_test"],
    ["perigee", "--length-m", "30000", "--amplitude-deg", "40", "--orbit-radius-m", "1e308"],
    ["mission", "--bag", "/proc/tether_deployer_test/b"],
    ["simulate", "--set", "tether_stiffness_n=1e10"],
    ["replay", "no_such_bag", "--rate", "1e-300"],
])
def test_no_traceback_from_a_real_process(argv):
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "tether_deployer", *argv], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
