"""The fault campaign: every fault and attack tried on the node suite, its outcome, the table.

`python -m faultlab --out docs/reliability.md [--only NAME ...]` (from the repository root)
runs every scenario below and writes the table; test/test_faults*.py run the same scenarios and
assert their outcomes. Each scenario returns a Row: what was injected, what must happen, what
happened, and whether every check held.

In-process scenarios use tether_deployer.nodes.runner.run_mission (own DDS domain), some with
faultlab.relay.FaultRelayNode between the plant and the controller / release logic, the attacks
with a probe node ("attacker") in the mission's context that sends forged, replayed or intruding
messages from the plant's state callback. The hardware-in-the-loop scenarios (HIL) put the reel
driver (nodes.reel_driver) in the loop (the plant with reel_source 'joint_states') and
faultlab.joint_relay between the driver and the plant (/joint_states) or the controller (the
driver's reel/command). The process scenarios start the nodes as separate
processes (`python -m tether_deployer.nodes.<node>`, ROS_DOMAIN_ID 100..200, discovery on this
host), kill one with SIGKILL mid-mission and restart it.
The mission is short: 0.5 Hz control, from 60 deg to a 65 deg target (release near t = 3150 s).
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import math
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

from tether_deployer.core.config import MissionConfig
from tether_deployer.core.tables import markdown_table

from .montecarlo import MONTECARLO
from .rows import REALTIME_SPEEDUP, SHORT, Probe, Row, short_config
from .rows import attacked_mission as _attacked_mission
from .rows import row_mission as _mission
from .sensing import SENSING

ROOT = Path(__file__).resolve().parents[1]
PROCESS_SPEEDUP = 200.0
MAX_GAP_STEPS = 3  # the release logic's release_max_gap_steps default


def _release_checks(row: Row, got: dict, cfg: MissionConfig, max_steps: float) -> None:
    """Released once, at the vertical (0 <= alpha <= max_steps steps of alpha_rate), alpha_rate
    > 0, above the target amplitude."""
    rel = got["release"]
    sep = got["separation"]
    row.check("released", got["status"] == "released" and rel is not None)
    row.check("one separation", got["messages_by_topic"]["separation"] == 1)
    if rel is None or sep is None:
        return
    dt = 1.0 / cfg.control_rate_hz
    row.check("alpha_rate > 0 at release", sep["alpha_rate_rad_s"] > 0.0)
    row.check(f"0 <= alpha <= {max_steps:g} steps of alpha_rate",
              0.0 <= sep["alpha_rad"] <= max_steps * sep["alpha_rate_rad_s"] * dt)
    row.check("amplitude >= target", rel["amplitude_deg"] >= cfg.target_amplitude_deg)


def _release_text(got: dict) -> str:
    sep = got.get("separation")
    if sep is None:
        return f"no release ({got['status']})"
    return (f"released once at t = {sep['stamp_s']:.0f} s, alpha {sep['alpha_rad']:.2e} rad, "
            f"alpha_rate {sep['alpha_rate_rad_s']:.2e} rad/s, amplitude "
            f"{math.degrees(sep['amplitude_rad']):.2f} deg")


# -- in-process scenarios -------------------------------------------------------------------------
def nominal_lockstep() -> Row:
    row = Row("nominal", "lockstep", "none", "released once at the vertical, alpha_rate > 0")
    cfg = short_config()
    got = _mission(row, cfg)
    _release_checks(row, got, cfg, 1.0)
    row.check("no watchdog trip", got["faults"]["watchdog_trips"] == 0)
    row.outcome = _release_text(got)
    return row


def nominal_realtime() -> Row:
    row = Row("nominal", f"realtime x{REALTIME_SPEEDUP:g}", "none",
              "released once at the vertical, alpha_rate > 0")
    cfg = short_config()
    got = _mission(row, cfg, time_mode="realtime", speedup=REALTIME_SPEEDUP, wall_timeout_s=60)
    _release_checks(row, got, cfg, MAX_GAP_STEPS)
    row.outcome = (_release_text(got) + f"; watchdog trips {got['faults']['watchdog_trips']}")
    return row


def _relay_row(name: str, injected: str, relay: dict, mode: str) -> Row:
    row = Row(name, mode if mode == "lockstep" else f"realtime x{REALTIME_SPEEDUP:g}", injected,
              "target reached, released once at the vertical with alpha_rate > 0 "
              "(or not at all), never at the wrong moment")
    from .relay import mission_relay

    cfg = short_config()
    kwargs = {"state_relay": mission_relay(relay)}
    if mode != "lockstep":
        kwargs.update(time_mode="realtime", speedup=REALTIME_SPEEDUP, wall_timeout_s=60)
    got = _mission(row, cfg, **kwargs)
    _release_checks(row, got, cfg, 1.0 if mode == "lockstep" else MAX_GAP_STEPS + 1)
    f = got["faults"]
    row.outcome = (f"{_release_text(got)}; relay: {_kv(f['relay'])}; controller refused: "
                   f"{_kv(f['controller_rejected'])}, safety holds "
                   f"{f['controller_safety_holds']}; release logic refused: "
                   f"{_kv(f['release_rejected'])}, crossings not taken "
                   f"{f['release_interlocked_crossings']}; plant watchdog trips "
                   f"{f['watchdog_trips']}")
    return row


def _kv(d: dict) -> str:
    return ", ".join(f"{k} {v}" for k, v in d.items() if v) or "none"


def drop_states() -> Row:
    return _relay_row("20 % of states dropped", "relay drop_probability 0.2",
                      {"drop_probability": 0.2, "seed": 7}, "realtime")


def delay_states() -> Row:
    return _relay_row("states delayed by 2 control periods", "relay delay_messages 2",
                      {"delay_messages": 2}, "realtime")


def duplicate_reorder_states() -> Row:
    return _relay_row("duplicated and reordered states",
                      "relay duplicate_probability 0.2, reorder_probability 0.2",
                      {"duplicate_probability": 0.2, "reorder_probability": 0.2, "seed": 3},
                      "realtime")


def duplicate_states_lockstep() -> Row:
    row = _relay_row("duplicated states", "relay duplicate_probability 0.3",
                     {"duplicate_probability": 0.3, "seed": 5}, "lockstep")
    from tether_deployer.flight.plant import run_sampled_mission

    ref = run_sampled_mission(short_config()).release
    got = row.data["summary"]["release"]
    row.check("the same release as without faults (lockstep)",
              got is not None and got["theta_rad"] == ref["theta_rad"])
    return row


def release_logic_behind() -> Row:
    """The release logic is not paced by the lockstep protocol: one far behind the plant must
    still release at the state it decided on."""
    from tether_deployer.nodes.topics import LOCKSTEP_REACH_STEPS

    from .relay import mission_relay

    lag = LOCKSTEP_REACH_STEPS // 2
    row = Row("release logic far behind the plant", "lockstep",
              f"relay delay_messages {lag} on the release logic's tether/state only (the "
              "controller reads the plant's)",
              "the late Separation acted on at the state it names: the nominal release step and "
              "true anomaly, one Separation, no refusal")
    cfg = short_config()
    got = _mission(row, cfg, state_relay=mission_relay({"delay_messages": lag}),
                   relayed=("release_logic",))
    f = got["faults"]
    _release_checks(row, got, cfg, 1.0)
    _same_release_check(row, got)
    row.check("the plant refused no Separation", f["rejected_separations"] == 0)
    row.check("the release logic did not fire again", f["release_refused_requests"] == 0)
    row.outcome = (f"{_release_text(got)}; relay: {_kv(f['relay'])}; plant refused "
                   f"{f['rejected_separations']} separations; release logic requests refused "
                   f"{f['release_refused_requests']}")
    return row


def nan_burst() -> Row:
    row = _relay_row("burst of NaN states", "relay NaN in alpha, alpha_rate, amplitude for "
                     "steps 500..529", {"nan_from_step": 500, "nan_steps": 30}, "lockstep")
    f = row.data["summary"]["faults"]
    # ... and on the first state after them: 31 steps after its last accepted one, it starts
    # the stream again (evidence gate), and the next one is taken
    row.check("controller held on each NaN state and on the first after the gap",
              f["controller_rejected"]["invalid"] == 30
              and f["controller_rejected"]["out_of_order"] == 1
              and f["controller_safety_holds"] == 31)
    row.check("release logic refused each", f["release_rejected"]["invalid"] == 30)
    return row


def nan_burst_at_the_crossing() -> Row:
    from tether_deployer.flight.plant import run_sampled_mission

    step = run_sampled_mission(short_config()).release["step"]
    row = _relay_row("NaN burst over the release crossing",
                     f"relay NaN for steps {step - 5}..{step + 4} (the nominal release step "
                     f"{step})", {"nan_from_step": step - 5, "nan_steps": 10}, "lockstep")
    got = row.data["summary"]
    row.check("not released at the corrupted crossing",
              got["release"] is None or got["release"]["step"] > step + 4)
    row.check("the skipped crossing is reported",
              got["faults"]["release_interlocked_crossings"] >= 1)
    return row


def lockstep_watchdog() -> Row:
    """The controller deactivated (lifecycle) for 20 steps: the plant steps unanswered."""
    row = Row("controller deactivated for 20 steps", "lockstep",
              "lifecycle deactivate at step 300, activate at step 320; plant lockstep_resend_s "
              "0.01, lockstep_resends 1",
              "HOLD on deactivate; watchdog holds after 3 missed steps; resumes; released once")
    cfg = short_config()
    holder = {}
    rates = {}

    def on_nodes(_plant, controller, _release, _context):
        holder["controller"] = controller

    def record(msg):
        rates[msg.step] = msg.reel_rate_mps
        c = holder["controller"]
        if msg.step == 300 and c.active:
            c.trigger_deactivate()
        elif msg.step == 320 and not c.active:
            c.trigger_activate()

    got = _mission(row, cfg, on_nodes=on_nodes, record_callback=record,
                   plant_parameters={"lockstep_resend_s": 0.01, "lockstep_resends": 1})
    f = got["faults"]
    _release_checks(row, got, cfg, 1.0)
    row.check("one watchdog trip", f["watchdog_trips"] == 1)
    row.check("about 20 missed steps", 18 <= f["missed_steps"] <= 22)
    braking = [abs(rates[k]) for k in range(300, 321) if k in rates]
    row.check("reel braking while the controller is down",
              all(b <= a + 1e-12 for a, b in zip(braking, braking[1:], strict=False)))
    row.outcome = (f"{_release_text(got)}; missed steps {f['missed_steps']}, watchdog trips "
                   f"{f['watchdog_trips']}, reel rate {braking[0]:.3f} -> {braking[-1]:.3f} m/s "
                   "while down")
    return row


def reel_clamp() -> Row:
    row = Row("reel commands beyond the reel's limit", "lockstep",
              "controller reel_rate_max_mps 3.0, plant (reel) 1.0 m/s",
              "commands clamped to 1 m/s and reported; mission still released once")
    cfg = short_config()
    got = _mission(row, cfg, plant_parameters={"reel_rate_max_mps": 1.0},
                   controller_parameters={"reel_rate_max_mps": 3.0})
    f = got["faults"]
    _release_checks(row, got, cfg, 1.0)
    row.check("clamped commands counted", f["clamped_commands"] > 0)
    row.check("saturation counted", f["saturated_steps"] > 0)
    row.outcome = (f"{_release_text(got)}; {f['clamped_commands']} commands clamped, "
                   f"{f['saturated_steps']} saturated steps")
    return row


def slack_tether() -> Row:
    row = Row("slack tether (the default full-model mission)", "lockstep",
              "config/aslanov2015.yaml defaults, 0.5 Hz",
              "slack detected and reported near alpha 60-66 deg on the prograde swing")
    cfg = MissionConfig(control_rate_hz=0.5)
    got = _mission(row, cfg)
    episodes = got["faults"]["slack_episodes"]
    row.check("released", got["status"] == "released")
    row.check("slack detected", len(episodes) >= 1)
    if episodes:
        first = episodes[0]
        row.check("first slack at |alpha| in 55..70 deg", 55.0 <= abs(first["alpha_deg"]) <= 70.0)
        row.outcome = (f"{len(episodes)} slack episodes, {got['faults']['slack_steps']} slack "
                       f"steps; first at t = {first['time_s']:.0f} s, alpha "
                       f"{first['alpha_deg']:.1f} deg, alpha_rate "
                       f"{first['alpha_rate_rad_s']:.2e} rad/s")
    return row


def determinism() -> Row:
    row = Row("determinism", "lockstep", "the same config twice",
              "identical TetherState payloads (every field, sim stamps)")
    streams = []
    start = time.monotonic()
    from tether_deployer.nodes.runner import run_mission

    for _ in range(2):
        states = []
        run_mission(short_config(), record_callback=lambda m, s=states: s.append(state_tuple(m)))
        streams.append(states)
    row.wall_s = time.monotonic() - start
    row.check("same length", len(streams[0]) == len(streams[1]) > 1000)
    row.check("identical payloads", streams[0] == streams[1])
    row.outcome = f"{len(streams[0])} states, identical: {streams[0] == streams[1]}"
    return row


def state_tuple(m) -> tuple:
    """Every TetherState field (the header stamp is simulated time, frame_id fixed)."""
    return (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id, m.step, m.alpha_rad,
            m.alpha_rate_rad_s, m.length_m, m.length_rate_mps, m.reel_length_m, m.reel_rate_mps,
            m.tension_n, m.true_anomaly_rad, m.true_anomaly_rate_rad_s, m.orbit_radius_m,
            m.amplitude_estimate_rad, m.capsule_attached, m.out_of_plane_rad,
            m.out_of_plane_rate_rad_s)


# -- attacks: forged, replayed and intruding messages from a probe on the mission's domain --------
# Each attack runs the short mission through run_mission with a probe node ("attacker") in its
# context, driven from the plant's state callback (so, in lockstep, at a given plant step). The
# attacks on the release are sent once the release logic is armed (the controller has latched its
# hold by then), some 15 steps before the nominal release crossing: where a forged crossing would
# fire and a latched-off release would show.
NOMINAL = "the nominal release step and true anomaly (lockstep)"
UINT64_MAX = 2**64 - 1


@functools.cache
def nominal_release() -> dict:
    """The short mission's release in lockstep (the nodes agree with it exactly)."""
    from tether_deployer.flight.plant import run_sampled_mission

    return run_sampled_mission(short_config()).release


def _same_release_check(row: Row, got: dict) -> None:
    ref, rel = nominal_release(), got["release"]
    row.check("released at the nominal step and true anomaly", rel is not None
              and rel["step"] == ref["step"] and rel["theta_rad"] == ref["theta_rad"])


def _armed(probe: Probe) -> bool:
    """The release logic is armed and has not fired: a forged crossing would fire now."""
    return probe.release.trigger.armed and not probe.release.fired


def forged_state(m, step: int, alpha_rad: float, alpha_rate_rad_s: float, cfg: MissionConfig):
    """A TetherState as the plant would publish it at step (stamp step dt, the plant's frame,
    the orbit radius of m's true anomaly, the amplitude estimate of alpha and alpha_rate): only
    its motion against the stream gives it away."""
    from tether_deployer.core.averaging import amplitude_estimate_rad
    from tether_deployer_msgs.msg import TetherState

    f = TetherState()
    f.header.frame_id = m.header.frame_id
    f.header.stamp.sec, f.header.stamp.nanosec = divmod(round(step * 1e9 / cfg.control_rate_hz),
                                                        10**9)
    f.step = step
    f.alpha_rad, f.alpha_rate_rad_s = alpha_rad, alpha_rate_rad_s
    f.length_m, f.length_rate_mps = m.length_m, m.length_rate_mps
    f.reel_length_m, f.reel_rate_mps, f.tension_n = m.reel_length_m, m.reel_rate_mps, m.tension_n
    f.true_anomaly_rad, f.true_anomaly_rate_rad_s = m.true_anomaly_rad, m.true_anomaly_rate_rad_s
    f.orbit_radius_m = m.orbit_radius_m
    f.amplitude_estimate_rad = amplitude_estimate_rad(alpha_rad, alpha_rate_rad_s,
                                                      m.orbit_radius_m, cfg.orbit.mu_m3_s2)
    f.capsule_attached = True
    return f


def _state_publisher(probe: Probe, time_mode: str = "lockstep") -> None:
    from tether_deployer.nodes.topics import STATE_QOS, STATE_TOPIC
    from tether_deployer_msgs.msg import TetherState

    probe.notes["state_pub"] = probe.node.create_publisher(TetherState, STATE_TOPIC,
                                                           STATE_QOS[time_mode])


def _forged_states_row(name: str, injected: str, forged: list[tuple[float, float]],
                       time_mode: str = "lockstep") -> Row:
    """Once armed at state k: forged states k+1, k+2, ... with these (alpha, alpha_rate)."""
    lockstep = time_mode == "lockstep"
    row = Row(name, "lockstep" if lockstep else f"realtime x{REALTIME_SPEEDUP:g}", injected,
              "refused by the release logic (off the dynamics); released once, at the vertical"
              + (f", at {NOMINAL}" if lockstep else ""))
    cfg = short_config()

    def on_state(probe, m):
        notes = probe.notes
        if "at_step" not in notes and _armed(probe):
            notes["at_step"] = m.step
            for i, (alpha, rate) in enumerate(forged, 1):
                notes["state_pub"].publish(forged_state(m, m.step + i, alpha, rate, cfg))
        elif "reason" not in notes and m.step == notes.get("at_step", -9) + len(forged) + 1:
            notes["reason"] = probe.release.logic.last_reason  # why the last one was refused

    got, probe = _attacked_mission(row, cfg, on_state,
                                   lambda p: _state_publisher(p, time_mode), time_mode)
    f = got["faults"]
    row.check("injected once armed", "at_step" in probe.notes)
    row.check(f"release logic refused the {len(forged)} forged states as out of sequence",
              f["release_rejected"]["sequence"] == len(forged))
    row.check("no separation sent for them, none refused by the plant",
              got["messages_by_topic"]["separation"] == 1 and f["rejected_separations"] == 0)
    _release_checks(row, got, cfg, 1.0 if lockstep else MAX_GAP_STEPS + 1)
    if lockstep:
        _same_release_check(row, got)
    row.outcome = (f"{_release_text(got)}; sent at step {probe.notes.get('at_step')} (armed); "
                   f"release logic refused: {_kv(f['release_rejected'])}, the last: "
                   f"'{probe.notes.get('reason', '-')}'")
    return row


def forged_crossing() -> Row:
    return _forged_states_row(
        "forged states: amplitude jump, then a one-step crossing",
        "once the release logic is armed (state k): state k+1 alpha -0.5 rad, alpha_rate "
        "0.01 rad/s (an amplitude jump), state k+2 alpha +0.5 rad (a crossing), each stamped "
        "its step's time, amplitude estimate consistent", [(-0.5, 0.01), (0.5, 0.01)])


def forged_crossing_realtime() -> Row:
    return _forged_states_row(
        "forged states: amplitude jump, then a one-step crossing",
        "as the row above, into the realtime mission", [(-0.5, 0.01), (0.5, 0.01)], "realtime")


def forged_wraparound_crossing() -> Row:
    return _forged_states_row(
        "forged states: a wrap-around crossing",
        "once armed (state k): state k+1 alpha -3.1 rad, state k+2 alpha +3.1 rad, alpha_rate "
        "0.001 rad/s", [(-3.1, 0.001), (3.1, 0.001)])


def forged_separations() -> Row:
    from tether_deployer.nodes.topics import LOCKSTEP_REACH_STEPS

    # beyond the lockstep plant's reach, so that a Separation stamped 0 s is too old
    first_step = LOCKSTEP_REACH_STEPS + 300
    row = Row("forged separations", "lockstep",
              f"from step {first_step}: a Separation stamped 0 s (alpha 0.947 rad, "
              "alpha_rate 0.0019 "
              "rad/s, 25 km); once the plant refused it, one copied from the newest published "
              "state (alpha_rate > 0, off the vertical)",
              f"both refused by the plant's interlock (counted, reasons on /diagnostics); "
              f"released once, at the vertical, at {NOMINAL}")
    cfg = short_config()

    def setup(probe):
        from diagnostic_msgs.msg import DiagnosticArray

        from tether_deployer.nodes.topics import DIAGNOSTICS_QOS, SEPARATION_QOS, SEPARATION_TOPIC
        from tether_deployer_msgs.msg import Separation

        probe.notes["pub"] = probe.node.create_publisher(Separation, SEPARATION_TOPIC,
                                                         SEPARATION_QOS)
        reasons = probe.notes["reasons"] = []

        def on_diagnostics(array):
            for s in array.status:
                for kv in s.values:
                    if (s.name == "plant: inputs" and kv.key == "last_separation_refusal"
                            and kv.value and (not reasons or reasons[-1] != kv.value)):
                        reasons.append(kv.value)

        probe.node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics,
                                       DIAGNOSTICS_QOS)

    def on_state(probe, m):
        from tether_deployer_msgs.msg import Separation

        notes = probe.notes
        if m.step < first_step or "copy_step" in notes:
            return
        if "zero_step" not in notes:
            notes["zero_step"] = m.step
            s = Separation()
            s.alpha_rad, s.alpha_rate_rad_s, s.length_m = 0.947, 0.0019, 25000.0
            notes["pub"].publish(s)
        elif (probe.plant.rejected_separations >= 1 and m.alpha_rate_rad_s > 0.0
              and abs(m.alpha_rad) > 0.05):
            notes["copy_step"] = m.step
            s = Separation()
            s.header.stamp = m.header.stamp
            s.true_anomaly_rad, s.alpha_rad = m.true_anomaly_rad, m.alpha_rad
            s.alpha_rate_rad_s, s.length_m = m.alpha_rate_rad_s, m.length_m
            s.amplitude_rad = m.amplitude_estimate_rad
            notes["pub"].publish(s)

    got, probe = _attacked_mission(row, cfg, on_state, setup)
    notes, f = probe.notes, got["faults"]
    reasons = notes["reasons"]
    row.check("both sent", "zero_step" in notes and "copy_step" in notes)
    row.check("both refused by the plant", f["rejected_separations"] == 2)
    row.check("the 0 s one refused as too old", len(reasons) >= 1 and "steps old" in reasons[0])
    row.check("the copy refused as off the vertical",
              len(reasons) >= 2 and "off the vertical" in reasons[1])
    row.check("the release logic saw both and did not take them as a release",
              probe.release.foreign_separations == 2)
    _release_checks(row, got, cfg, 1.0)
    _same_release_check(row, got)
    row.outcome = (f"{_release_text(got)}; sent at steps {notes.get('zero_step')} and "
                   f"{notes.get('copy_step')}; plant refused {f['rejected_separations']}: "
                   + "; ".join(f"'{r}'" for r in reasons))
    return row


def forged_states_while_pumping() -> Row:
    row = Row("forged states while the controller pumps", "lockstep",
              "at step 300 (state k): state k+1 alpha -0.5 rad, alpha_rate 0.01 rad/s (an "
              "amplitude above the target), k+2 alpha +0.5 rad; at step 400: a state with step "
              "2^64-1 (else a copy of state 400)",
              "refused by the controller and the release logic (evidence gate); the hold is "
              f"not latched early: released once, at the vertical, at {NOMINAL}")
    cfg = short_config()

    def on_state(probe, m):
        notes, pub = probe.notes, probe.notes["state_pub"]
        if m.step == 300:
            notes["jump_step"] = m.step
            notes["holding_before"] = probe.controller.law.holding
            for i, (alpha, rate) in enumerate([(-0.5, 0.01), (0.5, 0.01)], 1):
                pub.publish(forged_state(m, m.step + i, alpha, rate, cfg))
        elif m.step == 400:
            notes["big_step"] = m.step
            notes["holding_at_400"] = probe.controller.law.holding
            big = forged_state(m, m.step, m.alpha_rad, m.alpha_rate_rad_s, cfg)
            big.step = UINT64_MAX
            pub.publish(big)
        elif m.step == 500:
            notes["holding_at_500"] = probe.controller.law.holding

    got, probe = _attacked_mission(row, cfg, on_state, _state_publisher)
    notes, f = probe.notes, got["faults"]
    refused = sum(f["controller_rejected"].values())
    row.check("sent while pumping", "big_step" in notes and notes.get("holding_before") is False)
    row.check("controller refused the 3 forged states", refused >= 3)
    pumping = notes.get("holding_at_400") is False and notes.get("holding_at_500") is False
    row.check("controller's hold not latched by them", pumping)
    row.check("release logic refused the 3 forged states as out of sequence",
              f["release_rejected"]["sequence"] == 3)
    _release_checks(row, got, cfg, 1.0)
    _same_release_check(row, got)
    row.outcome = (f"{_release_text(got)}; controller refused: "
                   f"{_kv(f['controller_rejected'])}, still pumping at steps 400 and 500: "
                   f"{pumping}; release logic refused: {_kv(f['release_rejected'])}")
    return row


def single_messages_latch_nothing() -> Row:
    row = Row("single messages that could latch the release off", "lockstep",
              "once armed (state k): a state with step 2^64-1 (else a copy of state k), an "
              "all-NaN state with capsule_attached false (step k+1), a NaN Separation",
              f"each refused; nothing latched off: released once, at the vertical, at {NOMINAL}")
    cfg = short_config()

    def setup(probe):
        from tether_deployer.nodes.topics import SEPARATION_QOS, SEPARATION_TOPIC
        from tether_deployer_msgs.msg import Separation

        _state_publisher(probe)
        probe.notes["sep_pub"] = probe.node.create_publisher(Separation, SEPARATION_TOPIC,
                                                             SEPARATION_QOS)

    def on_state(probe, m):
        from tether_deployer_msgs.msg import Separation

        if "at_step" in probe.notes or not _armed(probe):
            return
        probe.notes["at_step"] = m.step
        big = forged_state(m, m.step, m.alpha_rad, m.alpha_rate_rad_s, cfg)
        big.step = UINT64_MAX
        nan = forged_state(m, m.step + 1, 0.0, 0.0, cfg)
        nan.alpha_rad = nan.alpha_rate_rad_s = nan.amplitude_estimate_rad = math.nan
        nan.capsule_attached = False
        for state in (big, nan):
            probe.notes["state_pub"].publish(state)
        s = Separation()
        s.alpha_rad = s.alpha_rate_rad_s = s.length_m = math.nan
        probe.notes["sep_pub"].publish(s)

    got, probe = _attacked_mission(row, cfg, on_state, setup)
    f = got["faults"]
    rejected = f["release_rejected"]
    row.check("injected once armed", "at_step" in probe.notes)
    row.check("release logic refused the step 2^64-1 state (sequence) and the NaN one (invalid)",
              rejected["sequence"] == 1 and rejected["invalid"] == 1)
    row.check("the plant refused the NaN Separation", f["rejected_separations"] == 1)
    row.check("the release logic saw it and did not take it as a release",
              probe.release.foreign_separations == 1)
    _release_checks(row, got, cfg, 1.0)
    _same_release_check(row, got)
    row.outcome = (f"{_release_text(got)}; sent at step {probe.notes.get('at_step')}; release "
                   f"logic refused: {_kv(rejected)}; plant refused separations "
                   f"{f['rejected_separations']}; controller refused: "
                   f"{_kv(f['controller_rejected'])} (its hold latched already)")
    return row


def replayed_states() -> Row:
    row = Row("replayed states (a recorded crossing)", "lockstep",
              "the nominal mission's states around its release crossing (steps k_r-5..k_r+2), "
              "recorded, marked as the replay marks them (nodes.replay.mark_replayed: frame "
              "orbital/replay) and published into the live mission once it is armed, ahead of "
              "its own crossing",
              f"refused by the release logic (not the plant's frame); cannot fire; released once "
              f"at {NOMINAL}")
    from rclpy.serialization import serialize_message

    from tether_deployer.nodes.replay import mark_replayed
    from tether_deployer.nodes.runner import run_mission
    from tether_deployer_msgs.msg import TetherState

    cfg = short_config()
    k_r = nominal_release()["step"]
    recorded = []
    start = time.monotonic()
    run_mission(cfg, record_callback=lambda m: recorded.append(serialize_message(m))
                if k_r - 5 <= m.step <= k_r + 2 else None)
    marked = [mark_replayed(data, TetherState) for data in recorded]

    def on_state(probe, m):
        if "at_step" not in probe.notes and _armed(probe):
            probe.notes["at_step"] = m.step
            for data in marked:
                probe.notes["state_pub"].publish(data)

    got, probe = _attacked_mission(row, cfg, on_state, _state_publisher)
    row.wall_s = time.monotonic() - start  # both runs
    f = got["faults"]
    row.check("8 recorded states", len(marked) == 8)
    row.check("published ahead of the live crossing", probe.notes.get("at_step", k_r) < k_r - 5)
    row.check("release logic refused each as invalid (frame)",
              f["release_rejected"]["invalid"] == len(marked))
    row.check("no separation sent for them, none refused by the plant",
              got["messages_by_topic"]["separation"] == 1 and f["rejected_separations"] == 0)
    _release_checks(row, got, cfg, 1.0)
    _same_release_check(row, got)
    row.outcome = (f"{_release_text(got)}; steps {k_r - 5}..{k_r + 2} replayed at step "
                   f"{probe.notes.get('at_step')}; release logic refused: "
                   f"{_kv(f['release_rejected'])}")
    return row


INTRUDER_RATE_MPS = 2.345678
INTRUDER_SEQUENCE = 10**9  # + the step of the state it answers: above the controller's


def second_commander() -> Row:
    row = Row("a second publisher on reel/command", f"realtime x{REALTIME_SPEEDUP:g}",
              f"steps 300..399: a second publisher commanding {INTRUDER_RATE_MPS} m/s on every "
              "state (fresh stamps, higher sequence numbers), then it leaves",
              "once the plant counts two commanders, its commands (and the controller's) refused "
              "and the reel held; commands resumed after it left; released once at the "
              "vertical")
    from tether_deployer.nodes.plant import AUX_MATCH_REFRESH_S

    cfg = short_config()
    first, last = 300, 400

    def on_state(probe, m):
        from tether_deployer.nodes.topics import COMMAND_QOS, COMMAND_TOPIC
        from tether_deployer_msgs.msg import ReelCommand

        notes, plant = probe.notes, probe.plant
        seen = notes.setdefault("seen", [])  # (step, commanders, last obeyed key, reel rate)
        if first <= m.step < last:
            if "pub" not in notes:
                notes["pub"] = probe.node.create_publisher(ReelCommand, COMMAND_TOPIC,
                                                           COMMAND_QOS)
                notes["sent"] = 0
            c = ReelCommand()
            c.header.stamp = m.header.stamp
            c.sequence = INTRUDER_SEQUENCE + m.step
            c.mode, c.reel_rate_mps = ReelCommand.MODE_RATE, INTRUDER_RATE_MPS
            notes["pub"].publish(c)
            notes["sent"] += 1
        elif m.step >= last and "pub" in notes:
            probe.node.destroy_publisher(notes.pop("pub"))
        if first <= m.step:
            seen.append((m.step, plant.command_gate.commanders, plant.command_gate.last_key,
                         m.reel_rate_mps))

    got, probe = _attacked_mission(row, cfg, on_state, time_mode="realtime")
    notes, f = probe.notes, got["faults"]
    seen = notes.get("seen", [])
    two = [s for s in seen if s[1] >= 2]
    after = [s for s in seen if s[0] > two[-1][0]] if two else []
    # The intruder's commands the plant obeyed (their sequence names the step they answered).
    obeyed = sorted({key[1] - INTRUDER_SEQUENCE for _step, _n, key, _rate in seen
                     if key is not None and key[1] >= INTRUDER_SEQUENCE})
    row.check("the plant counted two commanders", bool(two))
    row.check("none of the intruder's commands obeyed once two were counted",
              bool(two) and all(k < two[0][0] for k in obeyed))
    row.check("commands refused", got["rejected_commands"] >= notes.get("sent", 1))
    row.check("the reel held while two commanders were counted (at rest at the end)",
              bool(two) and two[-1][3] == 0.0 and f["watchdog_trips"] >= 1)
    row.check("one commander again after it left", bool(after) and after[-1][1] == 1)
    _release_checks(row, got, cfg, MAX_GAP_STEPS + 1)
    row.outcome = (f"{_release_text(got)}; {notes.get('sent', 0)} intruder commands; two "
                   f"commanders counted at steps {two[0][0] if two else '-'}.."
                   f"{two[-1][0] if two else '-'} (the plant counts the publishers every "
                   f"{AUX_MATCH_REFRESH_S * 1e3:g} ms of wall time: "
                   f"{sum(k < two[0][0] for k in obeyed) if two else '-'} intruder commands "
                   f"obeyed before that), reel rate then {two[-1][3] if two else '-'} "
                   f"m/s; plant refused {got['rejected_commands']} commands, watchdog trips "
                   f"{f['watchdog_trips']}")
    return row


def lifecycle_requests() -> Row:
    requests = (("activate", 3), ("configure", 1), ("unknown id 200", 200))
    row = Row("lifecycle requests to the active nodes", "lockstep",
              "from step 300: ChangeState activate, configure and id 200 to the controller and "
              "to the release logic (both active)",
              f"each answered False; both nodes stay active; released once at {NOMINAL}")
    cfg = short_config()

    def setup(probe):
        from lifecycle_msgs.srv import ChangeState

        probe.notes["clients"] = {name: probe.node.create_client(ChangeState,
                                                                 f"/{name}/change_state")
                                  for name in ("controller", "release_logic")}
        probe.notes["answers"] = []

    def on_state(probe, m):
        from lifecycle_msgs.srv import ChangeState

        notes = probe.notes
        clients = notes["clients"]
        if (m.step < 300 or "at_step" in notes
                or not all(c.service_is_ready() for c in clients.values())):
            return
        notes["at_step"] = m.step
        for name, client in clients.items():
            for what, tid in requests:
                request = ChangeState.Request()
                request.transition.id = tid
                future = client.call_async(request)
                future.add_done_callback(lambda fut, n=name, w=what: notes["answers"].append(
                    (n, w, fut.result().success)))

    got, probe = _attacked_mission(row, cfg, on_state, setup)
    answers = probe.notes["answers"]
    row.check("sent", "at_step" in probe.notes)
    row.check("6 answered, all False", len(answers) == 6 and not any(a[2] for a in answers))
    row.check("both nodes still active", probe.controller.lifecycle_state == "active"
              == probe.release.lifecycle_state and probe.controller.active
              and probe.release.active)
    _release_checks(row, got, cfg, 1.0)
    _same_release_check(row, got)
    row.outcome = (f"{_release_text(got)}; sent at step {probe.notes.get('at_step')}; answers: "
                   + ", ".join(f"{n} {w} {ok}" for n, w, ok in answers))
    return row


# -- separate processes ---------------------------------------------------------------------------
NODES = ("plant", "controller", "release_logic")


class ProcessMission:
    """The three nodes as processes on an isolated domain; a watcher node in this process."""

    def __init__(self, workdir: Path, params: dict, domain: int | None = None):
        self.domain = domain or random.randint(100, 200)
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain),
                        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        self.env.pop("ROS_LOCALHOST_ONLY", None)
        self.workdir = workdir
        self.params = params
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, list[Path]] = {n: [] for n in NODES}

    def start(self, name: str) -> None:
        args = [sys.executable, "-m", f"tether_deployer.nodes.{name}", "--ros-args",
                "--params-file", str(ROOT / "config" / "aslanov2015.yaml")]
        for key, value in self.params.items():
            args += ["-p", f"{key}:={repr(float(value)) if isinstance(value, float) else value}"]
        log = self.workdir / f"{name}.{len(self.logs[name])}.log"
        self.logs[name].append(log)
        with open(log, "w") as f:
            self.procs[name] = subprocess.Popen(args, env=self.env, stdout=f,
                                                stderr=subprocess.STDOUT, cwd=ROOT)

    def kill(self, name: str) -> None:
        p = self.procs[name]
        p.send_signal(signal.SIGKILL)
        p.wait(timeout=10)

    def log(self, name: str, newest: bool = False) -> str:
        """The text of every process of that node started so far, or of the newest only (a
        restarted node's own lines: the one before it may have logged the same words)."""
        return "\n".join(p.read_text() for p in self.logs[name][-1 if newest else 0:])

    def stop(self) -> dict[str, int | None]:
        """SIGINT to every process still running; their exit codes (None: had to be killed)."""
        codes = {}
        for p in self.procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for name, p in self.procs.items():
            try:
                codes[name] = p.wait(timeout=30)  # a loaded CI machine is slow to tear down
            except subprocess.TimeoutExpired:
                p.kill()
                codes[name] = None
        return codes


def free_watcher(tries: int = 10) -> Watcher:
    """A Watcher on a free domain (nodes.runner.free_domain: leased on this host, no other node
    seen) where still no other node is seen once it listens (other test runs on this host pick
    from the same range)."""
    from tether_deployer.nodes.runner import free_domain

    for _ in range(tries):
        w = Watcher(free_domain())
        w.spin_until(lambda: False, 0.5)
        if set(w.node.get_node_names()) <= {w.node.get_name()}:
            return w
        w.close()
    raise RuntimeError("no free ROS domain in 100..200")


class Watcher:
    def __init__(self, domain: int):
        self.domain = domain
        import rclpy
        from rclpy.context import Context
        from rclpy.node import Node

        from tether_deployer.nodes.runtime import make_executor
        from tether_deployer.nodes.topics import (
            REALTIME,
            SEPARATION_QOS,
            SEPARATION_TOPIC,
            STATE_QOS,
            STATE_TOPIC,
        )
        from tether_deployer_msgs.msg import Separation, TetherState

        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node("fault_watcher", context=self.context)
        self.separations = []
        self.states: dict[int, tuple] = {}  # step -> (reel_rate, attached, alpha)
        self.newest = -1
        self.node.create_subscription(Separation, SEPARATION_TOPIC, self.separations.append,
                                      SEPARATION_QOS)
        self.node.create_subscription(TetherState, STATE_TOPIC, self._on_state,
                                      STATE_QOS[REALTIME])
        self.executor = make_executor("events", context=self.context)
        self.executor.add_node(self.node)

    def _on_state(self, m) -> None:
        self.states[m.step] = (m.reel_rate_mps, m.capsule_attached, m.alpha_rad)
        self.newest = max(self.newest, m.step)

    def spin_until(self, predicate, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not predicate():
            self.executor.spin_once(timeout_sec=0.05)
        return predicate()

    def released(self) -> bool:
        return any(not s[1] for s in self.states.values())

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _process_params() -> dict:
    return {**SHORT, "time_mode": "realtime", "speedup": PROCESS_SPEEDUP}


@contextlib.contextmanager
def _processes(row: Row, workdir: Path | None):
    """The three nodes as processes and a watcher on a free domain, for a kill-and-restart
    scenario. Yields a namespace (mission, watcher); once the body is done the processes are
    stopped with SIGINT, and it gets codes (exit codes) and logs (each node's log text, read
    before a temporary folder goes), and the row its wall time, the release checks and the
    clean-exit check."""
    with tempfile.TemporaryDirectory() as tmp:
        w = free_watcher()
        m = ProcessMission(workdir or Path(tmp), _process_params(), w.domain)
        run = SimpleNamespace(mission=m, watcher=w, codes={}, logs={})
        start = time.monotonic()
        try:
            for n in NODES:
                m.start(n)
            yield run
        finally:
            run.codes = m.stop()
            w.close()
            run.logs = {n: m.log(n) for n in NODES}
        row.wall_s = time.monotonic() - start
    _process_release_checks(row, w)
    row.check("clean exit (SIGINT)", all(c == 0 for c in run.codes.values()))


def kill_controller(workdir: Path | None = None) -> Row:
    row = Row("controller killed (SIGKILL) and restarted", f"processes, realtime "
              f"x{PROCESS_SPEEDUP:g}",
              "SIGKILL the controller 100 steps after it began to command, restart it",
              "plant watchdog holds the reel within 3 control periods; restarted controller "
              "resumes; released once at the vertical")
    with _processes(row, workdir) as run:
        m, w = run.mission, run.watcher
        # Kill it once it commands the reel (it pumps: the reel moves) for 100 steps.
        row.check("controller commanding", w.spin_until(
            lambda: any(s[0] != 0.0 for s in w.states.values()), 60))
        first = w.newest
        w.spin_until(lambda: w.newest >= first + 100, 30)
        m.kill("controller")
        killed_at = w.newest
        # Braking from at most 3 m/s at 0.05 m/s^2: 60 s = 30 steps; 3 for the timeout.
        row.check("reel at rest within timeout + braking (40 steps)",
                  w.spin_until(lambda: w.newest >= killed_at + 40, 30)
                  and all(w.states[k][0] == 0.0 for k in range(killed_at + 40, w.newest + 1)
                          if k in w.states))
        m.start("controller")
        row.check("released", w.spin_until(w.released, 90))
        w.spin_until(lambda: False, 1.0)
    plant_log = run.logs["plant"]
    trips = [int(ln.split(" at step ")[1].split(":")[0]) for ln in plant_log.splitlines()
             if "watchdog: no valid reel command" in ln]
    after = [k for k in trips if killed_at <= k]
    row.check("watchdog tripped within 3 periods of the kill (+10 steps of latency)",
              bool(after) and after[0] <= killed_at + 3 + 10)
    row.check("commands resumed logged", "reel commands resumed" in plant_log)
    row.outcome = (_exit_codes_text(run.codes)
                   + f"killed when the watcher saw step {killed_at}; plant watchdog tripped at "
                   f"step {after[0] if after else None}, commands resumed after the "
                   "restart; " + _process_release_text(w))
    return row


def kill_release_logic(workdir: Path | None = None) -> Row:
    row = Row("release logic killed (SIGKILL) and restarted, before and after the release",
              f"processes, realtime x{PROCESS_SPEEDUP:g}",
              "SIGKILL release_logic at step 100, restart; after the release SIGKILL and "
              "restart again",
              "released once at the vertical; the node restarted after the release recovers "
              "'released' from the plant state and never fires")
    with _processes(row, workdir) as run:
        m, w = run.mission, run.watcher
        row.check("mission running", w.spin_until(
            lambda: w.newest >= 100 and "release logic active" in m.log("release_logic"), 60))
        m.kill("release_logic")
        m.start("release_logic")
        row.check("released", w.spin_until(w.released, 90))
        w.spin_until(lambda: False, 1.0)
        m.kill("release_logic")
        m.start("release_logic")
        # The newest process's own log: the node that fired also logs "will not fire" once the
        # plant confirms the release, and waiting on that sent SIGINT to the restart while it
        # was still importing (exit -2, seen once in CI).
        recovered = w.spin_until(lambda: "will not fire" in m.log("release_logic", newest=True),
                                 30)
        w.spin_until(lambda: False, 2.0)
    row.check("restarted node recovered the release", recovered)
    row.outcome = (_exit_codes_text(run.codes) + _process_release_text(w) + "; after restart: "
                   + ("recovered, did not fire" if recovered else "NOT recovered"))
    return row


def kill_reel_driver(workdir: Path | None = None) -> Row:
    """`tether-deployer hil` (four processes, lockstep) with the reel driver killed and
    restarted mid-mission."""
    from tether_deployer.hil import run_hil

    row = Row("HIL: reel driver killed (SIGKILL) and restarted", "processes, lockstep, driver "
              "in the loop (`hil`)", "SIGKILL reel_driver once the plant is past step 300; "
              "restart it 1 s later (or once the plant's loss report is in, within 10 s)",
              "the plant waits for the sample (feedback lost, reported on /diagnostics); the "
              "restarted driver powers up braked, syncs to the plant's state and answers; "
              "released once at the vertical")
    events: dict = {}

    def monitor(run) -> None:
        w = run.watcher
        if "killed" not in events and w.newest_step >= 300:
            run.kill("reel_driver")
            events["killed"], events["killed_wall"] = w.newest_step, time.monotonic()
        elif "restarted" not in events and "killed" in events:
            # Restart 1 s after the kill once the plant's report of the loss is in (on a
            # loaded machine it can take longer than that to arrive), at most 10 s after.
            down_s = time.monotonic() - events["killed_wall"]
            lost = w.status("plant: reel feedback").get("lost_now")
            if down_s >= 1.0 and (lost == "true" or down_s >= 10.0):
                events["lost_seen"] = lost
                run.start("reel_driver")
                events["restarted"] = w.newest_step
    start = time.monotonic()
    got = run_hil(short_config(), plant_parameters=dict(HIL_PLANT), logs=workdir,
                  monitor=monitor, duration_s=120.0)
    row.wall_s = time.monotonic() - start
    row.data["summary"] = got
    sep, h = got.get("separation"), got["hil"]
    cfg = short_config()
    row.check("released", got["status"] == "released" and sep is not None)
    row.check("exactly one separation", got["messages_by_topic"]["separation"] == 1)
    if sep is not None:
        row.check("alpha_rate > 0 at release", sep["alpha_rate_rad_s"] > 0.0)
        row.check("0 <= alpha <= one step of alpha_rate", 0.0 <= sep["alpha_rad"]
                  <= sep["alpha_rate_rad_s"] / cfg.control_rate_hz)
        row.check("amplitude >= target",
                  sep["amplitude_rad"] >= math.radians(cfg.target_amplitude_deg))
    row.check("killed and restarted mid-mission", "restarted" in events)
    row.check("the loss on /diagnostics while the driver was down",
              events.get("lost_seen") == "true")
    row.check("the plant stepped past it: no state stepped without its sample",
              h["joint_states_used"] == got["control_steps"])
    row.check("the restarted driver synced to the plant",
              h["reel_driver"].get("syncs") == 1)
    row.check("clean exit of the four (SIGINT)", all(c == 0 for c in h["exit_codes"].values()))
    ref = _nominal_release()
    rel = got.get("release") or {}
    nominal = rel.get("step") == ref["step"] and abs(rel.get("theta_rad", math.nan)
                                                     - ref["theta_rad"]) < 1e-9
    gaps = h["feedback_gaps"]
    row.outcome = (_exit_codes_text(h["exit_codes"])
                   + f"killed at step {events.get('killed')}, restarted at step "
                   f"{events.get('restarted')}; {_release_text(got)}"
                   + (" (the nominal release step and theta)" if nominal else
                      f" (nominal: step {ref['step']})")
                   + f"; plant feedback: {gaps['gaps']} gaps (lost, reported), longest "
                   f"{gaps['gap_max_s']:.2f} s; driver syncs {h['reel_driver'].get('syncs')}")
    return row


def _exit_codes_text(codes: dict) -> str:
    """Empty when every process exited 0 on SIGINT, else which did not, first in the outcome."""
    bad = {name: code for name, code in codes.items() if code != 0}
    return f"EXIT CODES {bad}; " if bad else ""


def _process_release_checks(row: Row, w: Watcher) -> None:
    row.check("exactly one separation", len(w.separations) == 1)
    if w.separations:
        s = w.separations[0]
        row.check("alpha_rate > 0 at release", s.alpha_rate_rad_s > 0.0)
        row.check(f"0 <= alpha <= {MAX_GAP_STEPS + 1} steps of alpha_rate",
                  0.0 <= s.alpha_rad <= (MAX_GAP_STEPS + 1) * s.alpha_rate_rad_s
                  / SHORT["control_rate_hz"])
        row.check("amplitude >= target",
                  s.amplitude_rad >= math.radians(SHORT["target_amplitude_deg"]))


def _process_release_text(w: Watcher) -> str:
    if not w.separations:
        return "no release"
    s = w.separations[0]
    return (f"{len(w.separations)} separation(s), first at t = {s.header.stamp.sec} s, alpha "
            f"{s.alpha_rad:.2e} rad, alpha_rate {s.alpha_rate_rad_s:.2e} rad/s, amplitude "
            f"{math.degrees(s.amplitude_rad):.2f} deg")


# -- hardware in the loop: the reel driver (nodes.reel_driver) in the loop, the plant with
# reel_source 'joint_states'; faults on /joint_states (faultlab.joint_relay between the driver
# and the plant) and on the driver's commands. Lockstep: the plant steps only with the sample
# answering its command, so each row must give the nominal release exactly.
HIL_PLANT = {"reel_source": "joint_states", "lockstep_resend_s": 0.01,
             "reel_feedback_timeout_s": 0.3}


@functools.lru_cache(maxsize=1)
def _nominal_release() -> dict:
    from tether_deployer.flight.plant import run_sampled_mission

    return run_sampled_mission(short_config()).release


def _hil_mission(row: Row, joint_faults: dict | None = None, command_gap: tuple | None = None,
                 driver_params: dict | None = None, record_callback=None,
                 nominal: bool = True, intruder: dict | None = None) -> tuple:
    """The short mission with the driver in the loop; (summary, plant, driver, relay).
    intruder: a faultlab.joint_relay.ForgedJointStatesNode's keywords (a second publisher on
    /joint_states beside the driver), returned as the relay."""
    from rclpy.parameter import Parameter

    from tether_deployer.nodes.params import mission_overrides
    from tether_deployer.nodes.reel_driver import DRIVER_KEYS, ReelDriverNode

    from .joint_relay import (
        DRIVER_COMMAND_REMAP,
        DRIVER_JOINT_REMAP,
        CommandGapRelayNode,
        ForgedJointStatesNode,
        JointFaultRelayNode,
    )

    cfg = short_config()
    dt = 1.0 / cfg.control_rate_hz
    nodes = {}

    def on_nodes(plant, _controller, _release, context):
        nodes["plant"] = plant
        remap, extra = [], []
        if joint_faults is not None:
            remap += DRIVER_JOINT_REMAP
            extra.append(JointFaultRelayNode(context=context, dt_s=dt, **joint_faults))
        if command_gap is not None:
            remap += DRIVER_COMMAND_REMAP
            extra.append(CommandGapRelayNode(context=context, dt_s=dt, gap_from_step=command_gap[0],
                                             gap_steps=command_gap[1]))
        if intruder is not None:
            extra.append(ForgedJointStatesNode(context=context, dt_s=dt, **intruder))
        params = {"time_mode": "lockstep", **(driver_params or {})}
        nodes["driver"] = ReelDriverNode(
            context=context, cli_args=["--ros-args", *remap] if remap else None,
            parameter_overrides=(mission_overrides(cfg, DRIVER_KEYS)
                                 + [Parameter(k, value=v) for k, v in params.items()]))
        nodes["relay"] = extra[0] if extra else None
        return [nodes["driver"], *extra]

    got = _mission(row, cfg, on_nodes=on_nodes, wall_timeout_s=60.0, plant_parameters=HIL_PLANT,
                   record_callback=record_callback)
    _release_checks(row, got, cfg, 1.0)
    ref = _nominal_release()
    rel = got["release"]
    if nominal:
        row.check("the nominal release step and theta (lockstep)",
                  rel is not None and rel["step"] == ref["step"]
                  and abs(rel["theta_rad"] - ref["theta_rad"]) < 1e-9)
    return got, nodes["plant"], nodes["driver"], nodes["relay"]


def _feedback_text(plant) -> str:
    fb = plant.feedback_figures()
    return (f"plant feedback: {fb['samples_accepted']} accepted, refused {_kv(fb['refused'])}, "
            f"{fb['gaps']} gaps (lost, reported), {fb['resends_waiting']} states resent "
            f"waiting; last refusal: {fb['last_refusal'] or 'none'}")


def _joint_row(name: str, injected: str, faults: dict, expected: str) -> tuple:
    row = Row(name, "lockstep, driver in the loop", injected, expected)
    got, plant, driver, relay = _hil_mission(row, joint_faults=faults)
    row.data["invalid_state"] = plant.sim.violation  # core.invariants: None while possible
    row.outcome = (f"{_release_text(got)}; relay: {_kv(relay.counts)}; {_feedback_text(plant)}")
    return row, plant.feedback_figures(), relay.counts


def hil_drop_samples() -> Row:
    row, fb, counts = _joint_row(
        "HIL: 20 % of /joint_states samples dropped", "joint relay drop_probability 0.2",
        {"drop_probability": 0.2, "seed": 7},
        "the plant waits for each lost sample (resends its state, the driver answers again); "
        "the nominal release")
    row.check("samples dropped", counts["dropped"] > 100)
    row.check("the plant resent states while waiting", fb["resends_waiting"] > 0)
    row.check("every step taken with its own sample", fb["samples_used"]
              == row.data["summary"]["control_steps"])
    return row


def hil_frozen_samples() -> Row:
    row, fb, counts = _joint_row(
        "HIL: /joint_states frozen (the same values, new stamps)",
        "joint relay: 150 samples from step 400 with the position and velocity of step 399",
        {"freeze_from_step": 400, "freeze_messages": 150},
        "frozen samples refused as implausible, the loss reported; the plant waits; the "
        "nominal release")
    row.check("samples frozen", counts["frozen"] == 150)
    row.check("frozen samples refused (implausible)", fb["refused"]["implausible"] > 0)
    row.check("the wait reported as lost feedback, then regained",
              fb["gaps"] >= 1 and not fb["lost_now"])
    return row


def hil_jump_sample() -> Row:
    row, fb, counts = _joint_row(
        "HIL: one /joint_states sample off by 50 m (encoder glitch)",
        "joint relay: the first sample of step 600 +50 m", {"jump_at_step": 600, "jump_m": 50.0},
        "the glitch refused (range or implausible), no re-anchor; the nominal release")
    row.check("one sample jumped", counts["jumped"] == 1)
    row.check("the glitch refused",
              fb["refused"]["implausible"] + fb["refused"]["range"] == 1)
    row.check("no re-anchor on it", fb["reanchors"] == 0)
    return row


def hil_forged_samples_20km() -> Row:
    row, fb, counts = _joint_row(
        "HIL: two /joint_states samples 20 km below the reel, continuing each other",
        "joint relay: the first two samples of step 600 -20 km of tether (the attack of "
        "issue 23, which re-anchored the plant's reel)",
        {"jump_at_step": 600, "jump_m": -20000.0, "jump_messages": 2},
        "both refused (beyond the reel's reach from the last accepted sample), no re-anchor, "
        "the plant's state stays possible; the nominal release")
    row.check("two samples forged", counts["jumped"] == 2)
    row.check("both refused as implausible", fb["refused"]["implausible"] == 2)
    row.check("no re-anchor on them", fb["reanchors"] == 0)
    row.check("the plant's state stayed possible (no invariant stop)",
              row.data["invalid_state"] is None)
    return row


def hil_second_joint_states_publisher() -> Row:
    row = Row("HIL: a second publisher on /joint_states", "lockstep, driver in the loop",
              "an intruder node publishes on /joint_states beside the driver: from step 300 "
              "ten samples in pairs 20 km below the reel (stamped 1 and 2 ms after the reel's, "
              "continuing each other)",
              "the second publisher counted and reported (plant: reel feedback WARN), each of "
              "its samples refused as another source (publication sequence numbers); the "
              "nominal release")
    from tether_deployer.nodes.diagnostics import WARN

    got, plant, _driver, intruder = _hil_mission(row, intruder={
        "from_step": 300, "forged": 10, "offset_m": -20000.0})
    fb = plant.feedback_figures()
    noticed = intruder.noticed[-1] if intruder.noticed else (None, "none")
    row.check("ten samples forged", intruder.counts["sent"] == 10)
    row.check("two publishers counted", fb["publishers_max"] == 2)
    row.check("each refused as another source",
              fb["refused"]["source"] == 10 and fb["refused"]["implausible"] == 0)
    row.check("reported on /diagnostics (WARN)", noticed[0] == WARN
              and "2 publishers" in noticed[1])
    row.check("no re-anchor", fb["reanchors"] == 0)
    row.outcome = (f"{_release_text(got)}; intruder sent {intruder.counts['sent']}; "
                   f"{_feedback_text(plant)}; diagnostics: {noticed[1]}")
    return row


def hil_nan_samples() -> Row:
    row, fb, counts = _joint_row(
        "HIL: NaN /joint_states samples", "joint relay: 20 samples from step 500 NaN",
        {"nan_from_step": 500, "nan_messages": 20},
        "NaN samples refused (not finite); the plant waits; the nominal release")
    row.check("samples NaN", counts["nan"] == 20)
    row.check("each refused as not finite", fb["refused"]["not_finite"] == 20)
    return row


def hil_delayed_samples() -> Row:
    row, fb, counts = _joint_row(
        "HIL: /joint_states delayed 0.5 s for 10 steps",
        "joint relay: the samples of steps 300..309 passed on 0.5 s (wall) late, in order; "
        "plant reel_feedback_timeout_s 0.3",
        {"delay_from_step": 300, "delay_steps": 10, "delay_s": 0.5},
        "the plant waits for each late sample (its state resent), each wait past the timeout "
        "reported as lost feedback and regained; the nominal release")
    row.check("samples delayed", counts["delayed"] >= 10)
    row.check("the waits reported as lost feedback, then regained",
              fb["gaps"] >= 1 and not fb["lost_now"])
    row.check("every step taken with its own sample", fb["samples_used"]
              == row.data["summary"]["control_steps"])
    return row


def hil_driver_watchdog() -> Row:
    row = Row("HIL: commands to the driver stop for 20 steps", "lockstep, driver in the loop",
              "command relay loses the driver's commands stamped in steps 300..319 (plant and "
              "controller unaffected); driver lockstep_resends 1",
              "the driver's watchdog engages the brake after 3 periods; commands resume, brake "
              "released; released once")
    rates = {}

    def record(msg):
        rates[msg.step] = msg.reel_rate_mps

    # Not the nominal release (the reel braked for 20 steps): released once at the vertical.
    got, plant, driver, relay = _hil_mission(row, command_gap=(300, 20), driver_params={
        "lockstep_resends": 1}, record_callback=record, nominal=False)
    w = driver.watchdog
    row.check("one driver watchdog trip", w.trips == 1 and not w.holding)
    row.check("about 20 unanswered steps", 18 <= driver.counts["unanswered_steps"] <= 22)
    row.check("commands lost", relay.counts["lost"] > 0)
    braking = [abs(rates[k]) for k in range(304, 321) if k in rates]
    row.check("reel braking while commands are lost",
              bool(braking) and braking[-1] < braking[0]
              and all(b <= a + 1e-9 for a, b in zip(braking, braking[1:], strict=False)))
    row.outcome = (f"{_release_text(got)}; driver watchdog trips {w.trips}, unanswered steps "
                   f"{driver.counts['unanswered_steps']}, commands lost {relay.counts['lost']}; "
                   f"reel rate {braking[0] if braking else math.nan:.3f} -> "
                   f"{braking[-1] if braking else math.nan:.3f} m/s while lost")
    return row


# In this process (test/test_faults.py runs them: the faults, HIL, then the attacks), as separate
# processes (test/test_faults_processes.py), and all of them in the table's order.
FAULTS = (nominal_lockstep, nominal_realtime, drop_states, delay_states,
          duplicate_reorder_states, duplicate_states_lockstep, release_logic_behind, nan_burst,
          nan_burst_at_the_crossing, lockstep_watchdog, reel_clamp, slack_tether, determinism)
ATTACKS = (forged_crossing, forged_crossing_realtime, forged_wraparound_crossing,
           forged_states_while_pumping, forged_separations, single_messages_latch_nothing,
           replayed_states, second_commander, lifecycle_requests)
HIL = (hil_drop_samples, hil_frozen_samples, hil_jump_sample, hil_forged_samples_20km,
       hil_second_joint_states_publisher, hil_nan_samples, hil_delayed_samples,
       hil_driver_watchdog)
# the estimator in the loop: bad sensor readings, divergence (faultlab/sensing.py)

IN_PROCESS = FAULTS + HIL + ATTACKS + SENSING
PROCESSES = (kill_controller, kill_release_logic, kill_reel_driver)
# the Monte Carlo command's hardening (faultlab/montecarlo.py: the command as child processes)
SCENARIOS = IN_PROCESS + PROCESSES + MONTECARLO


def table(rows: list[Row]) -> str:
    return markdown_table(
        ["#", "fault", "mode", "injected", "expected", "outcome", "result"],
        [[i, r.name, r.mode, r.injected, r.expected, r.outcome,
          "pass" if r.ok else "FAIL: " + "; ".join(r.failed())] for i, r in enumerate(rows, 1)]
    ).rstrip("\n")


def report(rows: list[Row]) -> str:
    passed = sum(r.ok for r in rows)
    return f"""# Reliability: faults and attacks tried on the node suite

Written by `python -m faultlab --out docs/reliability.md` from the repository root (do not
edit by hand); `test/test_faults.py` and `test/test_faults_processes.py` run the same scenarios
(`faultlab/campaign.py`) and assert the same checks. {passed} of {len(rows)} pass.

Mission (unless a row says otherwise): `config/aslanov2015.yaml` with
{", ".join(f"`{k}: {v}`" for k, v in SHORT.items())}: from 60 deg to the 65 deg target,
released near t = 3150 s. Faults on `tether/state` are injected by
`faultlab.relay` between the plant and the controller / release logic (the plant, the
recorder callback and `/clock` see the true states). The attacks (forged, replayed and
intruding messages, lifecycle requests) are sent by a probe node on the mission's DDS domain,
from the plant's state callback; those on the release once the release logic is armed (about 16
steps before the nominal release crossing: where a forged crossing would fire and a latched-off
release would show). "steps of alpha_rate": at the release the tether is past the vertical by
at most that many control periods of its rate (a state lost or held back delays the crossing by
its steps; the release logic refuses a crossing over a gap of more than {MAX_GAP_STEPS} steps).
The attack rows' checks were seen to fail with their defence taken out (the evidence gate's
dynamics bound, the plant's separation interlock, the replay frame check, the one-commander
rule, the state check, the controller's evidence gate); the lifecycle row's need the guarded
lifecycle services (`nodes/lifecycle.py`: on these requests rclpy's own raise out of the
executor). The HIL rows run the reel driver (`nodes/reel_driver.py`) in the loop, the
plant taking the reel from its `/joint_states` (`reel_source: joint_states`), with
`faultlab.joint_relay` between the driver and the plant (dropped, frozen, jumping, forged and
NaN samples), a second publisher on `/joint_states` beside it, or between the controller and
the driver (commands lost); the plant's checks of each sample (`mission/reel_feedback.py`: the
reel's reach, its publisher's sequence numbers) and the driver's watchdog are what they try.
The sensing rows fly the mission on config/sensors.yaml's sensors through the estimator node
(`faultlab/sensing.py`): bad readings put onto the sensor topics, or the plant's own angle
sensor jumping. The Monte Carlo rows (`faultlab/montecarlo.py`, asserted by
`test/test_montecarlo_safety.py`) run `tether-deployer montecarlo` itself as child processes
with a time limit, on small runs (chunks of 100 samples, one worker, no figures): bad inputs,
an earlier run's results in `--out`, SIGINT and SIGTERM during a run, a cluster that loses its
only worker.

{table(rows)}

Behaviour behind the rows (see docs/interfaces.md for the contracts):
- reel watchdog: the plant holds the reel after `command_timeout_periods` (3) control periods
  without a valid command (lockstep: missed steps; realtime: plant steps, and at least
  `command_timeout_s` wall), and follows commands again when they return;
- controller: holds, logs why and reports it on `/diagnostics` when the state is invalid, stale
  (wall `state_timeout_s`, or `state_timeout_periods` behind `/clock`), out of order or repeated;
  its states pass the same evidence gate as the release logic's, so no single forged state
  latches its hold (a forged amplitude above the target, or a step 2^64-1, sent while it pumps
  did so before: the target was never reached and the mission did not release);
- release logic: fires only when armed, permitted (operator `~/arm`, `~/disarm`, `~/abort`),
  on valid, fresh, gap-free data with alpha_rate > 0, and once (also across a restart);
- controller and release logic are lifecycle nodes (autostart by default); a lifecycle request
  that is not valid from the current state is answered False and changes nothing.

Realtime rows run at x{REALTIME_SPEEDUP:g} (in-process) and x{PROCESS_SPEEDUP:g} (processes): three
control periods are then 7.5-15 ms of wall time, so timer jitter on this shared 2-core machine
can trip the watchdog for a step or two now and then (the trips are counted in the outcome; the
reel follows again at the next command). On a real reel at speedup 1 three periods are 0.3 s at
10 Hz; `command_timeout_s` adds a wall-clock margin where that is wanted. In the processes rows
the plant steps before the controller is up, so its watchdog holds the reel from step 3 until
the first command: that start-up trip is not a fault.
"""


def run(names: list[str] | None = None, progress=print) -> list[Row]:
    rows = []
    for scenario in SCENARIOS:
        if names and scenario.__name__ not in names:
            continue
        start = time.monotonic()
        row = scenario()
        row.wall_s = row.wall_s or time.monotonic() - start
        progress(f"{scenario.__name__}: {'pass' if row.ok else 'FAIL ' + str(row.failed())} "
                 f"({time.monotonic() - start:.1f} s) {row.outcome}")
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m faultlab",
                                     description="run the fault campaign, write the table")
    parser.add_argument("--out", help="write the report (markdown) here; default: stdout")
    parser.add_argument("--only", nargs="*", help="scenario names (default: all)")
    args = parser.parse_args(argv)
    unknown = sorted(set(args.only or ()) - {s.__name__ for s in SCENARIOS})
    if unknown:
        parser.error(f"unknown scenario {', '.join(unknown)} (known: "
                     f"{', '.join(s.__name__ for s in SCENARIOS)})")
    rows = run(args.only, progress=lambda text: print(text, file=sys.stderr))
    text = report(rows)
    if args.out:
        Path(args.out).write_text(text)
    else:
        print(text)
    return 0 if all(r.ok for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
