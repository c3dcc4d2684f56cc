"""A mission recorded into a bag: nodes.runner.run_mission with a RecorderNode beside its nodes.

run_recorded_mission waits (WAIT_PUBLISHERS_S at most) until the recorder's subscriptions have
matched every publisher of the mission's nodes before the mission starts, so that the first
samples are not lost to discovery (RecorderNode.wait_for_publishers). A write that fails (a
full disk) is raised at the end as bag.writer.BagWriteError (`mission --bag`: exit status 2;
docs/bags.md).
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from ..bag.writer import BagWriteError
from ..core import schema
from .record_topics import recorded_topics, topic_names
from .recorder import RecorderNode
from .topics import LOCKSTEP

WAIT_PUBLISHERS_S = 10.0  # run_recorded_mission: the longest wait for the mission's publishers


def run_recorded_mission(cfg, bag, storage: str = "mcap", *, time_mode: str = LOCKSTEP,
                         ros2_control_controller_name: str = "", flush_interval_s: float = 0.5,
                         writer_process: bool = True, topics=(), exclude=(), **kwargs) -> dict:
    """nodes.runner.run_mission with a RecorderNode beside the three nodes (its on_nodes hook).

    topics: record only these topics of the suite (names; empty: all); exclude: not these (a
    name that is not one of the suite's is a ValueError, before any node starts).
    Returns the mission's summary plus 'bag' (the folder) and 'recorded' (messages per topic).
    kwargs go to run_mission (record_callback, model, speedup, ...).
    """
    from rclpy.parameter import Parameter

    from .params import mission_keys, mission_overrides
    from .runner import run_mission

    path = Path(bag)
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        raise ValueError(f"bag {path}: exists already (not overwriting)")  # before any node
    schema.NODE_BY_NAME["storage"].check(storage)  # the parameter table's row
    topics, exclude = topic_names(topics), topic_names(exclude)
    recorded_topics(ros2_control_controller_name, topics, exclude)  # a bad name: before nodes
    holder = {}
    model = kwargs.get("model")
    mission_cfg = cfg.replace(model=model) if model else cfg

    def on_nodes(plant, controller, release, context):
        recorder = RecorderNode(context=context, parameter_overrides=(
            mission_overrides(mission_cfg, mission_keys(RecorderNode.NODE_NAME)) + [
                Parameter("bag", value=str(bag)), Parameter("storage", value=storage),
                Parameter("time_mode", value=time_mode),
                Parameter("flush_interval_s", value=float(flush_interval_s)),
                Parameter("writer_process", value=writer_process),
                Parameter("ros2_control_controller_name", value=ros2_control_controller_name),
                Parameter("topics", value=",".join(topics)),
                Parameter("exclude", value=",".join(exclude))]))
        recorder.print_errors = False  # raised below instead
        holder["recorder"] = recorder
        # The nodes do not spin yet: the first samples wait until the recorder has matched
        # every publisher of the mission (discovery, even in one process, takes a moment):
        # those of the three nodes, and those the graph knows of in this process already (the
        # estimator's).
        expected = Counter(pub.topic_name for node in (plant, controller, release)
                           for pub in node.publishers)
        for name in recorder.subscribed_topics():
            expected[name] = max(expected[name], recorder.count_publishers(name))
        short = recorder.wait_for_publishers(expected, WAIT_PUBLISHERS_S)
        if short:
            recorder.get_logger().warning(
                "not all publishers matched: " + ", ".join(
                    f"{t} {n} of {expected[t]}" for t, n in sorted(short.items())))
        return [recorder]

    summary = run_mission(cfg, time_mode=time_mode, on_nodes=on_nodes,
                          ros2_control_controller_name=ros2_control_controller_name, **kwargs)
    recorder = holder.get("recorder")
    if recorder is not None:
        recorder.close()  # destroy_node did already; a no-op then
        if recorder.error:
            raise BagWriteError(recorder.error)
        summary["bag"] = str(recorder.path)
        summary["recorded"] = {k: v for k, v in recorder.counts.items() if v}
    return summary
