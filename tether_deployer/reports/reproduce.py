"""`tether-deployer reproduce --out DIR`: the paper's Section IV, value by value, and Figs. 2-4.

Nothing here is tuned to the paper's figures: each row gives the paper's value, the project's,
and where they differ, the reason that was found.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from ..core import averaging
from ..core.config import MissionConfig
from ..core.models import ReducedDynamics, paper_eq6_tension_n
from ..core.perigee import free_libration_release
from ..core.tables import markdown_table
from ..flight.simulate import simulate

CONTROLLED = MissionConfig()  # the defaults are the paper's controlled case (config/aslanov2015)
YES2 = MissionConfig(lambda_m=0.0, initial_length_m=30000.0, target_amplitude_deg=40.0)
LIBRATIONS = 5  # the paper: 74.5 deg "after 5 complete librations"


def amplitude_after_librations(lambda_m: float, librations: int = LIBRATIONS,
                               model: str = "reduced") -> float:
    """|alpha| [deg] at the end of the N-th complete libration (turning point 2N), pumping all
    the way (no hold); 90 if the tether goes over the top first."""
    cfg = CONTROLLED.replace(lambda_m=lambda_m, target_amplitude_deg=89.999,
                             release_after_librations=0, time_limit_orbits=20.0)
    result = simulate(cfg, model)
    points = result.turning_points
    if len(points) < 2 * librations:
        return 90.0
    return abs(points[2 * librations - 1]["alpha_deg"])


def lambda_for_amplitude(amplitude_deg: float = 74.5, librations: int = LIBRATIONS) -> float:
    """The lambda [m] whose pumping reaches amplitude_deg after N complete librations."""
    return brentq(lambda lam: amplitude_after_librations(lam, librations) - amplitude_deg,
                  50.0, 750.0, xtol=0.05)


def yes2_length_for(delta_h_m: float, amplitude_deg: float = 40.0) -> float:
    """Tether length [m] that gives delta_h from a free libration (paper's formula)."""
    amp = math.radians(amplitude_deg)
    return brentq(lambda l: free_libration_release(l, amp, YES2.orbit_radius_m).delta_h_m
                  - delta_h_m, 1000.0, 100000.0, xtol=1.0)


def printed_eq6_range(result) -> tuple[float, float]:
    """Tension by the paper's printed eq. [6] along a reduced-model trajectory."""
    cfg = result.config
    omega = cfg.orbit.mean_motion_rad_s
    dyn = ReducedDynamics(cfg.orbit, cfg.capsule_mass_kg)
    values = []
    for row, rate in zip(result.states, result.reel_rate_mps, strict=True):
        acc = dyn.derivatives(row, rate)[2]
        lam = cfg.lambda_m if rate != 0.0 else 0.0
        values.append(paper_eq6_tension_n(cfg.capsule_mass_kg, omega, row[1], row[2] / omega,
                                          acc / omega**2, row[3], lam))
    return min(values), max(values)


def _row(quantity, paper, project, note=""):
    return {"quantity": quantity, "paper": paper, "project": project, "note": note}


def largest_angle_deg(summary: dict) -> float:
    """The largest abs(alpha) [deg] the swing reaches, at a turning point (the hold and the release
    go by the energy estimate of the amplitude instead, which is larger while the law pumps)."""
    return max(abs(p["alpha_deg"]) for p in summary["turning_points"])


def formula_against_two_body(summary: dict) -> str:
    r = summary["release"]
    return (f"formula {r['delta_h_m'] * 1e-3:.1f}, two-body {r['delta_h_two_body_m'] * 1e-3:.1f}"
            f" ({(r['delta_h_m'] - r['delta_h_two_body_m']) * 1e-3:+.1f})")


def build_table(runs: dict) -> list[dict]:
    red, full = runs["reduced"], runs["full"]
    rs, fs = red.summary(), full.summary()
    yes2_free = free_libration_release(30000.0, math.radians(40.0), YES2.orbit_radius_m)
    yes2_full = simulate(YES2, "full").summary()["release"]
    lam_star = lambda_for_amplitude()
    star = simulate(CONTROLLED.replace(lambda_m=lam_star), "reduced").summary()  # the hold rule
    eccentric = {model: simulate(CONTROLLED.replace(eccentricity=0.02), model).summary()
                 for model in ("reduced", "full")}
    slack = fs["slack"]
    eq6_min, eq6_max = printed_eq6_range(red)
    dh_ctrl = rs["release"]["delta_h_m"]
    yes2_len = yes2_length_for(dh_ctrl)
    yes2_len_330 = yes2_length_for(-330e3)
    ctrl_len_330 = brentq(lambda l: free_libration_release(
        l, math.radians(74.5), YES2.orbit_radius_m).delta_h_m + 330e3, 1000.0, 1e5, xtol=1.0)
    amp5 = amplitude_after_librations(CONTROLLED.lambda_m)
    km = 1e-3
    return [
        _row("YES2 dh, 40 deg, 30 km, R0 6645 km [km]", "about -330",
             f"{yes2_free.delta_h_m * km:.1f} (formula), {yes2_free.delta_h_two_body_m * km:.1f} "
             f"(two-body), {yes2_full['delta_h_m'] * km:.1f} (full model run)",
             "formula and two-body agree: the release velocity is horizontal"),
        _row("complete librations to reach 74.5 deg (lambda 750 m)", "5",
             f"{rs['librations']} (reduced), {fs['librations']} (full)",
             "hold reached during libration " + str(rs["librations"] + 1)
             + ": 74.5 deg is the energy estimate of the amplitude"),
        _row("largest abs(alpha) reached, lambda 750 m [deg]", "74.5",
             f"{largest_angle_deg(rs):.1f} (reduced), {largest_angle_deg(fs):.1f} (full)",
             "at a turning point; the estimate reaches 74.5 deg on the swing that follows the "
             f"last turning point ({abs(rs['turning_points'][-1]['alpha_deg']):.1f}, "
             f"{abs(fs['turning_points'][-1]['alpha_deg']):.1f} deg), pumped by the law, and "
             "the release at the vertical comes before another turning point"),
        _row("orbits to release (lambda 750 m)", "about 4.2",
             f"{rs['orbits']:.2f} (reduced), {fs['orbits']:.2f} (full)", ""),
        _row("amplitude after 5 complete librations, lambda 750 m [deg]", "74.5",
             "over the top (90)" if amp5 >= 90.0 else f"{amp5:.1f}",
             "with lambda = 750 m the pumping passes 74.5 deg in 3 librations"),
        _row("lambda giving 74.5 deg after 5 complete librations [m]", "750",
             f"{lam_star:.0f}",
             f"abs(alpha) at the 10th turning point, pumping on; with the hold rule (hold at "
             f"{star['hold']['amplitude_deg']:.1f} deg, release at the vertical): "
             f"{star['librations']} librations, {star['orbits']:.2f} orbits, released at "
             f"{star['release']['amplitude_deg']:.2f} deg"),
        _row("tether length range, lambda 750 m [km]", "24 .. 25.3",
             f"{rs['length_min_m'] * km:.2f} .. {rs['length_max_m'] * km:.2f} (reduced), "
             f"{fs['length_min_m'] * km:.2f} .. {fs['length_max_m'] * km:.2f} (full)",
             "l0 + lambda alpha is invariant, so the range is at least 2 lambda alpha_m = "
             f"{2 * 750 * math.radians(74.5) * km:.2f} km at 74.5 deg"),
        _row(f"tether length range, lambda {lam_star:.0f} m [km]", "24 .. 25.3",
             f"{star['length_min_m'] * km:.2f} .. {star['length_max_m'] * km:.2f} (reduced)",
             "the hold rule, to the release"),
        _row("tension [N]", "below 2, always taut",
             f"{rs['tension_min_n']:.2f} .. {rs['tension_max_n']:.2f} (reduced), "
             f"{fs['tension_min_n']:.2f} .. {fs['tension_max_n']:.2f} (full)",
             f"printed eq. [6] gives {eq6_min:.2f} .. {eq6_max:.2f} on the same trajectory; "
             "it lacks the Coriolis term 2 alpha', which drives the tension to zero (slack) "
             "on the prograde swing above about 60 deg; the range is the integrator's, over "
             "all its steps"),
        _row("slack (tension zero), lambda 750 m, full model", "never (always taut)",
             f"{slack['episodes']} episodes, {slack['total_s']:.0f} s in all, the longest "
             f"{slack['longest_s']:.0f} s, up to {slack['max_slack_m']:.1f} m slack",
             "slack: reel length minus the capsule's distance; the first episode starts at "
             f"t = {slack['each'][0]['start_s']:.0f} s, the hold comes at "
             f"{fs['hold']['time_s']:.0f} s" if slack["episodes"] else ""),
        _row("dh at release [km]", "-335",
             f"{dh_ctrl * km:.1f} (reduced), {fs['release']['delta_h_m'] * km:.1f} (full); "
             f"two-body {rs['release']['delta_h_two_body_m'] * km:.1f}, "
             f"{fs['release']['delta_h_two_body_m'] * km:.1f}",
             f"release amplitude {rs['release']['amplitude_deg']:.1f} deg (the brake pumps "
             "on); formula and two-body agree: circular orbit, horizontal release"),
        _row("dh, formula against two-body, e = 0.02 [km]", "-",
             f"{formula_against_two_body(eccentric['reduced'])} (reduced), "
             f"{formula_against_two_body(eccentric['full'])} (full)",
             "the formula takes the release velocity as horizontal; off an apsis of an "
             "eccentric orbit it is not: the capsule's radial velocity at release is "
             f"{eccentric['reduced']['release']['capsule_velocity_mps'][0]:.1f} m/s (reduced), "
             f"{eccentric['full']['release']['capsule_velocity_mps'][0]:.1f} m/s (full)"),
        _row("tether saved against YES2 for the same dh [km]", "about 5",
             f"{(yes2_len - rs['release']['length_m']) * km:.1f}",
             f"YES2-style 40 deg needs {yes2_len * km:.1f} km for {dh_ctrl * km:.0f} km; "
             f"for -330 km: {yes2_len_330 * km:.1f} km at 40 deg, {ctrl_len_330 * km:.1f} km "
             "at 74.5 deg"),
    ]


def markdown(table: list[dict]) -> str:
    return markdown_table(["quantity", "paper", "project", "note"],
                          [[r["quantity"], r["paper"], r["project"], r["note"]] for r in table])


def figures(runs: dict, out: Path) -> list[Path]:
    """Figs. 2-4 of the reduced and the full model's runs (envelope from the reduced one)."""
    return mission_figures({f"{model} model": runs[model] for model in ("reduced", "full")}, out)


def mission_figures(runs: dict, out: Path) -> list[Path]:
    """The paper's Figs. 2-4 (alpha, tether length, tension against the true anomaly) of one or
    more MissionResults (label -> result) as PNG files in out: fig2_alpha.png, fig3_length.png,
    fig4_tension.png. Fig. 2 has the amplitude envelope of the averaged theory (exact law) of
    the first run, from its start to its hold; each release is a dotted line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    first = next(iter(runs.values()))
    cfg = first.config
    eps = cfg.lambda_m / (cfg.initial_length_m + cfg.lambda_m * cfg.initial_amplitude_rad)
    hold_theta = first.hold["theta_rad"] if first.hold else first.theta_rad[-1]
    grid = np.linspace(first.theta_rad[0], hold_theta, 300)
    envelope = np.degrees(averaging.amplitude_history(grid, cfg.initial_amplitude_rad, eps))
    paths = []
    panels = [("fig2_alpha.png", "alpha [deg]", lambda r: np.degrees(r.alpha_rad)),
              ("fig3_length.png", "tether length [km]", lambda r: r.length_m * 1e-3),
              ("fig4_tension.png", "tension [N]", lambda r: r.tension_n)]
    for name, label, value in panels:
        fig, ax = plt.subplots(figsize=(8, 4.5), dpi=100)
        for i, (run_label, r) in enumerate(runs.items()):
            ax.plot(r.theta_rad, value(r), ("-", "--", "-.", ":")[i % 4], label=run_label)
            if r.release:
                ax.axvline(r.release["theta_rad"], color="k" if i == 0 else "grey",
                           lw=0.8, ls=":")
        if name.startswith("fig2"):
            ax.plot(grid, envelope, "r-", lw=0.8, label="averaged theory (exact)")
            ax.plot(grid, -envelope, "r-", lw=0.8)
        ax.set_xlabel("true anomaly theta [rad]")
        ax.set_ylabel(label)
        ax.set_title(f"lambda = {cfg.lambda_m:.0f} m, release at the dotted line")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
        fig.tight_layout()
        path = out / name
        fig.savefig(path)
        plt.close(fig)
        paths.append(path)
    return paths


REPRODUCE_STAGES = 4  # progress(stage) is called after each: two runs, the table, the figures


def reproduce(out_dir: str | Path, progress=None) -> str:
    """Write the figures and the table (markdown and JSON) into out_dir; return the markdown.

    progress(stages_done): called after each of the REPRODUCE_STAGES stages (a progress bar)."""
    step = progress or (lambda _done: None)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    # 1 s samples for the full model, so that Fig. 4 shows the peaks of the snaps
    runs = {"reduced": simulate(CONTROLLED, "reduced")}
    step(1)
    runs["full"] = simulate(CONTROLLED, "full", output_interval_s=1.0)
    step(2)
    table = build_table(runs)
    step(3)
    figures(runs, out)
    step(4)
    text = markdown(table)
    (out / "reproduction.md").write_text(
        "# Reproduction of Aslanov (IAC-15-C1.7.9), Section IV\n\n"
        "Made by `tether-deployer reproduce`. Capsule 6 kg; tether EA 19.6 kN (0.5 mm Dyneema, "
        "E = 100 GPa), strain-rate damping 1e4 N s; R0 = 6645 km, mu = 3.986004418e14.\n\n"
        + text)
    (out / "reproduction.json").write_text(json.dumps(table, indent=2))
    return text
