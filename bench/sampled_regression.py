"""The sampled loop (flight.plant.run_sampled_mission, the nodes' lockstep mission without ROS)
before and after a change: the same missions, bit for bit.

  python bench/sampled_regression.py dump before.json [CONFIG ...]   every config of config/
                                              (or the named ones) with each model it flies
                                              (its own; reduced too for a full, undeployed
                                              swing-law mission): status, hold, release,
                                              deployed, stage1, turning points, as repr
  python bench/sampled_regression.py compare before.json after.json  which differ

A dump is rewritten after each mission, so a long run can be compared as far as it got.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tether_deployer.core.config import load  # noqa: E402
from tether_deployer.flight.plant import run_sampled_mission  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
NOT_MISSIONS = {"dispersions"}  # montecarlo's dispersions file


def dump(path: Path, names: list[str]) -> None:
    names = names or sorted(p.stem for p in (ROOT / "config").glob("*.yaml")
                            if p.stem not in NOT_MISSIONS)
    out = {}
    for name in names:
        cfg = load(ROOT / "config" / f"{name}.yaml")
        models = [cfg.model]
        if cfg.model == "full" and cfg.deployment == "none" and cfg.control_law == "swing":
            models.append("reduced")
        for model in models:
            start = time.monotonic()
            r = run_sampled_mission(cfg, model)
            out[f"{name}/{model}"] = repr({
                "status": r.status, "hold": r.hold, "release": r.release, "deployed": r.deployed,
                "stage1": r.stage1, "turning_points": r.turning_points})
            path.write_text(json.dumps(out, indent=1))
            print(f"{name} {model}: {r.status} ({time.monotonic() - start:.0f} s)", flush=True)


def compare(before: Path, after: Path) -> int:
    a, b = json.loads(before.read_text()), json.loads(after.read_text())
    differ = [k for k in a if k in b and a[k] != b[k]]
    for k in differ:
        print(f"{k} differs:\n  before {a[k]}\n  after  {b[k]}")
    print(f"{len([k for k in a if k in b]) - len(differ)} identical, {len(differ)} differ, "
          f"{len(set(a) ^ set(b))} in one dump only")
    return 1 if differ else 0


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "dump":
        dump(Path(sys.argv[2]), sys.argv[3:])
    elif len(sys.argv) == 4 and sys.argv[1] == "compare":
        raise SystemExit(compare(Path(sys.argv[2]), Path(sys.argv[3])))
    else:
        print(__doc__, file=sys.stderr)
        raise SystemExit(2)
