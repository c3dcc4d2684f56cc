"""onboard.reel_driver.ReelDriverCore without ROS: the driver's clock on the plant's time and
its side of the lockstep protocol."""

import math

import pytest

from tether_deployer.core.config import MissionConfig
from tether_deployer.core.reel import MODE_BRAKE, MODE_HOLD, MODE_RATE, ReelLimits
from tether_deployer.core.reel_motor import MotorParams, ReelMotor
from tether_deployer.onboard.actions import PUBLISH, REPORT, logs
from tether_deployer.onboard.reel_driver import ReelDriverCore
from tether_deployer.onboard.state import PlantState

CFG = MissionConfig()
DT_NS = 100_000_000
PARAMS = {"speedup": 1.0, "lockstep_resends": 2, "publish_rate_hz": 100.0,
          "publish_on_command": True, "sync_from_state": True, "command_stale_periods": 3.0,
          "command_timeout_periods": 3.0, "command_timeout_s": 0.0}


def driver(lockstep=True, commanders=1, latency_s=0.0, **params):
    motor = ReelMotor(ReelLimits.from_config(CFG), MotorParams(latency_s=latency_s),
                      length_m=CFG.initial_length_m)
    return ReelDriverCore(motor, 0.1, {**PARAMS, **params}, lockstep=lockstep, wall_s=0.0,
                          commander_count=lambda: commanders)


def state(stamp_ns, length=CFG.initial_length_m, rate=0.0, tension=2.0):
    return PlantState(round(stamp_ns / DT_NS), stamp_ns, 0.0, 0.0, length, rate, length, rate,
                      tension, 0.0, 0.00117, 6645.0e3, 0.0, True)


def test_lockstep_steps_one_period_on_the_state_and_its_answer_then_publishes():
    d = driver()
    assert d.on_state(state(0), 0.0) == []  # waits for the answer
    out = d.on_command(0, 1, MODE_RATE, 0.05, 0.01)
    assert out[-1] == PUBLISH and d.t_ns == DT_NS and d.motor.t_s == pytest.approx(0.1)
    assert any("first reel command" in entry.text for entry in logs(out)) and REPORT in out
    assert not d.motor.brake_engaged and d.motor.rate_mps > 0.0
    assert d.tension_n == 2.0


def test_an_answer_before_its_state_waits_for_it():
    d = driver()
    assert PUBLISH not in d.on_command(0, 1, MODE_RATE, 0.05, 0.0)
    assert d.t_ns == 0 and d.answer is not None
    assert d.on_state(state(0), 0.01) == [PUBLISH] and d.t_ns == DT_NS


def test_a_second_answer_and_an_answer_for_another_state_are_late():
    d = driver()
    d.on_state(state(0), 0.0)
    d.on_command(0, 1, MODE_RATE, 0.05, 0.0)
    assert d.on_command(0, 2, MODE_RATE, 0.05, 0.0) == []  # a resend's second answer
    assert d.counts["late"] == 1 and d.t_ns == DT_NS


def test_a_state_resent_after_the_step_is_answered_with_the_same_sample():
    d = driver()
    d.on_state(state(0), 0.0)
    d.on_command(0, 1, MODE_RATE, 0.05, 0.0)
    assert d.on_state(state(0), 0.5) == [PUBLISH] and d.t_ns == DT_NS  # no second step


def test_lockstep_steps_unanswered_after_the_resends_only_once_a_commander_is_matched():
    silent = driver(commanders=0)
    for k in range(5):
        assert silent.on_state(state(0), 0.5 * k) == []
    assert silent.t_ns == 0 and silent.receipts == 5  # not in the loop: it never steps
    d = driver(lockstep_resends=2)
    assert d.on_state(state(0), 0.0) == [] and d.on_state(state(0), 0.5) == []
    assert d.on_state(state(0), 1.0) == [PUBLISH]  # the third receipt: unanswered
    assert d.counts["unanswered_steps"] == 1 and d.t_ns == DT_NS
    assert d.motor.brake_engaged  # no command ever came: the start-up brake stays on


def test_the_watchdog_engages_the_brake_after_unanswered_steps():
    d = driver(lockstep_resends=0, command_timeout_periods=3.0)
    d.on_command(0, 1, MODE_RATE, 0.05, 0.0)  # the answer first (resends 0: no waiting)
    d.on_state(state(0), 0.0)
    assert not d.motor.brake_engaged and d.counts["unanswered_steps"] == 0
    for k in range(1, 4):
        out = d.on_state(state(k * DT_NS), 0.1 * k)
    assert d.watchdog.trips == 1 and d.motor.brake_engaged and REPORT in out


def test_lockstep_tick_repeats_the_newest_sample_while_waiting_once_matched():
    assert driver(commanders=0).tick(1.0) == []
    d = driver()
    assert d.tick(0.005) == []  # within 1 / publish_rate_hz of the last step
    assert d.tick(0.02) == [PUBLISH]


def test_sync_from_state_takes_the_plants_reel_and_time():
    d = driver()
    d.on_state(state(50 * DT_NS, length=1000.0, rate=0.5), 0.0)
    assert d.synced and d.t_ns == 50 * DT_NS and d.counts["syncs"] == 1
    assert d.motor.length_m == 1000.0 and d.motor.rate_mps == 0.5
    assert d.motor.t_s == pytest.approx(5.0)
    again = driver(sync_from_state=False)
    again.on_state(state(50 * DT_NS), 0.0)
    assert again.t_ns == 0 and again.counts["syncs"] == 0


def test_the_realtime_clock_runs_from_clock_at_most_one_period_ahead():
    d = driver(lockstep=False, speedup=2.0)
    assert d.estimated_ns(0.0) == 0  # no /clock yet: the model's own time
    d.on_clock(10 * DT_NS, 1.0)
    assert d.estimated_ns(1.0) == 10 * DT_NS
    assert d.estimated_ns(1.02) == 10 * DT_NS + 40_000_000  # 20 ms of wall at speedup 2
    assert d.estimated_ns(5.0) == 11 * DT_NS  # at most one control period ahead
    d.on_clock(5 * DT_NS, 1.5)  # an older /clock does not move the anchor back
    assert d.clock_anchor == (10 * DT_NS, 1.0)


def test_the_realtime_watchdog_counts_periods_from_the_first_time_it_learns():
    d = driver(lockstep=False, command_timeout_periods=3.0)
    d.on_command(0, 1, MODE_RATE, 0.01, 0.0)  # before the plant's time is known
    d.on_clock(1000 * DT_NS, 0.0)  # the plant is at 100 s
    d.tick(0.0)
    assert d.watchdog.trips == 0  # 100 s before it learnt the time are not without commands
    d.on_clock(1004 * DT_NS, 0.4)
    out = d.tick(0.4)
    assert d.watchdog.trips == 1 and d.motor.brake_engaged
    assert any("brake engaged" in entry.text for entry in logs(out))


def test_realtime_commands_act_on_arrival_and_publish_at_once_without_latency():
    d = driver(lockstep=False)
    d.on_clock(0, 0.0)
    assert d.on_command(0, 1, MODE_RATE, 0.05, 0.0)[-1] == PUBLISH
    late = driver(lockstep=False, latency_s=0.05)
    late.on_clock(0, 0.0)
    assert PUBLISH not in late.on_command(0, 1, MODE_RATE, 0.05, 0.0)


def test_the_command_policy():
    d = driver(lockstep=False)
    d.on_clock(0, 0.0)
    d.on_command(0, 1, MODE_RATE, 1.0e3, 0.0)
    assert d.counts["clamped"] == 1
    d.on_command(0, 2, MODE_BRAKE, 0.0, 0.0)  # no tether dynamics here: held
    d.on_command(0, 3, MODE_RATE, math.nan, 0.0)
    assert d.counts["invalid"] == 2 and d.motor.setpoint.holding
    out = d.on_command(0, 3, MODE_HOLD, 0.0, 0.0)  # repeated sequence: refused, still held
    assert d.counts["refused"] == 1 and [a.key for a in out] == ["refused"]
    d.gate.commanders = 2
    assert d.on_rate([0.05], "/reel_velocity_controller/commands", 0.0) == []
    assert d.last_refusal == "2 publishers on /reel_velocity_controller/commands"


def test_the_latency_is_from_the_states_receipt_to_the_sample_showing_its_command():
    d = driver()
    d.on_state(state(0), 1.0)
    out = d.on_command(0, 1, MODE_RATE, 0.05, 1.2)
    assert out[-1] == PUBLISH
    d.published(1.25)
    assert d.latencies == [pytest.approx(0.25)] and d.counts["samples"] == 1
    d.on_state(state(0), 1.3)  # the resend's sample: no second latency
    d.published(1.35)
    assert len(d.latencies) == 1


def test_the_reel_status_reports_the_brake_and_the_latency():
    from tether_deployer.onboard.actions import DIAG_OK, DIAG_WARN

    d = driver()
    no_latency = {"n": 0, "p50_ms": None, "p99_ms": None, "max_ms": None}
    reel, latency = d.diagnostics("reel_driver", no_latency)
    assert reel.level == DIAG_WARN and reel.values["brake_engaged"]  # powered up braked
    assert latency.message == "no commands yet" and latency.values["p50_ms"] == ""
    d.on_state(state(0), 0.0)
    d.on_command(0, 1, MODE_RATE, 0.05, 0.0)
    reel, latency = d.diagnostics("reel_driver", {"n": 1, "p50_ms": 0.5, "p99_ms": 0.5,
                                                  "max_ms": 0.5})
    assert reel.level == DIAG_OK and reel.values["commands_accepted"] == 1
    assert reel.values["time_s"] == pytest.approx(0.1)
    assert latency.message == "state -> sample p50 0.500 ms"


def test_the_wait_to_repeat_a_sample_starts_when_the_step_was_published():
    d = driver(publish_rate_hz=100.0)
    d.on_state(state(0), 0.0)
    assert d.on_command(0, 1, MODE_RATE, 0.05, 0.0)[-1] == PUBLISH
    d.published(0.05)  # a slow step: published 50 ms after the command came
    assert d.tick(0.055) == []  # 5 ms after the sample went out: not again yet
    assert d.tick(0.061) == [PUBLISH]
