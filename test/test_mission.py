"""The mission's rules (tether_deployer.mission), each on its own, without ROS.

Every transition of each rule is exercised on hand-made samples whose motion the dynamics allow
(alpha moving at a constant rate: alpha_ddot = 0), so a refusal here is the rule's, not the
sample's. The attacks of the hardening issue are replayed against the pure classes first; the
node tests (test_attacks.py) replay them through real rclpy.
"""

import math

import pytest

from tether_deployer.core.config import MissionConfig
from tether_deployer.core.deployment import handover_weight, static_law_rate_mps
from tether_deployer.core.reel import MODE_BRAKE, MODE_HOLD, MODE_RATE, braking_rate_mps
from tether_deployer.flight.plant import run_sampled_mission
from tether_deployer.mission.commands import CommandGate, ReelWatchdog
from tether_deployer.mission.evidence import (
    ACCEPTED,
    ANCHORED,
    REFUSED,
    REPEATED,
    EvidenceGate,
    EvidenceLimits,
    Sample,
)
from tether_deployer.mission.librations import (
    is_turning_point,
    librations_complete,
    turning_point_between,
)
from tether_deployer.mission.machine import MissionMachine
from tether_deployer.mission.phases import (
    PHASE_BRAKE,
    PHASE_HANDOVER,
    PHASE_STATIC,
    PHASE_SWING,
    MissionSequencer,
)
from tether_deployer.mission.release import FIRE, RELEASED, ReleaseLogic, ReleaseTrigger
from tether_deployer.mission.separation import (
    PublishedState,
    SeparationInterlock,
    SeparationRequest,
)
from tether_deployer.mission.swing import SwingController, swing_law_rate_mps

CFG = MissionConfig()
DT = 1.0 / CFG.control_rate_hz
TARGET = CFG.target_amplitude_rad
RATE = 0.0019  # rad/s, about the rate at the vertical at 74.5 deg


def ramp(first_step, alpha0, rate=RATE, n=4, amplitude=TARGET + 0.01, attached=True):
    """n samples from first_step, alpha moving at a constant rate (a possible motion)."""
    return [Sample(k, k * DT, alpha0 + rate * (k - first_step) * DT, rate, amplitude, attached)
            for k in range(first_step, first_step + n)]


def crossing_at(first_step, amplitude=TARGET + 0.01, n=4):
    """Samples crossing the vertical with alpha_rate > 0 between their 2nd and 3rd."""
    return ramp(first_step, -1.5 * RATE * DT, n=n, amplitude=amplitude)


# -- swing law and hold latch ------------------------------------------------------------------
def test_swing_law_pays_out_against_the_rate_and_clamps():
    assert swing_law_rate_mps(-1e-3, 750.0, 3.0) == pytest.approx(0.75)
    assert swing_law_rate_mps(1e-2, 750.0, 3.0) == -3.0
    assert swing_law_rate_mps(-1e-2, 750.0, 3.0) == 3.0


def test_hold_latch_holds_from_the_target_on_until_reset_and_when_disabled():
    law = SwingController(750.0, TARGET, 3.0, machine=MissionMachine(CFG))
    assert law.command(1e-3, TARGET - 0.1) == (False, -0.75)
    assert law.command(1e-3, TARGET) == (True, 0.0)
    assert law.command(1e-3, TARGET - 0.1) == (True, 0.0)  # latched
    law.reset()
    assert law.command(1e-3, TARGET - 0.1) == (False, -0.75)
    law.enabled = False
    assert law.command(1e-3, TARGET - 0.1) == (True, 0.0) and not law.holding


# -- librations ----------------------------------------------------------------------------------
def test_turning_points_and_complete_librations():
    assert is_turning_point(-1e-4, 0.0) and is_turning_point(1e-4, -1e-4)
    assert not is_turning_point(0.0, 1e-4) and not is_turning_point(1e-4, 2e-4)
    point = turning_point_between((0.0, 0.5, 1e-4, 0.0, 100.0), (1.0, 0.5, -1e-4, 0.1, 110.0))
    assert point["time_s"] == 0.5 and point["theta_rad"] == 0.05 and point["length_m"] == 105.0
    assert point["alpha_deg"] == pytest.approx(math.degrees(0.5 + 0.5 * 1e-4 * 0.5))
    assert turning_point_between((0.0, 0.5, 1e-4, 0, 1), (1.0, 0.6, 2e-4, 0, 1)) is None
    assert not librations_complete(3, 2) and librations_complete(4, 2)
    assert not librations_complete(100, 0)  # 0: never on librations


# -- evidence ------------------------------------------------------------------------------------
def limits(**kw):
    return EvidenceLimits.from_config(CFG, **kw)


def test_the_acceleration_bound_holds_a_real_mission_and_is_small():
    """Every pair of consecutive samples of the default mission (full model, 10 Hz) passes,
    and the bound is still orders of magnitude below the attacks' jumps."""
    lim = limits()
    result = run_sampled_mission(CFG.replace(time_limit_orbits=0.5))
    a, r, t = result.alpha_rad, result.alpha_rate_rad_s, result.time_s
    for k in range(1, len(t)):
        before = Sample(k - 1, t[k - 1], a[k - 1], r[k - 1], 0.0)
        after = Sample(k, t[k], a[k], r[k], 0.0)
        assert lim.implausible(before, after) is None
    assert lim.accel_max_rad_s2(2e-3) * DT < 2e-4  # a jump of 1e-3 rad/s (half the peak)


def test_gate_accepts_a_stream_ignores_repeats_and_refuses_bad_stamps():
    gate = EvidenceGate(limits())
    s = ramp(0, -0.01)
    assert gate.offer(s[0]).kind == ANCHORED
    assert gate.offer(s[1]) == (ACCEPTED, s[0], "")
    assert gate.offer(s[1]).kind == REPEATED
    bad = s[2]._replace(time_s=s[2].time_s + 0.05)
    assert gate.offer(bad).kind == REFUSED and "stamp" in gate.offer(bad).reason
    assert gate.offer(s[2]).kind == ACCEPTED


@pytest.mark.parametrize("forged, words", [
    (Sample(2, 2 * DT, 0.5, RATE, TARGET), "alpha moves"),  # one-step crossing -0.5 -> +0.5
    (Sample(2, 2 * DT, -0.5, 0.05, TARGET), "alpha_rate jumps"),  # amplitude jump by the rate
    (Sample(9, 9 * DT, -0.5, RATE, TARGET), "does not follow"),  # a gap beyond max_gap_steps
    (Sample(2**64 - 1, (2**64 - 1) * DT, -0.5, RATE, TARGET), "does not follow"),
])
def test_gate_refuses_single_forged_samples_and_the_stream_goes_on(forged, words):
    gate = EvidenceGate(limits())
    s = ramp(0, -0.5, n=4)
    gate.offer(s[0])
    gate.offer(s[1])
    verdict = gate.offer(forged)
    assert verdict.kind == REFUSED and words in verdict.reason
    assert gate.offer(s[2]) == (ACCEPTED, s[1], "")  # the real stream goes on: nothing latched
    assert gate.offer(s[3]).kind == ACCEPTED and gate.reanchors == 0


def test_gate_reanchors_on_two_consistent_samples_of_a_new_stream():
    gate = EvidenceGate(limits())
    for x in ramp(0, -0.5, n=2):
        gate.offer(x)
    restarted = ramp(100, 0.2, n=2)  # e.g. a plant restarted elsewhere
    assert gate.offer(restarted[0]).kind == REFUSED
    assert gate.offer(restarted[1]).kind == ANCHORED and gate.reanchors == 1
    assert gate.last == restarted[1]


def test_gate_refuses_a_wrap_around_crossing():
    gate = EvidenceGate(limits())
    gate.offer(Sample(0, 0.0, -3.1, 1e-3, TARGET))
    assert gate.offer(Sample(1, DT, 3.1, 1e-3, TARGET)).kind == REFUSED


# -- trigger -------------------------------------------------------------------------------------
def feed(trigger, samples, allow=True):
    fired = []
    for prev, cur in zip([None] + samples[:-1], samples, strict=True):
        if trigger.update(prev, cur, allow):
            fired.append(cur.step)
    return fired


def test_trigger_arms_at_the_target_from_the_next_sample_and_fires_once():
    trigger = ReleaseTrigger(TARGET, machine=MissionMachine(CFG))
    assert feed(trigger, crossing_at(0, amplitude=TARGET - 0.01)) == []  # not armed
    assert not trigger.armed
    trigger = ReleaseTrigger(TARGET, machine=MissionMachine(CFG))
    s = crossing_at(0)
    assert feed(trigger, s) == [2] and trigger.fired
    assert feed(trigger, crossing_at(10)) == []  # fired: never again until rearm()
    trigger.rearm()
    assert feed(trigger, crossing_at(20)) == [22]


def test_trigger_does_not_fire_on_the_sample_that_arms_it():
    trigger = ReleaseTrigger(TARGET, machine=MissionMachine(CFG))
    s = crossing_at(0)
    s[2] = s[2]._replace(amplitude_rad=TARGET)
    s[1] = s[1]._replace(amplitude_rad=TARGET - 0.01)
    s[0] = s[0]._replace(amplitude_rad=TARGET - 0.01)
    assert feed(trigger, s[:3]) == [] and trigger.armed


def test_trigger_arm_confirm_samples_needs_consecutive_samples_at_the_target():
    trigger = ReleaseTrigger(TARGET, arm_confirm_samples=3, machine=MissionMachine(CFG))
    s = ramp(0, -0.2, n=6)
    s[2] = s[2]._replace(amplitude_rad=TARGET - 0.01)  # a dip resets the count
    feed(trigger, s[:3])
    assert not trigger.armed
    trigger.update(s[2], s[3])
    trigger.update(s[3], s[4])
    assert not trigger.armed
    trigger.update(s[4], s[5])
    assert trigger.armed


def test_trigger_release_after_librations_and_interlocks():
    trigger = ReleaseTrigger(TARGET + 1.0, arm_after_librations=1, machine=MissionMachine(CFG))
    up = ramp(0, 0.1, rate=1e-4, n=2, amplitude=0.1)
    down = ramp(2, 0.1, rate=-1e-4, n=2, amplitude=0.1)
    feed(trigger, up + down + ramp(4, 0.1, rate=1e-4, n=2, amplitude=0.1))
    assert trigger.turning_points == 2 and trigger.armed  # one complete libration
    s = crossing_at(10, amplitude=0.1)
    assert feed(trigger, s, allow=False) == []
    assert trigger.crossing_refused(s[1], s[2])
    assert feed(trigger, crossing_at(20, amplitude=0.1)) == [22]


def test_trigger_wrong_sign_is_no_release_crossing():
    trigger = ReleaseTrigger(TARGET, machine=MissionMachine(CFG))
    down = ramp(0, 1.5 * RATE * DT, rate=-RATE, n=4)
    assert feed(trigger, down) == []


# -- the release logic: requests, confirmation, what no single message can do -------------------
def logic(**kw):
    return ReleaseLogic.from_config(CFG, **kw)


def run(lg, samples, invalid=None):
    return [(x.step, e) for x in samples if (e := lg.on_sample(x, invalid)) is not None]


def test_release_logic_fires_then_waits_for_the_plant_and_confirms_on_detached_states():
    lg = logic()
    assert run(lg, crossing_at(0)) == [(2, FIRE)]
    assert lg.fired and not lg.released
    detached = [x._replace(attached=False) for x in ramp(4, 0.0, n=2)]
    assert run(lg, detached) == [(5, RELEASED)]
    assert lg.released and run(lg, crossing_at(10)) == []


def test_a_request_the_plant_refuses_is_fired_again_at_the_next_crossing():
    lg = logic(confirm_window_steps=5)
    assert run(lg, crossing_at(0)) == [(2, FIRE)]
    assert run(lg, ramp(4, 0.0, n=4)) == []  # still attached within the window
    assert run(lg, crossing_at(40)) == [(42, FIRE)]  # the window passed: armed again
    assert lg.refused_requests == 1


def test_no_single_message_latches_the_release_off():
    lg = logic()
    real = crossing_at(0, n=2)
    run(lg, real)
    # one all-NaN detached state: invalid, counted, nothing latched
    nan = Sample(2, 2 * DT, math.nan, math.nan, math.nan, False)
    assert lg.on_sample(nan, invalid="alpha_rad = nan") is None
    assert lg.rejected["invalid"] == 1 and not lg.released
    # one valid-looking detached state: not enough for "released"
    lg.on_sample(Sample(2, 2 * DT, 0.0, RATE, TARGET, False))
    assert not lg.released
    # a state with step 2**64 - 1: refused, the stream goes on and fires
    lg.on_sample(Sample(2**64 - 1, (2**64 - 1) * DT, 0.0, RATE, TARGET + 0.01))
    assert run(lg, crossing_at(3)) == [(5, FIRE)]


def test_forged_amplitude_jump_then_forged_crossing_does_not_fire():
    lg = logic()
    run(lg, ramp(0, -0.5, rate=-RATE, n=3, amplitude=TARGET - 0.2))
    lg.on_sample(Sample(3, 3 * DT, -0.5, 0.01, TARGET + 0.1))  # amplitude jump via the rate
    lg.on_sample(Sample(4, 4 * DT, 0.5, 0.01, TARGET + 0.1))  # one-step "crossing"
    assert not lg.fired and not lg.trigger.armed and lg.rejected["sequence"] >= 2


def test_operator_permission_and_abort_keep_crossings_from_firing():
    lg = logic(permitted=False)
    assert run(lg, crossing_at(0)) == [] and lg.interlocked_crossings == 1
    lg.permitted = True
    assert run(lg, crossing_at(10)) == [(12, FIRE)]
    lg = logic()
    lg.aborted = True
    assert run(lg, crossing_at(0)) == [] and lg.interlocked_crossings == 1


def test_stale_states_count_for_arming_but_never_fire():
    lg = logic()
    for x in crossing_at(0):
        assert lg.on_sample(x, stale="stale") is None
    assert lg.trigger.armed and lg.rejected["stale"] == 4 and lg.interlocked_crossings == 1


# -- the actuator's interlock --------------------------------------------------------------------
def history(states):
    by_step = {s.step: s for s in states}
    return by_step.get


def test_the_plant_releases_only_at_its_own_vertical_on_a_state_it_published():
    lock = SeparationInterlock(DT)
    published = [PublishedState(k, 0.01 * k, -0.0003 + RATE * DT * (k - 40), RATE, 25000.0)
                 for k in range(40, 45)]
    at = published[2]  # alpha just past 0
    now = published[-1]

    def request(s, **changes):
        return SeparationRequest(round(s.step * DT * 1e9), s.true_anomaly_rad, s.alpha_rad,
                                 s.alpha_rate_rad_s, s.length_m)._replace(**changes)

    assert lock.check(request(at), True, history(published), now, False) == (42, "")
    assert lock.check(request(at), True, history(published), now, True) == (44, "")
    bad = [
        (request(at), False, now, "not attached"),
        (request(at, alpha_rad=0.947), True, now, "not the plant's"),  # forged fields
        (request(at)._replace(stamp_ns=0), True, now, "old"),  # forged, stamped 0 s
        (request(at)._replace(stamp_ns=round(42.5 * DT * 1e9)), True, now, "not the time"),
        (request(now)._replace(stamp_ns=round(50 * DT * 1e9)), True, now, "future"),
        (request(at, alpha_rate_rad_s=math.nan), True, now, "not finite"),
    ]
    for req, attached, current, words in bad:
        step, reason = lock.check(req, attached, history(published), current, False)
        assert step is None and words in reason, reason
    off = [s._replace(alpha_rad=1.02) for s in published]
    step, reason = lock.check(request(off[2]), True, history(off), off[-1], False)
    assert step is None and "off the vertical" in reason
    wrong = [s._replace(alpha_rate_rad_s=-RATE) for s in published]
    step, reason = lock.check(request(wrong[2]), True, history(wrong), wrong[-1], False)
    assert step is None and "<= 0" in reason
    assert lock.refused == len(bad) + 2


# -- commands and the watchdog -------------------------------------------------------------------
def test_command_gate_freshness_order_restart_and_one_commander():
    gate = CommandGate(DT, 3.0)
    ns = round(10 * DT * 1e9)
    assert gate.check(ns, 5, ns) == ""
    assert "out of order" in gate.check(ns, 5, ns)  # repeated
    assert "out of order" in gate.check(ns, 4, ns)
    assert gate.check(ns, 6, ns) == ""  # the same state answered again, newer sequence
    assert "future" in gate.check(ns + 10**8, 7, ns)
    assert "stale" in gate.check(0, 8, round(100 * DT * 1e9))
    later = round(11 * DT * 1e9)
    assert gate.check(later, 1, later) == ""  # a restarted commander: sequence from 1
    # a forged huge sequence blocks nothing for good: the next state's answers pass
    assert gate.check(later, 2**64 - 1, later) == ""
    assert gate.check(later + round(DT * 1e9), 2, later + round(DT * 1e9)) == ""
    gate.commanders = 2
    assert "one commander" in gate.check(later + 2 * round(DT * 1e9), 3,
                                         later + 2 * round(DT * 1e9))
    assert gate.refused == {"commanders": 1, "future": 1, "stale": 1, "order": 2}


def test_watchdog_trips_once_after_the_timeout_and_resumes():
    dog = ReelWatchdog(3.0, timeout_s=0.5)
    dog.valid_command(0.0)
    for _ in range(3):
        dog.period_without_command()
    assert not dog.tripped(0.2)  # not yet long enough in wall time
    assert dog.tripped(0.6) and not dog.tripped(0.7) and dog.trips == 1
    assert dog.valid_command(1.0) and not dog.holding
    lockstep = ReelWatchdog(2.0)
    lockstep.period_without_command()
    assert not lockstep.tripped()
    lockstep.period_without_command()
    assert lockstep.tripped()


# -- the phases ------------------------------------------------------------------------------------
def command(seq, t, reel_length_m, reel_rate_mps=0.5, alpha_rate=-1e-4, amplitude=0.3):
    """One sample for MissionSequencer.command (a tether on the vertical below the reel)."""
    return seq.command(t, reel_length_m, reel_rate_mps, 0.0, alpha_rate, reel_length_m,
                       reel_rate_mps, CFG.orbit.mean_motion_rad_s, CFG.orbit_radius_m, amplitude)


def test_phases_static_deployment_hands_over_without_a_jump_then_swings_and_holds():
    cfg = CFG.replace(deployment="static")
    seq = MissionSequencer(cfg)
    assert seq.phase == PHASE_STATIC
    c = command(seq, 0.0, 1000.0)
    assert c.mode == MODE_RATE and c.reel_rate_mps == pytest.approx(static_law_rate_mps(
        cfg, cfg.orbit.mean_motion_rad_s, 1000.0))
    end = cfg.initial_length_m - cfg.handover_length_m
    before = command(seq, 100.0, end - 1e-6).reel_rate_mps
    first = command(seq, 100.1, end)  # the first sample past the threshold: the hand-over
    assert seq.phase == PHASE_HANDOVER and seq.record(PHASE_HANDOVER)["time_s"] == 100.1
    assert first.reel_rate_mps == pytest.approx(before, abs=1e-6)  # weight 0: the static law
    mid = command(seq, 100.1 + cfg.handover_s / 2, end + 10.0)
    law = swing_law_rate_mps(-1e-4, cfg.lambda_m, cfg.reel_rate_max_mps)
    static = static_law_rate_mps(cfg, cfg.orbit.mean_motion_rad_s, end + 10.0)
    assert mid.reel_rate_mps == pytest.approx(0.5 * static + 0.5 * law)  # smoothstep at 1/2
    done = command(seq, 100.1 + cfg.handover_s, end + 20.0)
    assert seq.phase == PHASE_SWING and done.reel_rate_mps == law
    assert command(seq, 2000.0, end + 20.0, amplitude=TARGET).mode == MODE_HOLD  # the latch
    assert command(seq, 2001.0, end + 20.0, amplitude=0.3).mode == MODE_HOLD
    assert [seq.record(p) and seq.record(p)["phase"] for p in (PHASE_BRAKE, PHASE_HANDOVER,
                                                               PHASE_SWING)] == [
        None, PHASE_HANDOVER, PHASE_SWING]


def test_phases_dynamic_deployment_brakes_then_hands_over_from_the_brakes_profile():
    cfg = CFG.replace(deployment="dynamic")
    seq = MissionSequencer(cfg)
    stage1 = cfg.deploy_stage1_length_m - cfg.handover_length_m
    assert command(seq, 0.0, 1000.0).mode == MODE_RATE
    brake = command(seq, 50.0, stage1, reel_rate_mps=0.8)
    assert seq.phase == PHASE_BRAKE and brake.mode == MODE_BRAKE
    assert cfg.brake_force_min_n <= brake.brake_force_n <= cfg.brake_force_max_n
    assert seq.stage_start == (stage1, 0.8)
    end = cfg.initial_length_m - cfg.handover_length_m
    hand = command(seq, 3000.0, end, reel_rate_mps=2.0)
    assert seq.phase == PHASE_HANDOVER and hand.mode == MODE_RATE
    assert hand.reel_rate_mps == pytest.approx(2.0)  # weight 0: the brake's stopping profile
    later = command(seq, 3010.0, end + 5.0)
    law = swing_law_rate_mps(-1e-4, cfg.lambda_m, cfg.reel_rate_max_mps)
    w = handover_weight(10.0, cfg.handover_s)
    assert later.reel_rate_mps == pytest.approx(
        (1 - w) * braking_rate_mps(2.0, cfg.deploy_accel_mps2, 10.0) + w * law)


def test_phases_disabled_holds_in_every_phase():
    for deployment in ("none", "static", "dynamic"):
        seq = MissionSequencer(CFG.replace(deployment=deployment))
        seq.swing.enabled = False
        assert command(seq, 0.0, 1000.0).mode == MODE_HOLD
        assert [seq.record(p) for p in (PHASE_BRAKE, PHASE_HANDOVER, PHASE_SWING)] == [None] * 3



def test_the_sampled_actors_read_and_write_one_machine():
    """The sequencer, its swing law and the release trigger keep no mission state of their
    own: what they decide is the machine's, and what the machine says they follow."""
    cfg = CFG.replace(deployment="static")
    m = MissionMachine(cfg)
    seq, trigger = MissionSequencer(cfg, machine=m), ReleaseTrigger(TARGET, machine=m)
    assert seq.swing.machine is m and m.phase == seq.phase == PHASE_STATIC
    end = cfg.initial_length_m - cfg.handover_length_m
    command(seq, 100.0, end + 1.0)
    assert m.phase == PHASE_HANDOVER and m.deployed == seq.record(PHASE_HANDOVER)
    assert command(seq, 200.0, end + 2.0, amplitude=TARGET).mode == MODE_HOLD and m.holding
    m.unlatch_hold()  # the machine's latch is the law's
    assert command(seq, 201.0, end + 2.0).mode == MODE_RATE
    low = crossing_at(0, amplitude=TARGET - 0.01)
    assert feed(trigger, low) == [] and not m.armed
    m.arm()  # armed by the machine: the trigger fires at the next crossing
    assert feed(trigger, crossing_at(10, amplitude=TARGET - 0.01)) == [12] and m.fired
    m.rearm()
    m.disarm()
    assert feed(trigger, crossing_at(20, amplitude=TARGET - 0.01)) == [] and m.above_target == 0

# -- the lockstep protocol -------------------------------------------------------------------------
def test_lockstep_waits_resends_then_steps_unanswered():
    from tether_deployer.mission.lockstep import RESEND, STEP_UNANSWERED, LockstepProtocol

    p = LockstepProtocol(resends=2, resend_s=0.5)
    assert not p.started and p.tick(10.0) is None  # nothing published yet
    p.published(0.0, done=False)
    assert p.started and p.answers(0, 0) and not p.answers(1, 0)
    assert p.tick(0.4) is None
    assert p.tick(0.6) == RESEND and p.tick(1.0) is None  # the resend restarts the wait
    assert p.tick(1.2) == RESEND and p.tick(1.8) == STEP_UNANSWERED
    assert (p.resends, p.missed_steps) == (2, 1)
    p.stepped()
    assert not p.answers(0, 0) and p.tick(99.0) is None  # nothing awaited after a step
    p.published(2.0, done=False)
    assert p.resent == 0 and p.tick(2.6) == RESEND  # each state gets its own resends
    p.published(3.0, done=True)
    assert not p.answers(0, 0) and p.tick(99.0) is None  # the last state waits for nothing


def test_the_gates_fast_path_is_implausible_exactly():
    """EvidenceGate.offer accepts the next attached step on a written-out copy of
    EvidenceLimits.implausible (the common case, every state); on random pairs around the
    bounds the two decide alike."""
    import random

    rng = random.Random(12)
    lim = limits()
    for _ in range(20000):
        r0 = rng.uniform(-3e-3, 3e-3)
        a_max = lim.accel_max_rad_s2(abs(r0) + 2e-4)
        r1 = r0 + rng.uniform(-1.5, 1.5) * a_max * DT
        a0 = rng.uniform(-1.0, 1.0)
        a1 = a0 + 0.5 * (r0 + r1) * DT + rng.uniform(-1.5, 1.5) * 0.5 * a_max * DT * DT
        before, after = Sample(7, 7 * DT, a0, r0, 0.0), Sample(8, 8 * DT, a1, r1, 0.0)
        gate = EvidenceGate(lim)
        gate.offer(before)
        accepted = gate.offer(after).kind == ACCEPTED
        assert accepted == (lim.implausible(before, after) is None)
