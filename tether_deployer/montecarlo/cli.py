"""`tether-deployer montecarlo`: the parser and the command (added by tether_deployer/cli.py).

Everything is checked before any work (exit 2, one line naming it): the config, the
dispersions file, --samples against dispersions.MAX_SAMPLES, --workers, --chunk, --seed, the
output folder, the scheduler's address (one line naming it when it does not answer).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def _positive_int(name: str, low: int = 1):
    import argparse

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected a whole number, got "
                                             f"{text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"{name}: must be >= {low}, got {value}")
        return value
    return parse


def add_parser(sub) -> None:
    from .engine import DEFAULT_CHUNK

    p = sub.add_parser("montecarlo", help="dispersion of the delivery: many missions with the "
                                          "entry to the ground, on Dask")
    p.add_argument("--config", help="mission config (a ROS 2 parameter file)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one config value (repeatable)")
    p.add_argument("--dispersions", required=True, help="dispersions file (YAML, "
                   "config/dispersions.yaml)")
    p.add_argument("--samples", type=int, required=True, help="number of samples")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_positive_int("--workers"),
                       help="LocalCluster worker processes (default: the machine's cores)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="an existing Dask cluster, e.g. tcp://host:8786")
    p.add_argument("--seed", type=_positive_int("--seed", 0), default=0)
    p.add_argument("--model", choices=("reduced", "full"), default="reduced",
                   help="reduced (default): the batch integrator; full: simulate per sample")
    p.add_argument("--chunk", type=_positive_int("--chunk"), default=DEFAULT_CHUNK,
                   help=f"samples per task (default {DEFAULT_CHUNK})")
    p.add_argument("--out", required=True, help="output folder: samples/*.parquet, "
                   "summary.json, figures")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--json", action="store_true", help="the summary as JSON on stdout")
    p.set_defaults(func=cmd_montecarlo)


def _load(args):
    from ..cli import load_config  # the one loader: the nodes' keys in the file are not ours

    cfg, _node_values = load_config(args.config, args.set)
    return cfg


def cmd_montecarlo(args) -> int:
    from ..cli import check_output_dir
    from . import dispersions as disp
    from . import engine, figures, summary

    disp.check_samples(args.samples)
    cfg = _load(args)
    if args.model == "reduced" and cfg.deployment != "none":
        raise ValueError(f"deployment: {cfg.deployment!r} needs --model full (the batch "
                         "integrator runs the final phase only)")
    spec = disp.load(args.dispersions, cfg.as_dict())
    if args.model == "reduced":
        for d in spec:
            if d.key == "deployment":
                raise ValueError("deployment: not dispersed")
    out = check_output_dir(args.out, "--out")
    out.mkdir(parents=True, exist_ok=True)
    try:
        run = engine.run(cfg.as_dict(), spec, args.samples, out, seed=args.seed,
                         workers=args.workers, scheduler=args.scheduler, chunk=args.chunk,
                         model=args.model)
    except KeyboardInterrupt:
        parts = sorted((out / "samples").glob("part-*.parquet"))
        print(f"tether-deployer: montecarlo: interrupted; {len(parts)} finished chunks are "
              f"readable in {out / 'samples'}", file=sys.stderr)
        raise
    result = summary.summarize(run["samples_dir"], [d.key for d in spec], args.samples)
    result.update(run=dict(run, model=args.model, seed=args.seed, chunk=args.chunk,
                           config=args.config or "defaults", dispersions=args.dispersions,
                           scheduler=args.scheduler or "LocalCluster"),
                  dispersions={d.key: {"distribution": d.distribution, "mean": d.mean,
                                       "sigma": d.sigma, "low": d.low, "high": d.high,
                                       "source": d.source} for d in spec})
    if not args.no_figures:
        result["figures"] = figures.figures(run["samples_dir"], result, out)
    result["summary_json"] = str(summary.write(result, out))
    if args.json:
        print(json.dumps(summary.jsonable(result), indent=2))
    else:
        _print(result, Path(out))
    return 0


def _print(result: dict, out: Path) -> None:
    run = result["run"]
    print(f"montecarlo: {result['samples_written']} samples ({run['model']} model) in "
          f"{run['wall_time_s']:.1f} s on {run['workers']} workers: {result['landed']} landed")
    for reason, f in result["failures"].items():
        print(f"  failed {reason}: {f['count']} ({100 * f['fraction']:.2f} %)")
    for name, scale, unit in (("delta_h_m", 1e-3, "km"), ("perigee_altitude_m", 1e-3, "km"),
                              ("entry_flight_path_angle_deg", 1.0, "deg"),
                              ("downrange_m", 1e-3, "km"), ("crossrange_m", 1e-3, "km")):
        p = result["percentiles"][name]
        if p.get("count"):
            print(f"  {name}: p1 {p['p1'] * scale:.3f}, p50 {p['p50'] * scale:.3f}, "
                  f"p99 {p['p99'] * scale:.3f} {unit}")
    e = result.get("footprint_ellipse")
    if e:
        print(f"  99 % footprint ellipse: {e['semi_major']:.1f} x {e['semi_minor']:.1f} km "
              f"semi-axes, major axis {e['angle_deg']:.1f} deg from downrange")
    print(f"  wrote {out / 'samples'}, {result['summary_json']}"
          + (f" and {len(result.get('figures', []))} figures" if result.get("figures") else ""))
