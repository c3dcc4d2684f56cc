"""ROS 2 benchmarks: the messaging ceiling, the closed loop against it, latency across processes,
memory and growth. Each `*_rows()` returns rows for bench/run.py's tables.

All of it runs real rclpy (Fast DDS) on an isolated domain with localhost-only discovery.
"""

from __future__ import annotations

import cProfile
import io
import math
import os
import pstats
import random
import statistics
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from tether_deployer.core.config import MissionConfig
from tether_deployer.core.percentiles import percentile
from tether_deployer.nodes.runner import run_mission
from tether_deployer.nodes.runtime import make_executor, spin_until
from tether_deployer_msgs.msg import ReelCommand, TetherState

ROOT = Path(__file__).resolve().parents[1]
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def _isolated_env() -> dict:
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return dict(os.environ, ROS_DOMAIN_ID=str(random.randint(101, 199)))


def ping_pong_round_trips_per_s(executor: str = "events", duration_s: float = 3.0,
                                extra_state_subscribers: int = 0) -> float:
    """Two bare nodes in one process on one executor: TetherState out, ReelCommand back, the
    next TetherState sent on the answer. The most any lockstep loop in Python can reach.
    extra_state_subscribers: more bare nodes that take every TetherState and do nothing (1: the
    mission's topology, where the controller and the release logic both take every state)."""
    context = Context()
    rclpy.init(context=context, domain_id=random.randint(101, 199))
    try:
        ping = Node("ping", context=context)
        pong = Node("pong", context=context)
        others = [Node(f"listener{i}", context=context) for i in range(extra_state_subscribers)]
        for other in others:
            other.create_subscription(TetherState, "bench/state", lambda _msg: None, RELIABLE)
        state_pub = ping.create_publisher(TetherState, "bench/state", RELIABLE)
        cmd_pub = pong.create_publisher(ReelCommand, "bench/command", RELIABLE)
        state, cmd = TetherState(), ReelCommand()
        count = {"n": 0, "t0": None}
        done = Future()

        def on_state(msg):
            cmd.state_step = msg.step
            cmd_pub.publish(cmd)

        def on_cmd(msg):
            now = time.perf_counter()
            if count["t0"] is None:
                count["t0"] = now
            elif now - count["t0"] >= duration_s:
                done.set_result(count["n"] / (now - count["t0"]))
                return
            count["n"] += 1
            state.step = msg.state_step + 1
            state_pub.publish(state)

        pong.create_subscription(TetherState, "bench/state", on_state, RELIABLE)
        ping.create_subscription(ReelCommand, "bench/command", on_cmd, RELIABLE)
        spinner = make_executor(executor, context=context)
        for node in [ping, pong, *others]:
            spinner.add_node(node)
        # wait for discovery, then start the ball rolling
        deadline = time.monotonic() + 10.0
        while (state_pub.get_subscription_count() < 1 + len(others)
               or cmd_pub.get_subscription_count() < 1) and time.monotonic() < deadline:
            spin_until(spinner, Future(), context, 0.05)
        state_pub.publish(state)
        spin_until(spinner, done, context, duration_s + 10.0)
        spinner.shutdown()
        for node in [ping, pong, *others]:
            node.destroy_node()
        return done.result() if done.done() else 0.0
    finally:
        rclpy.try_shutdown(context=context)


LOOP_GOAL = 0.70  # the lockstep loop against the floor of the mission's own topology (issue 25)


def ceiling_rows() -> tuple[list[list[str]], float]:
    events, floor = [], []
    for _ in range(3):  # alternated, so both see the same machine
        events.append(ping_pong_round_trips_per_s("events"))
        floor.append(ping_pong_round_trips_per_s("events", extra_state_subscribers=1))
    events, floor = statistics.median(events), statistics.median(floor)
    single = ping_pong_round_trips_per_s("single")
    rows = [["ceiling: ping-pong round trips/s, EventsExecutor (the suite's)", f"{events:,.0f}",
             "-", f"{single:,.0f} (SingleThreadedExecutor)", f"{events / single:.1f}x", "-"],
            ["for scale: the same with a second bare node taking every TetherState (the "
             "mission's topology, no work in any callback): round trips/s", f"{floor:,.0f}",
             "-", f"{events:,.0f} (ceiling)", f"{floor / events:.2f}", "-"]]
    return rows, events


def closed_loop_rows(repeat: int = 3) -> list[list[str]]:
    """The default mission (10 Hz control, through to release) `repeat` times, each right after
    the floor of its own topology measured for it (ping_pong_round_trips_per_s with the state
    taken by two subscribers and the command answered by one, no work in any callback): the
    ratio of each pair, so that the load of this shared machine at the time weighs on both
    alike. Goal: >= LOOP_GOAL of that floor. Medians [ranges]."""
    cfg = MissionConfig()
    ceilings, rates, ratios, walls = [], [], [], []
    summary = {}
    for _ in range(repeat):
        ceilings.append(ping_pong_round_trips_per_s("events", extra_state_subscribers=1))
        summary = run_mission(cfg)
        rates.append(summary["steps_per_s"])
        ratios.append(summary["steps_per_s"] / ceilings[-1])
        walls.append(summary["wall_time_s"])
    ratio = statistics.median(ratios)
    wall = statistics.median(walls)
    return [
        [f"closed loop, default mission in one process: control steps/s (median of {repeat} "
         f"[{min(rates):,.0f}..{max(rates):,.0f}])", f"{statistics.median(rates):,.0f}",
         f">= {LOOP_GOAL} x floor", f"{statistics.median(ceilings):,.0f} (topology floor "
         "before each run)",
         # three decimals, truncated: a median of 0.6996 is not shown as a met 0.70
         "{:.3f} [{:.3f}..{:.3f}]".format(*(math.floor(r * 1000) / 1000
                                           for r in (ratio, min(ratios), max(ratios)))),
         "yes" if ratio >= LOOP_GOAL else "NO"],
        [f"closed loop, default mission: wall time [s] ({summary['control_steps']:,} steps, "
         f"{summary['status']}; median of {repeat} [{min(walls):.1f}..{max(walls):.1f}])",
         f"{wall:.1f}", "<= 20", "-", "-", "yes" if wall <= 20.0 else "NO"],
    ]


def profile_text(top: int = 12) -> str:
    """Where the lockstep loop's time goes (cProfile, tottime), on a shortened mission."""
    cfg = MissionConfig(time_limit_orbits=0.4)
    profiler = cProfile.Profile()
    profiler.enable()
    run_mission(cfg)
    profiler.disable()
    out = io.StringIO()
    stats = pstats.Stats(profiler, stream=out).sort_stats("tottime")
    stats.print_stats(top)
    lines = [ln for ln in out.getvalue().splitlines() if ln.strip()]
    start = next(i for i, ln in enumerate(lines) if ln.strip().startswith("ncalls"))
    return "\n".join(lines[start:start + top + 1])


def memory_rows() -> list[list[str]]:
    """Peak resident memory of `tether-deployer mission`: its ru_maxrss, read by a fresh
    intermediate process whose only child it is (this process has had other children)."""
    probe = ("import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True, "
             "stdout=subprocess.DEVNULL); "
             "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
    out = subprocess.run([sys.executable, "-c", probe, sys.executable, "-m", "tether_deployer",
                          "mission", "--config", str(ROOT / "config" / "aslanov2015.yaml"),
                          "--json"], check=True, env=_isolated_env(), capture_output=True,
                         text=True, cwd=ROOT)
    peak_mb = int(out.stdout.split()[-1]) / 1024.0
    return [["peak resident memory of `tether-deployer mission` [MB]", f"{peak_mb:.0f}",
             "<= 300", "-", "-", "yes" if peak_mb <= 300 else "NO"]]


def growth_rows() -> list[list[str]]:
    """Wall time against the control rate and the mission length (free libration, no release,
    so each run covers exactly the time asked for)."""
    free = MissionConfig(lambda_m=0.0, target_amplitude_deg=89.0)
    rows = []
    for rate, orbits in ((1.0, 1.0), (2.0, 1.0), (5.0, 1.0), (10.0, 1.0), (10.0, 0.5),
                         (10.0, 2.0)):
        s = run_mission(free.replace(control_rate_hz=rate, time_limit_orbits=orbits))
        per_step_us = 1e6 * s["wall_time_s"] / max(1, s["control_steps"])
        rows.append([f"growth [ms]: {rate:g} Hz, {orbits:g} orbit(s), "
                     f"{s['control_steps']:,} steps",
                     f"{1e3 * s['wall_time_s']:.0f}", "linear", "-",
                     f"{per_step_us:.0f} us/step", "-"])
    return rows


SUITE_CONTROLLER = [sys.executable, "-m", "tether_deployer.nodes.controller", "--ros-args",
                    "--params-file", str(ROOT / "config" / "aslanov2015.yaml"),
                    "-p", "time_mode:=realtime", "-p", "speedup:=1.0"]
BARE_ANSWERER = [sys.executable, str(Path(__file__).resolve().parent / "bare_answerer.py")]


def latency_probe(command: list[str], rate_hz: float = 100.0,
                  duration_s: float = 8.0) -> dict:
    """Run command (the answering process) and time, from this process, each TetherState
    published at rate_hz on a wall timer to the first ReelCommand that answers it (the command
    carries the state's stamp). Returns the latencies and the timer's intervals [s]."""
    env = _isolated_env()
    proc = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, cwd=ROOT)
    context = Context()
    rclpy.init(context=context, domain_id=int(env["ROS_DOMAIN_ID"]))
    sent: dict[tuple[int, int], float] = {}
    latencies: list[float] = []
    intervals: list[float] = []
    try:
        probe = Node("latency_probe", context=context)
        from tether_deployer.core.config import load
        from tether_deployer.flight.plant import PlantSimulator
        from tether_deployer.nodes.plant import fill_state
        from tether_deployer.nodes.topics import (
            COMMAND_QOS,
            COMMAND_TOPIC,
            ORBITAL_FRAME,
            STATE_TOPIC,
        )

        state_pub = probe.create_publisher(TetherState, STATE_TOPIC, RELIABLE)
        # The states a plant would publish (the controller refuses anything else): the suite's
        # mission sampled at rate_hz, its reel left at rest.
        sim = PlantSimulator(load(ROOT / "config" / "aslanov2015.yaml",
                                  {"control_rate_hz": rate_hz}))
        state = TetherState()
        state.header.frame_id = ORBITAL_FRAME
        last_tick = {"t": None}

        def on_cmd(msg):
            # in real time the command carries the stamp of the state it answers
            t0 = sent.pop((msg.header.stamp.sec, msg.header.stamp.nanosec), None)
            if t0 is not None:
                latencies.append(time.perf_counter() - t0)

        def tick():
            now = time.perf_counter()
            if last_tick["t"] is not None:
                intervals.append(now - last_tick["t"])
            last_tick["t"] = now
            sim.step()
            fill_state(state, sim)
            sent[(state.header.stamp.sec, state.header.stamp.nanosec)] = time.perf_counter()
            state_pub.publish(state)

        probe.create_subscription(ReelCommand, COMMAND_TOPIC, on_cmd, COMMAND_QOS)
        spinner = make_executor("events", context=context)
        spinner.add_node(probe)
        deadline = time.monotonic() + 15.0
        while state_pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            spin_until(spinner, Future(), context, 0.1)
        probe.create_timer(1.0 / rate_hz, tick)
        spin_until(spinner, Future(), context, 1.0)  # warm-up
        latencies.clear()
        intervals.clear()
        spin_until(spinner, Future(), context, duration_s)
        spinner.shutdown()
        probe.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
    return {"latencies": latencies, "intervals": intervals, "period": 1.0 / rate_hz}


def latency_runs(rate_hz: float = 100.0, duration_s: float = 8.0, rounds: int = 2,
                 suite: list[str] | None = None) -> dict[str, list[dict]]:
    """latency_probe of the bare answerer and of the suite's controller (realtime), alternated
    `rounds` times in this run."""
    suite = (suite or SUITE_CONTROLLER) + ["-p", f"control_rate_hz:={rate_hz}"]
    runs: dict[str, list[dict]] = {"bare": [], "suite": []}
    for i in range(rounds):  # the order alternates too
        for kind in (("bare", "suite") if i % 2 == 0 else ("suite", "bare")):
            command = BARE_ANSWERER if kind == "bare" else suite
            runs[kind].append(latency_probe(command, rate_hz, duration_s))
    return runs


def sleep_loop_intervals(rate_hz: float = 100.0, duration_s: float = 4.0) -> list[float]:
    """The machine's own timer baseline: a plain Python loop sleeping to absolute deadlines at
    rate_hz, no ROS; its intervals [s]."""
    ticks = []
    deadline = time.perf_counter()
    for _ in range(int(rate_hz * duration_s)):
        deadline += 1.0 / rate_hz
        wait = deadline - time.perf_counter()
        if wait > 0.0:
            time.sleep(wait)
        ticks.append(time.perf_counter())
    return [b - a for a, b in zip(ticks[:-1], ticks[1:], strict=True)]


def latency_stat(runs: list[dict], key: str, q: float) -> tuple[float, float, float]:
    """(median, min, max) over the runs of each run's q-quantile [ms] of the latencies
    (key 'latencies') or of the timer's |interval - period| (key 'intervals')."""
    values = []
    for r in runs:
        data = r[key] if key == "latencies" else [abs(i - r["period"]) for i in r[key]]
        values.append(1e3 * float(percentile(data, 100.0 * q)))
    return statistics.median(values), min(values), max(values)


def latency_rows(rate_hz: float = 100.0, duration_s: float = 8.0,
                 rounds: int = 3) -> list[list[str]]:
    """The controller as its own process in real-time mode at rate_hz, beside the same-run
    baseline (bench/bare_answerer.py: what rclpy and this machine allow), alternated `rounds`
    times; this process publishes TetherState at rate_hz (a probe in place of the plant).
    Figures: the median over the rounds of each round's percentile, [min..max] over them."""
    runs = latency_runs(rate_hz, duration_s, rounds)
    if not all(r["latencies"] for rs in runs.values() for r in rs):
        return [["latency: state -> reel command across processes", "no answers", "", "", "",
                 "NO"]]

    def fmt(stat: tuple[float, float, float]) -> str:
        return f"{stat[0]:.2f} [{stat[1]:.2f}..{stat[2]:.2f}]"

    s50, b50 = (latency_stat(runs[k], "latencies", 0.5) for k in ("suite", "bare"))
    s99, b99 = (latency_stat(runs[k], "latencies", 0.99) for k in ("suite", "bare"))
    sj, bj = (latency_stat(runs[k], "intervals", 0.99) for k in ("suite", "bare"))
    sleep = latency_stat([{"intervals": sleep_loop_intervals(rate_hz), "period": 1.0 / rate_hz}
                          for _ in range(rounds)], "intervals", 0.99)
    n = sum(len(r["latencies"]) for r in runs["suite"])
    return [
        [f"latency state -> reel command, separate processes, {rate_hz:g} Hz real time: p50 "
         f"[ms] (median of {rounds} rounds [range])", fmt(s50), "-",
         f"{fmt(b50)} (bare answerer)", f"{n} samples", "-"],
        ["latency, p99 [ms]", fmt(s99), "<= 2", f"{fmt(b99)} (bare answerer)",
         f"{s99[0] - b99[0]:+.2f} ms", "yes" if s99[0] <= 2.0 else "NO"],
        [f"timer jitter at {rate_hz:g} Hz (the probe's wall timer), p99 |dt - period| [ms]",
         fmt(sj), "-", f"{fmt(bj)} (with the bare answerer)", "-", "-"],
        [f"for scale: a plain Python sleep loop at {rate_hz:g} Hz (no ROS), p99 |dt - period| "
         "[ms]", fmt(sleep), "-", "-", "-", "-"],
    ]
