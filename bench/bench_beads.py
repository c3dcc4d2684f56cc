"""The high-fidelity plant beside today's full model, in the same run: the default mission on
the full model (linearised gravity), on the full model at exact gravity, and on the beads model
(N = 20, the realistic tether mass) through simulate and through the plant's lockstep loop
(flight.plant.run_sampled_mission, what `mission` and the plant node step). Speed as real time
(simulated mission time / wall time) and as a ratio to the full model's simulate.
`python bench/bench_beads.py` prints the rows alone."""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tether_deployer.core.config import MissionConfig  # noqa: E402
from tether_deployer.flight.plant import run_sampled_mission  # noqa: E402
from tether_deployer.flight.simulate import simulate  # noqa: E402

REAL_TIME_GOAL = 1000.0  # issue 15: the default mission, N = 20, at 1,000x real time


def _timed(fn, repeat: int):
    times, out = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), out


def rows(repeat: int = 3) -> list[list[str]]:
    cases = [("simulate, full model, linear gravity", lambda: simulate(MissionConfig())),
             ("simulate, full model, exact gravity",
              lambda: simulate(MissionConfig(gravity="exact"))),
             ("simulate, beads N = 20", lambda: simulate(MissionConfig(model="beads"))),
             ("plant lockstep loop, beads N = 20",
              lambda: run_sampled_mission(MissionConfig(model="beads")))]
    simulate(MissionConfig(model="beads", tether_segments=2, time_limit_orbits=0.01))  # JIT
    out, base = [], None
    for i, (name, fn) in enumerate(cases):
        wall, result = _timed(fn, repeat)
        summary = result.summary()
        real_time = summary["mission_time_s"] / wall
        base = wall if base is None else base
        beads = "beads" in name
        out.append([f"{name} [x real time], default mission ({summary['orbits']:.2f} orbits, "
                    f"{wall:.2f} s)", f"{real_time:.0f}",
                    f"{REAL_TIME_GOAL:.0f}" if beads else "-",
                    "full model's simulate" if i else "(baseline)",
                    f"{wall / base:.1f}x the baseline's time",
                    ("yes" if real_time >= REAL_TIME_GOAL else "NO") if beads else "-"])
    return out


if __name__ == "__main__":
    for row in rows():
        print(" | ".join(row))
