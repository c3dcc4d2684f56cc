"""onboard.plant.PlantCore without ROS: the lockstep start and steps, the command policy after
the gate, slack bookkeeping, the reel feedback's life cycle."""

import math
import subprocess
import sys

from tether_deployer.core.config import MissionConfig
from tether_deployer.core.reel import MODE_BRAKE, MODE_HOLD, MODE_RATE
from tether_deployer.mission.separation import SeparationRequest
from tether_deployer.onboard.actions import CLOCK, PUBLISH, REPORT, RESEND, Event, Log, logs
from tether_deployer.onboard.plant import CommandIn, PlantCore

PARAMS = {"command_stale_periods": 3.0, "separation_alpha_tolerance_rad": 0.01,
          "lockstep_resends": 2, "lockstep_resend_s": 0.5, "command_timeout_periods": 3.0,
          "command_timeout_s": 0.0, "realtime_wait_for_command": False, "halt_on_release": False,
          "reel_source": "model", "reel_feedback_timeout_s": 0.5,
          "reel_feedback_extrapolation_periods": 1.0, "reel_feedback_position_tolerance_m": 0.01,
          "reel_feedback_start_tolerance_m": 1.0}


class Driven:
    """A PlantCore as its node drives it: each state it asks for is sent at once (sent())."""

    def __init__(self, plant):
        self.core = plant

    def __getattr__(self, name):
        return getattr(self.core, name)

    def _send(self, actions, wall_s):
        if PUBLISH in actions:
            self.core.sent(wall_s)
        return actions

    def on_command(self, cmd, wall_s):
        return self._send(self.core.on_command(cmd, wall_s), wall_s)

    def lockstep_tick(self, wall_s, peers_ready):
        return self._send(self.core.lockstep_tick(wall_s, peers_ready), wall_s)

    def on_joint_sample(self, *args):
        return self._send(self.core.on_joint_sample(*args), args[-1])


def core(lockstep=True, cfg=None, **params):
    return Driven(PlantCore(cfg or MissionConfig(), {**PARAMS, **params}, lockstep=lockstep,
                            wall_s=0.0))


def command(plant, mode=MODE_RATE, rate=0.0, force=0.0, sequence=None, step=None):
    """The command answering the plant's current state."""
    k = plant.sim.step_index if step is None else step
    return CommandIn(round(k * plant.sim.dt * 1e9), k + 1 if sequence is None else sequence, k,
                     mode, rate, force)


def started(**params):
    plant = core(**params)
    assert plant.lockstep_tick(0.0, True) == [PUBLISH]
    return plant


def test_the_lockstep_start_waits_for_the_peers_then_publishes_state_zero_once():
    plant = core()
    assert plant.lockstep_tick(0.0, False) == [] and not plant.protocol.started
    assert plant.lockstep_tick(0.02, False) == []
    assert plant.lockstep_tick(0.04, True) == [PUBLISH]
    assert plant.protocol.started and plant.protocol.awaiting and plant.sim.step_index == 0
    assert plant.lockstep_tick(0.06, True) == []  # started: waits for the answer, no second start


def test_a_command_answering_the_state_steps_once_and_a_second_answer_is_refused():
    plant = started()
    assert plant.on_command(command(plant, rate=0.5), 0.1) == [PUBLISH]
    assert plant.sim.step_index == 1
    late = plant.on_command(command(plant, rate=0.5, step=0, sequence=5), 0.11)
    assert late == [] and plant.rejected_commands == 1 and plant.sim.step_index == 1


def test_an_unanswered_state_is_resent_then_stepped_as_a_missed_step():
    plant = started(lockstep_resends=2, lockstep_resend_s=0.5)
    assert plant.lockstep_tick(0.4, True) == []  # within lockstep_resend_s
    assert plant.lockstep_tick(0.6, True) == [RESEND]
    assert plant.lockstep_tick(1.2, True) == [RESEND]
    assert plant.lockstep_tick(1.8, True) == [PUBLISH]  # the resends spent: a missed step
    assert plant.protocol.missed_steps == 1 and plant.sim.step_index == 1


def test_the_wait_for_the_answer_starts_when_the_state_is_sent_not_when_it_was_decided():
    plant = core(lockstep_resend_s=0.5).core  # undriven: the test sends
    assert plant.lockstep_tick(0.0, True) == [PUBLISH]
    assert plant.protocol.awaiting is False  # not sent yet: nothing awaited
    plant.sent(0.3)  # a slow step: sent 0.3 s after it was decided
    assert plant.lockstep_tick(0.6, True) == []  # 0.3 s after sending: no resend yet
    assert plant.lockstep_tick(0.9, True) == [RESEND]


def test_missed_steps_trip_the_watchdog_which_holds_the_reel():
    plant = started(lockstep_resends=0, command_timeout_periods=3.0)
    plant.on_command(command(plant, rate=1.0), 0.0)
    wall = 0.0
    for _ in range(3):
        wall += 1.0
        out = plant.lockstep_tick(wall, True)
    assert plant.watchdog_holding and plant.watchdog_trips == 1 and REPORT in out
    assert any("watchdog" in entry.text for entry in logs(out))
    assert plant.sim.reel.holding


def test_the_command_policy_after_the_gate():
    plant = started()
    out = plant.on_command(command(plant, mode=99), 0.1)  # an unknown mode: held
    assert plant.invalid_commands == 1 and plant.sim.reel.holding
    assert [a.key for a in logs(out)] == ["invalid"] and PUBLISH in out
    plant.on_command(command(plant, rate=math.nan), 0.2)  # a NaN rate: held
    plant.on_command(command(plant, mode=MODE_BRAKE, force=-1.0), 0.3)  # a negative brake force
    assert plant.invalid_commands == 3
    out = plant.on_command(command(plant, rate=1.0e3), 0.4)  # beyond the reel's limit
    assert plant.clamped_commands == 1 and [a.key for a in logs(out)] == ["clamp"]
    assert plant.sim.reel_rate_mps <= plant.sim.reel.limits.rate_max_mps
    assert plant.rejected_commands == 0


def test_brake_with_the_reduced_model_is_invalid_and_a_refused_hold_still_holds():
    plant = started(cfg=MissionConfig(model="reduced"))
    plant.on_command(command(plant, mode=MODE_BRAKE, force=1.0), 0.1)
    assert plant.invalid_commands == 1
    plant.on_command(command(plant, rate=1.0), 0.2)
    assert not plant.sim.reel.holding
    stale = command(plant, mode=MODE_HOLD, step=0, sequence=100)  # answers a state gone by
    out = plant.on_command(stale, 0.3)
    assert [a.key for a in logs(out)] == ["refused"] and plant.rejected_commands == 1
    assert plant.sim.reel.holding  # a hold is always safe: applied though refused


def test_slack_bookkeeping_counts_steps_and_one_episode_per_slack_spell():
    plant = started()
    rate = plant.sim.reel.limits.rate_max_mps
    slack_logs = []
    for _ in range(80):  # paying out at the limit: the tether goes slack
        slack_logs += [a for a in logs(plant.on_command(command(plant, rate=rate), 0.0))
                       if a.key == "slack"]
    assert plant.slack and plant.slack_steps > 1 and len(plant.slack_episodes) == 1
    assert len(slack_logs) == 1 and slack_logs[0].level == "warning"
    episode = plant.slack_episodes[0]
    assert episode["step"] < 80 and math.isclose(episode["time_s"],
                                                 episode["step"] * plant.sim.dt)
    steps = plant.slack_steps
    for _ in range(60):  # reeling in: taut again
        plant.on_command(command(plant, rate=-rate), 0.0)
    assert not plant.slack and plant.slack_steps >= steps
    for _ in range(120):
        plant.on_command(command(plant, rate=rate), 0.0)
    assert len(plant.slack_episodes) == 2  # a new spell is a new episode
    status = {s.name: s for s in plant.diagnostics("plant", 0.0)}
    assert status["plant: tether"].values["slack_episodes"] == 2


def test_a_separation_with_unusable_fields_is_refused_and_spends_nothing():
    plant = started()
    request = SeparationRequest(0, 0.0, 0.0, 0.0, 25000.0)
    out = plant.on_separation(request, "alpha_rad not finite (nan)")
    assert plant.rejected_separations == 1 and plant.sim.attached
    assert out[0] == Log("error", "separation refused: alpha_rad not finite (nan)")


def test_realtime_waits_for_a_command_resending_the_first_state():
    plant = core(lockstep=False, realtime_wait_for_command=True)
    assert plant.realtime_tick(0.0) == [PUBLISH]
    assert plant.realtime_tick(0.1) == [RESEND] and plant.sim.step_index == 0
    plant.on_command(command(plant, rate=0.1, sequence=1), 0.15)
    assert plant.realtime_tick(0.2) == [PUBLISH] and plant.sim.step_index == 1


def test_the_mission_ends_at_the_time_limit_with_a_finished_event():
    plant = core(lockstep=False, cfg=MissionConfig(time_limit_orbits=0.0005))
    events = []
    for k in range(200):
        events += [a for a in plant.realtime_tick(0.1 * k) if type(a) is Event]
        if plant.finished:
            break
    assert events == [Event("finished")] and plant.sim.t >= plant.sim.time_limit_s
    assert plant.realtime_tick(100.0) == []


def feedback_plant(lockstep=True):
    return core(lockstep=lockstep, reel_source="joint_states")


def test_reel_feedback_starts_only_on_a_sample_at_the_initial_reel_length():
    plant = feedback_plant()
    length = plant.sim.reel_length_m
    assert plant.lockstep_tick(0.0, True) == []  # no sample yet
    plant.on_joint_sample(0, length + 5.0, 0.0, 1, 0.01)
    out = plant.lockstep_tick(0.02, True)
    assert out == [Log("warning", f"reel feedback: {plant.start_refusal}", "start")]
    assert not plant.feedback_started and "joint_position_offset_m" in plant.start_refusal
    assert not plant.protocol.started
    plant = feedback_plant()
    plant.on_joint_sample(0, length + 0.5, 0.0, 1, 0.01)  # within the start tolerance
    out = plant.lockstep_tick(0.02, True)
    assert plant.feedback_started and out[-1] == PUBLISH and plant.start_refusal == ""


def test_lockstep_feedback_steps_on_the_sample_answering_the_command_and_reports_a_loss():
    plant = feedback_plant()
    length, dt_ns = plant.sim.reel_length_m, round(plant.sim.dt * 1e9)
    plant.on_joint_sample(0, length, 0.0, 1, 0.0)
    plant.lockstep_tick(0.0, True)
    assert plant.on_command(command(plant, rate=0.2), 0.01) == []  # waits for the sample
    assert plant.sim.step_index == 0
    assert plant.lockstep_tick(0.3, True) == []
    out = plant.lockstep_tick(0.6, True)  # no sample for reel_feedback_timeout_s: lost
    assert plant.feedback_lost and REPORT in out and RESEND in out
    assert [a.level for a in logs(out)] == ["error"]
    out = plant.on_joint_sample(dt_ns, length + 0.0005, 0.01, 2, 0.9)
    assert PUBLISH in out and plant.sim.step_index == 1 and not plant.feedback_lost
    assert math.isclose(plant.sim.reel_length_m, length + 0.0005)
    gap = plant.feedback_gaps[0]
    assert gap["from_step"] == 0 and gap["to_step"] == 0 and math.isclose(gap["wall_s"], 0.9)
    assert plant.feedback_figures()["samples_used"] == 1


def test_realtime_feedback_loss_withholds_the_state_and_the_return_resyncs():
    plant = feedback_plant(lockstep=False)
    length = plant.sim.reel_length_m
    plant.on_joint_sample(0, length, 0.0, 1, 0.0)
    assert plant.realtime_tick(0.1)[-1] == PUBLISH
    out = plant.realtime_tick(1.0)  # 1 s without a sample: lost, /clock only
    assert plant.feedback_lost and out[-1] == CLOCK and PUBLISH not in out
    held = plant.sim.reel_length_m
    plant.realtime_tick(1.1)
    assert plant.sim.reel_length_m == held  # held where it was
    stamp = round(plant.sim.t * 1e9)
    plant.on_joint_sample(stamp, held + 0.008, 0.0, 2, 1.2)
    assert not plant.feedback_lost and math.isclose(plant.feedback_gaps[0]["resync_m"], 0.008)
    assert plant.realtime_tick(1.3)[-1] == PUBLISH


def test_a_joint_without_velocity_takes_the_difference_of_the_positions():
    plant = feedback_plant(lockstep=False)
    length = plant.sim.reel_length_m
    plant.on_joint_sample(0, length, 0.0, 1, 0.0)
    plant.realtime_tick(0.0)
    plant.on_joint_sample(100_000_000, length + 0.0005, math.nan, 2, 0.1)
    assert math.isclose(plant.feedback.newest.rate_mps, 0.005, rel_tol=1e-6)


def test_a_second_publisher_on_joint_states_is_logged_and_reported_once():
    plant = feedback_plant()
    assert plant.count_joint_publishers(1) == []
    out = plant.count_joint_publishers(2)
    assert len(logs(out)) == 1 and out[-1] == REPORT
    assert plant.count_joint_publishers(2) == [] and plant.joint_publishers_max == 2


def test_parameter_changes_reach_the_reel_the_protocol_and_the_watchdog(tmp_path):
    plant = core(lockstep=False)
    plant.params.update(lockstep_resends=5, command_timeout_periods=7.0,
                        command_stale_periods=4.0)
    wider = MissionConfig(reel_rate_max_mps=9.0)
    assert plant.set_params({"reel_rate_max_mps", "lockstep_resends", "command_stale_periods",
                             "speedup"}, lambda: wider)  # realtime: a new timer for speedup
    assert plant.sim.reel.limits.rate_max_mps == plant.feedback.limits.rate_max_mps == 9.0
    assert plant.protocol.resends_allowed == 5 and plant.watchdog.timeout_periods == 7.0
    assert plant.command_gate.stale_periods == 4.0
    assert not core().set_params({"speedup"}, MissionConfig)  # lockstep: no timer to change
    plant = PlantCore(MissionConfig(), PARAMS, lockstep=True, wall_s=0.0, record="summary")
    path = tmp_path / "summary.json"
    assert plant.write_summary(str(path), {"tether/state": 1}) is None
    assert '"control_steps": 0' in path.read_text()
    assert plant.write_summary(str(tmp_path), {}).startswith(f"summary_file {tmp_path}: ")

def test_the_onboard_package_imports_no_ros():
    code = ("import sys, tether_deployer.onboard.plant, tether_deployer.onboard.controller, "
            "tether_deployer.onboard.release_logic, tether_deployer.onboard.estimator, "
            "tether_deployer.onboard.reel_driver; "
            "print(sorted(m for m in sys.modules if m.startswith(('rclpy', 'tether_deployer_msgs',"
            " 'rosidl'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
