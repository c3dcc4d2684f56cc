"""Recording overhead: the lockstep mission with and without the bag recorder, interleaved.

    .venv/bin/python bench/bench_bag.py [--rate-hz 10] [--rounds 3] [--storage mcap]

Runs the mission of config defaults (the paper's case) at --rate-hz through the three nodes
(nodes.runner.run_mission) and the same with the recorder beside them
(nodes.recorded_mission.run_recorded_mission), alternately, --rounds times each, and prints the wall
times and the median slowdown. Each recorded run is checked to hold every published state.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
from pathlib import Path

from tether_deployer.core.config import MissionConfig
from tether_deployer.nodes.recorded_mission import run_recorded_mission
from tether_deployer.nodes.runner import run_mission


def measure(rate_hz: float = 10.0, rounds: int = 3, storage: str = "mcap") -> dict:
    """Wall times of the mission without and with the recorder, interleaved."""
    cfg = MissionConfig(control_rate_hz=rate_hz)
    plain, recorded = [], []
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "bag"
        for _ in range(rounds):
            plain.append(run_mission(cfg)["wall_time_s"])
            shutil.rmtree(bag, ignore_errors=True)
            s = run_recorded_mission(cfg, bag, storage)
            expected = s["messages_by_topic"]["state"] + s["state_resends"]
            assert s["recorded"]["/tether/state"] == expected, "a state was not recorded"
            recorded.append(s["wall_time_s"])
    return {"plain": plain, "recorded": recorded, "steps": s["control_steps"],
            "storage": storage}


def rows(rounds: int = 2) -> list[list[str]]:
    """bench/run.py's table rows: the recording overhead on the default mission."""
    m = measure(rounds=rounds)
    p, r = statistics.median(m["plain"]), statistics.median(m["recorded"])
    slowdown = 100.0 * (r / p - 1.0)
    return [[f"recording cost: default mission with the {m['storage']} recorder [s] "
             f"({m['steps']:,} steps, medians of {rounds})", f"{r:.1f}", "<= 20 % slower",
             f"{p:.1f} (no recorder)", f"+{slowdown:.1f} %", "yes" if slowdown <= 20.0 else "NO"]]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate-hz", type=float, default=10.0)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap")
    args = parser.parse_args()
    m = measure(args.rate_hz, args.rounds, args.storage)
    p, r = statistics.median(m["plain"]), statistics.median(m["recorded"])
    print(f"control steps {m['steps']}, {args.storage}")
    print("without recorder [s]: " + ", ".join(f"{x:.2f}" for x in m["plain"]))
    print("with recorder    [s]: " + ", ".join(f"{x:.2f}" for x in m["recorded"]))
    print(f"median {p:.2f} s -> {r:.2f} s: slowdown {100 * (r / p - 1):.1f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
