"""Study 6: the release on what the spacecraft measures, and on eccentric orbits.

Release accuracy against sensor quality: the sampled closed loop (flight.plant.run_sampled_mission,
full model, 1 Hz) on the realistic suite of config/sensors.yaml with the exit-angle sensor's
noise and the encoder's grade varied, with the estimator (state_source estimate) and without it
(measured: today's logic on the raw angle and its difference). Each row against the truth-fed
loop: alpha at the release, the release time, the amplitude and dh. Then the eccentric orbits:
the amplitude rule and the perigee rule (flight.simulate, and the perigee rule through the
estimator).
"""

from __future__ import annotations

import math
from pathlib import Path

from ..core.config import MissionConfig
from ..core.config import load as load_config
from ..core.schema import sensor_key as k
from ..core.tables import markdown_table
from ..flight.plant import run_sampled_mission
from ..flight.simulate import simulate

CONFIG = Path(__file__).resolve().parents[2] / "config"
KM = 1e-3
ANGLE_NOISE_DEG = (0.01, 0.1, 0.3, 1.0)
ENCODERS = {"1 cm, slip 1 mm/s^0.5": (0.01, 1e-3), "10 cm, slip 1 cm/s^0.5": (0.1, 1e-2)}
# (input, relative GNSS on, encoder): the raw readings do not use the GNSS
FINE, COARSE = ENCODERS
CASES = (("estimate", True, FINE), ("estimate", False, FINE), ("estimate", False, COARSE),
         ("measured", False, FINE))
TARGET_PERIGEE_M = -72000.0


def sensor_suite(cfg: MissionConfig) -> dict:
    """config/sensors.yaml's sensor keys (its suite), to put on another mission."""
    return {key: value for key, value in load_config(CONFIG / "sensors.yaml").as_dict().items()
            if key.startswith("sensor_")}


def _row(summary: dict, truth: dict) -> dict:
    r, t = summary["release"], truth["release"]
    if summary["status"] != "released" or r is None:
        return {"status": summary["status"]}
    return {"status": "released", "alpha_deg": math.degrees(r["alpha_rad"]),
            "time_error_s": r["time_s"] - t["time_s"],
            "amplitude_error_deg": r["amplitude_deg"] - t["amplitude_deg"],
            "delta_h_error_km": (r["delta_h_two_body_m"] - t["delta_h_two_body_m"]) * KM}


def sensor_grid() -> tuple[dict, dict]:
    base = MissionConfig(control_rate_hz=1.0)
    suite = sensor_suite(base)
    for rate_key in [key for key in suite if key.endswith("_rate_hz") and "gnss" not in key]:
        suite[rate_key] = 0.0  # every control step (1 Hz here)
    truth = run_sampled_mission(base).summary()
    grid = {}
    for source, gnss, encoder in CASES:
        quantum, walk = ENCODERS[encoder]
        for noise in ANGLE_NOISE_DEG:
            cfg = base.replace(**{**suite, k("exit_angle", "noise"): math.radians(noise),
                                  k("reel_length", "quantum"): quantum,
                                  k("reel_length", "bias_walk"): walk,
                                  k("gnss", "dropout"): suite[k("gnss", "dropout")] if gnss
                                  else 1.0}, state_source=source)
            grid[(source, gnss, encoder, noise)] = _row(run_sampled_mission(cfg).summary(),
                                                        truth)
    return grid, truth


def eccentric_rows() -> list[tuple[str, dict]]:
    rows = []
    for e in (0.01, 0.02):
        base = MissionConfig(eccentricity=e)
        rule = base.replace(release_rule="perigee", target_perigee_altitude_m=TARGET_PERIGEE_M,
                            target_amplitude_deg=80.0)
        rows.append((f"e = {e}, amplitude rule (74.5 deg)", simulate(base).summary()))
        rows.append((f"e = {e}, perigee rule (-72 km)", simulate(rule).summary()))
        measured = rule.replace(control_rate_hz=1.0, state_source="estimate",
                                **sensor_suite(rule))
        rows.append((f"e = {e}, perigee rule, estimator, sensors.yaml at 1 Hz",
                     run_sampled_mission(measured).summary()))
    return rows


def _cell(row: dict, key: str, fmt: str) -> str:
    return format(row[key], fmt) if key in row else row["status"]


def sensing_study(out: Path) -> tuple[str, dict]:
    grid, truth = sensor_grid()
    _plot(grid, out / "sensing.png")
    rows = [[source, "2 m, 0.1 Hz" if gnss else "off", encoder, f"{noise:g}",
             _cell(row, "alpha_deg", ".3f"), _cell(row, "time_error_s", "+.0f"),
             _cell(row, "amplitude_error_deg", "+.2f"), _cell(row, "delta_h_error_km", "+.2f")]
            for (source, gnss, encoder, noise), row in grid.items()]
    table = markdown_table(["input", "relative GNSS", "encoder", "angle noise [deg]",
                            "alpha at release [deg]", "release time error [s]",
                            "amplitude error [deg]", "dh error [km]"], rows)
    ecc = eccentric_rows()
    rows2 = []
    for name, s in ecc:
        r = s["release"] or {}
        entry = r.get("entry")
        rows2.append([name, s["status"], f"{s['orbits']:.2f}",
                      f"{r.get('amplitude_deg', math.nan):.1f}",
                      f"{r.get('perigee_altitude_m', math.nan) * KM:.1f}",
                      f"{math.degrees(entry['flight_path_angle_rad']):.2f}" if entry
                      else "no entry (released below the entry interface)" if r else "-"])
    table2 = markdown_table(["case", "status", "orbits", "amplitude at release [deg]",
                             "perigee altitude [km]", "entry flight-path angle [deg]"], rows2)
    tr = truth["release"]
    text = ("## 6. Sensors and estimation; eccentric orbits\n\n"
            "Release accuracy against sensor quality (`sensing.png`): the sampled loop (full "
            "model, 1 Hz) on config/sensors.yaml's suite with the exit-angle noise and the "
            "encoder varied, through the estimator (estimate) or on the raw readings "
            "(measured: alpha the latest exit angle, alpha_dot the difference of the last two), "
            f"against the truth-fed loop (release at {tr['time_s']:.0f} s, alpha "
            f"{math.degrees(tr['alpha_rad']):.3f} deg: a 1 Hz sample after the crossing, "
            f"{tr['amplitude_deg']:.2f} deg, dh {tr['delta_h_two_body_m'] * KM:.2f} km).\n\n"
            + table + "\n"
            "The raw readings fire on noise: the difference of two angle readings 1 s apart has "
            "a noise of sqrt(2) sigma per second, 2.5e-3 rad/s at 0.1 deg, above the peak "
            "libration rate, so the energy estimate crosses the target at once (study 4's "
            "1e-4 rad/s rate noise, which already fired at 54.5 deg, is 25 times less). The "
            "estimator fuses the same readings through the dynamics (and the relative GNSS "
            "fixes the angle sensor's drift; without it the drift, 1e-5 rad/s^0.5, is "
            "unobservable and stays in the angle).\n\n"
            "Eccentric orbits: the amplitude rule against the perigee rule (release_rule "
            "perigee, target -72 km, the circular mission's two-body perigee; the reel holds "
            "at 80 deg at most).\n\n" + table2 + "\n"
            "On these orbits the first crossings already give the target perigee (the mother "
            "itself is low at perigee: 200 km at e = 0.01, 134 km at e = 0.02), so the perigee "
            "rule releases within half an orbit from the 40 deg libration, without pumping; at "
            "e = 0.02 that first crossing overshoots the target (a lower perigee, a steeper "
            "entry). The amplitude rule pumps for 3 to 4 orbits and misses: short of the "
            "perigee at e = 0.01, below the entry interface at release at e = 0.02.\n")
    data = {"truth": tr, "grid": {" | ".join(map(str, key)): v for key, v in grid.items()},
            "eccentric": {name: s["release"] for name, s in ecc}}
    return text, data


def _plot(grid: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    quantities = (("alpha_deg", "|alpha| at release [deg]"),
                  ("amplitude_error_deg", "|amplitude error| [deg]"),
                  ("delta_h_error_km", "|dh error| [km]"))
    for ax, (key, label) in zip(axes, quantities, strict=True):
        for source, gnss, encoder in CASES:
            ys = [abs(grid[(source, gnss, encoder, n)].get(key, math.nan))
                  for n in ANGLE_NOISE_DEG]
            ax.loglog(ANGLE_NOISE_DEG, [max(y, 1e-4) for y in ys],
                      "-o" if source == "estimate" else "--x",
                      label=f"{source}, GNSS {'on' if gnss else 'off'}, encoder {encoder}")
        ax.set_xlabel("exit-angle noise [deg]")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("Release against the truth-fed loop (full model, 1 Hz): estimator vs raw")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
