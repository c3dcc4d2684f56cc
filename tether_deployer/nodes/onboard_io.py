"""Between a node and its behaviour class (onboard/): messages to plain data, actions to ROS.

The behaviour classes see no message and call no logger; the nodes convert with these.
"""

from __future__ import annotations

import json
import os

from ..jsonable import to_json
from ..onboard.actions import INFO, WARNING, Log, Status
from ..onboard.plant import CommandIn
from ..onboard.state import PlantState
from .diagnostics import diagnostic_status
from .runtime import stamp_to_ns


def log(node, throttle, entry: Log) -> None:
    """One log line: throttled under its key (a warning), or at its level."""
    if entry.key is not None:
        throttle.warning(entry.key, entry.text)
    elif entry.level == INFO:  # one call site per severity (rclpy's rule)
        node.get_logger().info(entry.text)
    elif entry.level == WARNING:
        node.get_logger().warning(entry.text)
    else:
        node.get_logger().error(entry.text)


def write_summary_file(throttle, path: str, data: dict) -> None:
    """A node's summary_file: written whole, then renamed (a reader never sees half a file, a
    killed node leaves the last one); a failure is a throttled warning."""
    try:
        tmp = f"{path}.tmp"
        with open(tmp, "w") as f:
            json.dump(to_json(data), f, indent=1)
        os.replace(tmp, path)
    except OSError as exc:
        throttle.warning("summary", f"summary_file {path}: {exc}")


def statuses(values: list[Status]) -> list:
    """The DiagnosticStatus messages of plain statuses."""
    return [diagnostic_status(*s) for s in values]


def command_in(msg) -> CommandIn:
    """A ReelCommand as plain data (every field read once: the lockstep loop's hot path)."""
    return _new_tuple(CommandIn, (stamp_to_ns(msg.header.stamp), msg.sequence, msg.state_step,
                                  msg.mode, msg.reel_rate_mps, msg.brake_force_n))


def state_in(msg) -> PlantState:
    """A TetherState as plain data."""
    stamp = msg.header.stamp
    return _new_tuple(PlantState, (
        msg.step, stamp.sec * 1_000_000_000 + stamp.nanosec, msg.alpha_rad, msg.alpha_rate_rad_s,
        msg.length_m, msg.length_rate_mps, msg.reel_length_m, msg.reel_rate_mps, msg.tension_n,
        msg.true_anomaly_rad, msg.true_anomaly_rate_rad_s, msg.orbit_radius_m,
        msg.amplitude_estimate_rad, msg.capsule_attached, msg.out_of_plane_rad,
        msg.out_of_plane_rate_rad_s))


_new_tuple = tuple.__new__  # what PlantState(...) calls, without its Python-level __new__
# (every state, every command)
