"""Proof that each mission rule exists once: change it in its one place (mission.rules, or
core.averaging for the amplitude estimate's formula) and every way of flying the mission
follows.

INTEGRATORS is the list of ways to fly a mission: each takes a MissionConfig and returns what
the mission did (a flight.simulate.MissionResult or anything with .hold, .release, .deployed).
A new integrator (the batch, the nodes) is one more entry. RULES is the list of rule changes:
how to change the rule (with pytest's monkeypatch, in its one place), the config to fly, and
what must move. A copy of a rule left in an integrator makes its (rule, integrator) test fail:
that integrator flies the old rule.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from faultlab.rows import short_config
from tether_deployer.bag.mission import replay
from tether_deployer.core import averaging
from tether_deployer.flight import plant as flight_plant
from tether_deployer.flight.plant import PlantSimulator, run_sampled_mission
from tether_deployer.flight.simulate import simulate
from tether_deployer.mission import rules

# Short missions: the pumping one (60 -> 65 deg, released after about 3,150 s) and a static
# deployment from 500 m to 1 km (handed over at about 4,100 s). Beads with two segments: a
# second each.
PUMPING = short_config(tether_segments=2)
DEPLOYING = short_config(deployment="static", deploy_start_length_m=500.0,
                         initial_length_m=1000.0, handover_length_m=50.0, handover_s=300.0,
                         time_limit_orbits=0.82, tether_segments=2)


def _stamp(t):
    sec, nanosec = divmod(round(t * 1e9), 10**9)
    return SimpleNamespace(header=SimpleNamespace(stamp=SimpleNamespace(sec=sec,
                                                                        nanosec=nanosec)))


def _bag_report(cfg):
    """The sampled mission's published states, reel commands and separation, as a bag holds
    them (lockstep), replayed by bag.mission (what `report` runs on a bag's messages)."""
    states, commands = {}, []

    class Recording(PlantSimulator):
        def _publish(self):
            msg = _stamp(self.t)
            vars(msg).update(self.state())
            states.setdefault(self.step_index, msg)

        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self._publish()

        def step(self, *args, **kwargs):
            super().step(*args, **kwargs)
            self._publish()

    apply = flight_plant.apply_command

    def recorded(plant, command):
        msg = _stamp(plant.t)
        msg.state_step, msg.mode = plant.step_index, command.mode
        commands.append(msg)
        apply(plant, command)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(flight_plant, "PlantSimulator", Recording)
        mp.setattr(flight_plant, "apply_command", recorded)
        flown = run_sampled_mission(cfg)
    separation = None
    if flown.release is not None:
        r = flown.release
        separation = _stamp(r["time_s"])
        vars(separation).update(
            true_anomaly_rad=r["theta_rad"], alpha_rad=r["alpha_rad"],
            alpha_rate_rad_s=r["alpha_rate_rad_s"], length_m=r["length_m"],
            amplitude_rad=math.radians(r["amplitude_deg"]), delta_h_m=r["delta_h_m"],
            perigee_radius_m=r["perigee_radius_m"], perigee_altitude_m=r["perigee_altitude_m"],
            capsule_position_m=SimpleNamespace(**dict(zip("xyz", r["capsule_position_m"],
                                                          strict=True))),
            capsule_velocity_mps=SimpleNamespace(**dict(zip("xyz", r["capsule_velocity_mps"],
                                                            strict=True))))
    result, _extras = replay(cfg, "lockstep", states, separation, commands)
    return result


def _nodes_mission(cfg):
    """The nodes' `mission`: plant, controller and release logic in one process, lockstep,
    on real rclpy (what `tether-deployer mission` runs). `hil` runs the same node classes in
    four processes, which a monkeypatch here does not reach: its column is
    test_rules_follow_hil.py, which makes the same changes in every process."""
    from tether_deployer.nodes.runner import run_mission

    s = run_mission(cfg)
    return SimpleNamespace(status=s["status"], hold=s["hold"], release=s["release"],
                           deployed=s["deployed"])


INTEGRATORS = [
    ("simulate reduced", lambda cfg: simulate(cfg, "reduced")),
    ("simulate full", lambda cfg: simulate(cfg, "full")),
    ("simulate exact gravity", lambda cfg: simulate(cfg.replace(gravity="exact"), "full")),
    ("simulate beads", lambda cfg: simulate(cfg, "beads")),
    ("sampled loop", run_sampled_mission),
    ("bag report", _bag_report),
    ("nodes mission", _nodes_mission),
]


def _scale_swing_gain(mp):
    rate, accel = rules.SwingLaw.rate_mps, rules.SwingLaw.accel_mps2
    mp.setattr(rules.SwingLaw, "rate_mps",
               lambda self, alpha_rate, lam, limit: rate(self, alpha_rate, 1.5 * lam, limit))
    mp.setattr(rules.SwingLaw, "accel_mps2",
               staticmethod(lambda alpha_accel, lam: accel(alpha_accel, 1.5 * lam)))


def _shift_hold_threshold(mp):
    mp.setattr(rules.HoldLatch, "threshold_rad",
               staticmethod(lambda target: target + math.radians(1.0)))


def _change_amplitude_estimate(mp):
    formula = averaging.amplitude_x
    mp.setattr(averaging, "amplitude_x", lambda *args: 1.05 * formula(*args))


def _move_release_crossing(mp):
    mp.setattr(rules.ReleaseCrossing, "CROSSING_RAD", 0.01)


def _move_handover(mp):
    threshold = rules.DeploymentHandover.threshold_m
    mp.setattr(rules.DeploymentHandover, "threshold_m",
               staticmethod(lambda cfg, stage: threshold(cfg, stage) - 200.0))


def _hold_time(r):
    return r.hold["time_s"]


RULES = [
    # (name, change, config, what is measured, what the change must do to it)
    ("swing law gain x1.5", _scale_swing_gain, PUMPING, _hold_time,
     lambda base, got: got < base - 50.0),  # pumps faster: the target sooner
    ("hold threshold +1 deg", _shift_hold_threshold, PUMPING,
     lambda r: r.hold["amplitude_deg"], lambda base, got: got > base + 0.7),
    ("amplitude estimate x1.05 (on sin^2)", _change_amplitude_estimate, PUMPING, _hold_time,
     lambda base, got: got < base - 50.0),  # the estimate reaches the target sooner
    ("release crossing at 0.01 rad", _move_release_crossing, PUMPING,
     lambda r: r.release["alpha_rad"],
     lambda base, got: abs(base) < 0.006 and 0.01 - 1e-9 <= got < 0.02),
    ("hand-over 200 m earlier", _move_handover, DEPLOYING,
     lambda r: r.deployed["reel_length_m"], lambda base, got: abs(got - (base - 200.0)) < 5.0),
]

_BASELINE: dict = {}


def _baseline(integrator, fly, cfg, measure):
    key = (integrator, id(cfg))
    if key not in _BASELINE:
        _BASELINE[key] = fly(cfg)
    return measure(_BASELINE[key])


@pytest.mark.parametrize("integrator, fly", INTEGRATORS, ids=[n for n, _f in INTEGRATORS])
@pytest.mark.parametrize("rule, change, cfg, measure, follows", RULES,
                         ids=[r[0] for r in RULES])
def test_every_integrator_follows_the_rule(rule, change, cfg, measure, follows, integrator, fly,
                                           monkeypatch):
    base = _baseline(integrator, fly, cfg, measure)
    change(monkeypatch)
    got = measure(fly(cfg))
    assert follows(base, got), f"{integrator} does not follow '{rule}': {base} -> {got}"


def test_the_bag_replays_the_sampled_mission():
    """The bag column replays what the sampled loop flew (so its changes are the bag's)."""
    flown, replayed = run_sampled_mission(PUMPING), _bag_report(PUMPING)
    assert replayed.hold == flown.hold and replayed.status == flown.status
    assert replayed.release["time_s"] == flown.release["time_s"]
    assert replayed.turning_points == flown.turning_points


def test_control_law_is_chosen_by_name(monkeypatch):
    """A reel-rate law registered under a name flies where a config names it: every
    integrator takes its law from the registry (here: a law that never pumps)."""

    class Still(rules.SwingLaw):
        name = "still"

        def rate_mps(self, alpha_rate, lambda_m, rate_limit_mps):
            return 0.0 * alpha_rate

        @staticmethod
        def accel_mps2(alpha_accel, lambda_m):
            return 0.0 * alpha_accel

    # a config names its law (control_law, "swing" by default; the table's choices): the law
    # registered under that name is the one that flies
    monkeypatch.setitem(rules.CONTROL_LAWS, "swing", Still())
    cfg = PUMPING.replace(time_limit_orbits=0.8)
    assert cfg.control_law == "swing"
    for name, fly in INTEGRATORS:
        got = fly(cfg)
        assert got.hold is None and got.status == rules.STATUS_TIME_LIMIT, name
    with pytest.raises(ValueError, match="control_law: unknown law 'nope'"):
        rules.control_law("nope")


# ---------------------------------------------------------------------------------------------
# The batch integrator (flight.batch) and what flies through it: `sweep` (reports.sweep, the
# reduced model) and `montecarlo` (montecarlo.chunk.run_chunk, the reduced model). The batch
# flies no deployment (simulate_batch refuses one: test_core_deployment.py), so the hand-over
# rule is not its; every other rule is. sweep and montecarlo record the release only (their
# columns): they must move under each change exactly as the batch does for the same mission.

def _batch(cfg):
    from tether_deployer.flight.batch import simulate_batch

    rec = simulate_batch([cfg], workers=1).record(0)
    hold = None if math.isnan(rec["hold_time_s"]) else {
        "time_s": rec["hold_time_s"], "theta_rad": rec["hold_theta_rad"],
        "amplitude_deg": rec["hold_amplitude_deg"]}
    release = None if rec["status"] != rules.STATUS_RELEASED else {
        "time_s": rec["release_time_s"], "theta_rad": rec["release_theta_rad"],
        "alpha_rad": rec["release_alpha_rad"], "amplitude_deg": rec["release_amplitude_deg"]}
    return SimpleNamespace(status=rec["status"], hold=hold, release=release, deployed=None)


def _sweep(cfg):
    from tether_deployer.reports.sweep import run

    row = run([cfg], "reduced")[0]
    return {"status": row["status"], "theta_rad": row["release_theta_rad"],
            "amplitude_deg": row["release_amplitude_deg"]}


def _montecarlo(cfg):
    import dataclasses

    from tether_deployer.montecarlo.chunk import run_chunk

    cols = run_chunk(dataclasses.asdict(cfg), (), 0, 0, 1, model="reduced")
    return {"status": cols["status"][0], "time_s": float(cols["release_time_s"][0]),
            "amplitude_deg": float(cols["release_amplitude_deg"][0])}


BATCH_RULES = [r for r in RULES if r[2].deployment == "none"]
THROUGH_THE_BATCH = [("sweep", _sweep), ("montecarlo", _montecarlo)]


@pytest.mark.parametrize("rule, change, cfg, measure, follows", BATCH_RULES,
                         ids=[r[0] for r in BATCH_RULES])
def test_the_batch_follows_the_rule(rule, change, cfg, measure, follows, monkeypatch):
    base = _baseline("batch", _batch, cfg, measure)
    change(monkeypatch)
    got = measure(_batch(cfg))
    assert follows(base, got), f"batch does not follow '{rule}': {base} -> {got}"


@pytest.mark.parametrize("through, fly", THROUGH_THE_BATCH, ids=[n for n, _f in THROUGH_THE_BATCH])
@pytest.mark.parametrize("rule, change, cfg", [r[:3] for r in BATCH_RULES],
                         ids=[r[0] for r in BATCH_RULES])
def test_sweep_and_montecarlo_follow_the_rule_as_the_batch(rule, change, cfg, through, fly,
                                                           monkeypatch):
    base = _baseline(through, fly, cfg, lambda r: r)
    change(monkeypatch)
    got, batch = fly(cfg), _batch(cfg)
    assert got["status"] == batch.status == rules.STATUS_RELEASED
    assert got == {"status": got["status"], **{k: batch.release[k] for k in got if k != "status"}}
    assert got != base, f"{through} does not follow '{rule}': {base} -> {got}"


def test_the_batch_takes_the_control_law_by_name(monkeypatch):
    """As test_control_law_is_chosen_by_name, for the batch and what flies through it."""

    class Still(rules.SwingLaw):
        name = "still"

        def rate_mps(self, alpha_rate, lambda_m, rate_limit_mps):
            return 0.0 * alpha_rate

    monkeypatch.setitem(rules.CONTROL_LAWS, "swing", Still())  # the law the config names
    cfg = PUMPING.replace(time_limit_orbits=0.8)
    got = _batch(cfg)
    assert got.hold is None and got.status == rules.STATUS_TIME_LIMIT
    for name, fly in THROUGH_THE_BATCH:
        assert fly(cfg)["status"] == rules.STATUS_TIME_LIMIT, name


# ---------------------------------------------------------------------------------------------
# The sampled actors (mission.swing.SwingController, mission.release.ReleaseTrigger,
# mission.phases.MissionSequencer) keep their mission state in the one MissionMachine: change a
# sampled transition there and the sampled loop and the nodes follow (a latch, an arming or a
# phase kept in the actor itself would not).
SAMPLED = [("sampled loop", run_sampled_mission), ("nodes mission", _nodes_mission)]
UNARMED = PUMPING.replace(time_limit_orbits=0.75)  # released at 0.58 orbits if it arms
TRANSITIONS = [
    # (name, the machine's method made a no-op, config, what must become None)
    ("arming", "arm", UNARMED, "release"),
    ("hold latch", "latch_hold", PUMPING, "hold"),
    ("deployment stage", "stage_ends", DEPLOYING, "deployed"),
]


@pytest.mark.parametrize("integrator, fly", SAMPLED, ids=[n for n, _f in SAMPLED])
@pytest.mark.parametrize("name, method, cfg, record", TRANSITIONS,
                         ids=[t[0] for t in TRANSITIONS])
def test_the_sampled_actors_keep_their_state_in_the_machine(name, method, cfg, record,
                                                            integrator, fly, monkeypatch):
    from tether_deployer.mission.machine import MissionMachine

    base = _baseline(integrator, fly, cfg, lambda r: getattr(r, record))
    assert base is not None
    monkeypatch.setattr(MissionMachine, method, lambda self, *args, **kwargs: None)
    got = getattr(fly(cfg), record)
    assert got is None, f"{integrator} keeps its own {name}: {got}"


@pytest.mark.parametrize("integrator, fly", SAMPLED, ids=[n for n, _f in SAMPLED])
def test_the_aiming_composition_is_written_once(integrator, fly, monkeypatch):
    """mission.outcome.Aim.sample is how the sampled loop, the controller and the release logic
    compose the aiming rule with the phases (armed, hold): changed there (here: hold from the
    first state, never armed by it), all follow."""
    from tether_deployer.mission import outcome

    monkeypatch.setattr(outcome.Aim, "sample", lambda self, *args: (False, True))
    got = fly(UNARMED.replace(release_rule="perigee"))  # an aiming rule: Aim.sample is called
    assert got.hold is not None and got.hold["time_s"] == 0.0, integrator
    assert got.release is None and got.status == rules.STATUS_TIME_LIMIT, integrator
