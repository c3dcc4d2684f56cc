"""The parameter overrides a node's own command line gives, read without rclpy.

rclpy applies a node's overrides (`--ros-args -p NAME:=VALUE`, `--params-file FILE`) only to the
parameters the node declares and silently drops the rest, and it has no public list of them.
So a typo (`-p lamda_m:=600`) would run the mission on the default. These pure functions read
the same arguments as rcl does (the `--ros-args` sections of argv, each up to `--` or the end)
and name the first override the node does not declare (nodes.runtime.run_node refuses to start
on it: one line, exit status 1):

- `--params-file FILE`: each section `NODE_NAME: {ros__parameters: {...}}` whose name matches
  the node's fully qualified name (a name without the leading `/` is taken with it; `*` and
  `**` are wildcards, as rcl's): a section for the node itself (`/plant`) must name only its
  parameters; a section for many nodes (`/**`, or any wildcard) feeds every node of a mission
  (config/*.yaml, hil's file), so it may also name the keys other nodes declare (shared: the
  table's keys, core.schema), never a key no node has. Nested keys are joined with `.`;
- `-p` / `--param NAME:=VALUE`: rcl gives it to every node of the process, as a `/**` section
  (`-p NODE:NAME:=VALUE`: to that node only, as its own section).
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Iterable
from fnmatch import fnmatchcase
from typing import NamedTuple

ROS_ARGS = "--ros-args"
END_OF_ROS_ARGS = "--"
PARAM_FLAGS = ("-p", "--param")
PARAMS_FILE_FLAG = "--params-file"
# rcl's other flags that take a value (skipped with it)
VALUE_FLAGS = ("-r", "--remap", "-e", "--enclave", "--log-level", "--log-config-file",
               "--log-file-name")
EVERY_NODE = "/**"


class Override(NamedTuple):
    """One parameter a command line gives: its name, the node pattern it is for (EVERY_NODE
    for a -p), whether that pattern is for many nodes (shared: a wildcard), and where it was
    given (for the error line)."""

    name: str
    node: str
    shared: bool
    source: str


def ros_arguments(argv: Iterable[str]) -> list[str]:
    """The tokens of every --ros-args section of argv (each ends at -- or at the end)."""
    out, inside = [], False
    for token in argv:
        if token == ROS_ARGS:
            inside = True
        elif inside and token == END_OF_ROS_ARGS:
            inside = False
        elif inside:
            out.append(token)
    return out


def _flatten(values: dict, prefix: str = "") -> list[str]:
    names = []
    for key, value in values.items():
        name = f"{prefix}{key}"
        names += _flatten(value, f"{name}.") if isinstance(value, dict) else [name]
    return names


def file_overrides(path: str, read: Callable[[str], str] | None = None) -> list[Override]:
    """The overrides of one ROS 2 parameter file (read(path) gives its text: default, the
    file's). ValueError naming the file if it cannot be read or is no parameter file."""
    import yaml

    try:
        text = read(path) if read is not None else open(path).read()  # noqa: SIM115
        doc = yaml.safe_load(text)
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"{PARAMS_FILE_FLAG} {path}: cannot be read: {exc}") from None
    if doc is None:
        return []
    if not isinstance(doc, dict):
        raise ValueError(f"{PARAMS_FILE_FLAG} {path}: not a ROS 2 parameter file (a mapping "
                         "of node names)")
    out = []
    for node, section in doc.items():
        params = section.get("ros__parameters") if isinstance(section, dict) else None
        if not isinstance(params, dict):
            continue
        pattern = str(node) if str(node).startswith("/") else f"/{node}"
        shared = "*" in pattern
        out += [Override(name, pattern, shared, f"{PARAMS_FILE_FLAG} {path}, section {node}")
                for name in _flatten(params)]
    return out


def parameter_overrides(argv: Iterable[str],
                        read: Callable[[str], str] | None = None) -> list[Override]:
    """Every parameter override of argv's --ros-args sections, in order."""
    tokens = ros_arguments(argv)
    out, i = [], 0
    while i < len(tokens):
        flag = tokens[i]
        value = tokens[i + 1] if i + 1 < len(tokens) else None
        if flag in PARAM_FLAGS and value is not None:
            name = value.split(":=", 1)[0]
            node, _, name = name.rpartition(":")
            pattern = EVERY_NODE if not node else node if node.startswith("/") else f"/{node}"
            out.append(Override(name, pattern, "*" in pattern, f"{flag} {value}"))
            i += 2
        elif flag == PARAMS_FILE_FLAG and value is not None:
            out += file_overrides(value, read)
            i += 2
        else:
            i += 2 if flag in VALUE_FLAGS else 1
    return out


def applies_to(pattern: str, node_fqn: str) -> bool:
    """A section's node pattern matches the node's fully qualified name (wildcards * and **;
    /**/ also matches no namespace at all)."""
    return (pattern == EVERY_NODE or fnmatchcase(node_fqn, pattern)
            or fnmatchcase(node_fqn, pattern.replace("/**/", "/")))


def undeclared_override(overrides: Iterable[Override], node_fqn: str,
                        declared: Callable[[str], bool],
                        shared_keys: Collection[str] = ()) -> Override | None:
    """The first override meant for the node (node_fqn) that it does not declare (declared:
    its has_parameter), None if there is none; a shared section's keys may also be
    shared_keys (what any node of the mission declares)."""
    for o in overrides:
        if not applies_to(o.node, node_fqn) or declared(o.name):
            continue
        if o.shared and o.name in shared_keys:
            continue
        return o
    return None


def undeclared_message(o: Override, node_name: str) -> str:
    """The one line a node refuses an undeclared override with."""
    return f"{o.name}: not a parameter of the {node_name} node (given by {o.source})"
