"""Benchmark of the batch integrator (flight/batch.py) against the plain way: a loop of solve_ivp.

`rows()` gives rows in bench/run.py's table format (case with its unit, median, goal,
baseline, vs baseline, goal met). The missions: 1,000 reduced-model missions, a full grid of 40
lambdas from 300 to 750 m by 25 initial amplitudes from 20 to 50 deg, the rest
config/aslanov2015.yaml's defaults (the paper's mission).

Baseline: per mission, scipy's solve_ivp with DOP853 and terminal events, in phases (pump until
the amplitude estimate reaches the target, then brake until the release crossing; over the top
and the reel limits end a phase too). Its tolerance, rtol 1e-10, is the loosest at which it
meets the accuracy goal itself (at 1e-10 it is within 5e-7 rad of DOP853 at rtol 1e-13 on these
missions; rtol 1e-9 is not). The loop is timed on every 10th mission (100) and scaled by 10:
the 1,000 would take half a minute per repeat. Goals: the batch at least 50 times faster, and
within 1e-6 rad of the baseline in release true anomaly and amplitude.

Run alone: `python bench/bench_sweep.py` prints the table.
"""

from __future__ import annotations

import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tether_deployer.core.averaging import amplitude_estimate_rad  # noqa: E402
from tether_deployer.core.config import MissionConfig  # noqa: E402
from tether_deployer.core.models import ReducedDynamics  # noqa: E402
from tether_deployer.core.reel import braking_rate_mps  # noqa: E402
from tether_deployer.flight.batch import DEFAULT_STEP_S, missions, simulate_batch  # noqa: E402
from tether_deployer.flight.simulate import simulate  # noqa: E402
from tether_deployer.mission.swing import swing_law_rate_mps  # noqa: E402

SPEEDUP_GOAL = 50.0
DEVIATION_GOAL_RAD = 1e-6
BASELINE_RTOL, BASELINE_ATOL = 1e-10, 1e-12
REFERENCE_RTOL, REFERENCE_ATOL = 1e-13, 1e-15
SUBSET = 10  # the baseline loop runs every SUBSET-th mission


def grid_configs(n_lambda: int = 40, n_amplitude: int = 25) -> list[MissionConfig]:
    lam, amp = np.meshgrid(np.linspace(300.0, 750.0, n_lambda),
                           np.linspace(20.0, 50.0, n_amplitude), indexing="ij")
    return missions(MissionConfig(),
                    {"lambda_m": lam.ravel(), "initial_amplitude_deg": amp.ravel()})


def baseline_mission(cfg: MissionConfig, rtol: float = BASELINE_RTOL,
                     atol: float = BASELINE_ATOL) -> dict:
    """One reduced-model mission with solve_ivp (DOP853, terminal events), phase by phase.

    Arms on the amplitude only (release_after_librations must be 0, as in the benchmark).
    """
    if cfg.release_after_librations:
        raise ValueError("release_after_librations: the baseline arms on the amplitude only")
    orbit = cfg.orbit
    dyn = ReducedDynamics(orbit, cfg.capsule_mass_kg)
    mu = orbit.mu_m3_s2
    t_end = cfg.time_limit_orbits * orbit.period_s
    target = cfg.target_amplitude_rad

    def amplitude(y):
        return amplitude_estimate_rad(y[1], y[2], orbit.radius_m(y[0]), mu)

    def event(fn):
        fn.terminal, fn.direction = True, 1.0
        return fn

    hold = event(lambda _t, y: amplitude(y) - target)
    release = event(lambda _t, y: y[1])  # rising through 0: alpha_dot > 0
    over = event(lambda _t, y: abs(y[1]) - 0.5 * math.pi)
    reel = event(lambda _t, y: max(cfg.reel_length_min_m - y[3], y[3] - cfg.reel_length_max_m))

    def pump(_t, y):
        return dyn.derivatives(y, swing_law_rate_mps(y[2], cfg.lambda_m, cfg.reel_rate_max_mps))

    t0 = 0.0
    y0 = [cfg.initial_true_anomaly_rad, cfg.initial_amplitude_rad, 0.0, cfg.initial_length_m]
    out = {"status": "time_limit", "release_theta_rad": math.nan,
           "release_amplitude_rad": math.nan}
    if amplitude(y0) < target - 1e-9:
        sol = solve_ivp(pump, (t0, t_end), y0, method="DOP853", rtol=rtol, atol=atol,
                        events=[hold, over, reel])
        if sol.status == 0:
            return out
        if sol.t_events[0].size == 0:
            out["status"] = "over_the_top" if sol.t_events[1].size else "reel_limit"
            return out
        t0, y0 = sol.t_events[0][0], sol.y_events[0][0]
    hold_t = t0
    hold_rate = swing_law_rate_mps(y0[2], cfg.lambda_m, cfg.reel_rate_max_mps)

    def brake(t, y):
        return dyn.derivatives(y, braking_rate_mps(hold_rate, cfg.reel_accel_max_mps2, t - hold_t))

    sol = solve_ivp(brake, (t0, t_end), y0, method="DOP853", rtol=rtol, atol=atol,
                    events=[release, over, reel])
    if sol.status == 0:
        return out
    if sol.t_events[0].size == 0:
        out["status"] = "over_the_top" if sol.t_events[1].size else "reel_limit"
        return out
    y = sol.y_events[0][0]
    out.update(status="released", release_theta_rad=float(y[0]),
               release_amplitude_rad=amplitude(y))
    return out


def max_deviation_rad(batch, indices, others: list[dict]) -> tuple[float, int]:
    """Largest |difference| in release theta and amplitude [rad]; and how many statuses differ."""
    worst, differ = 0.0, 0
    for i, other in zip(indices, others, strict=True):
        if batch.status[i] != other["status"]:
            differ += 1
            continue
        if other["status"] == "released":
            worst = max(worst, abs(batch.release_theta_rad[i] - other["release_theta_rad"]),
                        abs(math.radians(batch.release_amplitude_deg[i])
                            - other["release_amplitude_rad"]))
    return worst, differ


def _timed(fn):
    start = time.perf_counter()
    value = fn()
    return time.perf_counter() - start, value


def rows(repeat: int = 5, baseline_repeat: int = 3) -> list[list[str]]:
    configs = grid_configs()
    n = len(configs)
    subset = list(range(0, n, SUBSET))
    sub_configs = [configs[i] for i in subset]

    # the batch, one and two processes, interleaved so that both see the same machine load
    def batch_ms(cfgs, repeat):
        times = {1: [], 2: []}
        for _ in range(repeat):
            for workers in (1, 2):
                dt, _ = _timed(lambda w=workers: simulate_batch(cfgs, workers=w))
                times[workers].append(dt)
        return {w: 1e3 * statistics.median(v) for w, v in times.items()}

    result = simulate_batch(configs, workers=1)
    small = batch_ms(configs, repeat)
    large_configs = grid_configs(80, 50)
    large = batch_ms(large_configs, max(3, repeat // 2))

    base_times, simulate_times, base_out = [], [], None
    for _ in range(baseline_repeat):
        dt, base_out = _timed(lambda: [baseline_mission(c) for c in sub_configs])
        base_times.append(dt)
        dt, _ = _timed(lambda: [simulate(c, "reduced") for c in sub_configs])
        simulate_times.append(dt)
    base_ms = 1e3 * statistics.median(base_times) * n / len(subset)
    simulate_ms = 1e3 * statistics.median(simulate_times) * n / len(subset)
    reference = [baseline_mission(c, REFERENCE_RTOL, REFERENCE_ATOL) for c in sub_configs]

    dev_base, differ_base = max_deviation_rad(result, subset, base_out)
    dev_ref, differ_ref = max_deviation_rad(result, subset, reference)
    released = int(np.count_nonzero(result.status == "released"))
    goal_ms = base_ms / SPEEDUP_GOAL

    out = []
    for workers in (1, 2):
        ms = small[workers]
        out.append([f"batch [ms], {n:,} reduced missions ({released} released), {workers} process"
                    f"{'es' if workers > 1 else ''}, step {DEFAULT_STEP_S:.0f} s; baseline: loop "
                    f"of solve_ivp DOP853 rtol {BASELINE_RTOL:.0e} with events, timed on "
                    f"{len(subset)} missions x {n // len(subset)}",
                    f"{ms:.0f}", f"{goal_ms:.0f}", f"{base_ms:.0f}", f"{base_ms / ms:.0f}x faster",
                    "yes" if ms <= goal_ms else "NO"])
    out.append([f"batch [ms], 1 process, vs a loop of simulate(cfg, 'reduced') (timed on "
                f"{len(subset)} missions x {n // len(subset)})", f"{small[1]:.0f}", "-",
                f"{simulate_ms:.0f}", f"{simulate_ms / small[1]:.0f}x faster", "-"])
    out.append([f"batch [ms], {len(large_configs):,} missions (80 x 50 grid), 2 processes; "
                "baseline: the same in 1 process", f"{large[2]:.0f}", "-", f"{large[1]:.0f}",
                f"{large[1] / large[2]:.1f}x faster", "-"])
    for text, dev, differ in (
            (f"the baseline loop (rtol {BASELINE_RTOL:.0e})", dev_base, differ_base),
            (f"DOP853 at rtol {REFERENCE_RTOL:.0e}", dev_ref, differ_ref)):
        out.append([f"max deviation [rad] of release true anomaly and amplitude from {text}, "
                    f"{len(subset)} missions ({differ} statuses differ)", f"{dev:.1e}",
                    f"{DEVIATION_GOAL_RAD:.0e}", "-", "-",
                    "yes" if dev <= DEVIATION_GOAL_RAD and not differ else "NO"])
    return out


def main() -> int:
    from run import markdown

    print(markdown(rows()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
