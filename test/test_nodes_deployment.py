"""Whole missions through the ROS 2 nodes: a static or a dynamic (brake-driven) deployment,
the hand-over to the swing law and the release, recorded in a bag and read back.

The two mission configs run as they are, except at 1 Hz control (about 60,000 and 124,000
lockstep steps) to keep the suite short. References: flight.plant.run_sampled_mission (the same
loop without ROS: lockstep must agree exactly) and flight.simulate.simulate (the adaptive
integrator with located events: the same release to 0.02 rad and 0.1 deg).
"""

import math

import pytest
from samples import DEPLOYMENT_CONFIGS as CONFIGS
from samples import short_deployment

from tether_deployer import cli
from tether_deployer.bag import Bag
from tether_deployer.bag.mission import report
from tether_deployer.core.config import load
from tether_deployer.flight.plant import run_sampled_mission
from tether_deployer.flight.simulate import simulate
from tether_deployer.nodes.recorded_mission import run_recorded_mission
from tether_deployer_msgs.msg import ReelCommand


def fly_recorded(kind, tmp_path_factory):
    """The deployment `kind` as its config has it (at 1 Hz), recorded: (kind, cfg, bag path,
    summary, states by step, commands)."""
    cfg = load(CONFIGS[kind]).replace(control_rate_hz=1.0)
    path = tmp_path_factory.mktemp("deploy") / kind
    summary = run_recorded_mission(cfg, path, "mcap")
    with Bag(path) as bag:
        states = {msg.step: msg for _t, _s, msg in bag.messages(["/tether/state"])}
        commands = [msg for _t, _s, msg in bag.messages(["/reel/command"])]
    return kind, cfg, path, summary, states, commands


# The dynamic deployment's recorded mission and the same two tests are in
# test_nodes_deployment_dynamic.py: each mission takes minutes, and pytest-xdist's loadfile
# puts one file on one worker.
@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    return fly_recorded("static", tmp_path_factory)


def test_mission_runs_end_to_end_and_agrees_with_the_core(recorded):
    kind, cfg, _path, summary, _states, _commands = recorded
    assert summary["status"] == "released"
    sampled = run_sampled_mission(cfg).summary()
    for key in ("stage1", "deployed"):
        assert summary[key] == sampled[key], key
    assert summary["release"]["theta_rad"] == sampled["release"]["theta_rad"]  # lockstep: exact
    ref = simulate(cfg).summary()
    assert summary["release"]["theta_rad"] == pytest.approx(ref["release"]["theta_rad"],
                                                            abs=0.02)
    assert summary["release"]["amplitude_deg"] == pytest.approx(
        ref["release"]["amplitude_deg"], abs=0.1)
    assert summary["release"]["amplitude_deg"] >= cfg.target_amplitude_deg
    assert abs(summary["release"]["alpha_rad"]) < 0.01
    assert summary["release"]["alpha_rate_rad_s"] > 0.0
    assert (summary["stage1"] is not None) == (kind == "dynamic")
    assert summary["deployed"]["reel_length_m"] >= cfg.initial_length_m - cfg.handover_length_m


def test_the_bag_shows_the_phases_and_a_hand_over_without_a_jump(recorded):
    kind, cfg, path, summary, states, commands = recorded
    modes = [c.mode for c in commands]
    if kind == "dynamic":
        # rate (stage 1), then brake (stage 2), then rate again: one block of MODE_BRAKE
        first, last = modes.index(ReelCommand.MODE_BRAKE), len(modes) - 1 - modes[::-1].index(
            ReelCommand.MODE_BRAKE)
        assert set(modes[:first]) == {ReelCommand.MODE_RATE}
        assert set(modes[first:last + 1]) == {ReelCommand.MODE_BRAKE}
        brake = commands[first:last + 1]
        assert all(cfg.brake_force_min_n <= c.brake_force_n <= cfg.brake_force_max_n
                   for c in brake)
        # the length and speed come from the brake: far beyond the motor's rate limit
        fastest = max(states[c.state_step].reel_rate_mps for c in brake)
        assert fastest == pytest.approx(cfg.deploy_speed_max_mps, rel=0.03)
        assert fastest > 2.0 * cfg.reel_rate_max_mps
        assert min(states[c.state_step].alpha_rad for c in brake) < math.radians(-25.0)
        handover = commands[last + 1]
        # no jump: the motor takes over at the rate the brake let the tether run out
        expected = states[handover.state_step].reel_rate_mps
    else:
        assert ReelCommand.MODE_BRAKE not in modes
        step = next(s for s, m in sorted(states.items())
                    if m.reel_length_m >= cfg.initial_length_m - cfg.handover_length_m)
        index = next(i for i, c in enumerate(commands) if c.state_step == step)
        handover = commands[index]
        # no jump: the blend starts from the deployment law's own command
        expected = commands[index - 1].reel_rate_mps
    assert handover.mode == ReelCommand.MODE_RATE
    assert handover.reel_rate_mps == pytest.approx(expected, abs=1e-4)
    # and the commanded rate then changes smoothly, by less than the reel's acceleration limit
    dt = 1.0 / cfg.control_rate_hz
    window = [c.reel_rate_mps for c in commands
              if handover.state_step <= c.state_step < handover.state_step + 600]
    steps = [abs(b - a) for a, b in zip(window, window[1:], strict=False)]
    assert max(steps) < cfg.reel_accel_max_mps2 * dt
    # the bag reads back to the mission's summary
    rep = report(path)
    for key in ("status", "release", "hold", "turning_points", "orbits", "stage1", "deployed"):
        assert cli.to_json(rep[key]) == cli.to_json(summary[key]), key


def test_a_deployment_in_real_time_runs_its_phases_and_releases():
    """Real-time mode (wall timers, speedup 300, commands applied on arrival): a shortened
    dynamic deployment (1.5 km stage 1, 8 km, 4 m/s) runs its phases off the states' stamps and
    releases like the lockstep loop (to within a few control periods: real time is not
    deterministic)."""
    from tether_deployer.nodes.runner import run_mission

    cfg = short_deployment("dynamic", control_rate_hz=1.0)
    ref = run_sampled_mission(cfg).summary()
    got = run_mission(cfg, time_mode="realtime", speedup=300.0, wall_timeout_s=120.0)
    assert got["status"] == "released"
    for key in ("stage1", "deployed"):
        assert got[key]["time_s"] == pytest.approx(ref[key]["time_s"], abs=10.0), key
    assert got["release"]["amplitude_deg"] >= cfg.target_amplitude_deg
    assert got["release"]["theta_rad"] == pytest.approx(ref["release"]["theta_rad"], abs=0.02)


@pytest.mark.parametrize("kind", sorted(CONFIGS))
def test_the_controllers_summary_file_holds_its_phase_records_and_a_bad_path_loses_nothing(
        kind, tmp_path):
    """summary_file: the records written at each phase change are the summary's stage1 and
    deployed; one that cannot be written (no such folder) is reported, and the mission and its
    summary go on as without it."""
    import json

    from tether_deployer.nodes.runner import run_mission

    cfg = short_deployment(kind, control_rate_hz=0.5)  # the records, not the deployment
    good, bad = tmp_path / "phases.json", tmp_path / "no_such_folder" / "phases.json"
    written = run_mission(cfg, controller_parameters={"summary_file": str(good)})
    lost = run_mission(cfg, controller_parameters={"summary_file": str(bad)})
    assert written["status"] == lost["status"] == "released"
    assert json.loads(good.read_text()) == cli.to_json(
        {"stage1": written["stage1"], "deployed": written["deployed"]})
    assert written["deployed"] is not None and (written["stage1"] is not None) == (
        kind == "dynamic")
    assert not bad.parent.exists()
    for key in ("stage1", "deployed", "release"):
        assert lost[key] == written[key], key


def test_run_mission_refuses_a_relay_in_front_of_an_unknown_node_by_name():
    from faultlab.relay import mission_relay
    from tether_deployer.core.config import MissionConfig
    from tether_deployer.nodes.runner import run_mission

    with pytest.raises(ValueError, match="relayed must name 'controller' and/or "
                                         "'release_logic', got \\('plant',\\)"):
        run_mission(MissionConfig(), state_relay=mission_relay({}), relayed=("plant",))
