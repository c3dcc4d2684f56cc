"""The batch integrator before and after a change: the same results, and its speed.

  python bench/batch_regression.py dump before.npz        every result column of MISSIONS
  python bench/batch_regression.py compare before.npz     this checkout's against the dump:
                                                          per column, how many differ, by most
  python bench/batch_regression.py time OLD_BATCH.py [N]  simulate_batch of this checkout and of
                                                          an old flight/batch.py (git show
                                                          REV:tether_deployer/flight/batch.py
                                                          > OLD_BATCH.py), alternated N times in
                                                          one process, CPU time: the ratio

MISSIONS: every config in config/ with deployment none, the amplitude rule and the swing law (what
the batch flew before the landing rule came to it; all have a reduced model), a few
edge cases (free libration, over the top, the reel limits, the time limit) and 2,400 seeded
random missions (gain, amplitudes, target, eccentricity, true anomaly, librations to arm, reel
rate and brake limits, reel length limit, time limit): released, time limit, over the top and
reel-limit endings, holds from the start, clamped laws.
"""

from __future__ import annotations

import importlib.util
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tether_deployer.core.config import MissionConfig, load  # noqa: E402
from tether_deployer.flight import batch  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def missions() -> list[MissionConfig]:
    out = []
    for path in sorted((ROOT / "config").glob("*.yaml")):
        try:
            out.append(load(path).replace(deployment="none", release_rule="amplitude",
                                          control_law="swing"))
        except ValueError:  # not a mission config (dispersions.yaml)
            continue
    out += [MissionConfig(lambda_m=0.0, target_amplitude_deg=40.0, initial_length_m=30e3),
            MissionConfig(lambda_m=0.0, target_amplitude_deg=35.0, initial_amplitude_deg=35.0,
                          eccentricity=0.03, orbit_radius_m=7000e3, initial_true_anomaly_deg=40.0),
            MissionConfig(target_amplitude_deg=89.0, release_after_librations=2,
                          eccentricity=0.03, orbit_radius_m=7000e3, lambda_m=400.0),
            MissionConfig(time_limit_orbits=0.5),
            MissionConfig(target_amplitude_deg=89.9, lambda_m=2000.0),
            MissionConfig(reel_length_max_m=26000.0), MissionConfig(reel_length_min_m=24990.0)]
    rng = np.random.default_rng(20261218)
    n = 2400
    columns = {
        "lambda_m": rng.uniform(0.0, 1500.0, n),
        "initial_amplitude_deg": rng.uniform(5.0, 70.0, n),
        "target_amplitude_deg": rng.uniform(30.0, 89.5, n),
        "eccentricity": np.where(rng.random(n) < 0.5, 0.0, rng.uniform(0.0, 0.05, n)),
        "orbit_radius_m": rng.uniform(6645e3, 7500e3, n),
        "initial_true_anomaly_deg": rng.uniform(0.0, 360.0, n),
        "release_after_librations": rng.choice([0, 0, 0, 1, 2, 4], n),
        "reel_rate_max_mps": rng.uniform(0.5, 5.0, n),
        "reel_accel_max_mps2": rng.uniform(0.005, 0.2, n),
        "reel_length_max_m": rng.uniform(27e3, 60e3, n),
        "time_limit_orbits": rng.uniform(0.5, 6.0, n),
    }
    base = MissionConfig()
    for i in range(n):
        row = {k: int(v[i]) if k == "release_after_librations" else float(v[i])
               for k, v in columns.items()}
        try:
            out.append(base.replace(**row))
        except ValueError:  # a drawn combination the config refuses
            continue
    return out


def columns(result) -> dict:
    return {k: np.asarray(getattr(result, k)).astype(str) if k == "status" else
            np.asarray(getattr(result, k), dtype=float) for k in batch.BatchResult.ARRAYS}


def compare(before: dict, after: dict) -> None:
    for k in batch.BatchResult.ARRAYS:
        a, b = before[k], after[k]
        if k == "status":
            print(f"{k:28s} {int((a != b).sum())} differ")
            continue
        nan = int((np.isnan(a) != np.isnan(b)).sum())
        both = ~np.isnan(a) & ~np.isnan(b)
        d = np.abs(a[both] - b[both])
        print(f"{k:28s} {int((d != 0).sum())} differ, by at most {d.max() if d.size else 0.0:.3g}"
              f" ({nan} NaN where the other is not)")
    print({s: int((before["status"] == s).sum()) for s in sorted(set(before["status"]))})


def load_module(path: str):
    name = "tether_deployer.flight._batch_before"  # its relative imports resolve in the package
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def main(argv: list[str]) -> int:
    if len(argv) < 2 or argv[0] not in ("dump", "compare", "time"):
        print(__doc__, file=sys.stderr)
        return 2
    cfgs = missions()
    if argv[0] == "dump":
        np.savez(argv[1], **columns(batch.simulate_batch(cfgs, workers=1)))
    elif argv[0] == "compare":
        before = dict(np.load(argv[1]))
        compare(before, columns(batch.simulate_batch(cfgs, workers=1)))
    else:
        old, reps = load_module(argv[1]), int(argv[2]) if len(argv) > 2 else 7
        part = cfgs[-2000:]
        cpu: dict = {"before": [], "after": []}
        for _ in range(reps):
            for label, module in (("before", old), ("after", batch)):
                t0 = time.process_time()
                module.simulate_batch(part, workers=1)
                cpu[label].append(time.process_time() - t0)
        b, a = sorted(cpu["before"]), sorted(cpu["after"])
        print(f"{len(part)} missions, CPU s: before min {b[0]:.3f} median {b[reps // 2]:.3f}, "
              f"after min {a[0]:.3f} median {a[reps // 2]:.3f}; after/before min "
              f"{a[0] / b[0]:.3f} median {a[reps // 2] / b[reps // 2]:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
