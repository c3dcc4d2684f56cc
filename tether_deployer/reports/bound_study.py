"""The bound's study (issue 26): dh_max against the tension floor, the length cap and the time
allowed; a mesh study; the largest feasible tension floor; the optimal reel profile's figure.

`tether-deployer bound --study OUT` writes OUT/bound.json, OUT/bound_table.md and
OUT/bound_profile.png (docs/studies/bound.md quotes them).
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..core.config import MissionConfig
from ..core.tables import markdown_table
from ..flight.simulate import simulate
from ..jsonable import to_json
from ..optimal.bound import BoundProblem, default_warm_starts, reflight

KM = 1e-3
TENSION_FLOORS_N = (0.0, 0.15, 0.3, 0.5)
LENGTH_CAPS_M = (26400.0, 30000.0, 60000.0)
ORBITS = (3.0, 5.0, 10.0)
GRID_MESH_PER_ORBIT = 60  # intervals per orbit allowed
MESH_STUDY_PER_ORBIT = (30, 60, 120)
FIRST_STRETCH = ((0.25, 40), (0.25, 80), (1.0, 160))  # (orbits, intervals)
MESH_CELLS = ((3.0, 30000.0, 0.0), (3.0, 30000.0, 0.3), (10.0, 60000.0, 0.0))
GIVE_UP_AFTER = 2  # warm starts found infeasible by IPOPT before a cell is called infeasible


def _km(value_m) -> str:
    return "infeasible" if value_m is None else f"{value_m * KM:.1f}"


def paper_law(cfg: MissionConfig, target_deg: float):
    """The paper's law on the reduced model at a target: (dh two-body [m], min tension [N])."""
    res = simulate(replace(cfg, model="reduced", target_amplitude_deg=target_deg))
    return res.release["delta_h_two_body_m"], res.summary()["tension_min_n"], res


def plot_profile(path: Path, sol, law, title: str) -> None:
    """The optimal reel profile (length, rate, tension, alpha) against the paper's law."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    period = law.config.orbit.period_s
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    t_opt, t_law = sol.time_s / period, law.time_s / period
    axes[0].plot(t_opt, sol.reel_length_m * KM, label="bound (optimal)")
    axes[0].plot(t_law, law.reel_length_m * KM, "--", label="paper's law, 74.5 deg")
    axes[0].set_ylabel("reel length [km]")
    axes[0].legend(loc="best", fontsize=8)
    axes[1].plot(t_opt, sol.reel_rate_mps)
    axes[1].plot(t_law, law.reel_rate_mps, "--")
    axes[1].set_ylabel("reel rate [m/s]")
    axes[2].plot(sol.colloc_time_s / period, sol.colloc_tension_n)
    axes[2].plot(t_law, law.tension_n, "--")
    axes[2].set_ylabel("tension [N]")
    axes[3].plot(t_opt, np.degrees(sol.alpha_rad))
    axes[3].plot(t_law, np.degrees(law.alpha_rad), "--")
    axes[3].set_ylabel("alpha [deg]")
    axes[3].set_xlabel("time [orbits]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_bound_study(out: str | Path, cfg: MissionConfig | None = None,
                    floors=TENSION_FLOORS_N, caps=LENGTH_CAPS_M, orbits_list=ORBITS,
                    mesh_per_orbit: int = GRID_MESH_PER_ORBIT, progress=print) -> dict:
    """The grid, the mesh study, the largest floor and the figure; returns what it wrote."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = cfg or MissionConfig(model="reduced")
    t_start = time.perf_counter()
    grid = []
    problems: dict[int, BoundProblem] = {}
    # the largest floor any profile keeps over the first stretch of the mission (no release):
    # a floor above it is infeasible whatever the time allowed and the cap
    period = cfg.orbit.period_s
    first = []
    for fraction, n_int in FIRST_STRETCH:
        value, status = BoundProblem(cfg, n_int).max_floor_n(fraction * period)
        first.append({"orbits": fraction, "intervals": n_int, "floor_n": value,
                      "status": status})
        progress(f"largest floor over the first {fraction:g} orbit ({n_int} intervals): "
                 f"{value:.4f} N ({status})")
    ceiling = max(r["floor_n"] for r in first if r["status"] == "Solve_Succeeded")
    for orbits in orbits_list:
        n_int = int(round(mesh_per_orbit * orbits))
        problem = problems.setdefault(n_int, BoundProblem(cfg, n_int))
        for cap in caps:
            for floor in floors:
                if floor > ceiling:
                    grid.append({"orbits": orbits, "length_cap_m": cap, "tension_min_n": floor,
                                 "intervals": n_int, "feasible": False, "best": None,
                                 "delta_h_two_body_m": None, "solves": [],
                                 "infeasible_by": f"first-stretch floor {ceiling:.4f} N"})
                    progress(f"bound: {orbits:g} orbits, cap {cap * KM:g} km, floor {floor:g} "
                             f"N: infeasible (above {ceiling:.4f} N)")
                    continue
                result = problem.bound(floor, cap, orbits, give_up_after=GIVE_UP_AFTER)
                row = result.summary()
                best = result.best
                if best is not None:
                    check = reflight(cfg, best)
                    row["reflight"] = to_json(check.__dict__)
                grid.append(row)
                progress(f"bound: {orbits:g} orbits, cap {cap * KM:g} km, floor {floor:g} N: "
                         f"{_km(row['delta_h_two_body_m'])} km "
                         f"({sum(s.solve_time_s for s in result.solutions):.1f} s)")
    mesh = []
    by_cell = {(r["orbits"], r["length_cap_m"], r["tension_min_n"]): r for r in grid}
    for orbits, cap, floor in MESH_CELLS:
        # the grid's best warm start, on each mesh
        cell = by_cell.get((orbits, cap, floor))
        if cell is None or cell["best"] is None:
            continue
        warm = [w for w in default_warm_starts(orbits) if w.name == cell["best"]["warm_start"]]
        for per_orbit in MESH_STUDY_PER_ORBIT:
            n_int = int(round(per_orbit * orbits))
            problem = problems.setdefault(n_int, BoundProblem(cfg, n_int))
            result = problem.bound(floor, cap, orbits, warm)
            row = result.summary()
            if result.best is not None:
                row["reflight"] = to_json(reflight(cfg, result.best).__dict__)
            mesh.append(row)
            progress(f"mesh: {n_int} intervals, {orbits:g} orbits, cap {cap * KM:g} km, floor "
                     f"{floor:g} N: {_km(row['delta_h_two_body_m'])} km")
    n3 = int(round(mesh_per_orbit * 3.0))

    law_rows = {t: paper_law(cfg, t) for t in (65.0, 74.5)}
    fig_problem = problems.setdefault(n3, BoundProblem(cfg, n3))
    fig_cell = fig_problem.bound(0.0, 30000.0, 3.0)
    plot_profile(out / "bound_profile.png", fig_cell.best, law_rows[74.5][2],
                 f"bound, tension >= 0, length <= 30 km, 3 orbits ({n3} intervals): dh "
                 f"{fig_cell.best.delta_h_two_body_m * KM:.0f} km; paper's law "
                 f"{law_rows[74.5][0] * KM:.1f} km")
    fig_cell_03 = fig_problem.bound(0.3, 30000.0, 3.0)
    plot_profile(out / "bound_profile_03.png", fig_cell_03.best, law_rows[74.5][2],
                 f"bound, tension >= 0.3 N, length <= 30 km, 3 orbits ({n3} intervals): dh "
                 f"{fig_cell_03.best.delta_h_two_body_m * KM:.0f} km")

    table = bound_table(grid, floors, caps, orbits_list)
    mesh_table = markdown_table(
        ["orbits", "cap [km]", "floor [N]", "intervals", "dh_max [km]", "re-flown dh [km]",
         "re-flown min T [N]", "t_f [orbits]", "librations", "solves [s]"],
        [[f"{r['orbits']:g}", f"{r['length_cap_m'] * KM:g}", f"{r['tension_min_n']:g}",
          str(r["intervals"]), _km(r["delta_h_two_body_m"]),
          _km(r["reflight"]["delta_h_two_body_m"]) if r.get("reflight") else "-",
          f"{r['reflight']['tension_min_n']:.3f}" if r.get("reflight") else "-",
          f"{r['best']['final_time_s'] / cfg.orbit.period_s:.3f}" if r["best"] else "-",
          str(r["best"]["librations"]) if r["best"] else "-",
          f"{sum(s['solve_time_s'] for s in r['solves']):.1f}"] for r in mesh])
    law_table = markdown_table(
        ["paper's law target [deg]", "dh two-body [km]", "min tension [N]"],
        [[f"{t:g}", f"{v[0] * KM:.1f}", f"{v[1]:.3f}"] for t, v in law_rows.items()])
    floor_table = markdown_table(
        ["first stretch [orbits]", "intervals", "largest floor [N]", "IPOPT"],
        [[f"{r['orbits']:g}", str(r["intervals"]), f"{r['floor_n']:.4f}", r["status"]]
         for r in first])
    data = {"grid": grid, "mesh": mesh, "largest_floor": first,
            "paper_law": {str(t): {"delta_h_two_body_m": v[0], "tension_min_n": v[1]}
                          for t, v in law_rows.items()},
            "mesh_per_orbit": mesh_per_orbit, "wall_time_s": time.perf_counter() - t_start}
    (out / "bound.json").write_text(json.dumps(to_json(data), indent=1))
    (out / "bound_table.md").write_text(
        "## dh_max [km] (two-body perigee minus the orbit radius)\n\n" + table
        + "\n\n## Mesh study\n\n" + mesh_table + "\n\n## The paper's law (reduced)\n\n"
        + law_table + "\n\n## The largest floor over the first stretch (no release)\n\n"
        + floor_table + "\n")
    return data


def bound_table(grid, floors, caps, orbits_list) -> str:
    """dh_max [km] by (orbits, cap) rows and tension floor columns, with the best solve's
    number of librations."""
    by = {(r["orbits"], r["length_cap_m"], r["tension_min_n"]): r for r in grid}
    rows = []
    for orbits in orbits_list:
        for cap in caps:
            cells = []
            for floor in floors:
                r = by.get((orbits, cap, floor))
                if r is None:
                    cells.append("not run")
                elif r["best"] is None:
                    cells.append("infeasible")
                else:
                    b = r["best"]
                    # to the km: the grid's mesh (60 intervals per orbit) is within about 1 km
                    # of its limit (the mesh study), so a tenth would be noise
                    cells.append(f"{r['delta_h_two_body_m'] * KM:.0f} ({b['librations']} lib)")
            rows.append([f"{orbits:g}", f"{cap * KM:g}", *cells])
    return markdown_table(["orbits", "cap [km]", *[f"T >= {f:g} N" for f in floors]], rows)

