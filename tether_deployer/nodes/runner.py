"""The whole mission through the ROS 2 nodes, in one process, on one executor.

run_mission builds the plant, controller and release-logic nodes in an isolated rclpy context
(on its own DDS domain, discovery limited to this host unless the environment says otherwise),
spins them on one executor until the separation is done (or the time limit / over the top), and
returns the summary of flight.simulate.MissionResult.summary() built from the plant's samples, plus
figures of the run. It can be called repeatedly in one process.

Executor: rclpy.experimental.events_executor.EventsExecutor (default; measured several times
faster than SingleThreadedExecutor on these nodes, see docs/interfaces.md).
"""

from __future__ import annotations

import gc
import os
import random
import time

import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.task import Future
from rclpy.utilities import get_rmw_implementation_identifier

from ..core import schema
from ..core.config import MissionConfig
from ..flight.plant import STATUS_RELEASED, STATUS_RUNNING
from .controller import CONTROLLER_KEYS, ControllerNode, phase_records
from .params import mission_overrides
from .plant import PLANT_KEYS, PlantNode
from .release_logic import RELEASE_KEYS, ReleaseLogicNode
from .runtime import make_executor, spin_until
from .topics import LOCKSTEP, STATE_TOPIC

DOMAIN_RANGE = (101, 199)
# ROS_DOMAIN_ID's range: the rmw's (Fast DDS and Cyclone DDS map a domain to UDP ports, and
# refuse one above 232; docs.ros.org "The ROS_DOMAIN_ID").
DOMAIN_ID_MAX = 232
DISCOVERY_VARIABLES = ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOCALHOST_ONLY")
DRAIN_S = 0.1  # wall seconds spun after the end, so that messages in flight arrive


def run_mission(cfg: MissionConfig, model: str | None = None, time_mode: str = LOCKSTEP,
                record_callback=None, *, speedup: float = 100.0, executor: str = "events",
                domain_id: int | None = None, domain_source: str | None = None,
                ros2_control_controller_name: str = "", on_nodes=None,
                wall_timeout_s: float | None = None,
                state_relay=None, relayed: tuple = ("controller", "release_logic"),
                plant_parameters: dict | None = None,
                controller_parameters: dict | None = None,
                release_parameters: dict | None = None,
                estimator_parameters: dict | None = None) -> dict:
    """Run cfg's mission through the three nodes; the summary dict of MissionResult.summary().

    cfg: the mission (every node gets its keys as parameters). model: overrides cfg.model.
    time_mode: 'lockstep' (deterministic; agrees with flight.plant.run_sampled_mission exactly) or
    'realtime' (wall timers at speedup times real time). record_callback(TetherState) is called
    for every state the plant publishes. executor: 'events' or 'single'. domain_id: the DDS
    domain (default: a random one in 101..199 on which no other node is seen, so concurrent
    runs and other ROS graphs on the host do not mix), or ROS_DOMAIN_ID when the environment
    sets it (see choose_domain). ros2_control_controller_name: passed to
    the controller. on_nodes(plant, controller, release, context) is called once the nodes
    exist and may return more nodes (in that context) to spin with them, e.g. an observer.
    wall_timeout_s: give up (status 'wall_timeout') after this many wall seconds. The
    TetherState given to record_callback is reused by the plant: copy what you keep.
    state_relay(context, time_mode) -> node: builds a node put between the plant and the
    controller / release logic (their tether/state remapped to the topic in its `out_topic`
    attribute), which has a `counts` dict (in the summary's faults["relay"]) and a
    `diagnostics_pub`; e.g. faultlab.relay.mission_relay({"drop_probability": 0.2}) (test
    tooling, outside the package); None: none. relayed: which of the two read the relay
    (the other reads the plant's topic). plant_parameters, controller_parameters,
    release_parameters, estimator_parameters: more parameters of one node (name -> value), e.g.
    {"command_timeout_periods": 5.0}.

    Added to the summary: control_steps (plant steps), messages (published by the three nodes),
    messages_by_topic, wall_time_s, real_time_factor (simulated / wall seconds), steps_per_s,
    rmw, executor, time_mode, domain_id, domain_source and discovery_range (choose_domain),
    separation (the Separation message's fields, or None), guidance (an aiming release rule's
    report, the release logic's: mission.outcome.Aim.report),
    faults (what the plant, controller, release logic and relay refused, clamped or injected,
    and the slack episodes).
    """
    schema.NODE_BY_NAME["time_mode"].check(time_mode)  # the parameter table's row
    cfg = cfg.replace(model=model or cfg.model)
    domain_id, chosen = choose_domain(domain_id)
    # domain_source: who chose a given domain_id (the live view passes "picked" for the free
    # domain it chose for the mission), so the summary says where the domain came from
    domain_source = domain_source or chosen
    discovery = discovery_environment(domain_source)
    # rcl reads the discovery range from the environment at init; a picked domain's LOCALHOST
    # stays set for the process (as it always has: later probes and runs stay on this host)
    os.environ.update(discovery)
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    nodes = []
    spinner = None
    estimator = None
    try:
        common = [Parameter("time_mode", value=time_mode), Parameter("speedup", value=speedup)]
        remap = {}
        relay = None
        if state_relay is not None:
            if not relayed or not set(relayed) <= {"controller", "release_logic"}:
                raise ValueError(f"relayed must name 'controller' and/or 'release_logic', "
                                 f"got {relayed!r}")
            relay = state_relay(context, time_mode)
            remap = dict.fromkeys(relayed, ["--ros-args", "-r",
                                            f"{STATE_TOPIC}:={relay.out_topic}"])
        # The plant starts once the relay and the nodes reading it directly subscribe.
        direct_readers = 2 - len(remap) + (relay is not None)
        # In lockstep the viewer topics (capsule position, tension) and /clock go out once per
        # simulated second: the loop runs ~850x real time and they are not part of it.
        aux_every = max(1, round(cfg.control_rate_hz)) if time_mode == LOCKSTEP else 1
        plant = PlantNode(record="summary", context=context, parameter_overrides=(
            mission_overrides(cfg, PLANT_KEYS) + common
            + [Parameter("lockstep_wait_subscribers", value=direct_readers),
               Parameter("aux_every_steps", value=aux_every)]
            + _params(plant_parameters)))
        controller = ControllerNode(
            context=context, cli_args=remap.get("controller"), parameter_overrides=(
                mission_overrides(cfg, CONTROLLER_KEYS) + common
                + [Parameter("ros2_control_controller_name", value=ros2_control_controller_name)]
                + _params(controller_parameters)))
        release = ReleaseLogicNode(
            context=context, cli_args=remap.get("release_logic"), parameter_overrides=(
                mission_overrides(cfg, RELEASE_KEYS) + common[:1] + _params(release_parameters)))
        estimator = None
        if cfg.state_source != "truth":  # the controller and release logic read its estimate
            from .estimator import ESTIMATOR_KEYS, EstimatorNode

            estimator = EstimatorNode(context=context, parameter_overrides=(
                mission_overrides(cfg, ESTIMATOR_KEYS) + common[:1]
                + _params(estimator_parameters)))
        nodes = [plant, controller, release] + ([relay] if relay else []) + (
            [estimator] if estimator else [])
        if on_nodes is not None:
            nodes.extend(on_nodes(plant, controller, release, context) or ())

        done = Future()
        t_end = plant.sim.time_limit_s

        sim = plant.sim

        def on_state(msg):  # after every published state: keep it cheap
            if record_callback is not None:
                record_callback(msg)
            if (sim.status != STATUS_RUNNING or sim.t >= t_end) and not done.done():
                if sim.status == STATUS_RELEASED:  # published: the plant has reported it
                    done.set_result("released")
                elif sim.status != STATUS_RUNNING:
                    done.set_result(sim.status)  # over the top, reel limit
                else:
                    done.set_result("time_limit")

        def on_event(event):
            if event == "finished" and not done.done():
                done.set_result(event)

        plant.add_state_listener(on_state)
        plant.add_event_listener(on_event)
        spinner = make_executor(executor, context=context)
        for node in nodes:
            spinner.add_node(node)
        # What exists now lives through the run: the cyclic collector need not walk it again
        # and again (a full collection of it took up to ~0.1 s here, a pause in the loop).
        # Unfrozen after the run, so the nodes destroyed below are collected as usual.
        gc.freeze()
        try:
            start = time.perf_counter()
            spin_until(spinner, done, context, wall_timeout_s)
            wall = time.perf_counter() - start
        finally:
            gc.unfreeze()
        plant.halt()
        steps = plant.sim.step_index
        for node in (plant, controller, release, relay, estimator):  # the final diagnostics
            if node is not None:
                node.diagnostics_pub.publish()
        # Deliver what is in flight (the Separation to late subscribers, the last commands).
        spin_until(spinner, Future(), context, DRAIN_S)
    finally:
        if spinner is not None:
            spinner.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)

    sim = plant.sim
    summary = sim.summary()
    summary.update(phase_records(controller.sequencer))  # the phases: the controller's
    if not done.done():
        summary["status"] = "wall_timeout"
    elif sim.status == STATUS_RUNNING:
        summary["status"] = "time_limit"
    by_topic = {**plant.published, **controller.published, **release.published}
    summary.update({
        "control_steps": steps,
        "messages": sum(by_topic.values()),
        "messages_by_topic": by_topic,
        "rejected_commands": plant.rejected_commands,
        "state_resends": plant.protocol.resends,
        "wall_time_s": wall,
        "real_time_factor": sim.t / wall if wall > 0 else float("inf"),
        "steps_per_s": steps / wall if wall > 0 else float("inf"),
        "rmw": get_rmw_implementation_identifier(),
        "executor": executor,
        "time_mode": time_mode,
        "domain_id": domain_id,
        "domain_source": domain_source,
        "discovery_range": discovery_range(discovery),
        "separation": _separation_dict(release.separation),
        "faults": {
            "watchdog_trips": plant.watchdog_trips, "missed_steps": plant.protocol.missed_steps,
            "invalid_commands": plant.invalid_commands,
            "clamped_commands": plant.clamped_commands,
            "rejected_separations": plant.rejected_separations,
            "saturated_steps": plant.saturated_steps, "slack_steps": plant.slack_steps,
            "slack_episodes": list(plant.slack_episodes),
            "controller_rejected": dict(controller.rejected),
            "controller_safety_holds": controller.stale_holds,
            "release_rejected": dict(release.logic.rejected),
            "release_interlocked_crossings": release.logic.interlocked_crossings,
            "release_refused_requests": release.logic.refused_requests,
            "relay": dict(relay.counts) if relay is not None else None,
        },
    })
    guidance = release.core.guidance()  # an aiming release rule's (the one that armed)
    if guidance is not None:
        summary["guidance"] = guidance
    if estimator is not None:
        ekf = estimator.observer.ekf
        summary["estimator"] = {
            "state_source": cfg.state_source, "published": dict(estimator.published),
            "readings": estimator.readings, "accepted": ekf.accepted,
            "rejected": dict(ekf.rejected), "diverged": estimator.observer.diverged,
            "nis_mean": sum(ekf.nis) / len(ekf.nis) if ekf.nis else None,
            "sensor_messages": plant.sensors.published if plant.sensors else 0}
    return summary


def domain_from_environment() -> int | None:
    """ROS_DOMAIN_ID as the user set it (None if unset or empty, as rcl takes it); ValueError
    in one line if it is not a whole number in 0..DOMAIN_ID_MAX."""
    text = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not text:
        return None
    try:
        domain = int(text)
    except ValueError:
        domain = None
    if domain is None or not 0 <= domain <= DOMAIN_ID_MAX:
        raise ValueError(f"ROS_DOMAIN_ID: must be a whole number in 0..{DOMAIN_ID_MAX} (the "
                         f"rmw's range), got {text!r}")
    return domain


def choose_domain(domain_id: int | None = None) -> tuple[int, str]:
    """(the DDS domain of a run, where it came from): domain_id if given ('argument'), else
    ROS_DOMAIN_ID if the environment sets it ('ROS_DOMAIN_ID': the user's domain, on which
    their tools see the run), else a free one (free_domain: 'picked'). ValueError (one line)
    for a bad ROS_DOMAIN_ID or domain_id."""
    if domain_id is not None:
        if isinstance(domain_id, bool) or not isinstance(domain_id, int) or not (
                0 <= domain_id <= DOMAIN_ID_MAX):
            raise ValueError(f"domain_id: must be a whole number in 0..{DOMAIN_ID_MAX}, got "
                             f"{domain_id!r}")
        return domain_id, "argument"
    user = domain_from_environment()
    if user is not None:
        return user, "ROS_DOMAIN_ID"
    return free_domain(), "picked"


def discovery_environment(domain_source: str) -> dict:
    """The discovery variables to set for a run (on top of the environment): none if the user
    set ROS_AUTOMATIC_DISCOVERY_RANGE or ROS_LOCALHOST_ONLY (theirs, as set) or chose the
    domain (ROS 2's default range then, as their other tools have it); on a picked domain,
    discovery on this host only (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST)."""
    if domain_source != "picked" or any(os.environ.get(k) for k in DISCOVERY_VARIABLES):
        return {}
    return {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}


def discovery_range(discovery: dict) -> str:
    """The discovery setting a run had (for its summary): the range variable, else
    ROS_LOCALHOST_ONLY=..., else 'default' (ROS 2's: SUBNET)."""
    env = {**os.environ, **discovery}
    if env.get("ROS_AUTOMATIC_DISCOVERY_RANGE"):
        return env["ROS_AUTOMATIC_DISCOVERY_RANGE"]
    if env.get("ROS_LOCALHOST_ONLY"):
        return f"ROS_LOCALHOST_ONLY={env['ROS_LOCALHOST_ONLY']}"
    return "default"


LEASES_KEPT = 8  # domain leases one process holds at most (its newest runs')
_leases: list = []  # the open lock files of this process's domain leases, oldest first


def _lease(domain: int) -> bool:
    """Take a host-wide lease on domain (an exclusive lock on a file named after it, held by
    this process until it has taken LEASES_KEPT newer ones, or exits); False if another
    process holds it. Two runs that listen for nodes on a domain at the same moment both find
    it empty and then run on it together (seen with two test workers: each plant had two
    controllers, and both missions stalled); the lock tells them apart before any node
    starts. If the lock folder cannot be used, True (the listening check alone)."""
    import fcntl
    import tempfile

    folder = os.path.join(tempfile.gettempdir(), "tether_deployer-domains")
    try:
        os.makedirs(folder, mode=0o1777, exist_ok=True)
        f = open(os.path.join(folder, f"{domain}.lock"), "a")  # noqa: SIM115 - held open
    except OSError:
        return True
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        return False
    _leases.append(f)
    while len(_leases) > LEASES_KEPT:
        _leases.pop(0).close()  # closing the file releases its lock
    return True


def free_domain(tries: int = 10, listen_s: float = 0.3) -> int:
    """A random DDS domain in DOMAIN_RANGE that no other run on this host holds (_lease) and
    on which no other node is seen (within listen_s): other runs on this host (tests, helpers)
    pick from the same range."""
    from rclpy.node import Node

    domain = random.randint(*DOMAIN_RANGE)
    for _ in range(tries):
        if not _lease(domain):
            domain = random.randint(*DOMAIN_RANGE)
            continue
        context = Context()
        rclpy.init(context=context, domain_id=domain)
        try:
            probe = Node("domain_probe", context=context)
            spinner = make_executor("events", context=context)
            spinner.add_node(probe)
            spin_until(spinner, Future(), context, listen_s)
            others = set(probe.get_node_names()) - {"domain_probe"}
            spinner.shutdown()
            probe.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)
        if not others:
            return domain
        domain = random.randint(*DOMAIN_RANGE)
    return domain


def _params(values: dict | None) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in (values or {}).items()]


def _separation_dict(msg) -> dict | None:
    if msg is None:
        return None
    return {
        "stamp_s": msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec,
        "true_anomaly_rad": msg.true_anomaly_rad,
        "alpha_rad": msg.alpha_rad,
        "alpha_rate_rad_s": msg.alpha_rate_rad_s,
        "length_m": msg.length_m,
        "amplitude_rad": msg.amplitude_rad,
        "delta_h_m": msg.delta_h_m,
        "perigee_radius_m": msg.perigee_radius_m,
        "perigee_altitude_m": msg.perigee_altitude_m,
        "capsule_position_m": [msg.capsule_position_m.x, msg.capsule_position_m.y,
                               msg.capsule_position_m.z],
        "capsule_velocity_mps": [msg.capsule_velocity_mps.x, msg.capsule_velocity_mps.y,
                                 msg.capsule_velocity_mps.z],
    }
