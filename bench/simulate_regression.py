"""simulate before and after a change: every config x model's summary, compared.

  python bench/simulate_regression.py dump OUT.json [beads]   this checkout's summaries
  python bench/simulate_regression.py compare BEFORE.json AFTER.json

The cases: every mission config in config/ on the reduced model, the full model and the full
model at exact gravity (a model a config refuses is recorded as its one-line refusal); with
"beads", the beads model (4 segments, at most 1.2 orbits) for the configs without an aiming
release rule; and six edge cases (lambda 350 m, the time limit, over the top, the reel limit,
librations to arm). Each summary also carries the number of samples, the last state and the sum
of the sampled tensions. compare prints, per case, the fields that differ and by how much.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tether_deployer.core.config import MissionConfig, load  # noqa: E402
from tether_deployer.flight.simulate import simulate  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BEADS = ("aslanov2015", "taut", "yes2", "static_then_swing")


def cases(beads: bool):
    out = []
    for path in sorted((ROOT / "config").glob("*.yaml")):
        try:
            cfg = load(path)
        except ValueError:  # not a mission config (dispersions.yaml)
            continue
        out += [(f"{path.stem}/reduced", cfg, "reduced"), (f"{path.stem}/full", cfg, "full"),
                (f"{path.stem}/full/exact", cfg.replace(gravity="exact"), "full")]
        if beads and path.stem in BEADS:
            out.append((f"{path.stem}/beads", cfg.replace(
                tether_segments=4, time_limit_orbits=min(cfg.time_limit_orbits, 1.2)), "beads"))
    base = MissionConfig()
    out += [("lambda350/reduced", base.replace(lambda_m=350.0), "reduced"),
            ("lambda350/full", base.replace(lambda_m=350.0), "full"),
            ("timelimit/reduced", base.replace(time_limit_orbits=0.5), "reduced"),
            ("over/reduced", base.replace(target_amplitude_deg=89.9, lambda_m=2000.0), "reduced"),
            ("reelmax/reduced", base.replace(reel_length_max_m=26000.0), "reduced"),
            ("libr2/reduced", base.replace(target_amplitude_deg=89.0, release_after_librations=2,
                                           eccentricity=0.03, orbit_radius_m=7000e3,
                                           lambda_m=400.0), "reduced")]
    return out


def dump(path: str, beads: bool) -> None:
    out = {}
    for name, cfg, model in cases(beads):
        try:
            result = simulate(cfg, model)
            summary = result.summary()
            summary["n_samples"] = len(result.time_s)
            summary["last_state"] = [float(v) for v in result.states[-1]]
            summary["tension_sum"] = float(result.tension_n.sum())
        except ValueError as e:
            summary = {"refused": str(e)}
        out[name] = summary
    Path(path).write_text(json.dumps(out, indent=1, default=float))


def _walk(x, y, path, out):
    if isinstance(x, dict) and isinstance(y, dict):
        for k in sorted(set(x) | set(y)):
            _walk(x.get(k), y.get(k), f"{path}.{k}", out)
    elif isinstance(x, list) and isinstance(y, list) and len(x) == len(y):
        for i, (u, v) in enumerate(zip(x, y, strict=True)):
            _walk(u, v, f"{path}[{i}]", out)
    elif isinstance(x, float) and isinstance(y, float):
        if x != y and not (math.isnan(x) and math.isnan(y)):
            out.append(f"{path}: {x!r} -> {y!r} ({abs(x - y):.3g})")
    elif x != y:
        out.append(f"{path}: {x!r} -> {y!r}")


def compare(before: str, after: str) -> int:
    a, b = json.loads(Path(before).read_text()), json.loads(Path(after).read_text())
    same = 0
    for case in a:
        out: list = []
        _walk(a[case], b.get(case), "", out)
        if out:
            print(f"{case}: {len(out)} differ: " + "; ".join(out[:8]))
        else:
            same += 1
    print(f"{same} of {len(a)} cases identical")
    return 0


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "dump":
        dump(sys.argv[2], "beads" in sys.argv[3:])
    elif len(sys.argv) == 4 and sys.argv[1] == "compare":
        sys.exit(compare(sys.argv[2], sys.argv[3]))
    else:
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        sys.exit(2)
