"""onboard.release_logic and onboard.estimator without ROS: the release logic's input policy
(disarm on a lost estimate, stale states, the operator), the Separation's contents, and the
estimate a state's readings give."""

import math

import pytest

from tether_deployer.core.averaging import amplitude_estimate_rad
from tether_deployer.core.config import MissionConfig
from tether_deployer.core.perigee import release_outcome
from tether_deployer.mission.evidence import Sample
from tether_deployer.mission.release import FIRE
from tether_deployer.onboard.actions import REPORT, logs
from tether_deployer.onboard.estimator import Estimate, EstimatorCore
from tether_deployer.onboard.release_logic import (
    ReleaseCore,
    SeparationOut,
    separation_for,
)
from tether_deployer.onboard.state import PlantState

CFG = MissionConfig()
DT = 0.1
ARMED_RATE = 0.00196  # rad/s at the vertical: an amplitude of about 76 deg (target 74.5)
PARAMS = {"arm_confirm_samples": 2, "release_max_gap_steps": 3,
          "evidence_alpha_tolerance_rad": 0.0, "evidence_rate_tolerance_rad_s": 0.0,
          "auto_arm": True, "release_confirm_steps": 20, "control_rate_hz": 10.0,
          "state_timeout_periods": 3.0}


def state(step, alpha0=-0.0005, rate=ARMED_RATE, attached=True):
    """State `step` of alpha moving at its rate (through the vertical), and its Sample."""
    t = step * DT
    alpha, theta = alpha0 + rate * t, 0.00117 * t
    radius = CFG.orbit.radius_m(theta)
    amplitude = amplitude_estimate_rad(alpha, rate, radius, CFG.orbit.mu_m3_s2)
    s = PlantState(step, round(t * 1e9), alpha, rate, 25000.0, 0.0, 25000.0, 0.0, 1.0, theta,
                   0.00117, radius, amplitude, attached)
    return s, Sample(step, t, alpha, rate, amplitude, attached)


def release(cfg=CFG, **params):
    return ReleaseCore(cfg, {**PARAMS, **params})


def feed(core, k, invalid=None):
    """State k to the release logic as its node feeds it (FIRE: the Separation from fire())."""
    s, sample = state(k)
    out = []
    for a in core.on_state(sample, invalid, s):
        out += core.fire(s) if a == FIRE else [a]
    return out


def fly(core, steps, invalid=None):
    out = []
    for k in steps:
        out += feed(core, k, invalid)
    return out


def test_it_arms_and_fires_once_at_the_crossing_with_the_states_separation():
    core = release()
    out = fly(core, range(6))
    [sep] = [a for a in out if type(a) is SeparationOut]
    assert core.fired and REPORT in out
    s, _ = state(3)  # alpha crosses 0 between steps 2 and 3
    assert sep == separation_for(s, CFG.orbit) and sep.stamp_ns == s.stamp_ns
    _r, r_dot, _, _ = CFG.orbit.kinematics(s.true_anomaly_rad)
    expected = release_outcome(s.orbit_radius_m, r_dot, s.true_anomaly_rate_rad_s, s.alpha_rad,
                               s.alpha_rate_rad_s, s.length_m, s.length_rate_mps,
                               CFG.orbit.mu_m3_s2)
    assert sep.perigee_altitude_m == expected.perigee_altitude_m
    assert sep.capsule_velocity_mps == tuple(map(float, expected.velocity_mps))


def test_at_exact_gravity_the_separation_takes_the_mothers_radial_rate_from_its_radii():
    """gravity exact: the mother flies its own orbit, not the conic (TetherState carries its R,
    not its R_dot): the Separation's R_dot is the one of the radii the plant published up to
    the state it fired on (here rising at 3 m/s on a circular conic, whose R_dot is 0)."""
    cfg = CFG.replace(gravity="exact")
    core, out = release(cfg=cfg), []
    for k in range(6):
        s, sample = state(k)
        s = s._replace(orbit_radius_m=s.orbit_radius_m + 3.0 * s.time_s)
        for a in core.on_state(sample, None, s):
            out += core.fire(s) if a == FIRE else [a]
    [sep] = [a for a in out if type(a) is SeparationOut]
    s = state(3)[0]
    s = s._replace(orbit_radius_m=s.orbit_radius_m + 3.0 * s.time_s)
    assert sep == separation_for(s, cfg.orbit, core.radial_rate_mps(s))
    assert core.radial_rate_mps(s) == pytest.approx(3.0, abs=1e-6)
    assert sep.perigee_altitude_m != separation_for(s, cfg.orbit).perigee_altitude_m


def test_with_the_estimate_as_input_the_separation_is_the_plants_own_state_of_that_step():
    core = release(cfg=CFG.replace(state_source="estimate"))
    own = state(3)[0]._replace(length_m=25001.0)  # the plant's own (truth) state of step 3
    core.on_plant_state(own)
    out = fly(core, range(6))
    [sep] = [a for a in out if type(a) is SeparationOut]
    assert sep.length_m == 25001.0 and sep == separation_for(own, CFG.orbit)


def test_a_lost_estimate_disarms_until_it_rearms():
    core = release(cfg=CFG.replace(state_source="estimate"))
    fly(core, range(2))
    assert core.trigger.armed
    out = feed(core, 2, "alpha_rad not finite (nan)")
    assert not core.trigger.armed and core.trigger.above_target == 0
    assert "disarmed" in [a.key for a in logs(out)]
    truth = release()  # the plant's own states: an invalid one does not disarm
    fly(truth, range(2))
    feed(truth, 2, "alpha_rad not finite (nan)")
    assert truth.trigger.armed


def test_a_state_stale_behind_the_clock_never_fires():
    core = release()
    core.on_clock(round(10.0 * 1e9))  # far ahead of every state
    out = fly(core, range(6))
    assert not core.fired and core.logic.rejected["stale"] >= 1
    assert not [a for a in out if type(a) is SeparationOut]
    fresh = release()
    fresh.on_clock(round(0.55 * 1e9))  # 2.5 periods after state 3, the crossing: fires
    fly(fresh, range(6))
    assert fresh.fired and fresh.logic.rejected["stale"] == 3  # states 0-2: stale, still armed


def test_the_operator_disarm_and_abort():
    core = release(auto_arm=False)
    assert not [a for a in fly(core, range(6)) if type(a) is SeparationOut]
    assert not core.fired and core.logic.interlocked_crossings == 1
    assert core.logic.last_reason.endswith("not permitted by the operator")
    assert core.arm() == (True, "release permitted (fires at the vertical once the amplitude "
                                "target is reached)")
    assert core.logic.permitted
    assert core.disarm() == (True, "release not permitted") and not core.logic.permitted
    assert core.abort() == (True, "aborted: no release for the rest of the mission")
    assert core.arm() == (False, "aborted: release latched off")


def estimator():
    return EstimatorCore(CFG)  # state_source truth: it estimates (run alone)


def test_the_estimator_publishes_nan_before_it_has_converged_and_answers_a_resend_again():
    core = estimator()
    assert core.cfg.state_source == "estimate"
    s, _ = state(0)
    out = core.on_state(s, [])
    [e] = [a for a in out if type(a) is Estimate]
    assert math.isnan(e.alpha_rad) and math.isnan(e.amplitude_estimate_rad)
    assert core.is_resend(0) and not core.is_resend(1)
    core.reset()
    assert not core.is_resend(0)


def test_a_released_capsule_passes_the_plants_frozen_state():
    core = estimator()
    s, _ = state(4, attached=False)
    [e] = [a for a in core.on_state(s, []) if type(a) is Estimate]
    assert (e.alpha_rad, e.alpha_rate_rad_s, e.amplitude_estimate_rad) == pytest.approx(
        (s.alpha_rad, s.alpha_rate_rad_s, s.amplitude_estimate_rad))


def test_the_release_status():
    from tether_deployer.onboard.actions import DIAG_ERROR, DIAG_OK, DIAG_WARN

    core = release()
    [s] = core.diagnostics("release_logic", False, 0, "")
    assert (s.level, s.message) == (DIAG_WARN, "inactive: no release")
    fly(core, range(2))
    [s] = core.diagnostics("release_logic", True, 1, "")
    assert (s.level, s.message) == (DIAG_OK, "armed") and s.values["foreign_separations"] == 1
    core.abort()
    [s] = core.diagnostics("release_logic", True, 1, "")
    assert (s.level, s.message) == (DIAG_ERROR, "aborted: no release")
