"""simulate against bare integrations of the same right-hand side, alternated in one run (issue
25: the reduced model no slower than bare solve_ivp without events, 1.0x; the full model with its
tension extremes and slack tracked at least 2x faster than bare solve_ivp).

The same right-hand side as simulate's: the state as floats (y.tolist()), the config's reel-rate
law (mission.rules.control_law_of) and the model's derivatives; no events, no samples, no
tension track. Baselines, over the span simulate flew (to its release):
  solve_ivp RK45 rtol 1e-8 (the library rows' baseline, bench/run.py), the issue's "bare
  solve_ivp"; solve_ivp DOP853 at simulate's own tolerances (reduced: rtol 3e-13, atol 1e-15);
  scipy's ode dop853 at those tolerances, the Fortran integrator simulate drives: what the
  rules' events, the samples, the event refinements and the tension track add.
Each round times every case once, in turn; the figures are medians over the rounds of the CPU
time of this process (time.process_time: the host is shared, and a loaded host's wall time
counts the other processes). `python bench/bench_simulate.py [ROUNDS]` prints the rows alone.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

from scipy.integrate import ode, solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tether_deployer.core.config import MissionConfig  # noqa: E402
from tether_deployer.core.fidelity import dynamics_for  # noqa: E402
from tether_deployer.flight.simulate import ATOL, RTOL, simulate  # noqa: E402
from tether_deployer.mission.rules import control_law_of  # noqa: E402

MISSIONS = {"default mission": MissionConfig(), "lambda 350 m": MissionConfig(lambda_m=350.0)}
#: issue 25's goals: simulate's time over bare solve_ivp's (RK45 rtol 1e-8)
GOAL_RATIO = {"reduced": 1.0, "full": 0.5}


def same_rhs(cfg, dyn):
    """simulate's right-hand side without the rules: the state as floats, the law, dy/dt."""
    law, lam, limit = control_law_of(cfg), cfg.lambda_m, cfg.reel_rate_max_mps

    def rhs(_t, y):
        y = y.tolist()
        return dyn.derivatives(y, law.rate_mps(y[2], lam, limit))

    return rhs


def cases(cfg, model: str):
    """(name, fn) of simulate and its baselines on one mission and model; the span simulate
    flew; the summary."""
    result = simulate(cfg, model)
    t_end = float(result.time_s[-1])
    dyn = dynamics_for(cfg, model)
    y0 = dyn.initial_state(cfg.initial_true_anomaly_rad, cfg.initial_amplitude_rad, 0.0,
                           cfg.initial_length_m)
    rhs = same_rhs(cfg, dyn)
    out = [("simulate", lambda: simulate(cfg, model)),
           ("solve_ivp RK45 rtol 1e-8",
            lambda: solve_ivp(rhs, (0.0, t_end), y0, method="RK45", rtol=1e-8, atol=1e-9))]
    if model == "reduced":
        rtol, atol = RTOL[model], ATOL[model]

        def fortran():
            solver = ode(rhs)
            solver.set_integrator("dop853", rtol=rtol, atol=atol, nsteps=10**6)
            solver.set_initial_value(y0, 0.0)
            solver.integrate(t_end)

        out += [(f"solve_ivp DOP853 rtol {rtol:g} atol {atol:g}",
                 lambda: solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=rtol,
                                   atol=atol)),
                (f"ode dop853 (Fortran) rtol {rtol:g} atol {atol:g}", fortran)]
    return out, result.summary()


def rows(rounds: int = 7) -> list[list[str]]:
    out = []
    for model in ("reduced", "full"):
        for name, cfg in MISSIONS.items():
            timed, summary = cases(cfg, model)
            times = {case: [] for case, _fn in timed}
            for _ in range(rounds):
                for case, fn in timed:
                    start = time.process_time()
                    fn()
                    times[case].append(time.process_time() - start)
            ms = {case: 1e3 * statistics.median(t) for case, t in times.items()}
            ours = ms["simulate"]
            for case, base in list(ms.items())[1:]:
                goal = GOAL_RATIO[model] if case.startswith("solve_ivp RK45") else None
                ratio = ours / base
                out.append([
                    f"simulate {model} model [ms CPU], {name} ({summary['orbits']:.1f} orbits, "
                    f"{summary['status']}); baseline: {case}, the same rhs, no events",
                    f"{ours:.1f}", f"<= {goal:g}x the baseline" if goal else "-", f"{base:.1f}",
                    f"{ratio:.2f}x the baseline's time",
                    ("yes" if ratio <= goal else "NO") if goal else "-"])
    return out


if __name__ == "__main__":
    for row in rows(int(sys.argv[1]) if len(sys.argv) > 1 else 7):
        print(" | ".join(row))
