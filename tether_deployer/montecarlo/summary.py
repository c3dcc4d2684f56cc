"""The run's summary from its Parquet rows: percentiles, the footprint ellipse, failures,
sensitivities. Reads only the columns it needs (a 100,000-sample run: some tens of MB)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..core.percentiles import percentile

PERCENTILES = (1.0, 5.0, 50.0, 95.0, 99.0)
#: Reported with percentiles: the issue's five first, then the rest of the delivery.
REPORTED = ("delta_h_m", "perigee_altitude_m", "entry_flight_path_angle_deg", "downrange_m",
            "crossrange_m", "time_of_flight_s", "peak_deceleration_g", "peak_heat_flux_w_m2",
            "heat_load_j_m2", "landing_latitude_deg", "landing_longitude_deg")
#: The footprint ellipse holds this fraction of a normal distribution of the landing points.
ELLIPSE_PROBABILITY = 0.99
#: Outputs the sensitivities rank the inputs against.
SENSITIVITY_OUTPUTS = ("downrange_m", "crossrange_m", "perigee_altitude_m")


def read(folder, columns=None):
    """The rows of a run's samples folder (every whole part file), as a pyarrow Table."""
    import pyarrow.dataset as ds

    return ds.dataset(str(folder), format="parquet").to_table(columns=columns)


def numpy_columns(table) -> dict:
    """{name: numpy array} of a Table: numbers as floats with NaN for null, text as objects
    with None for null."""
    import pyarrow as pa

    out = {}
    for name in table.column_names:
        col = table.column(name)
        if pa.types.is_dictionary(col.type):
            col = col.cast(pa.string())
        if pa.types.is_string(col.type):
            out[name] = np.array(col.to_pylist(), dtype=object)
        else:
            out[name] = col.to_numpy().astype(float)
    return out


def _finite(x):
    x = np.asarray(x, dtype=float)
    return x[np.isfinite(x)]


def percentiles(values) -> dict:
    x = _finite(values)
    if not x.size:
        return {"count": 0}
    out = {"count": int(x.size), "mean": float(x.mean()), "std": float(x.std(ddof=1))
           if x.size > 1 else 0.0, "min": float(x.min()), "max": float(x.max())}
    for p, v in zip(PERCENTILES, percentile(x, PERCENTILES).tolist(), strict=True):
        out[f"p{p:g}"] = v
    return out


def ellipse(a, b, probability: float = ELLIPSE_PROBABILITY, about=None) -> dict | None:
    """The ellipse about the mean of points (a, b) that holds `probability` of a normal
    distribution with their covariance: semi-axes sqrt(-2 ln(1 - p) lambda_k) (chi-square with
    2 degrees of freedom), the major axis at angle_deg from the a axis; and the fraction of the
    points it actually holds. about: (a, b) of a point to centre it on instead of the mean (the
    second moments about it: a bias widens the ellipse)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    ok = np.isfinite(a) & np.isfinite(b)
    a, b = a[ok], b[ok]
    if a.size < 3:
        return None
    if about is None:
        center = np.array([a.mean(), b.mean()])
        cov = np.cov(np.vstack((a, b)))
    else:
        center = np.array(about, dtype=float)
        d = np.vstack((a, b)) - center[:, None]
        cov = d @ d.T / a.size
    lam, vec = np.linalg.eigh(cov)
    k2 = -2.0 * math.log(1.0 - probability)
    major, minor = math.sqrt(k2 * max(lam[1], 0.0)), math.sqrt(k2 * max(lam[0], 0.0))
    d = np.vstack((a, b)) - center[:, None]
    try:
        inside = float(np.mean(np.einsum("in,ij,jn->n", d, np.linalg.inv(cov), d) <= k2))
    except np.linalg.LinAlgError:
        inside = math.nan
    return {"probability": probability, "center": center.tolist(), "semi_major": major,
            "semi_minor": minor, "angle_deg": math.degrees(math.atan2(vec[1, 1], vec[0, 1])),
            "fraction_inside": inside}


def spearman(inputs: dict, outputs: dict) -> dict:
    """Spearman rank correlation of each input with each output (finite rows only)."""
    from scipy.stats import spearmanr

    out = {}
    for name, y in outputs.items():
        y = np.asarray(y, float)
        row = {}
        for key, x in inputs.items():
            x = np.asarray(x, float)
            ok = np.isfinite(x) & np.isfinite(y)
            if ok.sum() < 3 or np.ptp(x[ok]) == 0.0 or np.ptp(y[ok]) == 0.0:
                row[key] = None
                continue
            row[key] = float(spearmanr(x[ok], y[ok]).statistic)
        out[name] = row
    return out


def local_km(lat_deg, lon_deg, lat0, lon0):
    """East and north [km] of points from (lat0, lon0) on a sphere of the Earth's radius."""
    from ..core.constants import EARTH_RADIUS_M

    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    dlon = (lon - math.radians(lon0) + math.pi) % (2.0 * math.pi) - math.pi
    east = EARTH_RADIUS_M * dlon * math.cos(math.radians(lat0)) / 1e3
    north = EARTH_RADIUS_M * (lat - math.radians(lat0)) / 1e3
    return east, north


#: The miss percentiles reported about a target (issue 22).
MISS_PERCENTILES = (50.0, 90.0, 99.0)


def about_target(lat, lon, target_latitude_deg, target_longitude_deg, radius_km,
                 samples: int) -> dict:
    """The landings about a target (release_rule landing's, or a config's target keys): the
    miss distances' percentiles (MISS_PERCENTILES, on the sphere: mission.outcome.
    great_circle_m), the ELLIPSE_PROBABILITY ellipse about the target in east/north (km), and
    the fraction of the samples (every sample written: one that did not land counts outside)
    beyond radius_km."""
    from ..mission.outcome import great_circle_m

    miss = np.asarray(great_circle_m(lat, lon, target_latitude_deg, target_longitude_deg),
                      float) / 1e3
    miss = miss[np.isfinite(miss)]
    out = {"target_latitude_deg": target_latitude_deg,
           "target_longitude_deg": target_longitude_deg, "radius_km": radius_km,
           "landed": int(miss.size)}
    if miss.size:
        for p, v in zip(MISS_PERCENTILES, percentile(miss, MISS_PERCENTILES).tolist(),
                        strict=True):
            out[f"miss_p{p:g}_km"] = v
        out["miss_mean_km"], out["miss_max_km"] = float(miss.mean()), float(miss.max())
    out["fraction_outside_radius"] = (float(np.count_nonzero(miss > radius_km)
                                            + samples - miss.size) / samples
                                      if samples else math.nan)
    if miss.size >= 3:
        east, north = local_km(lat, lon, target_latitude_deg, target_longitude_deg)
        geo = ellipse(east, north, about=(0.0, 0.0))
        if geo:
            geo["axes"] = "east, north [km] from the target"
        out["footprint_ellipse_about_target"] = geo
    return out


def summarize(folder, dispersion_keys, samples: int, target: tuple | None = None) -> dict:
    """summary.json's content from the rows in folder; target: (latitude [deg], longitude
    [deg], radius [km]) adds miss_about_target (about_target)."""
    table = read(folder, ["sample", "failure", "librations", *REPORTED, *dispersion_keys])
    cols = numpy_columns(table)
    failure = cols["failure"]
    n = int(failure.size)
    landed = np.array([f is None for f in failure], dtype=bool)
    reasons, counts = np.unique(failure[~landed].astype(str), return_counts=True)
    lat, lon = cols["landing_latitude_deg"][landed], cols["landing_longitude_deg"][landed]
    footprint = ellipse(cols["downrange_m"] / 1e3, cols["crossrange_m"] / 1e3)
    if footprint:
        footprint["axes"] = "downrange, crossrange [km]"
    geo = None
    if lat.size >= 3:
        lat0, lon0 = float(np.mean(lat)), float(np.degrees(np.angle(np.mean(np.exp(
            1j * np.radians(lon))))))
        east, north = local_km(lat, lon, lat0, lon0)
        geo = ellipse(east, north)
        if geo:
            geo.update(axes="east, north [km] from the mean landing point",
                       mean_latitude_deg=lat0, mean_longitude_deg=lon0)
    # The release waits for the amplitude, so a sample releases after 3, 4, ... librations:
    # half an orbit apart, thousands of km apart on the ground. One ellipse per count.
    clusters = {}
    libs = cols["librations"][landed]
    for count in np.unique(libs[np.isfinite(libs)]).tolist():
        sel = libs == count
        if sel.sum() < max(3, 0.01 * landed.sum()):
            continue
        la, lo = lat[sel], lon[sel]
        lat0 = float(np.mean(la))
        lon0 = float(np.degrees(np.angle(np.mean(np.exp(1j * np.radians(lo))))))
        east, north = local_km(la, lo, lat0, lon0)
        clusters[str(int(count))] = {
            "fraction_of_landed": float(sel.mean()), "mean_latitude_deg": lat0,
            "mean_longitude_deg": lon0,
            "footprint_ellipse": ellipse(cols["downrange_m"][landed][sel] / 1e3,
                                         cols["crossrange_m"][landed][sel] / 1e3),
            "footprint_ellipse_geographic": ellipse(east, north)}
    extra = {}
    if target is not None:
        extra["miss_about_target"] = about_target(lat, lon, *target, n)
    return {
        **extra,
        "footprints_by_release_libration": clusters,
        "samples_requested": samples, "samples_written": n, "landed": int(landed.sum()),
        "failures": {str(r): {"count": int(c), "fraction": c / n if n else math.nan}
                     for r, c in zip(reasons.tolist(), counts.tolist(), strict=True)},
        "failure_fraction": float(1.0 - landed.mean()) if n else math.nan,
        "percentiles": {name: percentiles(cols[name][landed] if name in (
            "downrange_m", "crossrange_m", "time_of_flight_s", "landing_latitude_deg",
            "landing_longitude_deg") else cols[name]) for name in REPORTED},
        "footprint_ellipse": footprint, "footprint_ellipse_geographic": geo,
        "sensitivities_spearman": spearman(
            {k: cols[k][landed] for k in dispersion_keys},
            {k: cols[k][landed] for k in SENSITIVITY_OUTPUTS}),
    }


def jsonable(obj):
    """NaN and infinities as null (JSON has neither)."""
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, np.generic):
        return jsonable(obj.item())
    return obj


def write(summary: dict, out: Path) -> Path:
    """out/summary.json, whole or not at all (a temporary file, then renamed)."""
    import json
    import os

    path = Path(out) / "summary.json"
    tmp = path.with_name(f".summary.json.{os.getpid()}.tmp")
    try:
        tmp.write_text(json.dumps(jsonable(summary), indent=2) + "\n")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path
