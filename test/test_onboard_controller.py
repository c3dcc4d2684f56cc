"""onboard.controller without ROS: the stale-state hold, the lockstep answers, the command for a
state (the perigee rule over the phases)."""

import math

import pytest

from tether_deployer.core.averaging import amplitude_estimate_rad
from tether_deployer.core.config import MissionConfig
from tether_deployer.core.reel import MODE_HOLD, MODE_RATE
from tether_deployer.mission.evidence import Sample
from tether_deployer.mission.phases import MissionSequencer
from tether_deployer.onboard.actions import Log, logs
from tether_deployer.onboard.controller import CommandOut, ControllerCore, command_for_state
from tether_deployer.onboard.state import PlantState

CFG = MissionConfig()
DT = 0.1
RATE = 0.001
PARAMS = {"enabled": True, "state_timeout_s": 1.0, "state_timeout_periods": 3.0,
          "control_rate_hz": 10.0, "answer_on_state": True}


def state(step, alpha_rate=RATE, attached=True):
    """State `step` of a possible motion (alpha moving at its rate), and its verdict."""
    t = step * DT
    alpha, radius = 0.1 + RATE * t, CFG.orbit.radius_m(0.00117 * t)
    amplitude = amplitude_estimate_rad(alpha, alpha_rate, radius, CFG.orbit.mu_m3_s2)
    s = PlantState(step, round(t * 1e9), alpha, alpha_rate, 25000.0, 0.0, 25000.0, 0.0, 1.0,
                   0.00117 * t, 0.00117, radius, amplitude, attached)
    return s, Sample(step, t, alpha, alpha_rate, amplitude, attached)


def commands(actions):
    return [a for a in actions if type(a) is CommandOut]


def controller(lockstep=True, cfg=CFG, **params):
    return ControllerCore(cfg, {**PARAMS, **params}, lockstep=lockstep)


def test_lockstep_answers_each_state_with_the_swing_law_stamped_as_the_state():
    c = controller()
    s, sample = state(0)
    [out] = commands(c.on_state(s, sample, None, 0.0))
    assert out == CommandOut(s.stamp_ns, 0, MODE_RATE, -CFG.lambda_m * RATE)
    s, sample = state(1)
    assert commands(c.on_state(s, sample, None, 0.1))[0].state_step == 1


def test_lockstep_holds_for_a_refused_state_only_and_says_why():
    c = controller()
    c.on_state(*state(0), None, 0.0)
    s, sample = state(1)
    out = c.on_state(s, sample, "alpha_rad not finite (nan)", 0.1)
    assert commands(out) == [CommandOut(s.stamp_ns, 1, MODE_HOLD)]
    assert c.hold_reason == "invalid state: alpha_rad not finite (nan)"
    assert c.rejected["invalid"] == 1 and c.stale_holds == 1
    assert [a.key for a in logs(out)] == ["invalid", None]  # the refusal, then the hold
    out = c.on_state(*state(2), None, 0.2)
    assert commands(out)[0].mode == MODE_RATE and c.hold_reason == ""


def test_a_jump_the_dynamics_cannot_make_is_refused_out_of_order():
    c = controller()
    c.on_state(*state(0), None, 0.0)
    s, sample = state(1)
    far = s._replace(alpha_rad=1.0)
    out = c.on_state(far, sample._replace(alpha_rad=1.0), None, 0.1)
    assert c.rejected["out_of_order"] == 1 and commands(out)[0].mode == MODE_HOLD


def test_realtime_holds_once_the_newest_state_is_stale_on_the_wall_clock():
    c = controller(lockstep=False)
    assert c.tick(0.0, 0.1) == []  # nothing measured yet: no command
    out = c.on_state(*state(0), None, 0.0)
    assert commands(out)[0].mode == MODE_RATE  # answered on arrival
    assert c.tick(0.05, 0.1) == []  # answered within this period: the timer only fills gaps
    assert commands(c.tick(0.5, 0.1))[0].mode == MODE_RATE  # a gap: the newest state again
    out = c.tick(1.2, 0.1)  # > state_timeout_s without a valid state
    assert commands(out) == [CommandOut(0, 0, MODE_HOLD)]
    assert c.hold_reason.startswith("stale state: no valid state for 1.20 s")
    assert len(logs(out)) == 1
    assert logs(c.tick(1.3, 0.1)) == []  # the same reason: logged once
    assert c.stale_holds == 2
    out = c.on_state(*state(1), None, 1.4)
    assert commands(out)[0].mode == MODE_RATE and c.hold_reason == ""
    assert logs(out) == [Log("info", "valid states again at step 1: commanding")]


def test_realtime_holds_on_a_state_too_old_behind_the_clock():
    c = controller(lockstep=False)
    c.on_clock(round(0.35 * 1e9))  # 3.5 control periods after state 0
    out = c.on_state(*state(0), None, 0.0)
    assert commands(out)[0].mode == MODE_HOLD
    assert c.hold_reason == "stale state: state 3.5 control periods old (simulated time)"
    c.on_clock(round(0.25 * 1e9))
    assert commands(c.tick(0.5, 0.1))[0].mode == MODE_RATE


def test_realtime_an_invalid_state_holds_until_a_valid_one_comes():
    c = controller(lockstep=False)
    c.on_state(*state(0), None, 0.0)
    s, sample = state(1)
    assert commands(c.on_state(s, sample, "tension_n not finite (nan)", 0.1)) == []
    out = c.tick(0.2, 0.1)
    assert commands(out)[0].mode == MODE_HOLD and c.hold_reason.startswith("invalid state")
    assert commands(c.on_state(*state(2), None, 0.3))[0].mode == MODE_RATE


def test_a_released_capsule_is_answered_with_a_hold():
    c = controller()
    s, sample = state(0, attached=False)
    assert commands(c.on_state(s, sample, None, 0.0))[0].mode == MODE_HOLD


def test_the_hold_reset_and_deactivation_hold():
    c = controller(lockstep=False)
    assert c.hold_now(0.0) == CommandOut(None, 0, MODE_HOLD)  # no state: keep the last stamp
    c.on_state(*state(3), None, 0.0)
    assert c.hold_now(0.1).stamp_ns == state(3)[0].stamp_ns
    c.reset()
    assert c.latest is None and c.gate.last is None


class RecordingRule:
    def __init__(self, hold):
        self.calls, self._hold = [], hold

    def sample(self, *args):
        self.calls.append(("sample", args))
        return self._hold, self._hold


def test_command_for_state_updates_the_rule_on_the_state_and_holds_on_its_verdict():
    s, _ = state(5)
    rule = RecordingRule(True)
    command = command_for_state(MissionSequencer(CFG), rule, s)
    assert command.mode == MODE_HOLD
    # Aim.sample, as the sampled loop and the release logic call it: the tether's and the
    # reel's lengths and the reel's rate (the landing rule brakes the reel in its prediction)
    assert rule.calls == [("sample", (s.stamp_ns * 1e-9, s.true_anomaly_rad, s.alpha_rad,
                                      s.alpha_rate_rad_s, s.amplitude_estimate_rad, s.length_m,
                                      s.reel_length_m, s.reel_rate_mps))]
    command = command_for_state(MissionSequencer(CFG), RecordingRule(False), s)
    assert command.mode == MODE_RATE and math.isclose(command.reel_rate_mps, -CFG.lambda_m * RATE)
    assert command_for_state(MissionSequencer(CFG), None, s) == command


def test_the_perigee_rule_holds_the_controller_when_its_prediction_is_at_the_target():
    armed = controller(cfg=CFG.replace(release_rule="perigee", target_perigee_altitude_m=1.0e7))
    assert commands(armed.on_state(*state(0), None, 0.0))[0].mode == MODE_HOLD
    assert armed.law.holding
    never = controller(cfg=CFG.replace(release_rule="perigee", target_perigee_altitude_m=-6.4e6))
    assert commands(never.on_state(*state(0), None, 0.0))[0].mode == MODE_RATE


def test_disabled_holds_and_the_parameters_follow_set_config():
    c = controller(enabled=False)
    assert commands(c.on_state(*state(0), None, 0.0))[0].mode == MODE_HOLD
    c.set_config(CFG.replace(lambda_m=100.0), True)
    out = commands(c.on_state(*state(1), None, 0.1))[0]
    assert out.mode == MODE_RATE and math.isclose(out.reel_rate_mps, -100.0 * RATE)


def test_the_stale_state_rule_is_one_function_for_the_controller_and_the_release_logic():
    from tether_deployer.onboard.state import periods_old

    assert periods_old(None, 0, 10.0, 3.0) is None  # no /clock: nothing is stale by it
    assert periods_old(350_000_000, 0, 10.0, 3.0) == pytest.approx(3.5)
    assert periods_old(250_000_000, 0, 10.0, 3.0) is None
    c = controller(lockstep=False)
    c.on_clock(250_000_000)
    assert commands(c.on_state(*state(0), None, 0.0))[0].mode == MODE_RATE


def test_the_control_status_says_why_it_holds():
    from tether_deployer.onboard.actions import DIAG_OK, DIAG_WARN

    c = controller()
    [status] = c.diagnostics("controller", False, 0)
    assert (status.level, status.message) == (DIAG_WARN, "inactive: not commanding")
    c.on_state(*state(0), None, 0.0)
    c.on_state(*state(1), "tension_n not finite (nan)", 0.1)
    [status] = c.diagnostics("controller", True, 2)
    assert status.level == DIAG_WARN and status.message.startswith("holding: invalid state")
    assert status.values["rejected_invalid"] == 1 and status.values["commands"] == 2
    c.on_state(*state(2), None, 0.2)
    [status] = c.diagnostics("controller", True, 3)
    assert (status.level, status.message) == (DIAG_OK, "pumping")
    assert status.values["last_step"] == 2


def test_the_controller_flies_the_law_control_law_names_with_the_load_cells_tension():
    """control_law: taut_swing (mission.taut, from the rules' registry): the controller's law is
    the taut law, and the state's tension (the load cell) reaches its guard: a tension below the
    floor makes it reel in where the swing law pays out."""
    from tether_deployer.mission.taut import TautSwingController

    cfg = MissionConfig(control_law="taut_swing", tension_min_n=0.1)
    c = controller(cfg=cfg)
    assert isinstance(c.law, TautSwingController)
    s, sample = state(0, alpha_rate=-RATE)
    [taut] = commands(c.on_state(s._replace(tension_n=0.01), sample, None, 0.0))
    [swing] = commands(controller().on_state(s, sample, None, 0.0))
    assert swing.reel_rate_mps > 0.0 > taut.reel_rate_mps


def test_the_taut_law_reads_the_states_out_of_plane_angle_and_rate():
    """TetherState's out_of_plane_rad and out_of_plane_rate_rad_s reach the taut law's damping
    (mission.taut.out_of_plane_rate_mps): at the out-of-plane vertical (beta = 0, rate large)
    it pays out faster than at a turning point (beta large, rate 0); without them (before) the
    two states gave the same command."""
    cfg = MissionConfig(control_law="taut_swing", tension_min_n=0.1, model="beads",
                        taut_out_of_plane_gain_mps=1.0)
    s, sample = state(0)
    answers = []
    for beta, beta_rate in ((0.0, 2e-4), (0.08, 0.0)):
        c = controller(cfg=cfg)
        s0 = s._replace(tension_n=0.5, out_of_plane_rad=beta, out_of_plane_rate_rad_s=beta_rate)
        c.on_state(s0, sample, None, 0.0)
        s1, sample1 = state(1)
        [out] = commands(c.on_state(s1._replace(tension_n=0.5, out_of_plane_rad=beta,
                                                out_of_plane_rate_rad_s=beta_rate),
                                    sample1, None, 0.1))
        answers.append(out.reel_rate_mps)
    assert answers[0] > answers[1]
