"""`tether-deployer montecarlo`: the parser and the command (added by tether_deployer/cli.py).

Everything is checked before any work (exit 2, one line naming it): the config, the
dispersions file, --samples against dispersions.MAX_SAMPLES, --workers against
engine.max_workers(), --chunk against engine.MAX_TASKS, --seed, the scheduler's address
(tcp:// only; one line naming it when it does not answer), the output folder: it must be empty
unless --overwrite, which moves what it holds into previous-<UTC time>/ inside it, only once
the cluster has answered (nothing of an earlier run is deleted).

summary.json says `complete` true or false, from the run's start (a marker written as soon as
the cluster answers) to its end: an interrupted run (SIGINT: exit 130, SIGTERM: exit 143), or
one whose cluster lost every worker or a chunk (exit 1, one line), gets a summary of the rows
written with the chunks and sample ranges missing, and the cluster closed.
"""

from __future__ import annotations

import contextlib
import json
import signal
import sys
import time
from pathlib import Path

#: Where --overwrite moves an earlier run's files (inside --out, with the time it moved them).
PREVIOUS = "previous-"
EXIT_SIGNALLED = {signal.SIGINT: 130, signal.SIGTERM: 143}


class Terminated(BaseException):
    """SIGTERM during the run (a BaseException, as KeyboardInterrupt: no library swallows it)."""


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
    from .engine import DEFAULT_CHUNK, MAX_TASKS, max_workers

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
                       help="LocalCluster worker processes (default: the machine's cores; at "
                            f"most {max_workers()}, 4 per core)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="an existing Dask cluster, tcp://HOST:PORT")
    p.add_argument("--seed", type=_positive_int("--seed", 0), default=0)
    p.add_argument("--model", choices=("reduced", "full"), default="reduced",
                   help="reduced (default): the batch integrator; full: simulate per sample")
    p.add_argument("--chunk", type=_positive_int("--chunk"), default=DEFAULT_CHUNK,
                   help=f"samples per task (default {DEFAULT_CHUNK}; at most {MAX_TASKS:,} "
                        "tasks)")
    p.add_argument("--out", required=True, help="output folder: samples/*.parquet, "
                   "summary.json, figures")
    p.add_argument("--overwrite", action="store_true", help="take an --out that holds "
                   f"files: move them into {PREVIOUS}<UTC time>/ inside it first")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--json", action="store_true", help="the summary as JSON on stdout")
    p.set_defaults(func=cmd_montecarlo)


def _load(args):
    from ..inputs import load_config  # the one loader: the nodes' keys in the file are not ours

    cfg, _node_values = load_config(args.config, args.set)
    return cfg


def _check_out(args) -> Path:
    from ..outputs import check_output_dir

    try:
        return check_output_dir(args.out, "--out", empty=not args.overwrite)
    except ValueError as exc:
        if args.overwrite or "not empty" not in str(exc):
            raise
        raise ValueError(f"{exc}; --overwrite moves what it holds into {PREVIOUS}<UTC time>/ "
                         "inside it") from None


def _move_aside(out: Path) -> Path | None:
    """Everything in out but earlier previous-* folders, into a new out/previous-<UTC time>/
    (renames: nothing copied, nothing deleted); None if out holds nothing else."""
    entries = [p for p in out.iterdir() if not p.name.startswith(PREVIOUS)]
    if not entries:
        return None
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    dest, k = out / f"{PREVIOUS}{stamp}", 1
    while dest.exists():
        dest, k = out / f"{PREVIOUS}{stamp}-{k}", k + 1
    dest.mkdir()
    for p in entries:
        p.rename(dest / p.name)
    return dest


@contextlib.contextmanager
def _signals():
    """SIGINT raises KeyboardInterrupt and SIGTERM Terminated, once: a second signal while the
    run closes its cluster and writes its summary is ignored."""
    fired = []

    def handler(signum, _frame):
        if fired:
            return
        fired.append(signum)
        raise KeyboardInterrupt if signum == signal.SIGINT else Terminated

    old = {s: signal.signal(s, handler) for s in EXIT_SIGNALLED}
    try:
        yield fired
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def cmd_montecarlo(args) -> int:
    from ..core.descent import uncertainty_keys
    from ..outputs import RunFailed
    from . import dispersions as disp
    from . import engine, figures, summary

    disp.check_samples(args.samples)
    engine.check_chunks(args.samples, args.chunk)
    if args.workers is not None:
        engine.check_workers(args.workers)
    if args.scheduler is not None:
        engine.check_scheduler(args.scheduler)
    cfg = _load(args)
    if args.model == "reduced" and cfg.deployment != "none":
        raise ValueError(f"deployment: {cfg.deployment!r} needs --model full (the batch "
                         "integrator runs the final phase only)")
    if args.model == "reduced" and cfg.release_rule not in ("amplitude", "landing"):
        raise ValueError(f"release_rule: {cfg.release_rule!r} needs --model full (the batch "
                         "integrator flies the amplitude and landing rules only)")
    spec = disp.load(args.dispersions, cfg.as_dict())
    if args.model == "reduced":
        for d in spec:
            if d.key == "deployment":
                raise ValueError("deployment: not dispersed")
    out = _check_out(args)
    state = engine.RunState()
    run_info = {"model": args.model, "seed": args.seed, "chunk": args.chunk,
                "config": args.config or "defaults",
                "config_path": str(Path(args.config).resolve()) if args.config else None,
                "set": list(args.set), "dispersions": args.dispersions,
                "dispersions_path": str(Path(args.dispersions).resolve()),
                "scheduler": args.scheduler or "LocalCluster", "command_line": sys.argv,
                "versions": engine.versions()}
    head = {"resolved_config": cfg.as_dict(),
            "dispersions": {d.key: d.as_dict() for d in spec},
            # issue 22: the model's own uncertainty (1 sigma, docs/delivery.md) beside the spread
            "model_uncertainty": uncertainty_keys(cfg)}

    # the miss about a target (issue 22): the landing rule's, or any config that names one
    target = ((cfg.target_latitude_deg, cfg.target_longitude_deg, cfg.target_reach_m / 1e3)
              if cfg.release_rule == "landing" or cfg.target_latitude_deg != 0.0
              or cfg.target_longitude_deg != 0.0 else None)

    def partial(why: str) -> Path:
        """summary.json of the rows written so far, complete: false."""
        result = dict(state.completeness(args.samples), ended=why, samples_requested=args.samples)
        if state.written:
            result.update(summary.summarize(state.samples_dir, [d.key for d in spec],
                                            args.samples, target))
            result.update(state.completeness(args.samples))
        result.update(head, run=dict(run_info, workers=len(state.workers_ran),
                                     workers_at_start=state.workers_at_start,
                                     wall_time_s=state.wall_time_s,
                                     moved_aside=str(moved) if moved else None))
        return summary.write(result, out)

    moved = None
    with _signals():
        try:
            with engine.Cluster(args.scheduler, args.workers) as cluster:
                out.mkdir(parents=True, exist_ok=True)
                if args.overwrite:
                    moved = _move_aside(out)
                state.chunks = engine.chunks(args.samples, args.chunk)
                partial("running")
                run = engine.run(cfg.as_dict(), spec, args.samples, out, seed=args.seed,
                                 chunk=args.chunk, model=args.model, cluster=cluster,
                                 state=state)
            result = summary.summarize(run["samples_dir"], [d.key for d in spec], args.samples,
                                       target)
            result.update(state.completeness(args.samples), ended="complete", **head,
                          run=dict(run_info, **{k: run[k] for k in (
                              "workers", "workers_at_start", "wall_time_s", "chunks",
                              "samples_dir")}, moved_aside=str(moved) if moved else None))
            if not args.no_figures:
                result["figures"] = figures.figures(run["samples_dir"], result, out)
            result["summary_json"] = str(summary.write(result, out))
        except (KeyboardInterrupt, Terminated) as exc:
            sig = signal.SIGINT if isinstance(exc, KeyboardInterrupt) else signal.SIGTERM
            if not state.chunks:  # before the run began (starting the cluster): nothing
                # of it to mark, and an earlier run's summary is still in place
                print(f"tether-deployer: montecarlo: interrupted ({sig.name}) before the run "
                      "began; nothing written", file=sys.stderr)
                return EXIT_SIGNALLED[sig]
            path = partial(f"interrupted ({sig.name})")
            done = state.completeness(args.samples)
            print(f"tether-deployer: montecarlo: interrupted ({sig.name}); "
                  f"{done['chunks_written']} of {done['chunks_total']} chunks "
                  f"({done['samples_written']} samples) are readable in {out / 'samples'}, "
                  f"{path} says complete: false", file=sys.stderr)
            return EXIT_SIGNALLED[sig]
        except engine.RunEnded as exc:
            path = partial(f"failed: {exc}")
            done = state.completeness(args.samples)
            raise RunFailed(f"montecarlo: {exc}; {done['chunks_written']} of "
                            f"{done['chunks_total']} chunks written, {path} says complete: "
                            "false") from None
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
