"""The run's figures (PNG, matplotlib's Agg): histograms, the footprint, the sensitivities."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .summary import ELLIPSE_PROBABILITY, local_km, numpy_columns, read

HISTOGRAMS = (("delta_h_m", 1e-3, "delta h [km]"), ("perigee_altitude_m", 1e-3,
              "perigee altitude [km]"), ("entry_flight_path_angle_deg", 1.0,
              "entry flight-path angle [deg]"), ("downrange_m", 1e-3, "downrange [km]"),
              ("crossrange_m", 1e-3, "crossrange [km]"), ("peak_deceleration_g", 1.0,
              "peak deceleration [g]"), ("peak_heat_flux_w_m2", 1e-4,
              "peak heat flux [W/cm^2]"), ("time_of_flight_s", 1.0 / 60.0,
              "release to ground [min]"))


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figures(folder, summary: dict, out: Path) -> list[str]:
    plt = _plt()
    out = Path(out)
    names = [h[0] for h in HISTOGRAMS] + ["landing_latitude_deg", "landing_longitude_deg"]
    cols = numpy_columns(read(folder, names))
    paths = []

    fig, axes = plt.subplots(2, 4, figsize=(16, 7))
    for ax, (name, factor, label) in zip(axes.ravel(), HISTOGRAMS, strict=True):
        x = cols[name][np.isfinite(cols[name])] * factor
        if x.size:
            ax.hist(x, bins=60, color="tab:blue")
        ax.set_xlabel(label)
        ax.set_ylabel("samples")
    fig.suptitle(f"{summary['samples_written']} samples, {summary['landed']} landed")
    fig.tight_layout()
    paths.append(out / "histograms.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 6))
    lat, lon = cols["landing_latitude_deg"], cols["landing_longitude_deg"]
    ok = np.isfinite(lat) & np.isfinite(lon)
    ax.scatter(lon[ok], lat[ok], s=2, alpha=0.4, rasterized=True, label="landing points")
    for count, cluster in (summary.get("footprints_by_release_libration") or {}).items():
        geo = dict(cluster["footprint_ellipse_geographic"] or {},
                   mean_latitude_deg=cluster["mean_latitude_deg"],
                   mean_longitude_deg=cluster["mean_longitude_deg"])
        if not geo.get("center"):
            continue
        t = np.linspace(0.0, 2.0 * math.pi, 200)
        c, s = math.cos(math.radians(geo["angle_deg"])), math.sin(math.radians(geo["angle_deg"]))
        e = geo["center"][0] + geo["semi_major"] * c * np.cos(t) - geo["semi_minor"] * s * np.sin(t)
        n = geo["center"][1] + geo["semi_major"] * s * np.cos(t) + geo["semi_minor"] * c * np.sin(t)
        lat0, lon0 = geo["mean_latitude_deg"], geo["mean_longitude_deg"]
        # back from east/north km (summary.local_km) to degrees
        east1, north1 = local_km(lat0 + 1.0, lon0 + 1.0, lat0, lon0)
        ax.plot(lon0 + e / float(east1), lat0 + n / float(north1), "-",
                label=f"release after {count} librations ({100 * cluster['fraction_of_landed']:.0f}"
                      f" %): {100 * ELLIPSE_PROBABILITY:.0f} % ellipse, {geo['semi_major']:.0f} x "
                      f"{geo['semi_minor']:.0f} km")
    ax.set_xlabel("longitude [deg E]")
    ax.set_ylabel("latitude [deg N]")
    ax.set_title("footprint")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    paths.append(out / "footprint.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)

    sens = summary.get("sensitivities_spearman") or {}
    outputs = [k for k in sens if sens[k]]
    if outputs:
        keys = list(sens[outputs[0]])
        fig, ax = plt.subplots(figsize=(10, 0.5 * len(keys) + 2))
        y = np.arange(len(keys))
        width = 0.8 / len(outputs)
        for k, name in enumerate(outputs):
            vals = [sens[name][key] if sens[name][key] is not None else 0.0 for key in keys]
            ax.barh(y + k * width, vals, height=width, label=name)
        ax.set_yticks(y + 0.4 - width / 2, keys)
        ax.set_xlabel("Spearman rank correlation")
        ax.axvline(0.0, color="k", lw=0.5)
        ax.set_xlim(-1, 1)
        ax.legend(loc="best")
        ax.set_title("sensitivities: which input moves the outcome")
        fig.tight_layout()
        paths.append(out / "sensitivities.png")
        fig.savefig(paths[-1], dpi=90)
        plt.close(fig)
    return [str(p) for p in paths]
