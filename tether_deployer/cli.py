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
  montecarlo dispersion of the delivery to the ground over many missions, on Dask
  bound      the largest perigee drop any reel profile gives (optimal control, CasADi + IPOPT)

Exit status: 0 done; 2 bad input (one line on stderr naming what is wrong, before any work:
a value, a file, an output folder that cannot be written); 1 the run failed on good input (one
line: e.g. `simulate: config X: integrator failed at t = ... s (...)`); 130 interrupted.

Config files are ROS 2 parameter files: the mission keys (core.schema) under `/**`, and the
nodes' own keys there or in a node's section (`controller:`); one file serves every command
(load_config): `mission` and `hil` pass those to the nodes they run, `simulate`, `sweep` and
`montecarlo` ignore them (a key no node takes is refused by name).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
from pathlib import Path

from .command_line import EXIT_BAD_INPUT, OneLineParser
from .inputs import load_config
from .jsonable import to_json  # noqa: F401  (cli.to_json: what the commands print)
from .outputs import RunFailed, check_output_dir

EXIT_RUN_FAILED = 1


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


@contextlib.contextmanager
def progress_bar(total: float, label: str, *, file=None):
    """A tqdm bar on stderr (file) for a long command, drawn only when it is a terminal. Yields
    to(value), which moves the bar to value (of total: simulated seconds, stages), or None when
    nothing is drawn; on success the bar ends full (a mission may end before its time limit)."""
    from tqdm import tqdm

    with tqdm(total=total if total and total > 0 else 1.0, desc=label, disable=None,
              file=file if file is not None else sys.stderr, ascii="-#",
              bar_format="{desc} [{bar:30}] {percentage:5.1f}% ({elapsed}<{remaining})") as bar:
        if bar.disable:
            yield None
            return
        yield lambda value: bar.update(value - bar.n)
        bar.update(bar.total - bar.n)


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
        landing = release.get("landing") or {}
        # issue 22: the digits the modelled uncertainty allows (core.descent.rounded)
        from .core.descent import rounded

        unc_km = landing.get("perigee_uncertainty_km", 0.1)
        coast = (f", {rounded(release['delta_h_coast_m'] / 1e3, unc_km)} km (the coast in "
                 f"{release['coast_gravity']})" if "delta_h_coast_m" in release else "")
        print(f"  perigee change {release['delta_h_m'] / 1e3:.1f} km (paper's formula), "
              f"{release['delta_h_two_body_m'] / 1e3:.1f} km (two-body){coast}; perigee "
              f"altitude {rounded(release['perigee_altitude_m'] / 1e3, unc_km)} km"
              + (f" +- {unc_km:g} km" if landing else ""))
        entry = release.get("entry")
        if entry:
            unc_s = landing.get("entry_time_uncertainty_s", 1.0)
            unc_deg = landing.get("entry_flight_path_angle_uncertainty_deg", 0.01)
            print(f"  entry interface ({entry['altitude_m'] / 1e3:.0f} km) after "
                  f"{rounded(entry['time_from_release_s'], unc_s)} s: speed "
                  f"{entry['speed_mps']:.1f} m/s, flight-path angle "
                  f"{rounded(math.degrees(entry['flight_path_angle_rad']), unc_deg)} deg, "
                  f"range {math.degrees(entry['range_angle_rad']):.1f} deg")
        if landing:
            unc = landing.get("landing_uncertainty_km", 0.1)
            unc_ll = unc / 111.0  # km of a degree on the ground
            print(f"  ground: {landing['delivery']}" + (
                f" at {rounded(landing['landing_latitude_deg'], unc_ll)} deg N, "
                f"{rounded(landing['landing_longitude_deg'], unc_ll)} deg E (+- {unc:g} km) "
                f"after {landing['time_of_flight_s']:.0f} s, downrange "
                f"{rounded(landing['downrange_m'] / 1e3, unc)} km, crossrange "
                f"{rounded(landing['crossrange_m'] / 1e3, unc)} km; peak "
                f"{landing['peak_deceleration_g']:.1f} g, heat flux "
                f"{landing['peak_heat_flux_w_m2'] / 1e4:.1f} W/cm^2, heat load "
                f"{landing['heat_load_j_m2'] / 1e4:.0f} J/cm^2"
                if landing["delivery"] == "landed" else ""))
    if summary.get("guidance"):  # an aiming release rule (mission.outcome)
        from .mission.outcome import guidance_line

        print(guidance_line(summary["guidance"]))
    print(f"  length {summary['length_min_m']:.1f} .. {summary['length_max_m']:.1f} m, "
          f"tension {summary['tension_min_n']:.3f} .. {summary['tension_max_n']:.3f} N")
    for key in ("control_steps", "messages", "wall_time_s", "real_time_factor", "rmw", "bag"):
        if key in summary:
            print(f"  {key}: {summary[key]}")


def _load_config(args):
    return load_config(args.config, args.set, args.model)


def _config_name(args) -> str:
    """The config as the command line gave it, for messages."""
    parts = [args.config or "defaults"] + [f"--set {item}" for item in args.set]
    if args.model:
        parts.append(f"--model {args.model}")
    return " ".join(parts)


def cmd_perigee(args) -> int:
    from .core import schema
    from .core.constants import EARTH_RADIUS_M
    from .core.perigee import free_libration_release

    if not 0.0 < args.amplitude_deg < 90.0:
        raise ValueError(f"--amplitude-deg: must be in (0, 90), got {args.amplitude_deg}")
    radius = schema.BY_NAME["orbit_radius_m"]
    try:
        radius.check(args.orbit_radius_m)
    except ValueError:
        raise ValueError(f"--orbit-radius-m: must be {radius.rule_text()} (above the Earth), "
                         f"got {args.orbit_radius_m}") from None
    longest = min(0.1 * args.orbit_radius_m, args.orbit_radius_m - EARTH_RADIUS_M)
    if not 0.0 < args.length_m < longest:
        raise ValueError(f"--length-m: must be > 0 and below {longest:g} m (10 percent of the "
                         f"orbit radius, the capsule above the Earth), got {args.length_m}")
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


def run_simulate(cfg, name: str, command: str = "simulate"):
    """flight.simulate.simulate(cfg), its integrator's failure as RunFailed in one line naming the
    config and the integrator's own warning (scipy's, e.g. 'lsoda: Excess work done on this
    call'); warnings of a run that succeeds go to stderr one line each."""
    import warnings

    from .flight.simulate import simulate

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            result = simulate(cfg, progress=lambda total_s: progress_bar(total_s, command))
        except RuntimeError as exc:
            said = [" ".join(str(w.message).split()).rstrip(".") for w in caught]
            why = f" ({'; '.join(dict.fromkeys(said))})" if said else ""
            raise RunFailed(f"{command}: config {name}: {exc}{why}") from None
    for text in dict.fromkeys(" ".join(str(w.message).split()) for w in caught):
        print(f"tether-deployer: warning: {command}: {text}", file=sys.stderr)
    return result


def cmd_simulate(args) -> int:
    cfg, _node_values = _load_config(args)  # the nodes' own keys: not the physics core's
    summary = run_simulate(cfg, _config_name(args)).summary()
    from .mission.outcome import with_landing

    return _emit_summary(args, with_landing(cfg, summary))


# Node-level keys `mission` sets itself for the nodes it runs in one process: a file's value (e.g.
# hil's own file) is not used, and a warning says so.
MISSION_SETS = {("plant", "lockstep_wait_subscribers"): "set by the mission command for the "
                                                        "nodes it runs in one process",
                ("recorder", "bag"): "give --bag", ("recorder", "storage"): "give --storage"}
# Keys that go to run_mission as one value for every node that declares them.
MISSION_SHARED = ("time_mode", "speedup", "ros2_control_controller_name")


def mission_arguments(cfg, node_values: dict, bag: bool) -> dict:
    """run_mission's (run_recorded_mission's with bag) keyword arguments from a file's
    node-level keys, each checked as its node would (type, range, time_mode, the ros2_control
    and brake rule), before any node starts. ValueError naming node and key."""
    from .nodes import params

    values = params.check_file_parameters(node_values)
    values.pop("reel_driver", None)  # not run by `mission` (hil runs it)
    for (node, key), why in MISSION_SETS.items():
        if key in values.get(node, {}):
            values[node].pop(key)
            print(f"tether-deployer: warning: mission: {node}: {key}: not taken from a file by "
                  f"`mission` ({why}); the file's value is not used", file=sys.stderr)
    if values.get("plant", {}).get("reel_source", "model") != "model":
        raise ValueError(f"plant: reel_source: {values['plant']['reel_source']!r} needs the reel "
                         "driver in the loop, which `mission` does not run: use `tether-deployer "
                         "hil`")
    for node in ("controller", "release_logic"):
        if values.get(node, {}).get("autostart") is False:
            raise ValueError(f"{node}: autostart: false needs an operator to configure and "
                             "activate the node; `mission` runs its nodes by itself (use ros2 "
                             "launch for that)")
    kwargs: dict = {}
    for key in MISSION_SHARED:
        value = params.agreed_value(values, key)
        if value is not None:
            kwargs[key] = value
    params.check_ros2_control({**cfg.as_dict(), **kwargs})
    recorder = values.pop("recorder", {})
    if bag:
        kwargs.update(recorder)  # flush_interval_s, writer_process
    for node, name in (("plant", "plant_parameters"), ("controller", "controller_parameters"),
                       ("release_logic", "release_parameters"),
                       ("estimator", "estimator_parameters")):
        if values.get(node):
            kwargs[name] = values[node]
    return kwargs


def cmd_mission(args) -> int:
    cfg, node_values = _load_config(args)
    try:
        kwargs = mission_arguments(cfg, node_values, args.bag is not None)
    except ValueError as exc:
        raise ValueError(f"{args.config}: {exc}" if args.config else str(exc)) from None
    if args.bag is None and (args.topics or args.exclude):
        raise ValueError(f"{'--topics' if args.topics else '--exclude'}: needs --bag")
    if args.bag is not None:
        from .nodes.record_topics import recorded_topics, topic_names

        for key in ("topics", "exclude"):  # the command line's, else the file's recorder keys
            kwargs[key] = getattr(args, key) or topic_names(kwargs.get(key, ""))
        try:  # a bad name: one line, before anything starts
            recorded_topics(kwargs.get("ros2_control_controller_name", ""), kwargs["topics"],
                            kwargs["exclude"])
        except ValueError as exc:
            raise ValueError(f"--{exc}") from None
        check_output_dir(args.bag, "--bag", empty=True)
    from .nodes.mission_view import mission_view  # --foxglove: a live view, on the mission's domain

    with mission_view(args.foxglove, kwargs) as live, \
            progress_bar(cfg.time_limit_orbits * cfg.orbit.period_s, "mission") as to:
        if to is not None:  # by simulated time against the time limit
            kwargs["record_callback"] = lambda m: to(m.header.stamp.sec
                                                     + 1e-9 * m.header.stamp.nanosec)
        if args.bag is not None:
            from .nodes.recorded_mission import run_recorded_mission

            summary = run_recorded_mission(cfg, args.bag, args.storage, **kwargs)
        else:
            from .nodes.runner import run_mission

            summary = run_mission(cfg, **kwargs)
    if live is not None:
        summary["live_view"] = live.summary()
    from .mission.outcome import with_landing

    return _emit_summary(args, with_landing(cfg, summary))


def cmd_report(args) -> int:
    from .bag.mission import report

    return _emit_summary(args, report(args.bag, landing=True))


def cmd_plot(args) -> int:
    from .bag.mission import mission_result
    from .reports.reproduce import mission_figures

    out = check_output_dir(args.out, "--out")
    result, _extras = mission_result(args.bag)
    out.mkdir(parents=True, exist_ok=True)
    for path in mission_figures({f"{result.model} model, bag {Path(args.bag).name}": result},
                                out):
        print(path)
    return 0


def cmd_replay(args) -> int:
    from .bag.reader import Bag
    from .nodes.replay import check_rate, replay

    check_rate(args.rate)
    with Bag(args.bag) as bag:
        duration = (bag.end_ns - bag.start_ns) * 1e-9
    with progress_bar(duration, "replay") as to:
        counts = replay(args.bag, args.rate, clock=args.clock,
                        wait_subscribers=args.wait_subscribers, progress=to)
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
    check_output_dir(args.out, "--out")
    from .reports.studies import run_studies

    print(run_studies(args.out))
    return 0


def cmd_reproduce(args) -> int:
    check_output_dir(args.out, "--out")
    from .reports.reproduce import REPRODUCE_STAGES, reproduce

    with progress_bar(REPRODUCE_STAGES, "reproduce") as to:
        table = reproduce(args.out, progress=to)
    print(table)
    return 0


def cmd_sweep(args) -> int:
    from .reports.sweep import parse_vary, sweep

    cfg, _node_values = _load_config(args)
    varies = [parse_vary(item, cfg) for item in args.vary]
    check_output_dir(args.out, "--out")
    try:
        result = sweep(cfg, varies, args.out, args.model)
    except RuntimeError as exc:  # the full model's integrator (in a worker process)
        raise RunFailed(f"sweep: config {_config_name(args)}: {exc}") from None
    if args.json:
        print(json.dumps(to_json(result), indent=2))
    else:
        counts = ", ".join(f"{n} {s}" for s, n in sorted(result["statuses"].items()))
        print(f"sweep: {result['missions']} missions, {result['model']} model, "
              f"{result['wall_time_s']:.2f} s: {counts}")
        print(f"  wrote {result['csv']} and {len(result['plots'])} plots")
    return 0


def cmd_bound(args) -> int:
    """The bound (tether_deployer.optimal.bound): one set of constraints, or --study OUT."""
    cfg, _node_values = _load_config(args)
    if args.study:
        check_output_dir(args.study, "--study")
        from .reports.bound_study import run_bound_study

        data = run_bound_study(args.study, cfg, mesh_per_orbit=args.mesh_per_orbit,
                               progress=lambda line: print(line, flush=True))
        print(f"bound: wrote {args.study}/bound.json, bound_table.md, bound_profile.png "
              f"({data['wall_time_s']:.0f} s)")
        return 0
    from .optimal.bound import BoundProblem, check_bound_inputs, reflight

    orbits = cfg.time_limit_orbits if args.orbits is None else args.orbits
    cap = cfg.reel_length_max_m if args.length_cap_m is None else args.length_cap_m
    check_bound_inputs(cfg, args.tension_min_n, cap, orbits)
    mesh = args.mesh if args.mesh is not None else int(round(args.mesh_per_orbit * orbits))
    result = BoundProblem(cfg, mesh, model=args.bound_model).bound(args.tension_min_n, cap,
                                                                   orbits)
    summary = result.summary()
    best = result.best
    if best is not None:
        summary["reflight"] = reflight(cfg, best, model=args.bound_model).__dict__
        if args.reflight_full and args.bound_model != "full":
            summary["reflight_full"] = reflight(cfg, best, model="full").__dict__
    if args.json:
        print(json.dumps(to_json(summary), indent=2))
        return 0
    period = cfg.orbit.period_s
    print(f"bound ({args.bound_model} model): tension >= {args.tension_min_n:g} N, length <= "
          f"{cap / 1e3:g} km, within {orbits:g} orbits, {mesh} intervals (Radau, degree 3)")
    for s in result.solutions:
        dh = f"{s.delta_h_two_body_m / 1e3:8.1f} km" if s.success else "   failed  "
        print(f"  from {s.warm_start:<16} {dh}  {s.librations} librations, t_f "
              f"{s.final_time_s / period:.3f} orbits, {s.iterations} iterations, "
              f"{s.solve_time_s:.1f} s ({s.status})")
    if best is None:
        print("  infeasible: no warm start converged")
        return 0
    print(f"dh_max {best.delta_h_two_body_m / 1e3:.1f} km (from {best.warm_start}): release "
          f"after {best.final_time_s / period:.3f} orbits, reel "
          f"{best.reel_length_m.min() / 1e3:.2f} .. {best.reel_length_m.max() / 1e3:.2f} km, "
          f"tension >= {best.tension_min_n:.3f} N")
    for key in ("reflight", "reflight_full"):
        if key in summary:
            r = summary[key]
            print(f"  re-flown ({r['model']}, solve_ivp): dh {r['delta_h_two_body_m'] / 1e3:.1f}"
                  f" km, tension >= {r['tension_min_n']:.3f} N, release at "
                  f"{r['release_time_s'] / period:.3f} orbits")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="tether-deployer", description=__doc__.splitlines()[0])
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
        p.add_argument("--model", choices=("reduced", "full", "beads"))
        p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                       help="override one config value (repeatable)")
        p.add_argument("--json", action="store_true")
        if name == "mission":
            p.add_argument("--bag", metavar="DIR", help="record every topic into this new "
                           "rosbag2 bag folder (docs/bags.md)")
            p.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap",
                           help="bag storage (default mcap)")
            p.add_argument("--topics", nargs="+", action="extend", default=[], metavar="TOPIC",
                           help="with --bag: record only these topics of the suite (default "
                                "all; /tether_deployer/config always)")
            p.add_argument("--exclude", nargs="+", action="extend", default=[], metavar="TOPIC",
                           help="with --bag: do not record these topics of the suite")
            from .nodes.foxglove_args import add_argument as add_foxglove  # --foxglove [PORT]
            add_foxglove(p)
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

    p = sub.add_parser("bound", help="the largest perigee drop any reel profile gives")
    p.add_argument("--config", help="mission config (a ROS 2 parameter file)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one config value (repeatable)")
    p.add_argument("--tension-min-n", type=_finite("--tension-min-n"), default=0.0,
                   help="tension floor at every collocation point [N] (default 0)")
    p.add_argument("--length-cap-m", type=_finite("--length-cap-m"),
                   help="longest reel length [m] (default reel_length_max_m)")
    p.add_argument("--orbits", type=_finite("--orbits"),
                   help="time allowed [orbits] (default time_limit_orbits)")
    p.add_argument("--mesh", type=int, help="collocation intervals (default 60 per orbit "
                                            "allowed)")
    p.add_argument("--mesh-per-orbit", type=int, default=60, help=argparse.SUPPRESS)
    p.add_argument("--model", dest="bound_model", choices=("reduced", "full"),
                   default="reduced", help="the model of the collocation (default reduced; full: "
                   "the elastic tether, kept taut, slower)")
    p.add_argument("--reflight-full", action="store_true",
                   help="also fly the optimal profile on the full (elastic) model")
    p.add_argument("--study", metavar="OUT", help="the whole grid, the mesh study and the "
                   "figures into folder OUT (minutes)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_bound, model=None)

    from .hil import add_parser as add_hil_parser  # tether-deployer hil: tether_deployer/hil.py
    add_hil_parser(sub)
    from .montecarlo.cli import add_parser as add_montecarlo_parser  # montecarlo/cli.py
    add_montecarlo_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ValueError as exc:
        print(f"tether-deployer: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except RunFailed as exc:
        print(f"tether-deployer: error: {exc}", file=sys.stderr)
        return EXIT_RUN_FAILED
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
