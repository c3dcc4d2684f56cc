"""`tether-deployer hil`: the mission with the reel driver in the loop, as four processes.

    tether-deployer hil --config FILE [--set KEY=VALUE]... [--time-mode lockstep|realtime]
                        [--speedup X] [--duration-s S] [--driver KEY=VALUE]...
                        [--plant KEY=VALUE]... [--logs DIR] [--bag DIR [--storage S]] [--json]

run_hil starts the plant (reel_source 'joint_states'), the controller, the release logic and the
reel driver (nodes.reel_driver: the emulated reel, or the stand-in for a real one, docs/hil.md)
as four processes (`python -m tether_deployer.nodes.<node>`) on a free DDS domain (discovery on
this host), with one parameter file written from the config. A watcher node in this process
waits for the release (the first state without the capsule), the plant's end (time limit, over
the top) or the duration (wall seconds), then collects the final /diagnostics, stops the four
with SIGINT and reads the plant's summary file and the controller's (its phase records: stage1,
deployed). The result has the fields of `tether-deployer mission --json` and `hil`: the
/joint_states samples published, received and used, the feedback gaps, the watchdog trips of
the plant and of the driver, and the latency
from a tether/state to the first /joint_states sample reflecting the command that answers it
(p50, p99, max; measured by the driver: from its receipt of the state to its publication of
that sample; lockstep with end_to_end (--end-to-end-latency) also by the watcher: state k
received to the sample stamped t_k + dt received). With bag (--bag DIR) the recorder
(nodes.recorder.RecorderNode, in this process beside the watcher; its bag written by a child
process, bag.sink) records every topic of the suite, /joint_states and
/<ros2_control_controller_name>/commands among them. Nothing is lost to discovery: the plant
is started last, once the recorder has matched the publishers of the other three, and in
lockstep it waits for the recorder's tether/state subscription too (docs/bags.md).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .jsonable import to_json

NODES = ("plant", "controller", "release_logic", "reel_driver")
DIAGNOSTICS_PERIOD_S = 0.25
STOP_TIMEOUT_S = 30.0


def _value(text: str):
    """A --driver / --plant value in its YAML type (0.05 float, 4096 int, true bool, else
    text)."""
    import yaml

    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def _key_values(items: list[str], what: str) -> dict:
    out = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ValueError(f"{what}: expected KEY=VALUE, got {item!r}")
        out[key.strip()] = _value(text)
    return out


def parameters_document(cfg, time_mode: str, speedup: float, sections: dict) -> dict:
    """The ROS 2 parameter file of a HIL run: the mission's keys and the time mode for every
    node (/**), then each node's own section."""
    from .core import schema
    from .core.config import KEYS

    common = {k: schema.coerce(k, getattr(cfg, k)) for k in KEYS}
    common.update({"time_mode": time_mode, "speedup": float(speedup),
                   "diagnostics_period_s": DIAGNOSTICS_PERIOD_S})
    doc = {"/**": {"ros__parameters": common}}
    for node, values in sections.items():
        if values:
            doc[f"/{node}"] = {"ros__parameters": dict(values)}
    return doc


class HilRun:
    """What a run_hil monitor may do while the mission runs."""

    def __init__(self, watcher, kill, start):
        self.watcher, self.kill, self.start = watcher, kill, start


class _Watcher:
    """A node on the run's domain: states, separations, samples and the newest diagnostics."""

    def __init__(self, domain: int, time_mode: str, dt: float, sample_period_s: float,
                 follow: bool):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.context import Context
        from rclpy.node import Node
        from sensor_msgs.msg import JointState

        from tether_deployer_msgs.msg import Separation, TetherState

        from .nodes.joint_states import JOINT_STATE_SUB_QOS, JOINT_STATES_TOPIC
        from .nodes.runtime import make_executor
        from .nodes.topics import (
            DIAGNOSTICS_QOS,
            DIAGNOSTICS_TOPIC,
            SEPARATION_QOS,
            SEPARATION_TOPIC,
            STATE_QOS,
            STATE_TOPIC,
        )

        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node("hil_watcher", context=self.context)
        self.dt_ns = round(dt * 1e9)
        self.lockstep = time_mode == "lockstep"
        self.separations = []
        self.first_state_wall: float | None = None
        self.released_wall: float | None = None
        self.newest_step = -1
        self.samples = 0
        # realtime: the intervals between /joint_states samples once the mission runs (wall)
        self.gap_limit_s = 3.0 * sample_period_s
        self.sample_gap_max_s = 0.0
        self.sample_gaps_over = 0
        self._sample_wall: float | None = None
        self.statuses: dict[str, dict] = {}
        self._state_rx: dict[int, float] = {}
        self.end_to_end: list[float] = []
        # follow: every state and (lockstep) every sample, for the end-to-end latency and a
        # monitor; else the first state only (the mission's start), and in realtime the samples
        # (their intervals): in lockstep a fifth reader of every message would cost the loop
        # about 15 % on two cores.
        self.follow = follow
        self._states_sub = self.node.create_subscription(TetherState, STATE_TOPIC,
                                                         self._on_state, STATE_QOS[time_mode])
        self.node.create_subscription(Separation, SEPARATION_TOPIC, self._on_separation,
                                      SEPARATION_QOS)
        if follow or not self.lockstep:
            self.node.create_subscription(JointState, JOINT_STATES_TOPIC, self._on_sample,
                                          JOINT_STATE_SUB_QOS[time_mode])
        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diagnostics,
                                      DIAGNOSTICS_QOS)
        self.executor = make_executor("events", context=self.context)
        self.executor.add_node(self.node)

    def _on_state(self, m) -> None:
        now = time.monotonic()
        if self.first_state_wall is None:
            self.first_state_wall = now
        self.newest_step = max(self.newest_step, m.step)
        stamp = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        if self.lockstep and stamp not in self._state_rx:
            if len(self._state_rx) > 1024:
                self._state_rx.clear()
            self._state_rx[stamp] = now
        if not m.capsule_attached and self.released_wall is None:
            self.released_wall = now

    def _on_sample(self, m) -> None:
        self.samples += 1
        if self.first_state_wall is not None and self.released_wall is None:
            now = time.monotonic()
            if self._sample_wall is not None:
                gap = now - self._sample_wall
                self.sample_gap_max_s = max(self.sample_gap_max_s, gap)
                self.sample_gaps_over += gap > self.gap_limit_s
            self._sample_wall = now
        if self.lockstep:
            stamp = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
            rx = self._state_rx.pop(stamp - self.dt_ns, None)
            if rx is not None:
                self.end_to_end.append(time.monotonic() - rx)

    def _on_separation(self, msg) -> None:
        self.separations.append(msg)
        if self.released_wall is None:
            self.released_wall = time.monotonic()

    def _on_diagnostics(self, msg) -> None:
        for s in msg.status:
            self.statuses[s.name] = {kv.key: kv.value for kv in s.values}

    def status(self, name: str) -> dict:
        return self.statuses.get(name, {})

    def spin_until(self, predicate, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not predicate():
            self.executor.spin_once(timeout_sec=0.05)
            if (not self.follow and self._states_sub is not None
                    and self.first_state_wall is not None):
                self.node.destroy_subscription(self._states_sub)  # (outside its callback)
                self._states_sub = None
        return predicate()

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _start_recorder(watcher, cfg, bag: Path, storage: str, time_mode: str, rc_name: str):
    """A RecorderNode on the watcher's context and executor (its bag written by a child
    process)."""
    from rclpy.parameter import Parameter

    from .core.config import KEYS
    from .nodes.params import mission_overrides
    from .nodes.recorder import RecorderNode

    recorder = RecorderNode(context=watcher.context, parameter_overrides=(
        mission_overrides(cfg, KEYS) + [
            Parameter("bag", value=str(bag)), Parameter("storage", value=storage),
            Parameter("time_mode", value=time_mode), Parameter("writer_process", value=True),
            Parameter("ros2_control_controller_name", value=rc_name)]))
    recorder.print_errors = False  # in the summary (recording_error) instead
    watcher.executor.add_node(recorder)
    return recorder


def _wait_for_publishers(recorder, rc_name: str) -> None:
    """Until the recorder has matched the controller's, the release logic's and the reel
    driver's publishers (at most WAIT_PUBLISHERS_S; a warning names those still short)."""
    from collections import Counter

    from .nodes.recorded_mission import WAIT_PUBLISHERS_S
    from .nodes.topics import (
        COMMAND_TOPIC,
        DIAGNOSTICS_TOPIC,
        JOINT_STATES_TOPIC,
        ROS2_CONTROL_COMMANDS_TOPIC,
        SEPARATION_TOPIC,
        absolute,
    )

    expected = Counter({absolute(COMMAND_TOPIC): 1, absolute(SEPARATION_TOPIC): 1,
                        JOINT_STATES_TOPIC: 1, DIAGNOSTICS_TOPIC: 3})
    if rc_name:
        expected[ROS2_CONTROL_COMMANDS_TOPIC.format(name=rc_name.strip("/"))] = 1
    short = recorder.wait_for_publishers(expected, WAIT_PUBLISHERS_S)
    if short:
        recorder.get_logger().warning("not all publishers matched: " + ", ".join(
            f"{t} {n} of {expected[t]}" for t, n in sorted(short.items())))


def _number(text, kind=float):
    """A diagnostics value (text) as a number: an int where it is one; None if not a number."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        return None
    if kind is int or (value.is_integer() and "." not in str(text) and "e" not in str(text)):
        return int(value)
    return value


def run_hil(cfg, *, time_mode: str = "lockstep", speedup: float = 1.0,
            duration_s: float | None = None, driver_parameters: dict | None = None,
            plant_parameters: dict | None = None, controller_parameters: dict | None = None,
            release_parameters: dict | None = None, logs: str | Path | None = None,
            domain_id: int | None = None, startup_timeout_s: float = 60.0,
            monitor=None, end_to_end: bool = False,
            file_parameters: dict | None = None, bag: str | Path | None = None,
            storage: str = "mcap", foxglove_port: int | None = None) -> dict:
    """cfg's mission with the reel driver in the loop, four processes; the summary (see the
    module docstring). duration_s: stop after this many wall seconds (status 'wall_timeout'
    if not released by then). logs: a folder for the nodes' logs (default: a temporary one,
    removed). The *_parameters are more parameters of one node. monitor: called about every
    50 ms while the mission runs with a HilRun (its watcher; kill(name) and start(name) of a
    node: the fault campaign's kill-and-restart). end_to_end: the watcher follows every state
    and sample (lockstep: the end-to-end latency; a monitor gets it too). domain_id: the DDS
    domain, else ROS_DOMAIN_ID if the user set it (discovery as they set it), else a free one
    (nodes.runner.choose_domain; the summary's domain_source says which). file_parameters:
    {node: values} of a parameter file's node-level keys (inputs.load_config, checked by
    nodes.params.check_file_parameters), under the *_parameters; the keys hil sets itself
    (_file_sections) are hil's, a file's other value for one is warned about. bag: record the run
    into this new bag folder (storage 'mcap' or 'sqlite3'); the summary then has 'bag' and
    'recorded' (messages per topic, read back from the bag). foxglove_port: serve
    the topics live to Foxglove on this port (0: a free one; nodes/live_view.py), in the
    summary's live_view."""
    from rclpy.utilities import get_rmw_implementation_identifier

    from .core.schema import NODE_BY_NAME
    from .nodes.runner import choose_domain, discovery_environment, discovery_range

    for key, value in (("time_mode", time_mode), ("speedup", speedup)):
        NODE_BY_NAME[key].check(value)  # the parameter table's rows, as the nodes check them
    if duration_s is not None and not (math.isfinite(duration_s) and duration_s > 0.0):
        raise ValueError(f"duration_s: must be finite and > 0, got {duration_s}")
    if cfg.deployment == "dynamic":
        raise ValueError("deployment: 'dynamic' commands the friction brake (MODE_BRAKE), which "
                         "the reel emulator does not model (its payout needs the tether's "
                         "dynamics): use 'none' or 'static' with hil")
    recording = bag is not None
    if recording:
        NODE_BY_NAME["storage"].check(storage)
        bag = Path(bag)
        if bag.exists() and (not bag.is_dir() or any(bag.iterdir())):
            raise ValueError(f"bag {bag}: exists already (not overwriting)")
    domain, domain_source = choose_domain(domain_id)  # ROS_DOMAIN_ID if the user set it
    discovery = discovery_environment(domain_source)
    os.environ.update(discovery)  # the watcher, in this process (as run_mission does)
    tmp = None
    if logs is None:
        tmp = tempfile.mkdtemp(prefix="hil-")
        workdir = Path(tmp)
    else:
        workdir = Path(logs)
        workdir.mkdir(parents=True, exist_ok=True)
    summary_file = workdir / "plant_summary.json"
    phases_file = workdir / "controller_summary.json"
    guidance_file = workdir / "release_logic_summary.json"  # an aiming rule's guidance
    for stale in (summary_file, phases_file, guidance_file):
        if stale.exists():
            stale.unlink()
    forced = {"plant": {"reel_source": "joint_states", "lockstep_wait_subscribers": 4,
                        "summary_file": str(summary_file), "halt_on_release": True},
              "controller": {"summary_file": str(phases_file)},
              "release_logic": {"summary_file": str(guidance_file)}}
    given = _file_sections(file_parameters, forced, time_mode, speedup)
    sections = {
        "plant": {"realtime_wait_for_command": True, **given["plant"], **forced["plant"],
                  **(plant_parameters or {})},
        "controller": {**given["controller"], **forced["controller"],
                       **(controller_parameters or {})},
        "release_logic": {**given["release_logic"], **forced["release_logic"],
                          **(release_parameters or {})},
        "reel_driver": {**given["reel_driver"], **(driver_parameters or {})}}
    rc_name = str(sections["controller"].get("ros2_control_controller_name", ""))
    if recording:  # the lockstep plant waits for the recorder's subscription too
        sections["plant"]["lockstep_wait_subscribers"] += 1
    import yaml

    params_file = workdir / "hil_params.yaml"
    params_file.write_text(yaml.safe_dump(parameters_document(cfg, time_mode, speedup,
                                                              sections), sort_keys=False))
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))  # discovery: the user's, as set
    from .core.schema import node_parameter

    rate_hz = sections["reel_driver"].get("publish_rate_hz",
                                          node_parameter("reel_driver", "publish_rate_hz").default)
    watcher = _Watcher(domain, time_mode, 1.0 / cfg.control_rate_hz, 1.0 / float(rate_hz),
                       follow=end_to_end or monitor is not None)
    procs: dict[str, subprocess.Popen] = {}
    log_files = {}
    codes: dict[str, int | None] = {}
    start = time.monotonic()
    killed: set[str] = set()

    def start_node(name: str) -> None:
        if name in log_files:
            log_files[name].close()
        log_files[name] = open(workdir / f"{name}.log", "a")  # noqa: SIM115
        procs[name] = subprocess.Popen(
            [sys.executable, "-m", f"tether_deployer.nodes.{name}", "--ros-args",
             "--params-file", str(params_file)],
            env=env, stdout=log_files[name], stderr=subprocess.STDOUT)
        killed.discard(name)

    def kill_node(name: str) -> None:
        killed.add(name)
        procs[name].kill()
        procs[name].wait(timeout=STOP_TIMEOUT_S)

    run = HilRun(watcher, kill_node, start_node)
    recorder = None
    live = None
    try:
        if foxglove_port is not None:  # the live view (--foxglove), before any node starts
            from .nodes.live_view import LiveView
            from .nodes.view_topics import joint_state_topics

            live = LiveView(foxglove_port, domain_id=domain, announce=True,
                            extra_topics=joint_state_topics())
        if recording:
            recorder = _start_recorder(watcher, cfg, bag, storage, time_mode, rc_name)
            for name in NODES[1:]:
                start_node(name)
            _wait_for_publishers(recorder, rc_name)
            start_node(NODES[0])  # the plant: the mission starts
        else:
            for name in NODES:
                start_node(name)
        deadline = None if duration_s is None else start + duration_s

        def over() -> bool:
            now = time.monotonic()
            return (watcher.released_wall is not None
                    or watcher.status("plant: release").get("finished") == "true"
                    or any(p.poll() is not None for n, p in procs.items() if n not in killed)
                    or (deadline is not None and now >= deadline)
                    or (watcher.first_state_wall is None and now - start > startup_timeout_s))
        while not over():
            watcher.spin_until(over, 0.05 if monitor is not None else 1.0)
            if monitor is not None:
                monitor(run)
        end = time.monotonic()
        # the final diagnostics of every node (published every DIAGNOSTICS_PERIOD_S)
        watcher.statuses.clear()
        names = ("plant: reel", "controller: control", "release_logic: release",
                 "reel_driver: reel", "reel_driver: latency", "plant: reel feedback")
        watcher.spin_until(lambda: all(n in watcher.statuses for n in names),
                           10 * DIAGNOSTICS_PERIOD_S)
        watcher.spin_until(lambda: False, 2 * DIAGNOSTICS_PERIOD_S)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for name, p in procs.items():
            try:
                codes[name] = p.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=10)
                codes[name] = None
        if recorder is not None:  # after the four: what they published is in the bag
            recorder.destroy_node()  # closes the bag
        for f in log_files.values():
            f.close()
        watcher.close()
        if live is not None:
            live.close()
    try:
        record = json.loads(summary_file.read_text())
    except (OSError, ValueError) as exc:
        logs_text = "\n".join(f"--- {n}\n" + (workdir / f"{n}.log").read_text()[-3000:]
                              for n in NODES if (workdir / f"{n}.log").exists())
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        raise RuntimeError(f"hil: no plant summary ({exc}); exit codes {codes}\n"
                           f"{logs_text}") from None
    if phases_file.exists():  # written at the controller's first phase change
        record.update(json.loads(phases_file.read_text()))
    if guidance_file.exists():  # the release logic's aiming rule (as the mission summary's)
        record.update(json.loads(guidance_file.read_text()))
    summary = _summary(record, watcher, codes, time_mode, domain, start, end,
                       get_rmw_implementation_identifier(), duration_s)
    summary["hil"]["logs"] = None if tmp is not None else str(workdir)
    summary.update(domain_source=domain_source, discovery_range=discovery_range(discovery))
    if recorder is not None:
        summary["bag"] = str(recorder.path)
        summary["recorded"] = {k: v for k, v in recorder.counts.items() if v}
        if recorder.error:
            summary["recording_error"] = recorder.error
    if live is not None:
        summary["live_view"] = live.summary()
    if tmp is not None:
        shutil.rmtree(tmp, ignore_errors=True)
    return summary


def _file_sections(file_parameters: dict | None, forced: dict, time_mode: str,
                   speedup: float) -> dict[str, dict]:
    """{node: a file's values for it} of the four nodes, without the keys hil sets itself
    (forced, per node; time_mode, speedup and diagnostics_period_s for all): a file's other
    value for one of those is named in a warning on stderr (hil's own file, from an earlier
    run with other --logs, has its summary files)."""
    every = {"time_mode": time_mode, "speedup": float(speedup),
             "diagnostics_period_s": DIAGNOSTICS_PERIOD_S}
    out = {}
    for node in NODES:
        values = dict((file_parameters or {}).get(node, {}))
        for key, value in {**every, **forced.get(node, {})}.items():
            if key in values and values.pop(key) != value:
                print(f"tether-deployer: warning: hil: {node}: {key}: set by hil for the nodes "
                      f"it runs ({value!r}); the file's value is not used", file=sys.stderr)
        out[node] = values
    return out


def _summary(record: dict, w: _Watcher, codes: dict, time_mode: str, domain: int,
             start: float, end: float, rmw: str, duration_s) -> dict:
    from .nodes.reel_driver import percentiles_ms

    plant_faults = record.pop("faults")
    feedback = record.pop("reel_feedback", {})
    by_topic = dict(record.pop("messages_by_topic"))
    control = w.status("controller: control")
    release = w.status("release_logic: release")
    driver = w.status("reel_driver: reel")
    latency = w.status("reel_driver: latency")
    by_topic["command"] = _number(control.get("commands"), int)
    by_topic["separation"] = len(w.separations)
    by_topic["joint_states"] = _number(driver.get("samples_published"), int)
    summary = dict(record)
    if w.released_wall is None and record.get("status") in ("running", "time_limit") \
            and duration_s is not None and end - start >= duration_s:
        summary["status"] = "wall_timeout"
    mission_wall = (end - w.first_state_wall) if w.first_state_wall is not None else None
    sim_t = record.get("mission_time_s") or 0.0
    steps = record["control_steps"]
    summary.setdefault("stage1", None)
    summary.setdefault("deployed", None)
    summary.update({
        "messages": sum(v for v in by_topic.values() if v),
        "messages_by_topic": by_topic,
        "wall_time_s": end - start,
        "real_time_factor": (sim_t / mission_wall if mission_wall else None),
        "steps_per_s": (steps / mission_wall if mission_wall else None),
        "rmw": rmw, "executor": "events", "time_mode": time_mode, "domain_id": domain,
        "separation": _separation_dict(w.separations[0]) if w.separations else None,
        "faults": {
            **plant_faults,
            "controller_rejected": {k: _number(control.get(f"rejected_{k}"), int)
                                    for k in ("invalid", "out_of_order", "repeated")},
            "controller_safety_holds": _number(control.get("stale_holds"), int),
            "release_rejected": {k: _number(release.get(f"rejected_{k}"), int)
                                 for k in ("invalid", "sequence", "stale")},
            "release_interlocked_crossings": _number(release.get("interlocked_crossings"),
                                                     int),
            "relay": None,
        },
    })
    summary["hil"] = {
        "mission_wall_s": mission_wall,
        "joint_states_published": _number(driver.get("samples_published"), int),
        "joint_states_received_by_watcher": w.samples,
        "joint_states_used": feedback.get("samples_used"),
        "joint_states_refused": feedback.get("refused"),
        "feedback_gaps": {k: feedback.get(k) for k in ("gaps", "gap_total_s", "gap_max_s",
                                                         "gap_episodes", "reanchors",
                                                         "lost_now")},
        "feedback_waits": feedback.get("waits"),
        # realtime, as the watcher received them (lockstep: samples wait for the loop)
        "sample_intervals": {"max_ms": 1e3 * w.sample_gap_max_s,
                             "over_3_periods": w.sample_gaps_over,
                             "limit_ms": 1e3 * w.gap_limit_s},
        "watchdog_trips": {"plant": plant_faults.get("watchdog_trips"),
                           "reel_driver": _number(driver.get("watchdog_trips"), int)},
        "reel_driver": {k: (_number(v) if _number(v) is not None else v)
                        for k, v in driver.items()},
        "latency_ms": {
            "state_to_sample_at_driver": {k: _number(latency.get(k)) for k in
                                          ("n", "p50_ms", "p99_ms", "max_ms")},
            "state_to_sample_end_to_end": (percentiles_ms(w.end_to_end)
                                           if time_mode == "lockstep" and w.follow else None),
        },
        "exit_codes": dict(codes),
    }
    return summary


def _separation_dict(msg) -> dict:
    return {
        "stamp_s": msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec,
        "true_anomaly_rad": msg.true_anomaly_rad, "alpha_rad": msg.alpha_rad,
        "alpha_rate_rad_s": msg.alpha_rate_rad_s, "length_m": msg.length_m,
        "amplitude_rad": msg.amplitude_rad, "delta_h_m": msg.delta_h_m,
        "perigee_radius_m": msg.perigee_radius_m, "perigee_altitude_m": msg.perigee_altitude_m,
        "capsule_position_m": [msg.capsule_position_m.x, msg.capsule_position_m.y,
                               msg.capsule_position_m.z],
        "capsule_velocity_mps": [msg.capsule_velocity_mps.x, msg.capsule_velocity_mps.y,
                                 msg.capsule_velocity_mps.z],
    }


# -- the command line ------------------------------------------------------------------------------
def add_parser(sub) -> None:
    """The `hil` subcommand on cli.py's subparsers."""
    p = sub.add_parser("hil", help="the mission with the reel driver in the loop (four "
                                   "processes)")
    p.add_argument("--config", help="mission config (a ROS 2 parameter file)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one config value (repeatable)")
    p.add_argument("--time-mode", choices=("lockstep", "realtime"),
                   help="default: the file's time_mode, else lockstep")
    p.add_argument("--speedup", type=float,
                   help="realtime: simulated seconds per wall second (default: the file's "
                        "speedup, else 1)")
    p.add_argument("--duration-s", type=float, default=None,
                   help="stop after this many wall seconds if not released by then")
    p.add_argument("--driver", action="append", default=[], metavar="KEY=VALUE",
                   help="a reel_driver parameter, e.g. time_constant_s=0.05 (repeatable)")
    p.add_argument("--plant", action="append", default=[], metavar="KEY=VALUE",
                   help="a plant parameter, e.g. reel_feedback_timeout_s=1.0 (repeatable)")
    p.add_argument("--end-to-end-latency", action="store_true",
                   help="lockstep: also time state k to the sample stamped t_k + dt as this "
                        "process receives them (a fifth reader of every message: slower)")
    p.add_argument("--logs", metavar="DIR", help="keep the nodes' logs and the parameter "
                                                 "file in DIR")
    p.add_argument("--bag", metavar="DIR", help="record every topic into this new rosbag2 bag "
                                                "folder (docs/bags.md)")
    p.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap",
                   help="bag storage (default mcap)")
    p.add_argument("--json", action="store_true")
    from .nodes.foxglove_args import add_argument as add_foxglove  # --foxglove [PORT]
    add_foxglove(p)
    p.set_defaults(func=cmd_hil)


def _load_config(args):
    """(cfg, run_hil's time_mode, speedup and file_parameters) of --config and --set (the one
    loader of every command, inputs.load_config), the file's node values checked as the nodes
    would; --time-mode and --speedup over the file's."""
    from .inputs import load_config
    from .nodes import params

    cfg, node_values = load_config(args.config, args.set)
    try:
        values = params.check_file_parameters(node_values)
        shared = {key: params.agreed_value(values, key, NODES) for key in ("time_mode",
                                                                            "speedup")}
    except ValueError as exc:
        raise ValueError(f"{args.config}: {exc}") from None
    return cfg, {"time_mode": args.time_mode or shared["time_mode"] or "lockstep",
                 "speedup": args.speedup if args.speedup is not None else
                 (shared["speedup"] or 1.0), "file_parameters": values}


def _node_values(items: list[str], what: str, node: str) -> dict:
    """--driver / --plant KEY=VALUE items, checked and converted by the table's rows for node
    (nodes.params.check_node_parameters: an unknown or mission key is refused by name)."""
    from .nodes.params import check_node_parameters

    try:
        return check_node_parameters(node, _key_values(items, what))
    except ValueError as exc:
        raise ValueError(f"{what}: {exc}") from None


def cmd_hil(args) -> int:
    cfg, kwargs = _load_config(args)
    driver = _node_values(args.driver, "--driver", "reel_driver")
    plant = _node_values(args.plant, "--plant", "plant")
    if args.bag is not None:
        from .outputs import check_output_dir

        check_output_dir(args.bag, "--bag", empty=True)
    from .mission.outcome import with_landing

    summary = with_landing(cfg, run_hil(cfg, duration_s=args.duration_s,
                                        driver_parameters=driver, plant_parameters=plant,
                                        logs=args.logs, end_to_end=args.end_to_end_latency,
                                        bag=args.bag, storage=args.storage,
                                        foxglove_port=args.foxglove, **kwargs))
    if args.json:
        print(json.dumps(to_json(summary), indent=2))
    else:
        _print(summary)
    if summary.get("recording_error"):
        print(f"tether-deployer hil: {summary['recording_error']}", file=sys.stderr)
        return 1
    bad = {n: c for n, c in summary["hil"]["exit_codes"].items() if c != 0}
    if bad:
        print(f"tether-deployer hil: nodes did not exit cleanly: {bad}", file=sys.stderr)
        return 1
    return 0


def _print(s: dict) -> None:
    release = s.get("release")
    print(f"hil ({s['time_mode']}): {s['status']} after {s['orbits']:.3f} orbits, "
          f"{s['librations']} complete librations, {s['control_steps']} steps")
    if release:
        print(f"  release at theta {release['theta_rad']:.6f} rad (t = {release['time_s']:.1f} "
              f"s), amplitude {release['amplitude_deg']:.4f} deg, perigee altitude "
              f"{release['perigee_altitude_m'] / 1e3:.1f} km")
    if s.get("guidance"):  # an aiming release rule (mission.outcome), as `mission` prints it
        from .mission.outcome import guidance_line

        print(guidance_line(s["guidance"]))
    h = s["hil"]
    lat = h["latency_ms"]["state_to_sample_at_driver"]
    print(f"  /joint_states: {h['joint_states_published']} published, "
          f"{h['joint_states_used']} used; feedback gaps {h['feedback_gaps']['gaps']}; "
          f"watchdog trips plant {h['watchdog_trips']['plant']}, driver "
          f"{h['watchdog_trips']['reel_driver']}")
    if lat.get("n"):
        print(f"  state -> sample latency (driver) p50 {lat['p50_ms']:.3f} ms, p99 "
              f"{lat['p99_ms']:.3f} ms, max {lat['max_ms']:.3f} ms ({lat['n']:.0f} commands)")
    print(f"  wall {s['wall_time_s']:.2f} s (mission {h['mission_wall_s'] or 0.0:.2f} s), "
          f"exit codes {h['exit_codes']}")
    if s.get("recorded"):
        print(f"  bag {s['bag']}: {sum(s['recorded'].values())} messages on "
              f"{sum(1 for n in s['recorded'].values() if n)} topics")
