"""`tether-deployer study --out DIR`: the trade studies of a mission designer, as tables and plots.

1. Tether length needed for a perigee change, with and without the swing law.
2. Amplitude at release, perigee change, librations and orbits against lambda and the initial
   amplitude.
3. What the mother's eccentricity and the tether's stiffness and damping change.
4. Robustness: reel rate limits, sensor noise on alpha and its rate, a 1 s command delay.
5. The deployment before the final phase: none, static, dynamic (YES2-like, brake-driven).
6. Sensors and estimation, and the perigee release rule on eccentric orbits (reports.sensing).
7. A real tether: the swing law on the beads model (reports.study_beads).

Studies 1 to 3 and 5 use the reference integrator (flight.simulate); study 4 the sampled closed
loop of the node suite without ROS (flight.plant.run_sampled_mission), at 1 Hz control.
"""

from __future__ import annotations

import json
import math
import random
from pathlib import Path

from scipy.optimize import brentq

from ..core.config import MissionConfig, load
from ..core.constants import EARTH_RADIUS_M
from ..core.perigee import free_libration_release
from ..core.tables import markdown_table as _table
from ..flight.plant import run_sampled_mission
from ..flight.simulate import simulate
from .sensing import sensing_study
from .study_beads import beads_study

BASE = MissionConfig()
DH_TARGET_M = -330e3
KM = 1e-3


def _release(summary: dict, key: str, scale: float = 1.0, digits: int = 1) -> str:
    release = summary.get("release")
    return f"{release[key] * scale:.{digits}f}" if release else "-"


def length_for_perigee_change(dh_m: float = DH_TARGET_M) -> tuple[str, dict]:
    """Study 1: the tether length that gives dh_m."""
    free40 = brentq(lambda l: free_libration_release(l, math.radians(40.0), 6645e3).delta_h_m
                    - dh_m, 1e3, 1e5, xtol=1.0)
    rows, data = [["free libration, 40 deg (YES2 style), paper's formula", f"{free40 * KM:.2f}",
                   "-"]], {"free_40_deg_m": free40}
    for lam in (500.0, 750.0):
        def dh_of(length, lam=lam):
            s = simulate(BASE.replace(model="reduced", lambda_m=lam, initial_length_m=length))
            return s.summary()["release"]["delta_h_two_body_m"] - dh_m

        length = brentq(dh_of, 10e3, 40e3, xtol=5.0)
        s = simulate(BASE.replace(model="reduced", lambda_m=lam, initial_length_m=length))
        release_len = s.summary()["release"]["length_m"]
        rows.append([f"swing law, lambda {lam:.0f} m, to 74.5 deg (reduced model, two-body)",
                     f"{length * KM:.2f} (initial), {release_len * KM:.2f} (at release)",
                     f"{(free40 - release_len) * KM:.2f}"])
        data[f"swing_lambda_{lam:.0f}_m"] = {"initial_m": length, "release_m": release_len}
    text = (f"## 1. Tether length for dh = {dh_m * KM:.0f} km\n\n"
            + _table(["case", "length [km]", "saved against YES2 style [km]"], rows))
    return text, data


def lambda_and_amplitude_study(out: Path) -> tuple[str, dict]:
    """Study 2: amplitude at release and dh against lambda and the initial amplitude."""
    rows, data = [], {"lambda": [], "initial_amplitude": []}
    for lam in (200.0, 350.0, 500.0, 750.0, 1000.0):
        s = simulate(BASE.replace(model="reduced", lambda_m=lam)).summary()
        data["lambda"].append((lam, s))
        rows.append([f"lambda {lam:.0f} m", s["status"], _release(s, "amplitude_deg"),
                     _release(s, "delta_h_m", KM), s["librations"], f"{s['orbits']:.2f}"])
    for amp in (10.0, 20.0, 30.0, 40.0, 50.0, 60.0):
        s = simulate(BASE.replace(model="reduced", initial_amplitude_deg=amp)).summary()
        data["initial_amplitude"].append((amp, s))
        rows.append([f"initial amplitude {amp:.0f} deg", s["status"],
                     _release(s, "amplitude_deg"), _release(s, "delta_h_m", KM),
                     s["librations"], f"{s['orbits']:.2f}"])
    _plot_study2(data, out)
    text = ("## 2. Against lambda and the initial amplitude (target 74.5 deg, reduced model)\n\n"
            + _table(["case", "status", "amplitude at release [deg]", "dh [km]", "librations",
                      "orbits"], rows)
            + "\nThe amplitude at release is set by the target; lambda and the initial amplitude "
              "set how long it takes (`study2.png`).\n")
    return text, {k: [(x, s["orbits"]) for x, s in v] for k, v in data.items()}


def _plot_study2(data: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), dpi=100)
    for ax, (key, label) in zip(axes, (("lambda", "lambda [m]"),
                                       ("initial_amplitude", "initial amplitude [deg]")),
                                strict=True):
        xs = [x for x, _ in data[key]]
        ax.plot(xs, [s["orbits"] for _, s in data[key]], "o-", label="orbits to release")
        ax.plot(xs, [s["librations"] for _, s in data[key]], "s-", label="complete librations")
        ax.set_xlabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "study2.png")
    plt.close(fig)


def orbit_and_tether_study() -> tuple[str, dict]:
    """Study 3: eccentricity, stiffness, damping (full model)."""
    cases = [("reference (e = 0, EA 19.6 kN, C 1e4 N s)", {})]
    cases += [(f"eccentricity {e}", {"eccentricity": e}) for e in (0.005, 0.01, 0.02)]
    cases += [(f"EA {ea:.0f} N", {"tether_stiffness_n": ea}) for ea in (5e3, 2e5)]
    cases += [(f"damping {c:.0f} N s", {"tether_damping_n_s": c}) for c in (1e3, 1e5)]
    rows, data = [], {}
    for name, change in cases:
        s = simulate(BASE.replace(**change), "full").summary()
        data[name] = s
        slack = s["slack"]
        rows.append([name, s["status"], f"{s['orbits']:.3f}", _release(s, "amplitude_deg", 1, 2),
                     _release(s, "delta_h_two_body_m", KM, 2),
                     _release(s, "delta_h_m", KM, 2),
                     _release(s, "perigee_altitude_m", KM, 2),
                     f"{s['tension_min_n']:.2f} .. {s['tension_max_n']:.2f}",
                     f"{slack['episodes']}, {slack['total_s']:.0f} s, "
                     f"{slack['max_slack_m']:.0f} m"])

    def formula_minus_two_body_km(name):
        release = data[name]["release"]
        return (release["delta_h_m"] - release["delta_h_two_body_m"]) * KM

    eccentric = data["eccentricity 0.02"]["release"]
    capsule_altitude = math.hypot(*eccentric["capsule_position_m"][:2]) - EARTH_RADIUS_M
    differences = ", ".join(f"{formula_minus_two_body_km(f'eccentricity {e}'):.1f} km at "
                            f"e = {e}" for e in (0.005, 0.01, 0.02))
    reference = data[cases[0][0]]["release"]
    text = ("## 3. Eccentricity, stiffness and damping (full model, lambda 750 m)\n\n"
            + _table(["case", "status", "orbits", "amplitude at release [deg]",
                      "dh two-body [km]", "dh paper's formula [km]", "perigee altitude [km]",
                      "tension [N]", "slack: episodes, in all, largest"], rows)
            + "\nAltitudes are above a sphere of Earth's equatorial radius, 6378.137 km "
              "(WGS-84); the tension range and the slack are over every step of the "
              "integrator (slack: reel length minus the capsule's distance). With e > 0 the "
              "orbit forces the libration (the theta_ddot term): the energy estimate reaches "
              "the target while the turning points stay lower, the tether goes slack and snaps "
              "more, and the mother's radius at release changes. The paper's dh formula takes "
              "the release velocity as horizontal, which it is on a circular orbit "
              f"({reference['delta_h_m'] * KM:.2f} km against "
              f"{reference['delta_h_two_body_m'] * KM:.2f} km) or at an apsis; off an apsis "
              "the mother's radial velocity enters, and the "
              f"formula is above the two-body perigee by {differences}. At e = 0.02 the "
              "release comes near perigee with the capsule "
              f"{capsule_altitude * KM:.1f} km up, already below the 120 km entry interface "
              "(so no entry is computed), its two-body perigee "
              f"{eccentric['perigee_altitude_m'] * KM:.1f} km up. Stiffness and damping barely "
              "move the libration (the stretch is under a metre) until the tether goes slack; "
              "then they set how hard it snaps taut and how much swing energy each snap "
              "dissipates.\n")
    return text, {k: {"orbits": v["orbits"], "release": v["release"]} for k, v in data.items()}


def robustness_study(seed: int = 1) -> tuple[str, dict]:
    """Study 4: the sampled closed loop at 1 Hz with perturbations."""
    cfg = BASE.replace(control_rate_hz=1.0)
    omega = cfg.orbit.mean_motion_rad_s

    def noisy(sigma_alpha, sigma_rate):
        rng = random.Random(seed)

        def measure(alpha, alpha_rate, _amplitude):
            a = alpha + rng.gauss(0.0, sigma_alpha)
            r = alpha_rate + rng.gauss(0.0, sigma_rate)
            x = math.sin(a) ** 2 + (r / omega) ** 2 / 3.0
            return a, r, math.asin(math.sqrt(min(1.0, x)))
        return measure

    cases = [("nominal (1 Hz control)", cfg, {})]
    cases += [(f"reel rate limit {v} m/s", cfg.replace(reel_rate_max_mps=v), {})
              for v in (1.0, 0.5, 0.25)]
    cases += [(f"noise 0.1 deg, {s:.0e} rad/s", cfg, {"measure": noisy(math.radians(0.1), s)})
              for s in (1e-5, 1e-4)]
    cases += [("command delay 1 s", cfg, {"delay_steps": 1}),
              ("command delay 10 s", cfg, {"delay_steps": 10})]
    rows, data = [], {}
    nominal = None
    for name, c, kwargs in cases:
        s = run_sampled_mission(c, **kwargs).summary()
        data[name] = s
        nominal = nominal or s
        d_dh = (s["release"]["delta_h_two_body_m"] - nominal["release"]["delta_h_two_body_m"]
                if s["release"] and nominal["release"] else float("nan"))
        rows.append([name, s["status"], f"{s['orbits']:.3f}", _release(s, "amplitude_deg", 1, 2),
                     _release(s, "alpha_rad", 180.0 / math.pi, 3),
                     _release(s, "delta_h_two_body_m", KM, 2), f"{d_dh * KM:+.2f}"])
    text = ("## 4. Robustness (sampled closed loop, full model)\n\n"
            + _table(["case", "status", "orbits", "amplitude at release [deg]",
                      "alpha at release [deg]", "dh two-body [km]", "change [km]"], rows)
            + "\nA rate limit below the law's peak (about 1.5 m/s) slows the pumping; at 1 m/s "
              "the hold comes at the same time but the slack-and-snap cycles after it "
              "dissipate swing energy, so the release comes at 67 deg. Noise of 1e-5 rad/s on "
              "the rate is harmless; 1e-4 rad/s (5 percent of the peak rate) makes the "
              "energy-based amplitude estimate cross the target early, and the release fires "
              "at a lower amplitude: the estimate needs filtering before flight. Delays of 1 "
              "to 10 s are negligible against a 3,100 s libration.\n")
    return text, {k: {"orbits": v["orbits"], "release": v["release"]} for k, v in data.items()}


CONFIG_DIR = Path(__file__).resolve().parents[2] / "config"
DEPLOYMENTS = (("none: the final phase from 40 deg at 25 km", "aslanov2015.yaml"),
               ("static, from 500 m", "static_then_swing.yaml"),
               ("dynamic (YES2-like), from 500 m", "dynamic_then_swing.yaml"))


def deployment_study(out: Path) -> tuple[str, dict]:
    """Study 5: the three deployments of config/ before the same final phase (full model)."""
    rows, data = [], {}
    dynamic = None
    for name, file in DEPLOYMENTS:
        result = simulate(load(CONFIG_DIR / file), "full", output_interval_s=10.0)
        s = result.summary()
        d = s["deployed"]
        before = result.time_s <= d["time_s"] if d else None
        ahead = -math.degrees(result.alpha_rad[before].min()) if d else None
        speed = result.reel_rate_mps[before].max() if d else None
        data[name] = {"orbits": s["orbits"], "deployed": d, "stage1": s["stage1"],
                      "release": s["release"], "ahead_deg": ahead, "fastest_mps": speed}
        rows.append([name, f"{d['time_s'] / 3600.0:.2f}" if d else "0",
                     f"{d['amplitude_deg']:.1f}" if d else "40.0",
                     f"{ahead:.1f}" if d else "-", f"{speed:.2f}" if d else "-",
                     f"{s['orbits']:.2f}", _release(s, "amplitude_deg", 1, 2),
                     _release(s, "delta_h_two_body_m", KM, 1)])
        if file.startswith("dynamic"):
            dynamic = result
    _plot_deployment(dynamic, out)
    text = ("## 5. The deployment before the final phase (full model, lambda 750 m, to 25 km)\n"
            "\n" + _table(["case", "deployed after [h]", "amplitude at hand-over [deg]",
                           "furthest ahead of the vertical while deploying [deg]",
                           "fastest payout [m/s]", "orbits to release (all)",
                           "amplitude at release [deg]", "dh two-body [km]"], rows)
            + "\nThe static law holds the tether near its Coriolis angle (-11.8 deg for "
              "c = 0.3, after a start-up overshoot; the motor's 3 m/s limit caps the "
              "exponential stage late) and brings it back to the vertical, so the swing law "
              "starts from almost nothing and needs most of the orbits. The dynamic "
              "deployment's brake stage, at up to 8 m/s with the motor idle, carries the "
              "tether far ahead of the vertical (YES2 planned a swing of about 45 deg); the "
              "brake's slow-down at the end swings it back, and the final phase starts from a "
              "larger swing and is shorter (`deployment.png`: stage 1 to 3.4 km, the brake "
              "stage, the hand-over, the pumping). The release itself is the same in all "
              "three: the target amplitude sets it.\n")
    return text, data


def _plot_deployment(result, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    hours = result.time_s / 3600.0
    fig, axes = plt.subplots(4, 1, figsize=(9, 9), dpi=100, sharex=True)
    series = ((result.reel_length_m * KM, "tether length l0 [km]"),
              (result.reel_rate_mps, "payout rate [m/s]"),
              (result.alpha_rad * 180.0 / math.pi, "alpha [deg]"),
              (result.tension_n, "tension [N]"))
    for ax, (values, label) in zip(axes, series, strict=True):
        ax.plot(hours, values, lw=0.8)
        ax.set_ylabel(label, fontsize=8)
        ax.grid(True, alpha=0.3)
        for event, style in ((result.stage1, "g--"), (result.deployed, "r--")):
            if event:
                ax.axvline(event["time_s"] / 3600.0, color=style[0], ls="--", lw=0.8)
    axes[-1].set_xlabel("time [h] (green: brake stage on; red: hand-over to the swing law)")
    fig.suptitle("config/dynamic_then_swing.yaml (flight.simulate, full model)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "deployment.png")
    plt.close(fig)


def run_studies(out_dir: str | Path) -> str:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    parts, data = [], {}
    for name, fn in (("length", length_for_perigee_change),
                     ("lambda_amplitude", lambda: lambda_and_amplitude_study(out)),
                     ("orbit_tether", orbit_and_tether_study),
                     ("robustness", robustness_study),
                     ("deployment", lambda: deployment_study(out)),
                     ("sensing", lambda: sensing_study(out)),
                     ("beads", lambda: beads_study(out))):  # reports.study_beads
        text, values = fn()
        parts.append(text)
        data[name] = values
    text = ("# Trade studies\n\nMade by `tether-deployer study --out docs/studies`. The mission "
            "is config/aslanov2015.yaml unless a row says otherwise.\n\n" + "\n".join(parts))
    (out / "studies.md").write_text(text)
    (out / "studies.json").write_text(json.dumps(data, indent=2, default=str))
    return text
