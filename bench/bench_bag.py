"""Recording overhead: the lockstep mission with and without the bag recorder, interleaved.

    .venv/bin/python bench/bench_bag.py [--rate-hz 10] [--rounds 3] [--storage mcap]

Runs the mission of config defaults (the paper's case) at --rate-hz through the three nodes
(nodes.runner.run_mission) and the same with the recorder beside them
(nodes.recorder.run_recorded_mission), alternately, --rounds times each, and prints the wall
times and the median slowdown. Each recorded run is checked to hold every published state.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
from pathlib import Path

from tether_deployer.core.config import MissionConfig
from tether_deployer.nodes.recorder import run_recorded_mission
from tether_deployer.nodes.runner import run_mission


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate-hz", type=float, default=10.0)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap")
    args = parser.parse_args()
    cfg = MissionConfig(control_rate_hz=args.rate_hz)
    plain, recorded = [], []
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "bag"
        for _ in range(args.rounds):
            plain.append(run_mission(cfg)["wall_time_s"])
            shutil.rmtree(bag, ignore_errors=True)
            s = run_recorded_mission(cfg, bag, args.storage)
            expected = s["messages_by_topic"]["state"] + s["state_resends"]
            assert s["recorded"]["/tether/state"] == expected, "a state was not recorded"
            recorded.append(s["wall_time_s"])
    p, r = statistics.median(plain), statistics.median(recorded)
    print(f"control steps {s['control_steps']}, {args.storage}")
    print("without recorder [s]: " + ", ".join(f"{x:.2f}" for x in plain))
    print("with recorder    [s]: " + ", ".join(f"{x:.2f}" for x in recorded))
    print(f"median {p:.2f} s -> {r:.2f} s: slowdown {100 * (r / p - 1):.1f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
