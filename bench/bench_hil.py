"""Benchmarks of the mission with the reel driver in the loop (`tether-deployer hil`), each
beside a floor measured in the same run with bare rclpy processes on the same topics, QoS and
executor (bench/bare_answerer.py in the controller's place, bench/bare_reel.py in the
driver's, this process in the plant's):

- real time, 100 Hz, separate processes for REALTIME_S: the reel driver's latency from a
  tether/state to the first /joint_states sample reflecting the command that answers it (p50,
  p99, max), against the bare two hops state -> command -> sample; watchdog trips; gaps
  between /joint_states samples longer than 3 publish periods (seen by the hil watcher);
- the whole default mission in lockstep (four processes): wall time against the bare ring
  state -> command -> sample -> next state at full speed (the floor of that topology), and the
  agreement with `tether-deployer mission` (one process, lockstep) of the same config;
- a stretch of the default mission in real time at speedup 10 (STRETCH_S of wall time).

    python bench/bench_hil.py [--quick]     # prints the table (run.py adds it to make bench)
"""

from __future__ import annotations

import json
import math
import os
import random
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import rclpy  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.task import Future  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from tether_deployer.core.config import MissionConfig  # noqa: E402
from tether_deployer.hil import run_hil  # noqa: E402
from tether_deployer.nodes.joint_states import (  # noqa: E402
    JOINT_STATE_SUB_QOS,
    JOINT_STATES_TOPIC,
)
from tether_deployer.nodes.reel_driver import percentiles_ms  # noqa: E402
from tether_deployer.nodes.runner import run_mission  # noqa: E402
from tether_deployer.nodes.runtime import make_executor, spin_until  # noqa: E402
from tether_deployer.nodes.topics import LOCKSTEP, STATE_QOS, STATE_TOPIC  # noqa: E402
from tether_deployer_msgs.msg import TetherState  # noqa: E402

HERE = Path(__file__).resolve().parent
REALTIME_S = 300.0  # the 5 minutes at 100 Hz
STRETCH_S = 60.0  # 10 minutes of mission time at speedup 10
# issue 25's goals, each against its same-run floor: the latency p99 at most this many times
# the bare two hops' p99; the lockstep mission's steps/s at least this fraction of the bare ring's
LATENCY_P99_GOAL_X_BARE = 2.0
MISSION_FLOOR_GOAL = 0.85
THETA_GOAL_RAD, AMPLITUDE_GOAL_DEG = 0.01, 0.5


def bare_floor(dt_s: float, duration_s: float, ring: bool, rate_hz: float = 100.0) -> dict:
    """The bare topology: this process publishes TetherState (on a wall timer at rate_hz, or,
    ring, the next state as soon as the sample answering the last one arrives), the bare
    answerer commands, the bare reel forwards the command as a JointState. Returns the bare
    reel's latencies [s] (its state receipt to its sample) and the states per second."""
    domain = random.randint(101, 199)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    answerer = subprocess.Popen([sys.executable, str(HERE / "bare_answerer.py")], env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    reel = subprocess.Popen([sys.executable, str(HERE / "bare_reel.py"), repr(dt_s)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    dt_ns = round(dt_s * 1e9)
    count = {"step": 0, "sent_wall": 0.0, "t0": None, "n": 0}
    try:
        node = Node("bare_plant", context=context)
        pub = node.create_publisher(TetherState, STATE_TOPIC, STATE_QOS[LOCKSTEP])
        state = TetherState()
        state.capsule_attached = True

        def publish(step: int) -> None:
            state.step = step
            state.header.stamp.sec, state.header.stamp.nanosec = divmod(step * dt_ns, 10**9)
            state.alpha_rate_rad_s = 1e-3 * math.sin(0.01 * step)
            count["step"], count["sent_wall"] = step, time.monotonic()
            pub.publish(state)
            count["n"] += 1

        def on_sample(msg) -> None:
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            if ring and stamp == (count["step"] + 1) * dt_ns:
                publish(count["step"] + 1)

        def tick() -> None:
            if not ring:
                publish(count["step"] + 1)
            elif time.monotonic() - count["sent_wall"] > 0.5:  # a lost message: again
                pub.publish(state)

        node.create_subscription(JointState, JOINT_STATES_TOPIC, on_sample,
                                 JOINT_STATE_SUB_QOS[LOCKSTEP])
        spinner = make_executor("events", context=context)
        spinner.add_node(node)
        deadline = time.monotonic() + 20.0
        while pub.get_subscription_count() < 2 and time.monotonic() < deadline:
            spin_until(spinner, Future(), context, 0.1)
        spin_until(spinner, Future(), context, 1.0)  # the answerer's command publisher matches
        node.create_timer(1.0 / rate_hz, tick)
        if ring:
            publish(0)
        spin_until(spinner, Future(), context, 1.0)  # warm-up
        n0, t0 = count["n"], time.monotonic()
        spin_until(spinner, Future(), context, duration_s)
        rate = (count["n"] - n0) / (time.monotonic() - t0)
        spinner.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
        reel.send_signal(signal.SIGINT)
        answerer.send_signal(signal.SIGINT)
        try:
            out, _ = reel.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            reel.kill()
            out = "[]"
        try:
            answerer.wait(timeout=15)
        except subprocess.TimeoutExpired:
            answerer.kill()
    latencies = json.loads(out.strip().splitlines()[-1] if out.strip() else "[]")
    return {"latencies": latencies[int(rate_hz):] if not ring else latencies,
            "states_per_s": rate}


def realtime_rows(duration_s: float) -> list[list[str]]:
    cfg = MissionConfig(control_rate_hz=100.0)
    floor = bare_floor(0.01, min(duration_s, 60.0), ring=False)
    got = run_hil(cfg, time_mode="realtime", speedup=1.0, duration_s=duration_s)
    h = got["hil"]
    lat = h["latency_ms"]["state_to_sample_at_driver"]
    fl = floor["latencies"]
    bare = percentiles_ms(fl)  # the driver's own percentile rule
    gaps = h["sample_intervals"]
    trips = h["watchdog_trips"]
    floor_text = (f"{bare['p50_ms']:.2f} / {bare['p99_ms']:.2f} / {bare['max_ms']:.2f} (bare two "
                  f"hops, {len(fl)} samples)") if fl else "no samples"
    p99_goal_ms = LATENCY_P99_GOAL_X_BARE * (bare["p99_ms"] if fl else math.nan)
    head = f"real time, 100 Hz, separate processes, {duration_s / 60:g} min"
    return [
        [f"{head}: latency state -> answering /joint_states sample at the driver, p50 / p99 / "
         "max [ms]", f"{lat['p50_ms']:.2f} / {lat['p99_ms']:.2f} / {lat['max_ms']:.2f} "
         f"({lat['n']} commands)",
         f"p99 <= {LATENCY_P99_GOAL_X_BARE:g} x bare p99 ({p99_goal_ms:.2f})", floor_text,
         f"p99 {lat['p99_ms'] / (bare['p99_ms'] or math.nan):.2f} x bare",
         "yes" if lat["p99_ms"] <= p99_goal_ms else "NO"],
        [f"{head}: watchdog trips (plant, driver); /joint_states gaps > 3 periods (longest "
         "[ms])", f"{trips['plant']}, {trips['reel_driver']}; {gaps['over_3_periods']} "
         f"({gaps['max_ms']:.1f})", "0; 0", "-", f"real-time factor "
         f"{got['real_time_factor']:.3f}",
         "yes" if (trips["plant"], trips["reel_driver"], gaps["over_3_periods"]) == (0, 0, 0)
         else "NO"],
    ]


def lockstep_rows() -> list[list[str]]:
    cfg = MissionConfig()
    start = time.monotonic()
    reference = run_mission(cfg)
    one_process_s = time.monotonic() - start
    got = run_hil(cfg)
    floors = [bare_floor(1.0 / cfg.control_rate_hz, 10.0, ring=True)["states_per_s"]
              for _ in range(2)]
    floor = statistics.median(floors)
    steps = got["control_steps"]
    rel, ref = got.get("release") or {}, reference["release"]
    dtheta = abs(rel.get("theta_rad", math.nan) - ref["theta_rad"])
    damp = abs(rel.get("amplitude_deg", math.nan) - ref["amplitude_deg"])
    wall = got["hil"]["mission_wall_s"]
    ratio = (steps / wall) / floor
    return [
        [f"whole default mission, lockstep, four processes ({steps} steps): wall [s]",
         f"{wall:.1f} ({steps / wall:.0f} steps/s)", f">= {MISSION_FLOOR_GOAL:g} x floor",
         f"{steps / floor:.1f} (bare ring floor, {floor:.0f} steps/s); one process "
         f"`mission` {one_process_s:.1f}", f"{ratio:.2f} x floor",
         "yes" if ratio >= MISSION_FLOOR_GOAL else "NO"],
        ["whole default mission, lockstep: agreement with `mission` (release theta [rad], "
         "amplitude [deg])", f"{dtheta:.2e}, {damp:.2e} (step {rel.get('step')} vs "
         f"{ref['step']})", f"< {THETA_GOAL_RAD:g}, < {AMPLITUDE_GOAL_DEG:g}", "-", "-",
         "yes" if dtheta < THETA_GOAL_RAD and damp < AMPLITUDE_GOAL_DEG else "NO"],
    ]


def stretch_rows(duration_s: float) -> list[list[str]]:
    got = run_hil(MissionConfig(), time_mode="realtime", speedup=10.0, duration_s=duration_s)
    h = got["hil"]
    lat = h["latency_ms"]["state_to_sample_at_driver"]
    trips = h["watchdog_trips"]
    return [[f"default mission, real time x10, {duration_s:g} s wall "
             f"({got['mission_time_s'] / 60:.1f} min of mission): real-time factor; latency "
             "p50 / p99 [ms]; trips; gaps > 3 periods",
             f"{got['real_time_factor']:.2f}; {lat['p50_ms']:.2f} / {lat['p99_ms']:.2f}; "
             f"{trips['plant']}, {trips['reel_driver']}; "
             f"{h['sample_intervals']['over_3_periods']}", "10; -; 0, 0; 0", "-", "-",
             "yes" if abs(got["real_time_factor"] - 10.0) < 0.5 and trips["plant"] == 0
             and trips["reel_driver"] == 0 else "NO"]]


def rows(quick: bool = False) -> list[list[str]]:
    return (realtime_rows(30.0 if quick else REALTIME_S) + lockstep_rows()
            + stretch_rows(15.0 if quick else STRETCH_S))


if __name__ == "__main__":
    from run import markdown  # bench/run.py's table, this folder first on sys.path

    print(markdown(rows(quick="--quick" in sys.argv)), end="")
