"""`tether-deployer` (also `python -m tether_deployer`): the mission from the command line.

Commands:
  perigee    perigee change of a release at the vertical from a free libration
  simulate   a whole mission with the physics core alone (no ROS)
  mission    the same mission through the ROS 2 nodes in one process
  reproduce  the paper's figures and a table comparing the paper and this project
  sweep      a grid of missions (--vary KEY=START:STOP:N ...): a CSV and plots
  study      trade studies (tether length, lambda, eccentricity, stiffness, robustness)
  report     a recorded mission's summary from its bag (mission --bag DIR records one)
  plot       the paper's Figs. 2-4 from a bag
  replay     publish a bag's state stream again, on its timing (--rate X)
  bag        bag recover DIR: complete a bag whose recorder was killed

Bad input gives one line on stderr naming what is wrong, and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

EXIT_BAD_INPUT = 2


def _finite(name: str):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected a number, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{name}: must be finite, got {text!r}")
        return value
    return parse


def to_json(obj):
    """Plain JSON types from numpy scalars and arrays inside dicts and lists."""
    if isinstance(obj, dict):
        return {str(k): to_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_json(v) for v in obj]
    if hasattr(obj, "tolist"):
        return obj.tolist()
    return obj


def _print_summary(summary: dict) -> None:
    release = summary.get("release")
    print(f"model {summary['model']}: {summary['status']} after {summary['orbits']:.3f} orbits, "
          f"{summary['librations']} complete librations")
    for key, what in (("stage1", "brake stage from"),
                      ("deployed", "hand-over to the swing law at")):
        event = summary.get(key)
        if event:
            print(f"  {what} t = {event['time_s']:.1f} s, reel length "
                  f"{event['reel_length_m']:.1f} m, payout {event['reel_rate_mps']:.3f} m/s")
    if summary.get("hold"):
        print(f"  hold at theta {summary['hold']['theta_rad']:.4f} rad, "
              f"amplitude {summary['hold']['amplitude_deg']:.2f} deg")
    if release:
        print(f"  release at theta {release['theta_rad']:.4f} rad (t = {release['time_s']:.1f} s), "
              f"amplitude {release['amplitude_deg']:.2f} deg, length {release['length_m']:.1f} m")
        print(f"  perigee change {release['delta_h_m'] / 1e3:.1f} km (paper's formula), "
              f"{release['delta_h_two_body_m'] / 1e3:.1f} km (two-body); perigee altitude "
              f"{release['perigee_altitude_m'] / 1e3:.1f} km")
        entry = release.get("entry")
        if entry:
            print(f"  entry interface ({entry['altitude_m'] / 1e3:.0f} km) after "
                  f"{entry['time_from_release_s']:.0f} s: speed {entry['speed_mps']:.1f} m/s, "
                  f"flight-path angle {math.degrees(entry['flight_path_angle_rad']):.2f} deg, "
                  f"range {math.degrees(entry['range_angle_rad']):.1f} deg")
    print(f"  length {summary['length_min_m']:.1f} .. {summary['length_max_m']:.1f} m, "
          f"tension {summary['tension_min_n']:.3f} .. {summary['tension_max_n']:.3f} N")
    for key in ("control_steps", "messages", "wall_time_s", "real_time_factor", "rmw", "bag"):
        if key in summary:
            print(f"  {key}: {summary[key]}")


def _load_config(args):
    from .core import config

    overrides = dict(config.parse_set(item) for item in args.set)
    if args.model:
        overrides["model"] = args.model
    if args.config:
        return config.load(args.config, overrides)
    return config.from_mapping(overrides)


def cmd_perigee(args) -> int:
    from .core.perigee import free_libration_release

    if not 0.0 < args.amplitude_deg < 90.0:
        raise ValueError(f"--amplitude-deg: must be in (0, 90), got {args.amplitude_deg}")
    if args.length_m <= 0.0:
        raise ValueError(f"--length-m: must be > 0, got {args.length_m}")
    if args.orbit_radius_m <= 0.0:
        raise ValueError(f"--orbit-radius-m: must be > 0, got {args.orbit_radius_m}")
    out = free_libration_release(args.length_m, math.radians(args.amplitude_deg),
                                 args.orbit_radius_m)
    result = {
        "length_m": args.length_m, "amplitude_deg": args.amplitude_deg,
        "orbit_radius_m": args.orbit_radius_m,
        "delta_h_m": out.delta_h_m, "delta_h_two_body_m": out.delta_h_two_body_m,
        "perigee_radius_m": out.perigee_radius_m, "perigee_altitude_m": out.perigee_altitude_m,
        "release_speed_mps": math.hypot(*out.velocity_mps),
    }
    if args.json:
        print(json.dumps(to_json(result), indent=2))
    else:
        print(f"perigee change {out.delta_h_m / 1e3:.2f} km (paper's formula), "
              f"perigee altitude {out.perigee_altitude_m / 1e3:.2f} km (two-body)")
    return 0


def _emit_summary(args, summary: dict) -> int:
    if args.json:
        print(json.dumps(to_json(summary), indent=2))
    else:
        _print_summary(summary)
    return 0


def cmd_simulate(args) -> int:
    from .core.simulate import simulate

    return _emit_summary(args, simulate(_load_config(args)).summary())


def cmd_mission(args) -> int:
    from .progress import Progress

    cfg = _load_config(args)
    with Progress(cfg.time_limit_orbits * cfg.orbit.period_s, "mission") as bar:
        kwargs = {}
        if bar.enabled:  # by simulated time against the time limit
            kwargs["record_callback"] = lambda m: bar.update(m.header.stamp.sec
                                                             + 1e-9 * m.header.stamp.nanosec)
        if args.bag:
            from .nodes.recorder import run_recorded_mission

            summary = run_recorded_mission(cfg, args.bag, args.storage, **kwargs)
        else:
            from .nodes.runner import run_mission

            summary = run_mission(cfg, **kwargs)
    return _emit_summary(args, summary)


def cmd_report(args) -> int:
    from .bag.mission import report

    return _emit_summary(args, report(args.bag))


def cmd_plot(args) -> int:
    from pathlib import Path

    from .bag.mission import mission_result
    from .reports.reproduce import mission_figures

    result, _extras = mission_result(args.bag)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for path in mission_figures({f"{result.model} model, bag {Path(args.bag).name}": result},
                                out):
        print(path)
    return 0


def cmd_replay(args) -> int:
    from .bag.reader import Bag
    from .nodes.replay import replay
    from .progress import Progress

    with Bag(args.bag) as bag:
        duration = (bag.end_ns - bag.start_ns) * 1e-9
    with Progress(duration, "replay") as bar:
        counts = replay(args.bag, args.rate, clock=args.clock,
                        wait_subscribers=args.wait_subscribers, progress=bar)
    print(json.dumps(counts) if args.json else
          "replayed " + ", ".join(f"{n} on {t}" for t, n in counts.items()))
    return 0


def cmd_bag(args) -> int:
    from .bag.recover import recover

    result = recover(args.dir)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"bag {args.dir}: {result['status']}, {result['messages']} messages")
    return 0


def cmd_study(args) -> int:
    from .reports.studies import run_studies

    print(run_studies(args.out))
    return 0


def cmd_reproduce(args) -> int:
    from .progress import Progress
    from .reports.reproduce import REPRODUCE_STAGES, reproduce

    with Progress(REPRODUCE_STAGES, "reproduce") as bar:
        table = reproduce(args.out, progress=bar.update)
    print(table)
    return 0


def cmd_sweep(args) -> int:
    from .reports.sweep import parse_vary, sweep

    cfg = _load_config(args)
    result = sweep(cfg, [parse_vary(item, cfg) for item in args.vary], args.out, args.model)
    if args.json:
        print(json.dumps(to_json(result), indent=2))
    else:
        counts = ", ".join(f"{n} {s}" for s, n in sorted(result["statuses"].items()))
        print(f"sweep: {result['missions']} missions, {result['model']} model, "
              f"{result['wall_time_s']:.2f} s: {counts}")
        print(f"  wrote {result['csv']} and {len(result['plots'])} plots")
    return 0


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error (and exit status 2) instead of usage plus error."""

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="tether-deployer", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("perigee", help="perigee change of a release from a free libration")
    p.add_argument("--length-m", type=_finite("--length-m"), required=True)
    p.add_argument("--amplitude-deg", type=_finite("--amplitude-deg"), required=True)
    p.add_argument("--orbit-radius-m", type=_finite("--orbit-radius-m"), default=6645.0e3)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_perigee)

    for name, func, text in (("simulate", cmd_simulate, "a mission with the physics core"),
                             ("mission", cmd_mission, "a mission through the ROS 2 nodes")):
        p = sub.add_parser(name, help=text)
        p.add_argument("--config", help="mission config (a ROS 2 parameter file)")
        p.add_argument("--model", choices=("reduced", "full"))
        p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                       help="override one config value (repeatable)")
        p.add_argument("--json", action="store_true")
        if name == "mission":
            p.add_argument("--bag", metavar="DIR", help="record every topic into this new "
                           "rosbag2 bag folder (docs/bags.md)")
            p.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap",
                           help="bag storage (default mcap)")
        p.set_defaults(func=func)

    p = sub.add_parser("study", help="trade studies: length, lambda, orbit, tether, robustness")
    p.add_argument("--out", required=True, help="output folder (tables, plots)")
    p.set_defaults(func=cmd_study)

    p = sub.add_parser("sweep", help="a grid of missions: a CSV and plots")
    p.add_argument("--config", help="mission config (a ROS 2 parameter file)")
    p.add_argument("--vary", action="append", required=True, metavar="KEY=START:STOP:N",
                   help="vary a config value over N values from START to STOP (repeatable: "
                        "the full grid)")
    p.add_argument("--model", choices=("reduced", "full"), default="reduced",
                   help="reduced (default): all missions at once by the batch integrator")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one config value (repeatable)")
    p.add_argument("--out", default="out/sweep", help="output folder (default out/sweep)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("report", help="a recorded mission's summary, from its bag alone")
    p.add_argument("bag", help="bag folder (tether-deployer mission --bag, or the recorder)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("plot", help="the paper's Figs. 2-4 of a recorded mission (PNG)")
    p.add_argument("bag", help="bag folder")
    p.add_argument("--out", required=True, help="output folder")
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("replay", help="publish a bag's state stream again, on its timing")
    p.add_argument("bag", help="bag folder")
    p.add_argument("--rate", type=_finite("--rate"), default=1.0,
                   help="speed-up factor (default 1: the recorded timing)")
    p.add_argument("--clock", action="store_true", help="also publish the recorded /clock")
    p.add_argument("--wait-subscribers", type=int, default=0, metavar="N",
                   help="first wait (up to 10 s) for N subscribers of tether/state")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("bag", help="bag tools: recover")
    bag_sub = p.add_subparsers(dest="bag_command", required=True)
    q = bag_sub.add_parser("recover", help="complete a bag whose recorder was killed")
    q.add_argument("dir", help="bag folder")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=cmd_bag)

    p = sub.add_parser("reproduce", help="the paper's figures and a comparison table")
    p.add_argument("--out", required=True, help="output folder")
    p.set_defaults(func=cmd_reproduce)

    from .hil import add_parser as add_hil_parser  # tether-deployer hil: tether_deployer/hil.py
    add_hil_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ValueError as exc:
        print(f"tether-deployer: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
