"""Study: the coast with and without J2, and the delivery's uncertainty budget (issue 22).

The default mission (config/aslanov2015.yaml) at gravity exact_j2: the mother flies J2 at
62.9 deg, and the released capsule's coast is integrated in the same field (core.coast). The
same release flown without J2 on the coast (the point mass, = the conic), and the default
mission at linear gravity (the conic, as before issue 22) beside it. Then the budget: each of
the models' known uncertainties varied alone on the same release (the descent from the same
interface, or the coast from the same release), the landing, entry and perigee moved by it.

    python -m tether_deployer.reports.study_coast --out docs/studies
writes coast.md (and coast.json) there; core.descent.DELIVERY_UNCERTAINTY holds its budget.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..core.coast import coast_to_interface
from ..core.descent import (
    Release,
    Vehicle,
    descend,
    ranges_m,
    release_of_record,
    start_in_field,
    start_of,
)
from ..core.gravity import GravityField
from ..core.tables import markdown_table
from ..flight.simulate import simulate

CONFIG = "config/aslanov2015.yaml"
KM = 1e-3


def _config(overrides: dict):
    """The default mission's config with overrides (mission keys: core.config.load; the
    commands' loader, tether_deployer.inputs, sits above the reports)."""
    from ..core.config import load

    return load(CONFIG, overrides)


def _flown(start, vehicle: Vehicle) -> dict:
    """Entry and landing of a Start (core.descent) with the descent's reference integrator."""
    d = descend(start.interface_position_m, start.interface_velocity_mps, vehicle)
    down, cross = ranges_m(start.release_position_m[:, None], start.release_velocity_mps[:, None],
                           np.array(d.landing_position_m)[:, None])
    return {"coast_s": start.coast_s,
            "entry_angle_deg": math.degrees(start.entry_flight_path_angle_rad),
            "downrange_km": float(down[0]) * KM, "crossrange_km": float(cross[0]) * KM,
            "latitude_deg": d.landing_latitude_deg, "longitude_deg": d.landing_longitude_deg}


def _perigee_km(release: Release, field: GravityField) -> float:
    r_in, v_in = release.capsule_state_inertial()
    return (coast_to_interface(r_in, v_in, field).perigee_radius_m
            - release.orbit_radius_m) * KM


def _mission_from_start(cfg, share: float) -> dict:
    """The release of cfg's mission with the mother started at the circular speed of the
    radial field mu / R^2 (1 + share (3/2) J2 (R_E / R)^2) instead of its osculating state."""
    from unittest import mock

    from ..core import inertial

    def start(orbit, theta0, j2, plane=None):
        r, r_dot, theta_dot, _ = orbit.kinematics(theta0)
        theta_dot *= math.sqrt(1.0 + share * 1.5 * j2 * (6378137.0 / r) ** 2)
        return r, r_dot, r * r * theta_dot

    with mock.patch.object(inertial, "mother_initial_state", start):
        return simulate(cfg).summary()["release"]


def coast_study() -> dict:
    """The figures of coast.md (plain values)."""
    cfg = _config({"gravity": "exact_j2"})
    rec = simulate(cfg).summary()["release"]
    rel = release_of_record(cfg, rec)
    vehicle = Vehicle.of(cfg)
    j2, point = GravityField.of(cfg), GravityField(cfg.orbit.mu_m3_s2, 0.0)
    rows = {"J2 coast (exact_j2, the mission's field)": (start_in_field(rel, j2), j2),
            "point-mass coast (no J2 on the coast)": (start_in_field(rel, point), point)}
    cases = {name: dict(_flown(s, vehicle), perigee_change_km=_perigee_km(rel, f))
             for name, (s, f) in rows.items()}
    lin_cfg = _config({})
    lin = simulate(lin_cfg).summary()["release"]
    lin_rel = release_of_record(lin_cfg, lin)
    cases["linear gravity mission, conic coast (before issue 22)"] = dict(
        _flown(start_of(lin_rel), Vehicle.of(lin_cfg)),
        perigee_change_km=lin["delta_h_two_body_m"] * KM)
    # the budget: each known uncertainty alone, about the J2 coast's flight
    base_start = rows["J2 coast (exact_j2, the mission's field)"][0]
    base = cases["J2 coast (exact_j2, the mission's field)"]
    budget = {}

    def moved(label, start=base_start, veh=vehicle, perigee=None):
        got = _flown(start, veh)
        budget[label] = {
            "landing_km": math.hypot(got["downrange_km"] - base["downrange_km"],
                                     got["crossrange_km"] - base["crossrange_km"]),
            "entry_time_s": abs(got["coast_s"] - base["coast_s"]),
            "entry_angle_deg": abs(got["entry_angle_deg"] - base["entry_angle_deg"]),
            "perigee_km": abs(perigee - base["perigee_change_km"]) if perigee is not None
            else 0.0}

    moved("atmosphere: exponential table instead of US76",
          veh=replace(vehicle, atmosphere_model="exponential"))
    for scale in (0.85, 1.15):
        moved(f"atmosphere: density x{scale} (1 sigma of dispersions.yaml)",
              veh=replace(vehicle, density_scale=scale))
    for cd in (0.87, 0.97):
        moved(f"drag coefficient: {cd} (1 sigma: 0.05)", veh=replace(vehicle, drag_coefficient=cd))
    # the mother's initial orbit: an inclined J2 orbit has no circular orbit, so "circular at
    # 6,645 km" is a convention. The mission flown again from the two other near-circular
    # starts (core.inertial.mother_initial_state replaced for this measurement only): circular
    # in the local radial field at the start point, and in the orbit-mean radial field.
    for label, share in (("local", 1.0), ("mean", 1.0 - 1.5 * math.sin(
            math.radians(cfg.orbit_inclination_deg)) ** 2)):
        other = _mission_from_start(cfg, share)
        o_rel = release_of_record(cfg, other)
        moved(f"mother's initial orbit: circular in the {label} J2 field, not osculating",
              start=start_in_field(o_rel, j2), perigee=_perigee_km(o_rel, j2))
    # gravity beyond J2 (J3 = -2.5e-6, J4 = -1.6e-6, 0.2 % of J2): a fraction of J2's effect
    j2_effect = cases["point-mass coast (no J2 on the coast)"]
    budget["gravity beyond J2: J3, J4 (0.3 % of the J2 coast's effect, estimated)"] = {
        "landing_km": 0.003 * math.hypot(j2_effect["downrange_km"] - base["downrange_km"],
                                         j2_effect["crossrange_km"] - base["crossrange_km"]),
        "entry_time_s": 0.003 * abs(j2_effect["coast_s"] - base["coast_s"]),
        "entry_angle_deg": 0.003 * abs(j2_effect["entry_angle_deg"] - base["entry_angle_deg"]),
        "perigee_km": 0.003 * abs(j2_effect["perigee_change_km"] - base["perigee_change_km"])}
    # one sigma of each: the larger of a pair, root-sum-square over the independent sources
    groups: dict = {}
    for label, row in budget.items():
        groups.setdefault(label.split(":")[0], []).append(row)
    total = {k: math.sqrt(sum(max(r[k] for r in rows_) ** 2 for rows_ in groups.values()))
              for k in ("landing_km", "entry_time_s", "entry_angle_deg", "perigee_km")}
    # a coast without J2 (gravity linear or exact: the conic) has J2's whole effect on top
    no_j2 = {"landing_km": math.hypot(j2_effect["downrange_km"] - base["downrange_km"],
                                      j2_effect["crossrange_km"] - base["crossrange_km"]),
             "entry_time_s": abs(j2_effect["coast_s"] - base["coast_s"]),
             "entry_angle_deg": abs(j2_effect["entry_angle_deg"] - base["entry_angle_deg"]),
             "perigee_km": abs(j2_effect["perigee_change_km"] - base["perigee_change_km"])}
    total_no_j2 = {k: math.hypot(total[k], no_j2[k]) for k in total}
    return {"release_time_s": rec["time_s"], "cases": cases, "budget": budget, "total": total,
            "total_without_j2_coast": total_no_j2}


def write(out: Path) -> str:
    got = coast_study()
    out.mkdir(parents=True, exist_ok=True)
    cases = got["cases"]
    names = list(cases)
    head = ["case", "entry [s]", "entry angle [deg]", "perigee change [km]", "downrange [km]",
            "crossrange [km]", "landing [deg N, deg E]"]
    rows = [[n, f"{c['coast_s']:.1f}", f"{c['entry_angle_deg']:.3f}",
             f"{c['perigee_change_km']:.1f}", f"{c['downrange_km']:.0f}",
             f"{c['crossrange_km']:.0f}", f"{c['latitude_deg']:.2f}, {c['longitude_deg']:.2f}"]
            for n, c in cases.items()]
    a, b = cases[names[0]], cases[names[1]]
    rows.append(["J2 on the coast minus without", f"{a['coast_s'] - b['coast_s']:+.1f}",
                 f"{a['entry_angle_deg'] - b['entry_angle_deg']:+.3f}",
                 f"{a['perigee_change_km'] - b['perigee_change_km']:+.1f}",
                 f"{a['downrange_km'] - b['downrange_km']:+.0f}",
                 f"{a['crossrange_km'] - b['crossrange_km']:+.0f}", ""])
    bhead = ["source (varied alone)", "landing [km]", "entry time [s]", "entry angle [deg]",
             "perigee [km]"]
    brows = [[k, f"{v['landing_km']:.1f}", f"{v['entry_time_s']:.2f}",
              f"{v['entry_angle_deg']:.4f}", f"{v['perigee_km']:.2f}"]
             for k, v in got["budget"].items()]
    t = got["total"]
    brows.append(["**total, 1 sigma** (largest of each source, root-sum-square): exact_j2",
                  f"{t['landing_km']:.0f}", f"{t['entry_time_s']:.1f}",
                  f"{t['entry_angle_deg']:.4f}", f"{t['perigee_km']:.1f}"])
    t = got["total_without_j2_coast"]
    brows.append(["**total** with the coast's J2 missing (gravity linear, exact: the conic)",
                  f"{t['landing_km']:.0f}", f"{t['entry_time_s']:.1f}",
                  f"{t['entry_angle_deg']:.4f}", f"{t['perigee_km']:.1f}"])
    text = "\n".join([
        "# The coast with and without J2 (issue 22)", "",
        "Generated by `python -m tether_deployer.reports.study_coast --out docs/studies` "
        "(reports/study_coast.py).", "",
        f"The default mission (`{CONFIG}`) at `gravity: exact_j2`: the mother flies J2 at "
        f"62.9 deg, released at t = {got['release_time_s']:.1f} s. The same release is flown "
        "to the ground with the coast integrated with J2 (the mission's field, core.coast) and "
        "without J2 on the coast (the point mass: the conic); the descent (core.descent.descend,"
        " DOP853) is the same. The linear-gravity mission (the conic, as before) beside them. "
        "Perigee change: the first minimum radius of the drag-free flight minus the mother's "
        "radius at release (the conic's: its two-body perigee).", "",
        markdown_table(head, rows), "",
        "## The uncertainty budget", "",
        "Each of the models' known uncertainties varied alone about the J2 coast's flight "
        "(the descent from the same interface, or the coast from the same release); the "
        "landing moved (distance on the ground), the entry time and angle at 120 km, the "
        "perigee change. `core.descent.DELIVERY_UNCERTAINTY` holds the totals, and the "
        "figures are printed to the digits they allow (docs/delivery.md).", "",
        markdown_table(bhead, brows), ""])
    (out / "coast.md").write_text(text)
    (out / "coast.json").write_text(json.dumps(got, indent=2) + "\n")
    return text


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, type=Path)
    print(write(parser.parse_args(argv).out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
