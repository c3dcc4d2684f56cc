"""The fault campaign: every fault tried on the node suite, its outcome, and the table of them.

`python -m faultlab --out docs/reliability.md [--only NAME ...]` (from the repository root)
runs every scenario below and writes the table; test/test_faults*.py run the same scenarios and
assert their outcomes. Each scenario returns a Row: what was injected, what must happen, what
happened, and whether every check held.

In-process scenarios use tether_deployer.nodes.runner.run_mission (own DDS domain), some with
faultlab.relay.FaultRelayNode between the plant and the controller / release logic; the
process scenarios start the nodes as separate processes (`python -m tether_deployer.nodes.<node>`,
ROS_DOMAIN_ID 100..200, discovery on this host), kill one with SIGKILL mid-mission and restart it.
The mission is short: 0.5 Hz control, from 60 deg to a 65 deg target (release near t = 3150 s).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

from tether_deployer.core.config import MissionConfig

ROOT = Path(__file__).resolve().parents[1]
SHORT = {"model": "full", "control_rate_hz": 0.5, "initial_amplitude_deg": 60.0,
         "target_amplitude_deg": 65.0}
REALTIME_SPEEDUP = 400.0
PROCESS_SPEEDUP = 200.0
MAX_GAP_STEPS = 3  # the release logic's release_max_gap_steps default


@dataclass
class Row:
    name: str
    mode: str
    injected: str
    expected: str
    outcome: str = ""
    checks: list = field(default_factory=list)  # (description, bool)
    wall_s: float = 0.0
    data: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return bool(self.checks) and all(ok for _, ok in self.checks)

    def check(self, description: str, ok: bool) -> None:
        self.checks.append((description, bool(ok)))

    def failed(self) -> list[str]:
        return [d for d, ok in self.checks if not ok]


def short_config(**changes) -> MissionConfig:
    return MissionConfig(**{**SHORT, **changes})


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


def _mission(row: Row, cfg: MissionConfig, **kwargs) -> dict:
    from tether_deployer.nodes.runner import run_mission

    start = time.monotonic()
    got = run_mission(cfg, **kwargs)
    row.wall_s = time.monotonic() - start
    row.data["summary"] = got
    return got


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
    from tether_deployer.core.plant import run_sampled_mission

    ref = run_sampled_mission(short_config()).release
    got = row.data["summary"]["release"]
    row.check("the same release as without faults (lockstep)",
              got is not None and got["theta_rad"] == ref["theta_rad"])
    return row


def nan_burst() -> Row:
    row = _relay_row("burst of NaN states", "relay NaN in alpha, alpha_rate, amplitude for "
                     "steps 500..529", {"nan_from_step": 500, "nan_steps": 30}, "lockstep")
    f = row.data["summary"]["faults"]
    row.check("controller held on each NaN state", f["controller_rejected"]["invalid"] == 30
              and f["controller_safety_holds"] == 30)
    row.check("release logic refused each", f["release_rejected"]["invalid"] == 30)
    return row


def nan_burst_at_the_crossing() -> Row:
    from tether_deployer.core.plant import run_sampled_mission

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
            m.amplitude_estimate_rad, m.capsule_attached)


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

    def log(self, name: str) -> str:
        return "\n".join(p.read_text() for p in self.logs[name])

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
    """A Watcher on a random domain in 100..200 where no other node is seen (other test runs on
    this host may use the same range)."""
    for _ in range(tries):
        w = Watcher(random.randint(100, 200))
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
        w.spin_until(lambda: "will not fire" in m.log("release_logic"), 30)
        w.spin_until(lambda: False, 2.0)
    recovered = "will not fire" in run.logs["release_logic"]
    row.check("restarted node recovered the release", recovered)
    row.outcome = (_exit_codes_text(run.codes) + _process_release_text(w) + "; after restart: "
                   + ("recovered, did not fire" if recovered else "NOT recovered"))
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


# In this process (test/test_faults.py runs them), as separate processes
# (test/test_faults_processes.py), and all of them in the table's order.
IN_PROCESS = (nominal_lockstep, nominal_realtime, drop_states, delay_states,
              duplicate_reorder_states, duplicate_states_lockstep, nan_burst,
              nan_burst_at_the_crossing, lockstep_watchdog, reel_clamp, slack_tether, determinism)
PROCESSES = (kill_controller, kill_release_logic)
SCENARIOS = IN_PROCESS + PROCESSES


def table(rows: list[Row]) -> str:
    def cell(text: str) -> str:
        return str(text).replace("|", "\\|").replace("\n", " ")

    lines = ["| # | fault | mode | injected | expected | outcome | result |",
             "|---|---|---|---|---|---|---|"]
    for i, r in enumerate(rows, 1):
        result = "pass" if r.ok else "FAIL: " + "; ".join(r.failed())
        lines.append(f"| {i} | {cell(r.name)} | {cell(r.mode)} | {cell(r.injected)} | "
                     f"{cell(r.expected)} | {cell(r.outcome)} | {cell(result)} |")
    return "\n".join(lines)


def report(rows: list[Row]) -> str:
    passed = sum(r.ok for r in rows)
    return f"""# Reliability: faults tried on the node suite

Written by `python -m faultlab --out docs/reliability.md` from the repository root (do not
edit by hand); `test/test_faults.py` and `test/test_faults_processes.py` run the same scenarios
(`faultlab/campaign.py`) and assert the same checks. {passed} of {len(rows)} pass.

Mission (unless a row says otherwise): `config/aslanov2015.yaml` with
{", ".join(f"`{k}: {v}`" for k, v in SHORT.items())}: from 60 deg to the 65 deg target,
released near t = 3150 s. Faults on `tether/state` are injected by
`faultlab.relay` between the plant and the controller / release logic (the plant, the
recorder callback and `/clock` see the true states). "steps of alpha_rate": at the release the
tether is past the vertical by at most that many control periods of its rate (a state lost or
held back delays the crossing by its steps; the release logic refuses a crossing over a gap of
more than {MAX_GAP_STEPS} steps).

{table(rows)}

Behaviour behind the rows (see docs/interfaces.md for the contracts):
- reel watchdog: the plant holds the reel after `command_timeout_periods` (3) control periods
  without a valid command (lockstep: missed steps; realtime: plant steps, and at least
  `command_timeout_s` wall), and follows commands again when they return;
- controller: holds, logs why and reports it on `/diagnostics` when the state is invalid, stale
  (wall `state_timeout_s`, or `state_timeout_periods` behind `/clock`), out of order or repeated;
- release logic: fires only when armed, permitted (operator `~/arm`, `~/disarm`, `~/abort`),
  on valid, fresh, gap-free data with alpha_rate > 0, and once (also across a restart);
- controller and release logic are lifecycle nodes (autostart by default).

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
