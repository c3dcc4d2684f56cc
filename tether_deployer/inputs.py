"""The commands' input: a --config parameter file with its --set items, read by one loader for
every command (cli.py, hil.py, montecarlo/cli.py). Here, not in cli.py, so that hil.py and
montecarlo/cli.py read their configs without importing cli.py (which imports them)."""

from __future__ import annotations


def _node_keys() -> dict:
    """The nodes' own keys (the parameter table's: no rclpy needed to place them)."""
    from .core.schema import node_level_keys

    return node_level_keys()


def load_config(path: str | None, set_items: list[str], model: str | None = None):
    """(MissionConfig, {node: node-level raw values}) of a command's --config FILE, --set
    KEY=VALUE items and --model: the one loader of every command (simulate, mission, sweep,
    hil, montecarlo), so one file serves them all; each takes the nodes' values it uses."""
    from .core import config

    overrides = dict(config.parse_set(item) for item in set_items)
    if model:
        overrides["model"] = model
    if path:
        return config.load_file(path, overrides, node_keys=_node_keys)
    return config.from_mapping(overrides), {}
