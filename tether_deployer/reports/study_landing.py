"""Study: the landing rule's reach along the default mission's ground track (issue 22).

The default mission (config/aslanov2015.yaml, the amplitude rule) lands at a point; targets
placed along its ground track (the same crossrange from the release point below the default
release, downrange moved by an offset) are flown by release_rule landing (config/landing.yaml:
the amplitude cap raised to 80 deg) with simulate: the miss, what the rule predicted before the
mission and at its arming, whether it called the target in reach, the amplitude it held at and
the librations it needed; the amplitude rule's miss to the same target beside it.

    python -m tether_deployer.reports.study_landing --out docs/studies
writes landing.md (and landing.json) there.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from ..core.constants import EARTH_RADIUS_M
from ..core.descent import geodetic_lat_lon_deg, landing_summary, release_of_record, start_of
from ..core.tables import markdown_table
from ..flight.simulate import simulate
from ..mission.outcome import flown_miss_km

DEFAULT = "config/aslanov2015.yaml"
GUIDED = "config/landing.yaml"
#: The targets: downrange offsets from the default landing [km] (short, nominal, long, ...).
OFFSETS_KM = {"short": -500.0, "nominal (config/landing.yaml)": -100.0, "long": 500.0,
              "far short": -3000.0}


def _load(path, overrides=None):
    from ..core.config import load  # the commands' loader sits above the reports

    return load(path, overrides or {})


def track_point(cfg, release: dict, landing: dict, offset_m: float) -> tuple[float, float]:
    """(lat, lon) [deg] of the point at the landing's downrange + offset_m and its crossrange,
    from the point below the release along its ground track (core.descent.ranges_m's frame)."""
    start = start_of(release_of_record(cfg, release), cfg.orbit.mu_m3_s2)
    p0 = start.release_position_m / np.linalg.norm(start.release_position_m)
    normal = np.cross(p0, start.release_velocity_mps)
    normal /= np.linalg.norm(normal)
    ahead = np.cross(normal, p0)
    down = (landing["downrange_m"] + offset_m) / EARTH_RADIUS_M
    cross = landing["crossrange_m"] / EARTH_RADIUS_M
    v = np.cos(cross) * (np.cos(down) * p0 + np.sin(down) * ahead) + np.sin(cross) * normal
    lat, lon = geodetic_lat_lon_deg(v * EARTH_RADIUS_M)
    return float(lat), float(lon)


def landing_study() -> dict:
    base = _load(DEFAULT)
    default = simulate(base).summary()
    default_landing = landing_summary(base, default["release"])
    out = {"default": {"latitude_deg": default_landing["landing_latitude_deg"],
                       "longitude_deg": default_landing["landing_longitude_deg"],
                       "downrange_km": default_landing["downrange_m"] / 1e3,
                       "release_time_s": default["release"]["time_s"],
                       "librations": default["librations"]},
           "targets": {}}
    for name, offset_km in OFFSETS_KM.items():
        lat, lon = track_point(base, default["release"], default_landing, offset_km * 1e3)
        cfg = _load(GUIDED, {"target_latitude_deg": round(lat, 3),
                             "target_longitude_deg": round(lon, 3)})
        got = simulate(cfg).summary()
        guide = got.get("guidance", {})
        row = {"offset_km": offset_km, "latitude_deg": cfg.target_latitude_deg,
               "longitude_deg": cfg.target_longitude_deg, "status": got["status"],
               "amplitude_rule_miss_km": flown_miss_km(cfg, default_landing),
               "predicted_before_km": guide.get("predicted_before_km"),
               "predicted_at_arm_km": guide.get("predicted_at_arm_km"),
               "in_reach": guide.get("in_reach"), "librations": got["librations"],
               "hold_amplitude_deg": got["hold"]["amplitude_deg"] if got["hold"] else None,
               "miss_km": None, "release_time_s": None}
        if got["release"]:
            landing = landing_summary(cfg, got["release"])
            row.update(miss_km=flown_miss_km(cfg, landing),
                       release_time_s=got["release"]["time_s"])
        out["targets"][name] = row
    return out


def _km(v):
    return "-" if v is None else f"{v:.0f}"


def write(out: Path) -> str:
    got = landing_study()
    out.mkdir(parents=True, exist_ok=True)
    d = got["default"]
    head = ["target", "offset [km]", "target [deg N, deg E]", "in reach", "predicted before "
            "[km]", "predicted at arming [km]", "flown miss [km]", "amplitude rule's miss [km]",
            "hold [deg]", "librations", "release [s]"]
    rows = []
    for name, r in got["targets"].items():
        rows.append([name, f"{r['offset_km']:+.0f}",
                     f"{r['latitude_deg']:.3f}, {r['longitude_deg']:.3f}",
                     "yes" if r["in_reach"] else "**no: out of reach**",
                     _km(r["predicted_before_km"]), _km(r["predicted_at_arm_km"]),
                     _km(r["miss_km"]), _km(r["amplitude_rule_miss_km"]),
                     "-" if r["hold_amplitude_deg"] is None else f"{r['hold_amplitude_deg']:.1f}",
                     str(r["librations"]),
                     "-" if r["release_time_s"] is None else f"{r['release_time_s']:.0f}"])
    text = "\n".join([
        "# The landing rule's reach along the track (issue 22)", "",
        "Generated by `python -m tether_deployer.reports.study_landing --out docs/studies` "
        "(reports/study_landing.py).", "",
        f"The default mission (`{DEFAULT}`, the amplitude rule: hold at 74.5 deg) lands at "
        f"{d['latitude_deg']:.2f} N, {d['longitude_deg']:.2f} E, {d['downrange_km']:.0f} km "
        f"downrange, released at {d['release_time_s']:.0f} s after {d['librations']} "
        "librations. Each target lies on its ground track (the same crossrange, the downrange "
        f"moved by the offset) and is flown by `release_rule: landing` (`{GUIDED}`: the cap "
        "80 deg, reach 100 km) with simulate (the full model, linear gravity: the conic coast). "
        "In reach: the rule's own verdict at its arming (a predicted miss within "
        "target_reach_m). The rule's levers: the moment it stops pumping (the landing of the "
        "next crossing moves by about 1,500 km back and forth within a libration as the swing "
        "law moves that crossing's time), and which crossing it releases at.", "",
        markdown_table(head, rows), "",
        "The modelled uncertainty of a landing at linear gravity is 392 km (1 sigma, "
        "docs/delivery.md); the misses above are within the model, not against the world.", ""])
    (out / "landing.md").write_text(text)
    (out / "landing.json").write_text(json.dumps(got, indent=2) + "\n")
    return text


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, type=Path)
    print(write(parser.parse_args(argv).out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
