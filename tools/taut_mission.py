#!/usr/bin/env python3
"""A beads mission in the sampled loop with every segment's tension watched (issue 26).

    PYTHONPATH=. .venv/bin/python tools/taut_mission.py config/taut.yaml [--set KEY=VALUE ...]

Flies flight.plant.run_sampled_mission (the plant the nodes wrap, the controller's law by
control_law) and prints one JSON line: the release (time, amplitude, two-body dh), the least
tension over every segment and the seconds below tension_min_n (each segment taken once a
second, at the step's reel rate; the steps where core.beads inserts or removes a node at the
reel apart: the remesh leaves the reel's segment a strain-rate jump for that step), the
longest reel length, and the out-of-plane amplitude at the release
(mission.taut.out_of_plane_amplitude_rad). Minutes of wall time at N = 20.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

from tether_deployer.core import beads
from tether_deployer.core.config import load, parse_set
from tether_deployer.core.fidelity import dynamics_for
from tether_deployer.flight.plant import run_sampled_mission
from tether_deployer.mission.taut import out_of_plane_amplitude_rad, out_of_plane_frequency_sq


def watched_mission(cfg) -> dict:
    dyn = dynamics_for(cfg)
    rate = [0.0]
    calls = [0]
    rows: list[tuple] = []
    advance = beads.BeadsDynamics.advance

    def spy(self, y, reel_rate, h):  # the reel rate of the step, for the segments' tension
        rate[0] = reel_rate
        return advance(self, y, reel_rate, h)

    width = [None]
    remesh = [math.inf]  # the least tension at the steps where the mesh changed

    def watch(y):
        calls[0] += 1
        if len(y) != width[0]:  # core.beads inserted or removed a node at the reel
            width[0] = len(y)
            remesh[0] = min(remesh[0], float(dyn.segment_tensions(y, rate[0])[0].min()))
        elif calls[0] % 10 == 0:
            rows.append((float(dyn.segment_tensions(y, rate[0])[0].min()), float(y[5]),
                         float(y[1]), float(y[2]), float(y[9]), float(y[10])))
    beads.BeadsDynamics.advance = spy
    beads.observers.append(watch)
    start = time.perf_counter()
    try:
        result = run_sampled_mission(cfg)
    finally:
        beads.observers.remove(watch)
        beads.BeadsDynamics.advance = advance
    rows_a = np.array(rows)
    rel = result.release
    w = cfg.orbit.mean_motion_rad_s
    _t, _l0, alpha, alpha_rate, beta, beta_rate = rows_a[-1]
    oop = out_of_plane_amplitude_rad(beta, beta_rate,
                                     out_of_plane_frequency_sq(w * w, w, alpha, alpha_rate))
    return {"status": result.status, "wall_s": round(time.perf_counter() - start, 1),
            "release_s": rel and rel["time_s"], "amplitude_deg": rel and rel["amplitude_deg"],
            "dh_two_body_km": rel and rel["delta_h_two_body_m"] * 1e-3,
            "tension_min_any_segment_n": float(rows_a[:, 0].min()),
            "below_tension_min_s": float(np.sum(rows_a[:, 0] < cfg.tension_min_n)),
            "tension_min_at_remesh_steps_n": remesh[0],
            "reel_length_max_m": float(rows_a[:, 1].max()),
            "out_of_plane_at_release_deg": math.degrees(float(oop))}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args(argv)
    try:
        cfg = load(args.config, dict(parse_set(item) for item in args.set))
    except (OSError, ValueError) as exc:
        print(f"taut_mission: {exc}", file=sys.stderr)
        return 2
    if cfg.model != "beads":
        print("taut_mission: model: needs beads", file=sys.stderr)
        return 2
    print(json.dumps(watched_mission(cfg)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
