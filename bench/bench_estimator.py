"""The estimator path against the truth-fed one (issue 25): the same mission and the same
control steps flown on config/sensors.yaml (the sensor topics, the estimator node, the
controller and the release logic on tether/state_estimate) and on config/aslanov2015.yaml (the
plant's truth), both through nodes.runner.run_mission in one process, interleaved so that the
load of this shared machine weighs on both alike. Goal: the estimator mission's wall time at
most 2x the truth-fed one's. Medians [ranges] of the per-pair ratios.

`python bench/bench_estimator.py [ORBITS [REPEAT]]` prints the row alone.
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tether_deployer.core.config import load  # noqa: E402
from tether_deployer.nodes.runner import run_mission  # noqa: E402

RATIO_GOAL = 2.0
ORBITS = 0.1  # ~8,000 control steps: a few seconds truth-fed


def pair(orbits: float = ORBITS) -> tuple[dict, dict]:
    """(estimator mission summary, truth-fed mission summary) on the same steps."""
    estimator = run_mission(load(ROOT / "config" / "sensors.yaml").replace(
        time_limit_orbits=orbits))
    truth = run_mission(load(ROOT / "config" / "aslanov2015.yaml").replace(
        time_limit_orbits=orbits))
    if estimator["control_steps"] != truth["control_steps"]:
        raise RuntimeError(f"not the same steps: {estimator['control_steps']} (estimator) "
                           f"against {truth['control_steps']} (truth)")
    return estimator, truth


def rows(orbits: float = ORBITS, repeat: int = 3) -> list[list[str]]:
    ests, truths, ratios = [], [], []
    steps = 0
    for _ in range(repeat):
        estimator, truth = pair(orbits)
        steps = truth["control_steps"]
        ests.append(estimator["wall_time_s"])
        truths.append(truth["wall_time_s"])
        ratios.append(ests[-1] / truths[-1])
    ratio = statistics.median(ratios)
    return [[f"estimator mission (config/sensors.yaml, {orbits} orbits, {steps:,} steps): wall "
             f"time [s] (median of {repeat} [{min(ests):.1f}..{max(ests):.1f}])",
             f"{statistics.median(ests):.2f}", f"<= {RATIO_GOAL:.0f} x truth-fed",
             f"{statistics.median(truths):.2f} (config/aslanov2015.yaml, the same steps, "
             "truth-fed, each right after)",
             f"{ratio:.2f}x slower [{min(ratios):.2f}..{max(ratios):.2f}]",
             "yes" if ratio <= RATIO_GOAL else "NO"]]


if __name__ == "__main__":
    args = [float(a) for a in sys.argv[1:]]
    for row in rows(args[0] if args else ORBITS, int(args[1]) if len(args) > 1 else 3):
        print(" | ".join(row))
