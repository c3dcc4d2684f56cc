"""The one parameter table of every key, mission and node alike: its loader (pure Python).

The table is tether_deployer/parameters.yaml (package data, read once at import), written in
the form of ROS 2's generate_parameter_library: a row per key with `type` (double, int, string,
bool), `default_value`, `description`, `read_only` (at run time, in the nodes that declare it)
and `validation` (bounds<> [lo, hi] inclusive; gt<> / gt_eq<> / lt<> / lt_eq<> for one bound;
one_of<> [[names]]; not_empty<> []), plus two fields of ours: `unit` (SI; "1": dimensionless)
and `nodes` (the nodes that declare the key; a mapping gives a node its own default_value or
read_only). Its sections: `mission` (MissionConfig's fields, in order) and `node` (the nodes'
own keys). Each row becomes a Param; everything else is generated from them:

  core.config.MissionConfig  its fields, defaults and per-key checks (type, finite, range; the
                             rules between keys stay there); `coerce` and `--set`;
  nodes.params               every node's ParameterDescriptors (type, range, read_only, the
                             description with unit and rule) and the check of every change,
                             and of a parameter file's node-level keys (check_node_parameters);
  docs/interfaces.md         the parameter tables, markdown_table() and node_markdown_table()
                             (`python -m tether_deployer.core.schema --write` rewrites them;
                             test_schema checks the copy).

An undeclared key is an error everywhere (check, coerce, node_parameter), never a default.
No numpy, no rclpy: importable anywhere.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from . import tables

KINDS = ("float", "int", "str", "choice", "bool")


@dataclass(frozen=True, slots=True)  # slots: check() runs for every key of every config
class Param:
    """One parameter. Numbers have a finite range low..high (each bound inclusive or not); a
    choice has its allowed values; a str may be required not empty. mission: a MissionConfig
    key; nodes: the nodes that declare it, node_overrides their own default / read_only."""

    name: str
    kind: str
    unit: str
    default: object
    description: str
    read_only: bool = True
    low: float | None = None
    high: float | None = None
    low_inclusive: bool = True
    high_inclusive: bool = True
    choices: tuple[str, ...] = ()
    not_empty: bool = False
    mission: bool = True
    nodes: tuple[str, ...] = ()
    node_overrides: Mapping[str, Mapping] = field(default_factory=dict, compare=False)

    @property
    def numeric(self) -> bool:
        return self.kind in ("float", "int")

    def for_node(self, node: str) -> Param:
        """This key as node declares it (its own default and read_only, if the table gives)."""
        return dataclasses.replace(self, nodes=(node,), node_overrides={},
                                   **self.node_overrides.get(node, {}))

    def range_text(self) -> str:
        """'(0, 10000]' for a number, 'reduced, full' for a choice, '' for a str or bool."""
        if self.numeric:
            return (("[" if self.low_inclusive else "(") + format_number(self.low) + ", "
                    + format_number(self.high) + ("]" if self.high_inclusive else ")"))
        if self.kind == "str" and self.not_empty:
            return "not empty"
        return ", ".join(self.choices)

    def rule_text(self) -> str:
        """What check() asks for, as in its messages: 'in (0, 10000] Hz'."""
        if self.kind == "choice":
            return f"one of {', '.join(self.choices)}"
        if self.kind == "str":
            return "a non-empty string" if self.not_empty else "a string"
        if self.kind == "bool":
            return "true or false"
        unit = "" if self.unit in ("", "1") else f" {self.unit}"
        return f"in {self.range_text()}{unit}"

    def long_description(self) -> str:
        """The description with the unit and the range: a ROS 2 ParameterDescriptor's text."""
        if self.numeric:
            return f"{self.description} [{self.unit}]; in {self.range_text()}"
        if self.kind == "choice" or (self.kind == "str" and self.not_empty):
            return f"{self.description}; {self.rule_text()}"
        return self.description

    def check(self, value) -> None:
        """Raise ValueError, its message starting with the key, unless value is valid."""
        if self.kind == "choice":
            if value not in self.choices:
                raise ValueError(f"{self.name}: must be {self.rule_text()}, got {value!r}")
            return
        if self.kind == "str":
            if not isinstance(value, str):
                raise ValueError(f"{self.name}: expected a string, got {value!r}")
            if self.not_empty and not value:
                raise ValueError(f"{self.name}: must not be empty")
            return
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise ValueError(f"{self.name}: expected a bool (true or false), got {value!r}")
            return
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{self.name}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ValueError(f"{self.name}: must be finite, got {value}")
        if self.kind == "int" and value != int(value):
            raise ValueError(f"{self.name}: expected a whole number, got {value}")
        low, high = self.low, self.high
        if not ((low <= value if self.low_inclusive else low < value)
                and (value <= high if self.high_inclusive else value < high)):
            raise ValueError(f"{self.name}: must be {self.rule_text()}, got {value}")

    def coerce(self, raw):
        """The value of raw (a YAML scalar or a --set string) in this key's type, or raise
        ValueError. Only the type: check() tests the value."""
        if self.kind == "bool":
            if not isinstance(raw, bool):  # (a ROS 2 node refuses "true", a string, too)
                raise ValueError(f"{self.name}: expected a bool (true or false), got {raw!r}")
            return raw
        if not self.numeric:
            if self.mission and isinstance(raw, (int, float)) and not isinstance(raw, bool):
                return str(raw)  # a YAML number for a name: refused by check(), by its value
            if not isinstance(raw, str):
                raise ValueError(f"{self.name}: expected a string, got {raw!r}")
            return raw
        if isinstance(raw, bool):
            raise ValueError(f"{self.name}: expected a number, got {raw!r}")
        try:
            number = float(raw)
        except (TypeError, ValueError):
            raise ValueError(f"{self.name}: expected a number, got {raw!r}") from None
        except OverflowError:  # an integer beyond any float (a YAML 1000...0 of 400 digits)
            raise ValueError(f"{self.name}: must be finite, got an integer too large for a "
                             "float") from None
        if self.kind == "int":
            if not (math.isfinite(number) and number == int(number)):
                raise ValueError(f"{self.name}: expected a whole number, got {raw!r}")
            return int(number)
        return number


def format_number(value: float) -> str:
    """Short and exact: 10000, 0.75, 6378137, 1e6 (a power of ten times 1-3 digits >= 1e5)."""
    if value != 0 and abs(value) >= 1e5:
        mantissa, exponent = f"{value:.15e}".split("e")
        mantissa = mantissa.rstrip("0").rstrip(".")
        if len(mantissa.lstrip("-").replace(".", "")) <= 3:
            return f"{mantissa}e{int(exponent)}"
    return f"{value:.15g}"


# -- the sensor keys' names (core.sensors): the table holds one row per channel and field
SENSOR_CHANNELS = ("reel_length", "reel_rate", "tension", "exit_angle", "gnss")
SENSOR_FIELDS = ("rate_hz", "noise", "bias_walk", "quantum", "max", "latency_s", "dropout")
_SENSOR_UNITS = {"reel_length": "m", "reel_rate": "mps", "tension": "n", "exit_angle": "rad",
                 "gnss": "m"}


def sensor_key(channel: str, field_name: str) -> str:
    """The key of one sensor channel's field: sensor_exit_angle_noise_rad, ..."""
    unit = _SENSOR_UNITS[channel]
    suffix = {"rate_hz": "rate_hz", "latency_s": "latency_s", "dropout": "dropout",
              "bias_walk": f"bias_walk_{unit}_per_sqrt_s"}.get(field_name, f"{field_name}_{unit}")
    return f"sensor_{channel}_{suffix}"


# -- the table: tether_deployer/parameters.yaml ----------------------------------------------
TABLE_FILE = "parameters.yaml"  # in the package (setup.py: package_data), read once at import
TYPES = {"double": "float", "int": "int", "string": "str", "bool": "bool"}  # YAML type: kind
_FIELDS = {"type", "unit", "default_value", "read_only", "validation", "nodes", "description"}
_OVERRIDABLE = {"default_value": "default", "read_only": "read_only"}  # per node
_NUMBER_VALIDATORS = ("bounds<>", "gt<>", "gt_eq<>", "lt<>", "lt_eq<>")


def _table_error(where: str, text: str) -> ValueError:
    return ValueError(f"{TABLE_FILE}: {where}: {text}")


def _bounds(name: str, validation: dict) -> dict:
    """Param's low/high and their inclusiveness from generate_parameter_library's validators:
    bounds<> [lo, hi] (both inclusive), gt<> / gt_eq<> [lo], lt<> / lt_eq<> [hi]."""
    out: dict = {}
    for validator, args in validation.items():
        if validator == "bounds<>":
            out.update(low=args[0], high=args[1], low_inclusive=True, high_inclusive=True)
        elif validator in ("gt<>", "gt_eq<>"):
            out.update(low=args[0], low_inclusive=validator == "gt_eq<>")
        elif validator in ("lt<>", "lt_eq<>"):
            out.update(high=args[0], high_inclusive=validator == "lt_eq<>")
    for key in ("low", "high"):
        value = out.get(key)
        if value is None:
            raise _table_error(name, "a number needs both bounds (bounds<>, or gt<> / gt_eq<> "
                               "and lt<> / lt_eq<>)")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _table_error(name, f"bound {value!r} is not a number (YAML: write 1.0e+6, "
                               "not 1e6)")
        out[key] = float(value)
    return out


def _param(name: str, row, mission: bool, nodes: tuple[str, ...]) -> Param:
    """One row of the table as a Param; ValueError naming the row if it is malformed."""
    if not isinstance(row, dict) or set(row) - _FIELDS or not {"type", "default_value",
                                                                "description"} <= set(row):
        raise _table_error(name, f"a row has the fields {', '.join(sorted(_FIELDS))} (type, "
                           "default_value and description required)")
    kind = TYPES.get(row["type"])
    if kind is None:
        raise _table_error(name, f"type must be one of {', '.join(TYPES)}, got {row['type']!r}")
    validation = row.get("validation") or {}
    allowed = (_NUMBER_VALIDATORS if kind in ("float", "int")
               else ("one_of<>", "not_empty<>") if kind == "str" else ())
    for validator in validation:
        if validator not in allowed:
            raise _table_error(name, f"unknown validator {validator!r} for a {row['type']} "
                               f"(known: {', '.join(allowed) or 'none'})")
    extra: dict = {}
    if kind in ("float", "int"):
        extra = _bounds(name, validation)
        if "unit" not in row:
            raise _table_error(name, 'a number needs its unit ("1": dimensionless)')
    elif "one_of<>" in validation:
        kind, extra = "choice", {"choices": tuple(validation["one_of<>"][0])}
    extra["not_empty"] = "not_empty<>" in validation
    takers = row.get("nodes") or []
    overrides = dict(takers) if isinstance(takers, dict) else {n: {} for n in takers}
    for node, over in overrides.items():
        if node not in nodes:
            raise _table_error(name, f"no node {node!r} (nodes: {', '.join(nodes)})")
        if set(over or {}) - set(_OVERRIDABLE):
            raise _table_error(name, f"{node}: a node may override "
                               f"{', '.join(_OVERRIDABLE)} only")
    param = Param(name, kind, str(row.get("unit", "")), row["default_value"],
                  " ".join(str(row["description"]).split()), bool(row.get("read_only", True)),
                  mission=mission, nodes=tuple(overrides),
                  node_overrides={n: {_OVERRIDABLE[k]: v for k, v in (o or {}).items()}
                                  for n, o in overrides.items() if o},
                  **extra)
    for p in (param, *(param.for_node(n) for n in param.node_overrides)):
        try:
            p.check(p.default)
        except ValueError as exc:
            raise _table_error(name, f"default_value: {exc}") from None
        if kind == "float" and not isinstance(p.default, float):
            raise _table_error(name, f"default_value: a double's default is written with a dot "
                               f"(MissionConfig and the descriptors keep its type), got "
                               f"{p.default!r}")
    return param


def load_table(text: str) -> tuple[tuple[Param, ...], tuple[Param, ...], tuple[str, ...],
                                  tuple[str, ...]]:
    """(mission Params in order, node-level Params, the nodes, the nodes that take every mission
    key read-only) of the table's YAML text; ValueError naming the row of a malformed one."""
    import yaml

    # libyaml's loader where PyYAML has it: the table in 0.03 s instead of 0.2 s at import
    class TableLoader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
        def construct_mapping(self, node, deep=False):
            keys = [self.construct_object(k, deep=True) for k, _v in node.value]
            twice = sorted({str(k) for k in keys if keys.count(k) > 1})
            if twice:  # PyYAML would keep the last one silently
                raise _table_error(", ".join(twice), "written twice")
            return super().construct_mapping(node, deep)

    doc = yaml.load(text, Loader=TableLoader)
    if not isinstance(doc, dict) or set(doc) != {"nodes", "every_mission_key", "mission", "node"}:
        raise _table_error("top level", "nodes, every_mission_key, mission and node")
    nodes, every = tuple(doc["nodes"]), tuple(doc["every_mission_key"])
    mission = tuple(_param(k, v, True, nodes) for k, v in doc["mission"].items())
    node = tuple(_param(k, v, False, nodes) for k, v in doc["node"].items())
    twice = {p.name for p in mission} & {p.name for p in node}
    if twice or not set(every) <= set(nodes):
        raise _table_error(", ".join(sorted(twice)) or "every_mission_key",
                           "a key is a mission key or a node key, once; nodes from `nodes`")
    return mission, node, nodes, every


def _read_table() -> str:
    from importlib.resources import files

    return files(__package__.rpartition(".")[0]).joinpath(TABLE_FILE).read_text("utf-8")


#: Every MissionConfig key, in the dataclass's order; the nodes' own keys; the nodes.
PARAMETERS, NODE_PARAMETERS, NODES, EVERY_MISSION_KEY = load_table(_read_table())
BY_NAME: dict[str, Param] = {p.name: p for p in PARAMETERS}
KEYS: tuple[str, ...] = tuple(BY_NAME)
NODE_BY_NAME: dict[str, Param] = {p.name: p for p in NODE_PARAMETERS}

# the allowed values, for the modules that name them (the table has them)
MODELS = BY_NAME["model"].choices
GRAVITIES = BY_NAME["gravity"].choices  # core.fidelity: linearised, core.inertial
DEPLOYMENTS = BY_NAME["deployment"].choices
ATMOSPHERES = BY_NAME["atmosphere_model"].choices  # core.atmosphere.ATMOSPHERE_MODELS
DESCENT_GRAVITIES = BY_NAME["descent_gravity"].choices  # core.descent
RELEASE_RULES = BY_NAME["release_rule"].choices
STATE_SOURCES = BY_NAME["state_source"].choices
missing = [sensor_key(c, f) for c in SENSOR_CHANNELS for f in SENSOR_FIELDS
           if sensor_key(c, f) not in BY_NAME]
if missing:
    raise _table_error(", ".join(missing), "sensor keys missing from the mission keys")
del missing


def node_parameters(node: str) -> dict[str, Param]:
    """{key: Param} of every key the node declares (its mission keys in the table's order, then
    its own), each with the node's default and read_only. ValueError for an unknown node."""
    if node not in NODES:
        raise ValueError(f"{node}: no such node (nodes: {', '.join(NODES)})")
    out = {}
    for p in PARAMETERS:
        if node in EVERY_MISSION_KEY:
            out[p.name] = dataclasses.replace(p, read_only=True, nodes=(node,),
                                              node_overrides={})
        elif node in p.nodes:
            out[p.name] = p.for_node(node)
    out.update({p.name: p.for_node(node) for p in NODE_PARAMETERS if node in p.nodes})
    return out


def node_parameter(node: str, key: str) -> Param:
    """The Param of key as node declares it; ValueError 'NODE: KEY: not a parameter of the NODE
    node' if it does not (an undeclared key is an error, never a default)."""
    found = node_parameters(node).get(key)
    if found is None:
        raise ValueError(f"{node}: {key}: not a parameter of the {node} node (parameters.yaml "
                         "lists the nodes of each key)")
    return found


def node_level_keys() -> dict[str, frozenset]:
    """{node: the keys it declares that are not mission keys} (where a parameter file's node
    keys go: core.config.split_parameters)."""
    return {node: frozenset(p.name for p in NODE_PARAMETERS if node in p.nodes)
            for node in NODES}


def launch_argument(node: str, key: str, what: str = "") -> dict:
    """DeclareLaunchArgument's keywords for a key of node (launch/*.launch.py): its name, the
    table's default as launch text, its description (what: a prefix) and a choice's values."""
    row = node_parameter(node, key)
    default = row.default
    text = ("true" if default else "false") if isinstance(default, bool) else str(default)
    out = {"name": key, "default_value": text, "description": what + row.long_description()}
    if row.kind == "choice":
        out["choices"] = list(row.choices)
    return out


def mission_keys(node: str) -> tuple[str, ...]:
    """The mission keys node declares, in the table's order."""
    return tuple(k for k in node_parameters(node) if k in BY_NAME)


def check(key: str, value) -> None:
    """Raise ValueError naming key unless value is valid for it (type, finite, range)."""
    param = BY_NAME.get(key)
    if param is None:
        raise ValueError(f"{key}: unknown parameter (known: {', '.join(KEYS)})")
    param.check(value)


def check_all(values: Mapping) -> None:
    """Check every key of the schema in values (a MissionConfig's fields); the first bad one
    raises ValueError naming it."""
    for param in PARAMETERS:
        param.check(values[param.name])


def coerce(key: str, raw):
    """raw (a YAML scalar or a --set string) in key's type, or raise ValueError naming key."""
    param = BY_NAME.get(key)
    if param is None and key in NODE_BY_NAME:
        raise ValueError(f"{key}: a key of the nodes {', '.join(NODE_BY_NAME[key].nodes)}, not a "
                         "mission key (the nodes read it from a parameter file)")
    if param is None:
        raise ValueError(f"{key}: unknown parameter (known: {', '.join(KEYS)})")
    return param.coerce(raw)


# -- the docs' tables (docs/interfaces.md) ---------------------------------------------------
TABLE_BEGIN = ("<!-- mission parameters: generated from tether_deployer/parameters.yaml by "
               "tether_deployer.core.schema (python -m tether_deployer.core.schema --write); "
               "test_schema checks this copy -->")
TABLE_END = "<!-- end of the mission parameters -->"
NODE_TABLE_BEGIN = ("<!-- node parameters: generated from tether_deployer/parameters.yaml by "
                    "tether_deployer.core.schema (python -m tether_deployer.core.schema "
                    "--write); test_schema checks this copy -->")
NODE_TABLE_END = "<!-- end of the node parameters -->"
DOC = Path("docs") / "interfaces.md"  # from the repository's root


def _value_text(param: Param, value) -> str:
    if param.numeric:
        return format_number(value)
    if param.kind == "bool":
        return "true" if value else "false"
    return str(value) if value != "" else "(empty)"


def _nodes_text(param: Param) -> str:
    out = []
    for node in param.nodes:
        own = param.node_overrides.get(node, {})
        notes = [f"default {_value_text(param, own['default'])}"] if "default" in own else []
        if "read_only" in own:
            notes.append("read-only" if own["read_only"] else "changeable")
        out.append(node + (f" ({', '.join(notes)})" if notes else ""))
    return ", ".join(out) or "-"


def _rows(params) -> list[list[str]]:
    return [[f"`{p.name}`", _nodes_text(p), p.kind, p.unit or "-", _value_text(p, p.default),
             p.range_text() or "-", "read-only" if p.read_only else "changeable", p.description]
            for p in params]


_COLUMNS = ["parameter", "nodes", "type", "unit", "default", "range", "at run time",
            "description"]


def markdown_table() -> str:
    """The mission parameters as a markdown table (docs/interfaces.md); nodes: those that
    declare the key besides the ones that take every mission key (the recorder)."""
    return tables.markdown_table(_COLUMNS, _rows(PARAMETERS)).rstrip("\n")


def node_markdown_table() -> str:
    """The nodes' own parameters as a markdown table (docs/interfaces.md)."""
    return tables.markdown_table(_COLUMNS, _rows(NODE_PARAMETERS)).rstrip("\n")


def _generated() -> tuple[tuple[str, str, str], ...]:
    return ((TABLE_BEGIN, TABLE_END, markdown_table()),
            (NODE_TABLE_BEGIN, NODE_TABLE_END, node_markdown_table()))


def table_in(text: str, begin: str = TABLE_BEGIN, end: str = TABLE_END) -> str:
    """The table between begin and end in a document's text ('' if none)."""
    start = text.find(begin)
    stop = text.find(end, start + 1)
    if start < 0 or stop < 0:
        return ""
    return text[start + len(begin):stop].strip("\n")


def with_tables(text: str) -> str:
    """text with every generated table between its markers replaced by the table's own;
    ValueError if a pair of markers is missing."""
    for begin, end, table in _generated():
        start, stop = text.find(begin), text.find(end)
        if start < 0 or stop < start:
            raise ValueError(f"{DOC}: the markers {begin[:30]}... and {end} are missing")
        text = text[:start] + f"{begin}\n\n{table}\n\n" + text[stop:]
    return text


def main(argv: list[str]) -> int:
    """Print the tables, or with --write [FILE] put them into FILE (docs/interfaces.md)."""
    if argv[:1] == ["--write"]:
        path = Path(argv[1]) if len(argv) > 1 else DOC
        path.write_text(with_tables(path.read_text("utf-8")), "utf-8")
        return 0
    for begin, end, table in _generated():
        print(f"{begin}\n\n{table}\n\n{end}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
