"""simulate of several checkouts, alternated on one host (before and after a change):

  git worktree add /tmp/old_fffa098 fffa098
  python bench/simulate_checkouts.py [--rounds 5] [--repeat 7] [--model reduced] DIR [DIR ...]

Each round runs, for each checkout in turn, one process that imports that checkout's package
(PYTHONPATH=DIR) and times simulate on the default mission and on lambda 350 m, --repeat times
each (CPU time of the process, its median); the figures are the medians over the rounds, and
the ratio of each checkout to the first.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

CHILD = """
import json, statistics, sys, time
from tether_deployer.core.config import MissionConfig
from tether_deployer.flight.simulate import simulate
repeat, model = int(sys.argv[1]), sys.argv[2]
out = {}
for name, cfg in (("default mission", MissionConfig()),
                  ("lambda 350 m", MissionConfig(lambda_m=350.0))):
    simulate(cfg, model)
    times = []
    for _ in range(repeat):
        start = time.process_time()
        simulate(cfg, model)
        times.append(time.process_time() - start)
    out[name] = 1e3 * statistics.median(times)
print(json.dumps(out))
"""


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dirs", nargs="+", help="checkouts (each with tether_deployer/)")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--model", default="reduced", choices=("reduced", "full"))
    args = parser.parse_args(argv)
    for d in args.dirs:
        if not os.path.isdir(os.path.join(d, "tether_deployer")):
            print(f"simulate_checkouts: {d}: no tether_deployer/ there", file=sys.stderr)
            return 2
    runs: dict = {d: {} for d in args.dirs}
    for _ in range(args.rounds):
        for d in args.dirs:
            env = dict(os.environ, PYTHONPATH=os.path.abspath(d))
            done = subprocess.run([sys.executable, "-c", CHILD, str(args.repeat), args.model],
                                  cwd=d, env=env, capture_output=True, text=True, check=True)
            for mission, ms in json.loads(done.stdout).items():
                runs[d].setdefault(mission, []).append(ms)
    first = args.dirs[0]
    for mission in runs[first]:
        base = statistics.median(runs[first][mission])
        for d in args.dirs:
            ms = statistics.median(runs[d][mission])
            print(f"simulate {args.model}, {mission}: {d}: {ms:.1f} ms CPU "
                  f"({ms / base:.2f}x {first})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
