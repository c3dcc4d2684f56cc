"""Benchmark of `tether-deployer montecarlo`: the delivery's Monte Carlo on Dask.

Rows in bench/run.py's table format (case with its unit, median, goal, baseline, vs baseline,
goal met). Each case runs once (a 100,000-sample run takes tens of seconds):

  100,000 reduced-model missions with the entry to the ground, the whole command (Dask
      LocalCluster of 2 workers, Parquet, summary.json, figures) in a child process: wall time
      against the goal of 120 s; baseline: the same chunks in one process without Dask (each
      chunk's rows written to Parquet too), so the engine's cost shows;
  the same with 1 worker: the scaling from 1 to 2 workers;
  the driver's peak memory (ru_maxrss of the driver process alone; goal 1 GB);
  1,000 full-model missions with entry (2 workers): wall time, and the cost per mission
      (wall x workers / missions) against one `simulate` of the default mission's full model
      (median of 3, the same run);
  the batch descent's landing point and peak deceleration against the DOP853 reference;
  issue 25's million deliveries with the landing rule (issue 22): N missions of
      config/landing.yaml on the batch (--model reduced, 2 workers) with
      config/dispersions_release.yaml, the per-sample cost (wall x 2 / N) against the same
      run with the amplitude rule (the default mission's 74.5 deg hold), the extrapolation to
      1,000,000 missions on 2 workers (per-sample cost x 1e6 / 2) against the goal of 300 s,
      and the driver's peak memory.

The machine is shared: the load average before and after each case is printed with it.
Run alone: `python bench/bench_montecarlo.py [--samples N] [--full N] [--landing N]
[--only landing]`.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

WALL_GOAL_S = 120.0
MEMORY_GOAL_MB = 1024.0
CONFIG = ROOT / "config" / "aslanov2015.yaml"
DISPERSIONS = ROOT / "config" / "dispersions.yaml"
LANDING_CONFIG = ROOT / "config" / "landing.yaml"
LANDING_DISPERSIONS = ROOT / "config" / "dispersions_release.yaml"
#: issue 25: a million deliveries with the landing rule on 2 workers within this [s]
MILLION_GOAL_S = 300.0

_DRIVER = """
import resource, sys
from tether_deployer.cli import main
code = main(sys.argv[1:])
print("MAXRSS_KB", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)
sys.exit(code)
"""


#: issue 25: one Dask worker within this factor of the same chunks in one process
ONE_WORKER_GOAL = 1.1


def load() -> str:
    return f"load {os.getloadavg()[0]:.1f}"


def run_cli(samples: int, workers: int, model: str = "reduced", config=CONFIG,
            dispersions=DISPERSIONS, extra=()) -> dict:
    """The montecarlo command in a child process: wall time, the driver's peak RSS, summary."""
    with tempfile.TemporaryDirectory() as out:
        args = ["--config", str(config), "--dispersions", str(dispersions), "--samples",
                str(samples), "--workers", str(workers), "--model", model, "--out", out,
                "--json", *extra]
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        before = load()
        start = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", _DRIVER, "montecarlo", *args], env=env,
                              capture_output=True, text=True, check=False)
        wall = time.perf_counter() - start
        if proc.returncode != 0:
            raise RuntimeError(f"montecarlo failed: {proc.stderr.strip().splitlines()[-1:]}")
        rss_kb = next(int(line.split()[1]) for line in proc.stderr.splitlines()
                      if line.startswith("MAXRSS_KB"))
        summary = json.loads(proc.stdout)
    return {"wall_s": wall, "rss_mb": rss_kb / 1024.0, "summary": summary,
            "load": f"{before}, after {load()}"}


def run_plain(samples: int) -> float:
    """The same chunks in this process, no Dask, each written to Parquet as the driver does."""
    import pyarrow.parquet as pq

    from tether_deployer.core.config import load as load_config
    from tether_deployer.montecarlo import dispersions, engine
    from tether_deployer.montecarlo.chunk import run_chunk

    cfg = load_config(CONFIG)
    spec = dispersions.load(DISPERSIONS, cfg.as_dict())
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as out:
        for a, b in engine.chunks(samples, engine.DEFAULT_CHUNK):
            pq.write_table(engine.table_of(run_chunk(cfg.as_dict(), spec, 0, a, b)),
                           Path(out) / f"part-{a:09d}.parquet")
    return time.perf_counter() - start


def simulate_full_s(repeat: int = 3) -> float:
    from tether_deployer.core.config import load as load_config
    from tether_deployer.flight.simulate import simulate

    cfg = load_config(CONFIG)
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        simulate(cfg, "full")
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def descent_accuracy() -> tuple[float, float]:
    """(landing distance [m], relative peak deceleration) of descend_batch from descend on the
    default mission."""
    import numpy as np

    from tether_deployer.core import descent as D
    from tether_deployer.core.config import MissionConfig
    from tether_deployer.flight.simulate import simulate

    cfg = MissionConfig(model="reduced")
    rel = simulate(cfg).summary()["release"]
    start = D.start_of(D.Release.of(cfg, rel["time_s"], rel["theta_rad"], rel["alpha_rad"],
                                    rel["alpha_rate_rad_s"], rel["length_m"],
                                    rel["length_rate_mps"]))
    vehicle = D.Vehicle.of(cfg)
    one = D.descend(start.interface_position_m, start.interface_velocity_mps, vehicle)
    many = D.descend_batch(start.interface_position_m[:, None],
                           start.interface_velocity_mps[:, None], vehicle,
                           vehicle.ballistic_coefficient_kg_m2)
    land = np.array([many[f"landing_{c}_m"][0] for c in "xyz"])
    return (float(np.linalg.norm(land - one.landing_position_m)),
            abs(many["peak_deceleration_g"][0] / one.peak_deceleration_g - 1.0))


def rows(samples: int = 100_000, full: int = 1000, landing: int = 4000) -> list[list[str]]:
    out = []
    two = run_cli(samples, 2)
    plain = run_plain(samples)
    s = two["summary"]
    out.append([f"montecarlo [s], {samples:,} reduced missions with entry ({s['landed']:,} "
                f"landed), Dask LocalCluster 2 workers, whole command (the run itself "
                f"{s['run']['wall_time_s']:.1f} s, cluster start included; {two['load']}); "
                "baseline: the same chunks in one process, no Dask",
                f"{two['wall_s']:.1f}", f"{WALL_GOAL_S:.0f}", f"{plain:.1f}",
                _ratio(plain, two["wall_s"]), "yes" if two["wall_s"] <= WALL_GOAL_S else "NO"])
    one = run_cli(samples, 1)
    out.append([f"montecarlo [s], {samples:,} reduced missions, 1 worker (the run itself "
                f"{one['summary']['run']['wall_time_s']:.1f} s; {one['load']}); "
                "baseline: 2 workers (the row above)", f"{one['wall_s']:.1f}", "-",
                f"{two['wall_s']:.1f}", f"2 workers {one['wall_s'] / two['wall_s']:.2f}x "
                "faster", "-"])
    run_one = one["summary"]["run"]["wall_time_s"]
    out.append([f"montecarlo [s], {samples:,} reduced missions, 1 worker, the run itself (cluster "
                f"started; the driver writes Parquet as chunks arrive); baseline: the same "
                f"chunks in one process, no Dask (goal: within {ONE_WORKER_GOAL:.1f}x)",
                f"{run_one:.1f}", f"{ONE_WORKER_GOAL * plain:.1f}", f"{plain:.1f}",
                _ratio(plain, run_one), "yes" if run_one <= ONE_WORKER_GOAL * plain else "NO"])
    out.append([f"driver peak memory [MB], {samples:,} samples (ru_maxrss of the driver "
                "process; 1 worker run in brackets)",
                f"{two['rss_mb']:.0f} ({one['rss_mb']:.0f})", f"{MEMORY_GOAL_MB:.0f}", "-", "-",
                "yes" if max(two["rss_mb"], one["rss_mb"]) <= MEMORY_GOAL_MB else "NO"])
    sim = simulate_full_s()
    fm = run_cli(full, 2, "full")
    per = fm["wall_s"] * 2 / full
    out.append([f"montecarlo [s], {full:,} full-model missions with entry, 2 workers "
                f"({fm['load']}); baseline: per-mission cost (wall x 2 / {full:,}) against "
                f"one simulate(full) of the default mission, {sim * 1e3:.0f} ms",
                f"{fm['wall_s']:.1f}", "-", f"{per * 1e3:.0f} ms/mission",
                _ratio(sim, per, "simulate"), "-"])
    dist, peak = descent_accuracy()
    out.append(["descent_batch vs descend (DOP853 rtol 1e-10), default mission: landing "
                "point [m], peak deceleration (relative)", f"{dist:.2f}", "10", f"{peak:.1e}",
                "-", "yes" if dist <= 10.0 else "NO"])
    out.extend(landing_rows(landing))
    return out


def landing_rows(samples: int = 4000) -> list[list[str]]:
    """Issue 25's row: the landing rule's deliveries on the batch, 2 workers, against the
    amplitude rule's in the same run; the extrapolation to a million."""
    guided = run_cli(samples, 2, config=LANDING_CONFIG, dispersions=LANDING_DISPERSIONS,
                     extra=("--chunk", str(max(1, samples // 4)), "--no-figures"))
    amplitude = run_cli(samples, 2, config=LANDING_CONFIG, dispersions=LANDING_DISPERSIONS,
                        extra=("--chunk", str(max(1, samples // 4)), "--no-figures", "--set",
                               "release_rule=amplitude", "--set", "target_amplitude_deg=74.5"))
    per_g = guided["summary"]["run"]["wall_time_s"] * 2 / samples
    per_a = amplitude["summary"]["run"]["wall_time_s"] * 2 / samples
    million = per_g * 1e6 / 2
    miss = guided["summary"].get("miss_about_target", {})
    return [
        [f"montecarlo [ms/sample], {samples:,} missions of config/landing.yaml with the "
         f"landing rule and the descent ({guided['summary']['landed']:,} landed, miss p50 "
         f"{miss.get('miss_p50_km', math.nan):.0f} km), 2 workers, the run's wall x 2 / "
         f"samples ({guided['load']}); baseline: the same with the amplitude rule "
         f"({amplitude['load']})", f"{per_g * 1e3:.1f}", "-", f"{per_a * 1e3:.2f}",
         _ratio(per_a, per_g), "-"],
        ["montecarlo [s], 1,000,000 missions with the landing rule and the descent, 2 "
         "workers: extrapolated from the row above (per-sample cost x 1e6 / 2); baseline: "
         "the amplitude rule's, extrapolated the same way",
         f"{million:.0f}", f"{MILLION_GOAL_S:.0f}", f"{per_a * 1e6 / 2:.0f}",
         _ratio(per_a, per_g), "yes" if million <= MILLION_GOAL_S else "NO"],
        [f"driver peak memory [MB], {samples:,} samples with the landing rule (ru_maxrss of "
         "the driver; its rows are written as chunks arrive, flat in the samples)",
         f"{guided['rss_mb']:.0f}", f"{MEMORY_GOAL_MB:.0f}", "-", "-",
         "yes" if guided["rss_mb"] <= MEMORY_GOAL_MB else "NO"],
    ]


def _ratio(base: float, ours: float, what: str = "baseline") -> str:
    if not (math.isfinite(base) and math.isfinite(ours)) or ours <= 0 or base <= 0:
        return "-"
    return (f"{base / ours:.2f}x faster than {what}" if base >= ours
            else f"{ours / base:.2f}x slower than {what}")


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--samples", type=int, default=100_000)
    parser.add_argument("--full", type=int, default=1000)
    parser.add_argument("--landing", type=int, default=4000)
    parser.add_argument("--only", choices=("landing",), default=None,
                        help="landing: issue 25's landing-rule rows alone")
    args = parser.parse_args()
    from run import markdown

    if args.only == "landing":
        print(markdown(landing_rows(args.landing)))
    else:
        print(markdown(rows(args.samples, args.full, args.landing)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
