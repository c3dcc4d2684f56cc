"""One task of the Monte Carlo run: samples start..stop through the mission and the entry.

run_chunk returns plain numpy columns (small: a few hundred bytes a sample) that the driver
writes to Parquet; nothing here touches the output folder, so a remote cluster needs no shared
file system. Each sample fails alone: a value the config refuses (invalid_sample), no release
(no_release), a perigee above the interface (no_reentry), a skip-out, the full model's
integrator (integrator_failed); the reason goes into the `failure` column, '' when landed.
NaN and '' mean no value here; the Parquet rows hold them as nulls (engine.table_of).
"""

from __future__ import annotations

import math

import numpy as np

from ..core import schema
from ..core.config import MissionConfig
from ..core.descent import DELIVERY_COLUMNS, Release, deliver, release_of_record
from ..flight.batch import simulate_batch
from .dispersions import CUT_KEYS, Dispersion, draw_chunk

#: What acts after the cut only (the capsule, the air): the landing rule predicts its descent
#: with the base config's values of these, not the sample's draws (the mission cannot know
#: them; a descent-only run is then the same release for every sample: the floor).
AFTER_CUT_KEYS = ("capsule_mass_kg", "capsule_drag_coefficient", "capsule_reference_area_m2",
                  "capsule_nose_radius_m", "atmosphere_density_scale", "atmosphere_model",
                  "descent_gravity")

MISSION_COLUMNS = ("status", "librations", "release_time_s", "release_amplitude_deg",
                   "release_length_m", "delta_h_m", "perigee_altitude_m")
FAILURES = ("invalid_sample", "integrator_failed", "no_release", "no_reentry", "skip_out",
            "time_limit")


def _full_model(cfg: MissionConfig):
    """simulate's full model for one sample: (mission columns, Release or None)."""
    import warnings

    from ..flight.simulate import simulate

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        summary = simulate(cfg, "full").summary()
    rel = summary.get("release")
    row = {"status": summary["status"], "librations": float(summary["librations"]),
           "release_time_s": math.nan,
           "release_amplitude_deg": math.nan, "release_length_m": math.nan,
           "delta_h_m": math.nan, "perigee_altitude_m": math.nan}
    if not rel:
        return row, None
    row.update(release_time_s=rel["time_s"], release_amplitude_deg=rel["amplitude_deg"],
               release_length_m=rel["length_m"], delta_h_m=float(rel["delta_h_m"]),
               perigee_altitude_m=rel["perigee_altitude_m"])
    return row, release_of_record(cfg, rel)  # exact gravity: the mother's own state


def run_chunk(base: dict, dispersions: tuple[Dispersion, ...], seed: int, start: int,
              stop: int, model: str = "reduced") -> dict:
    """Columns (name -> numpy array) of samples start..stop-1: the sample index, each dispersed
    input, the mission's outcome and the delivery's (core.descent.DELIVERY_COLUMNS), failure."""
    base_cfg = MissionConfig(**base)
    n = stop - start
    cols: dict = {"sample": np.arange(start, stop, dtype=np.int64)}
    drawn = draw_chunk(dispersions, seed, start, stop)
    for d in dispersions:
        cols[d.key] = drawn[d.key].astype(float)
    ints = {d.key for d in dispersions if d.key in schema.BY_NAME
            and schema.BY_NAME[d.key].kind == "int"}
    inputs = [{k: int(v[j]) if k in ints else v[j].item() for k, v in drawn.items()
               if k not in CUT_KEYS} for j in range(n)]
    # the release's own errors (dispersions.CUT_KEYS): 0 unless dispersed
    delay, angle_error, rate_error = (np.asarray(drawn.get(k, np.zeros(n)), dtype=float)
                                      for k in CUT_KEYS)
    failure = np.full(n, "", dtype=object)
    detail = np.full(n, "", dtype=object)
    configs: list = [None] * n
    for j, row in enumerate(inputs):
        try:
            configs[j] = base_cfg.replace(**row)
        except ValueError as exc:
            failure[j], detail[j] = "invalid_sample", str(exc)
    for key in CUT_KEYS:  # a drawn error outside its range: refused as a config's value is
        if key in drawn:
            for j in np.flatnonzero(~((drawn[key] >= CUT_KEYS[key].low)
                                      & (drawn[key] <= CUT_KEYS[key].high))).tolist():
                if configs[j] is not None:
                    configs[j] = None
                    failure[j] = "invalid_sample"
                    detail[j] = (f"{key}: must be in [{CUT_KEYS[key].low:g}, "
                                 f"{CUT_KEYS[key].high:g}], got {drawn[key][j]:g}")
    ok = [j for j in range(n) if configs[j] is not None]
    mission = {k: np.full(n, math.nan) for k in MISSION_COLUMNS[1:]}
    status = np.full(n, "", dtype=object)
    releases: list = [None] * n
    if model == "reduced" and ok:
        nominal = {k: getattr(base_cfg, k) for k in AFTER_CUT_KEYS}
        got = simulate_batch([configs[j] for j in ok], workers=1,
                             seen_error=np.vstack([angle_error[ok], rate_error[ok]]),
                             believed=[configs[j].replace(**nominal) for j in ok]
                             if base_cfg.release_rule == "landing" else None)
        idx = np.array(ok)
        status[idx] = got.status
        for key in MISSION_COLUMNS[2:]:
            mission[key][idx] = getattr(got, key)
        mission["librations"][idx] = got.librations
        for k, j in enumerate(ok):
            if got.status[k] == "released":
                releases[j] = Release.of(
                    configs[j], got.release_time_s[k], got.release_theta_rad[k],
                    got.release_alpha_rad[k], got.release_alpha_rate_rad_s[k],
                    got.release_length_m[k], got.release_length_rate_mps[k])
    else:
        for j in ok:
            try:
                row, releases[j] = _full_model(configs[j])
            except RuntimeError as exc:
                failure[j], detail[j] = "integrator_failed", " ".join(str(exc).split())
                continue
            status[j] = row.pop("status")
            for key, value in row.items():
                mission[key][j] = value
    for j, rel in enumerate(releases):
        if rel is not None and (delay[j] != 0.0 or angle_error[j] != 0.0):
            # the trigger fires where the angle seen (alpha + error) crosses zero, alpha =
            # -error there: the cut that much earlier, and delay later
            releases[j] = rel.delayed(delay[j] - angle_error[j] / rel.alpha_rate_rad_s,
                                      configs[j].orbit.mu_m3_s2)
    flown = [j for j in ok if failure[j] == ""]
    delivered = {k: np.full(n, math.nan) for k in DELIVERY_COLUMNS[1:]}
    delivery = np.full(n, "", dtype=object)
    if flown:
        got = deliver([configs[j] for j in flown], [releases[j] for j in flown])
        idx = np.array(flown)
        for key in DELIVERY_COLUMNS[1:]:
            delivered[key][idx] = got[key]
        delivery[idx] = got["delivery"]
        for j, why in zip(flown, got["delivery"], strict=True):
            if why != "landed":
                failure[j] = why
            if why == "no_release":
                detail[j] = f"mission ended {status[j]}"
    cols["status"] = status
    cols.update(mission)
    cols["delivery"] = delivery
    cols.update(delivered)
    cols["failure"] = failure
    cols["failure_detail"] = detail
    return cols
