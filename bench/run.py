"""Benchmarks: `make bench` prints a table and writes it to docs/benchmarks.md.

Speeds are medians of repeated runs, each beside a baseline measured in the same run (these
machines are shared and noisy): the baseline is the plain way to do the same job, scipy's
solve_ivp (RK45, rtol 1e-8) over the same mission span with no events.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_simulate  # noqa: E402

from tether_deployer.core.config import MissionConfig  # noqa: E402
from tether_deployer.core.models import make_dynamics  # noqa: E402
from tether_deployer.core.tables import markdown_table  # noqa: E402
from tether_deployer.flight.simulate import simulate  # noqa: E402

GOALS_MS = {"reduced": 20.0, "full": 300.0}


def median_ms(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def baseline(cfg: MissionConfig, model: str, t_end: float):
    dyn = make_dynamics(model, cfg.orbit, cfg.tether, cfg.capsule_mass_kg)
    y0 = dyn.initial_state(0.0, cfg.initial_amplitude_rad, 0.0, cfg.initial_length_m)
    rhs = bench_simulate.same_rhs(cfg, dyn)  # simulate's: the state as floats, law, derivatives
    return lambda: solve_ivp(rhs, (0.0, t_end), y0, method="RK45", rtol=1e-8, atol=1e-9)


# the default mission (2.8 orbits) and one of at least 5 orbits, as the goals ask
MISSIONS = {"default mission": MissionConfig(), "lambda 350 m": MissionConfig(lambda_m=350.0)}


def library_rows(repeat: int = 7) -> list[list[str]]:
    rows = []
    for (name, cfg), model in ((m, model) for m in MISSIONS.items()
                               for model in ("reduced", "full")):
        result = simulate(cfg, model)
        orbits = result.summary()["orbits"]
        ours = median_ms(lambda model=model, cfg=cfg: simulate(cfg, model), repeat)
        base = median_ms(baseline(cfg, model, result.time_s[-1]), max(3, repeat // 2))
        rows.append([f"simulate [ms], {model} model, {name} ({orbits:.1f} orbits)",
                     f"{ours:.1f}", f"{GOALS_MS[model]:.0f}", f"{base:.1f}",
                     (f"{base / ours:.1f}x faster" if base >= ours else
                      f"{ours / base:.1f}x slower"), "yes" if ours <= GOALS_MS[model] else "NO"])
    return rows


#: The columns of every benchmark row (the bench_*.py modules' rows()).
HEAD = ["case [unit]", "median", "goal", "baseline", "vs baseline", "goal met"]


def markdown(rows: list[list[str]]) -> str:
    return markdown_table(HEAD, rows)


def main() -> int:
    import bench_bag
    import bench_estimator
    import bench_hil
    import bench_ros

    sections = [("Library (physics core, no ROS)", library_rows()),
                ("simulate against bare integrations of the same rhs, alternated (issue 25)",
                 bench_simulate.rows())]
    try:
        import bench_sweep
    except ImportError:
        bench_sweep = None
    if bench_sweep is not None:
        sections.append(("Sweeps: batch integrator against a loop of solve_ivp",
                         bench_sweep.rows()))
    try:
        import bench_montecarlo
    except ImportError:
        bench_montecarlo = None
    if bench_montecarlo is not None:
        sections.append(("Monte Carlo of the delivery on Dask (tether-deployer montecarlo)",
                         bench_montecarlo.rows()))
    import bench_beads  # the high-fidelity plant (issue 15) beside the full model

    sections.append(("High-fidelity plant: exact gravity and the beads tether",
                     bench_beads.rows()))
    ceiling, _ceiling_value = bench_ros.ceiling_rows()
    sections += [
        ("ROS 2 messaging ceiling and the closed loop",
         ceiling + bench_ros.closed_loop_rows()),
        ("The estimator path against the truth-fed one, the same steps",
         bench_estimator.rows()),
        ("Recording", bench_bag.rows()),
        ("Memory", bench_ros.memory_rows()),  # first of the child processes: ru_maxrss is a max
        ("Latency for hardware in the loop", bench_ros.latency_rows()),
        ("Hardware in the loop: the reel driver in the loop (`tether-deployer hil`)",
         bench_hil.rows()),
        ("Growth with control rate and mission length", bench_ros.growth_rows()),
    ]
    profile = bench_ros.profile_text()
    text = "".join(f"## {title}\n\n{markdown(rows)}\n" for title, rows in sections)
    text += ("## Where the lockstep loop's time goes\n\ncProfile of `run_mission` on a "
             "0.4-orbit default mission, sorted by own time:\n\n```\n" + profile + "\n```\n")
    print(text)
    out = Path(__file__).resolve().parents[1] / "docs" / "benchmarks.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text(
        "# Benchmarks\n\nMade by `make bench` (`python bench/run.py`) on the project's 2-core "
        "machine. Each speed stands beside a baseline measured in the same run: for the library, "
        "scipy `solve_ivp` RK45 (rtol 1e-8) over the same span with no events; for the nodes, "
        "the ping-pong ceiling of two bare rclpy nodes (measured again right before each "
        "closed-loop run); for the latency, a bare rclpy process answering with the "
        "controller's topics, QoS and executor, alternated with the controller.\n\n" + text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
