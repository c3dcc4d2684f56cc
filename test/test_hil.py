"""tether-deployer hil: the four nodes as four processes (plant with reel_source joint_states,
controller, release logic, reel driver), real DDS, on the short mission (0.5 Hz control,
60 -> 65 deg, about 1,575 steps)."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from tether_deployer.core.config import MissionConfig
from tether_deployer.hil import run_hil
from tether_deployer.nodes.runner import run_mission

ROOT = Path(__file__).resolve().parents[1]
SHORT = MissionConfig(model="full", control_rate_hz=0.5, initial_amplitude_deg=60.0,
                      target_amplitude_deg=65.0)
CLEAN = {"plant": 0, "controller": 0, "release_logic": 0, "reel_driver": 0}
REALISTIC = {"time_constant_s": 0.05, "latency_s": 0.01, "counts_per_rev": 4096}


@pytest.fixture(scope="module")
def reference():
    return run_mission(SHORT)["release"]


def _agrees(release, reference, theta_rad, amplitude_deg):
    assert abs(release["theta_rad"] - reference["theta_rad"]) < theta_rad
    assert abs(release["amplitude_deg"] - reference["amplitude_deg"]) < amplitude_deg


def test_hil_lockstep_with_zero_lags_agrees_with_the_mission(reference):
    out = subprocess.run(
        [sys.executable, "-m", "tether_deployer", "hil", "--config",
         str(ROOT / "config" / "aslanov2015.yaml"), "--set", "control_rate_hz=0.5",
         "--set", "initial_amplitude_deg=60", "--set", "target_amplitude_deg=65",
         "--end-to-end-latency", "--json"],
        capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-3000:]
    got = json.loads(out.stdout)
    assert got["status"] == "released", got
    assert got["hil"]["exit_codes"] == CLEAN
    _agrees(got["release"], reference, 0.01, 0.5)
    # in fact the same step: the driver in the loop changes nothing but float64 rounding
    assert got["release"]["step"] == reference["step"]
    assert got["separation"]["true_anomaly_rad"] == pytest.approx(reference["theta_rad"],
                                                                  abs=1e-9)
    h = got["hil"]
    assert h["joint_states_used"] == got["control_steps"]
    # (a loaded machine may keep a sample longer than reel_feedback_timeout_s, 0.5 s: reported
    # as a gap, and in lockstep the mission is the same)
    assert h["feedback_gaps"]["lost_now"] is False
    assert h["watchdog_trips"] == {"plant": 0, "reel_driver": 0}
    lat = h["latency_ms"]["state_to_sample_at_driver"]
    # every state up to the release had its answer timed (the steps after it depend on when the
    # Separation reached the plant, and the driver's last diagnostics may miss the last one)
    assert lat["n"] >= got["release"]["step"] and 0.0 < lat["p50_ms"] <= lat["p99_ms"]
    assert h["latency_ms"]["state_to_sample_end_to_end"]["n"] > 0
    for key in ("control_steps", "messages", "messages_by_topic", "wall_time_s",
                "real_time_factor", "rmw", "time_mode", "domain_id", "faults", "hold",
                "turning_points", "librations", "tension_max_n"):
        assert key in got, key


def test_hil_lockstep_with_realistic_lags_stays_close(reference):
    got = run_hil(SHORT, driver_parameters=REALISTIC)
    assert got["status"] == "released" and got["hil"]["exit_codes"] == CLEAN
    _agrees(got["release"], reference, 0.01, 0.5)
    d_theta = got["release"]["theta_rad"] - reference["theta_rad"]
    d_amplitude = got["release"]["amplitude_deg"] - reference["amplitude_deg"]
    print(f"realistic lags: release theta {d_theta:+.3e} rad, amplitude {d_amplitude:+.4f} deg")


def test_hil_realtime_releases_once_at_the_vertical():
    got = run_hil(SHORT, time_mode="realtime", speedup=200.0, driver_parameters=REALISTIC,
                  duration_s=90.0)
    assert got["status"] == "released", got["hil"]
    assert got["hil"]["exit_codes"] == CLEAN
    sep = got["separation"]
    assert sep["alpha_rate_rad_s"] > 0.0
    assert 0.0 <= sep["alpha_rad"] <= 4 * sep["alpha_rate_rad_s"] / SHORT.control_rate_hz
    assert sep["amplitude_rad"] >= math.radians(SHORT.target_amplitude_deg)
    assert got["hil"]["joint_states_used"] > 0


def test_hil_realtime_bench_starts_on_the_first_command_without_a_watchdog_trip():
    """Realtime at speedup 1 (a bench): the plant repeats its first state until a command
    answers it and the driver powers up braked, so neither watchdog trips while the nodes
    discover each other; commands flow from then on."""
    # 5 periods (0.5 s) for both watchdogs: a loaded machine's stall mid-run is not the point
    got = run_hil(SHORT.replace(control_rate_hz=10.0), time_mode="realtime", speedup=1.0,
                  duration_s=12.0, plant_parameters={"command_timeout_periods": 5.0},
                  driver_parameters={"command_timeout_periods": 5.0})
    h = got["hil"]
    assert got["status"] == "wall_timeout" and got["control_steps"] >= 10, h
    assert h["watchdog_trips"] == {"plant": 0, "reel_driver": 0}
    assert h["exit_codes"] == CLEAN
    assert h["reel_driver"]["brake_engaged"] == "false"
    # a command may reach the driver before the state it answers (and its /clock): not refused
    # as "in the future" (the driver may discover the controller later than the plant did: it
    # stays braked until its first command)
    # (a command held up past command_stale_periods by a stall of this shared machine is
    # refused as stale, rightly: counted apart, not the point here)
    driver = h["reel_driver"]
    assert driver["commands_accepted"] >= 10
    assert driver["commands_refused_future"] == 0, driver["last_refusal"]
    assert driver["commands_refused"] == driver["commands_refused_stale"], driver["last_refusal"]


def test_hil_refuses_the_dynamic_deployment_by_name():
    out = subprocess.run(
        [sys.executable, "-m", "tether_deployer", "hil", "--config",
         str(ROOT / "config" / "dynamic_then_swing.yaml")],
        capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert out.returncode == 2 and "deployment" in out.stderr and "MODE_BRAKE" in out.stderr
    assert "Traceback" not in out.stderr


def test_hil_reports_the_controllers_phase_records_of_a_static_deployment():
    """stage1 / deployed come from the controller's process (its summary_file, written at
    each phase change): the hand-over of a static deployment as the sampled loop has it."""
    from samples import short_deployment

    from tether_deployer.flight.plant import run_sampled_mission

    # shortened (8 km, 45 deg: 13,808 steps instead of 62,023): the records, not the deployment
    cfg = short_deployment("static", control_rate_hz=0.5)
    got = run_hil(cfg)
    ref = run_sampled_mission(cfg).summary()
    assert got["status"] == "released" and got["hil"]["exit_codes"] == CLEAN
    assert got["stage1"] is None and ref["stage1"] is None  # static: no brake stage
    deployed, expected = got["deployed"], ref["deployed"]
    assert deployed["phase"] == expected["phase"] == "handover"
    assert deployed["time_s"] == expected["time_s"]  # the same step
    # the reel from the driver's emulated spool, not the plant's model: 1e-9 m apart (docs/hil.md)
    assert deployed["reel_length_m"] == pytest.approx(expected["reel_length_m"], abs=1e-6)
    assert deployed["reel_rate_mps"] == pytest.approx(expected["reel_rate_mps"], abs=1e-9)


def test_hil_flies_the_landing_rule_as_the_mission_does():
    """release_rule landing (test_landing's mission of one libration, at 0.5 Hz): the four
    processes hold and release at the mission's steps and report its guidance (the release
    logic's summary_file: the predicted miss before, at the arming and at the release, in
    reach) to a metre (the reel's length comes through the driver: 0.3 m measured)."""
    from test_landing import short_landing

    cfg = short_landing(0.5)
    got, ref = run_hil(cfg), run_mission(cfg)
    assert got["status"] == ref["status"] == "released"
    assert got["hil"]["exit_codes"] == CLEAN
    assert got["release"]["step"] == ref["release"]["step"]
    assert got["hold"]["time_s"] == pytest.approx(ref["hold"]["time_s"], abs=1e-9)
    guide, want = got["guidance"], ref["guidance"]
    assert guide.keys() == want.keys() and guide["in_reach"] is want["in_reach"] is True
    for key in ("predicted_before_km", "predicted_at_arm_km", "predicted_at_release_km"):
        assert guide[key] == pytest.approx(want[key], abs=1e-3)
