"""A mission rebuilt from its bag: flight.simulate.MissionResult, and its summary (`report`).

The bag holds what the plant published (tether/state, one TetherState per plant step), the
separation, the reel commands and the mission configuration (bag.record: custom_data, else the
/tether_deployer/config message, else the MCAP Metadata record). The plant's own
record (flight.plant.PlantSimulator.result()) is made of the same samples: the state vector of
step k is (true anomaly, alpha, alpha_rate, reel length) for the reduced model and (true
anomaly, alpha, alpha_rate, length, length rate, reel length) for the full one, every value a
float64 field of TetherState; its time is k dt exactly as the plant computes it. So the result
below is the plant's, value for value:
  samples     every attached state up to the release step (a repeated state counted once);
  release     flight.simulate.release_record of the release step's state (lockstep: the step of
              the Separation's stamp; realtime: the last attached state), on the dynamics the
              config chose (core.fidelity.dynamics_for) with the mother's published orbit
              radius and true-anomaly rate; its radial rate, which TetherState lacks, is the
              orbit's (at exact gravity the plant's own differs from it by ~1e-11 m/s);
  hold        the state of the MODE_HOLD command that starts the hold that lasts
              (MissionMachine.hold_command: mission.swing.lasting_hold over the commands
              answering attached states; lockstep: its state_step);
  status      mission.rules' end conditions on the last state (OVER, TIME_LIMIT, REEL), else
              STATUS_INCOMPLETE; the records are kept by a mission.machine.MissionMachine;
  turning     the plant's own detector (PlantSimulator._detect_turning_point) over the samples;
  stage1, deployed  a deployment's phase changes, from the controller's own sequencer
              (core.deployment.MissionSequencer) run over the samples: what the controller
              decided on them (a controller restarted mid-deployment may have switched later).
summary() of it is then the mission's summary: for a lockstep mission it equals what the
mission printed (test/test_bag.py checks it).
"""

from __future__ import annotations

import math

import numpy as np

from ..core.config import MissionConfig
from ..core.fidelity import dynamics_for
from ..core.inertial import radial_rate_from_radii
from ..flight.simulate import MissionResult, release_record
from ..mission.librations import turning_point_between
from ..mission.machine import MissionMachine
from ..mission.phases import PHASE_BRAKE, PHASE_HANDOVER, MissionSequencer
from ..mission.rules import (
    OVER,
    REEL,
    STATUS_OVER_THE_TOP,
    STATUS_REEL_LIMIT,
    STATUS_TIME_LIMIT,
    TIME_LIMIT,
)
from ..mission.rules import STATUS_INCOMPLETE as STATUS_INCOMPLETE
from ..mission.separation import step_of_stamp
from .reader import Bag
from .record import mission_record

STATE_TYPE = "tether_deployer_msgs/msg/TetherState"
SEPARATION_TYPE = "tether_deployer_msgs/msg/Separation"
COMMAND_TYPE = "tether_deployer_msgs/msg/ReelCommand"
MODE_HOLD = 1


def _ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def load_config(bag: Bag, record: dict | None = None) -> MissionConfig:
    """The bag's MissionConfig (from bag.record.mission_record, or the record given)."""
    record = mission_record(bag) if record is None else record
    try:
        return MissionConfig(**record["config"])
    except (TypeError, ValueError) as exc:
        raise ValueError(f"bag {bag.path}: bad mission configuration: {exc}") from None


def mission_result(path) -> tuple[MissionResult, dict]:
    """(MissionResult, extras) of the mission in the bag at path. extras: 'config',
    'time_mode', 'states' (distinct steps recorded), 'missing_steps', 'separation' (dict or
    None), 'control_steps' (the last step recorded)."""
    with Bag(path) as bag:
        record = mission_record(bag)
        cfg = load_config(bag, record)
        time_mode = record["time_mode"]
        topics_by_type: dict[str, list[str]] = {}
        for name, (msgtype, _count) in bag.topics.items():
            topics_by_type.setdefault(msgtype, []).append(name)
        states: dict[int, object] = {}
        separation = None
        commands = []
        for topic, _t, msg in bag.messages(
                [n for t in (STATE_TYPE, SEPARATION_TYPE, COMMAND_TYPE)
                 for n in topics_by_type.get(t, [])]):
            msgtype = bag.topics[topic][0]
            if msgtype == STATE_TYPE:
                states.setdefault(int(msg.step), msg)
            elif msgtype == SEPARATION_TYPE and separation is None:
                separation = msg
            elif msgtype == COMMAND_TYPE:
                commands.append(msg)
        if not states:
            raise ValueError(f"bag {bag.path}: no {STATE_TYPE} messages")
    return replay(cfg, time_mode, states, separation, commands)


def replay(cfg: MissionConfig, time_mode: str, states: dict, separation, commands: list):
    """(MissionResult, extras) of a mission from its recorded messages: states {step:
    TetherState}, the first Separation (or None), the ReelCommands in order (mission_result
    reads them from a bag). The mission's rules (mission.rules, mission.machine) are replayed
    over them: the turning points, the hold that lasts over the commands, the release, the
    deployment's phases and the end status."""
    dt = 1.0 / cfg.control_rate_hz
    dyn = dynamics_for(cfg)  # the model and gravity the mission was flown on
    steps = sorted(states)
    attached = [k for k in steps if states[k].capsule_attached]
    release_step = None
    if separation is not None and attached:
        release_step = attached[-1]
        if time_mode == "lockstep":  # the plant releases at the state the stamp names
            k = step_of_stamp(_ns(separation.header.stamp), dt)
            if k is not None and k in states:
                release_step = k
    kept = [k for k in attached if release_step is None or k <= release_step]

    def t_of(k: int) -> float:
        return k * dt if k else 0.0

    def y_of(m) -> list[float]:
        if cfg.model == "reduced":
            return [m.true_anomaly_rad, m.alpha_rad, m.alpha_rate_rad_s, m.reel_length_m]
        return [m.true_anomaly_rad, m.alpha_rad, m.alpha_rate_rad_s, m.length_m,
                m.length_rate_mps, m.reel_length_m]

    rows = [states[k] for k in kept]
    y = np.array([y_of(m) for m in rows])
    machine = MissionMachine(cfg, reel=dyn.REEL, length_of=dyn.length)
    previous = None
    for k, m in zip(kept, rows, strict=True):
        sample = (t_of(k), m.alpha_rad, m.alpha_rate_rad_s, m.true_anomaly_rad, m.length_m)
        if previous is not None:
            point = turning_point_between(previous, sample)  # the plant's own detector
            if point is not None:
                machine.turning_point(point["time_s"], None, record=point)
        previous = sample

    release = None
    if release_step is not None:
        m = states[release_step]
        # the mother's R and theta_dot as the plant published them (exact gravity: its own, not
        # the linearised orbit's); its R_dot is not in TetherState: the orbit's, as the
        # release logic's Separation takes it (onboard.release_logic.separation_for)
        r_dot = cfg.orbit.kinematics(m.true_anomaly_rad)[1]
        if not getattr(dyn, "radial_rate_is_conic", True):  # issue 22: an inclined J2 mother
            near = [k for k in steps if abs(k - release_step) <= 2][:5]
            r_dot = radial_rate_from_radii([t_of(k) for k in near],
                                           [states[k].orbit_radius_m for k in near],
                                           t_of(release_step))
        kinematics = (m.orbit_radius_m, r_dot, m.true_anomaly_rate_rad_s)
        release = release_record(dyn, t_of(release_step), y_of(m), m.reel_rate_mps, kinematics)
        release["step"] = int(release_step)
        machine.release_at(release["time_s"], y_of(m), release)
        machine.cut_after(release["time_s"])

    step_of_ns = {_ns(states[s].header.stamp): s for s in kept}
    for command in commands:
        k = int(command.state_step) if time_mode == "lockstep" else None
        if k is None:  # realtime: the state the command was computed from, by its stamp
            k = step_of_ns.get(_ns(command.header.stamp))
        if k not in states or not states[k].capsule_attached or (release_step is not None
                                                                   and k > release_step):
            continue
        m = states[k]
        machine.hold_command(command.mode == MODE_HOLD, lambda k=k, m=m: {
            "time_s": t_of(k), "theta_rad": m.true_anomaly_rad,
            "amplitude_deg": math.degrees(m.amplitude_estimate_rad)})

    last = rows[-1]
    if OVER.reached(last.alpha_rad):
        machine.end(STATUS_OVER_THE_TOP)
    elif TIME_LIMIT.reached(t_of(kept[-1]), TIME_LIMIT.limit_s(cfg)):
        machine.end(STATUS_TIME_LIMIT)
    elif REEL.reached(last.reel_length_m, cfg.reel_length_min_m, cfg.reel_length_max_m):
        machine.end(STATUS_REEL_LIMIT)
    else:
        machine.end(STATUS_INCOMPLETE)  # the bag ends before any end of the mission
    status, hold, turning = machine.status, machine.hold, machine.turning_points
    reel = dyn.REEL
    result = MissionResult(
        config=cfg, model=cfg.model, status=status,
        time_s=np.array([t_of(k) for k in kept]), states=y,
        theta_rad=y[:, 0], alpha_rad=y[:, 1], alpha_rate_rad_s=y[:, 2],
        length_m=np.array([m.length_m for m in rows]), reel_length_m=y[:, reel],
        reel_rate_mps=np.array([m.reel_rate_mps for m in rows]),
        tension_n=np.array([m.tension_n for m in rows]),
        amplitude_rad=np.array([m.amplitude_estimate_rad for m in rows]),
        turning_points=turning, hold=hold, release=release)
    if cfg.deployment != "none":
        sequencer = MissionSequencer(cfg)
        for k, m in zip(kept, rows, strict=True):
            sequencer.command(t_of(k), m.reel_length_m, m.reel_rate_mps, m.alpha_rad,
                              m.alpha_rate_rad_s, m.length_m, m.length_rate_mps,
                              m.true_anomaly_rate_rad_s, m.orbit_radius_m,
                              m.amplitude_estimate_rad)
        result.stage1 = sequencer.record(PHASE_BRAKE)
        result.deployed = sequencer.record(PHASE_HANDOVER)
    extras = {
        "config": cfg, "time_mode": time_mode, "states": len(steps),
        "missing_steps": steps[-1] + 1 - len(steps), "control_steps": steps[-1],
        "separation": _separation_dict(separation),
    }
    return result, extras


def _separation_dict(msg) -> dict | None:
    if msg is None:
        return None
    p, v = msg.capsule_position_m, msg.capsule_velocity_mps
    return {"stamp_s": msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec,
            "true_anomaly_rad": msg.true_anomaly_rad, "alpha_rad": msg.alpha_rad,
            "alpha_rate_rad_s": msg.alpha_rate_rad_s, "length_m": msg.length_m,
            "amplitude_rad": msg.amplitude_rad, "delta_h_m": msg.delta_h_m,
            "perigee_radius_m": msg.perigee_radius_m,
            "perigee_altitude_m": msg.perigee_altitude_m,
            "capsule_position_m": [p.x, p.y, p.z], "capsule_velocity_mps": [v.x, v.y, v.z]}


def report(path, landing: bool = False) -> dict:
    """The summary of `simulate --json` / `mission --json` (MissionResult.summary()) from the
    bag alone, plus control_steps, separation, 'bag' (the path) and 'recording' (time mode, distinct
    states recorded, missing steps). landing: the release's landing in it too
    (mission.outcome.with_landing), as the CLI prints every summary (`report`)."""
    result, extras = mission_result(path)
    summary = result.summary()
    if landing:  # the CLI's summaries (simulate, mission, hil) carry the release's landing
        from ..mission.outcome import with_landing

        summary = with_landing(extras["config"], summary)
    summary.update({
        "control_steps": extras["control_steps"],
        "separation": extras["separation"],
        "bag": str(path),
        "recording": {"time_mode": extras["time_mode"], "states": extras["states"],
                      "missing_steps": extras["missing_steps"]},
    })
    return summary
