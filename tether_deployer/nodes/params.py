"""The nodes' parameters, from the one table (core.schema, tether_deployer/parameters.yaml):
declaration with descriptors, and the check of every change.

A node calls declare_parameters(node, NODE_NAME) and gets a ParameterSet: every key the table
lists for that node, declared with a ParameterDescriptor made from its row (type, the
description with unit and rule, FloatingPointRange / IntegerRange, read_only; a choice's
allowed values and an exclusive bound in additional_constraints). Parameters carry the names
of core.config.MissionConfig, so one ROS 2 parameter file (`/**: ros__parameters:`, e.g.
config/aslanov2015.yaml) feeds every node and the command line. Values are checked by the
table's rows (Param.check) and, for the mission keys, by MissionConfig's rules between keys,
at start and in an on-set callback, which refuses a bad value with the reason and leaves the
node running on its old value. An integer given for a floating-point parameter
(`eccentricity: 0`, `ros2 param set ... 100`) is taken as the float it means. A key the table
does not list for the node is an error, never a default: params[KEY] raises KeyError naming
it, and the node's MissionConfig (ParameterSet.mission_config) raises UndeclaredParameter
when one of its undeclared keys is read.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.parameter import Parameter

from ..core import schema
from ..core.config import MissionConfig
from ..core.schema import Param

_DEFAULTS = MissionConfig()
_ROS_TYPES = {"float": ParameterType.PARAMETER_DOUBLE, "int": ParameterType.PARAMETER_INTEGER,
              "str": ParameterType.PARAMETER_STRING, "choice": ParameterType.PARAMETER_STRING,
              "bool": ParameterType.PARAMETER_BOOL}


def descriptor(param: Param) -> ParameterDescriptor:
    """The ParameterDescriptor of a table row. Its range is inclusive: an exclusive bound
    (control_rate_hz in (0, 10000]) is given as the bound itself, said in
    additional_constraints, and refused exactly by the check (at start and on set)."""
    kind = _ROS_TYPES[param.kind]
    d = ParameterDescriptor(name=param.name, type=kind, description=param.long_description(),
                            read_only=param.read_only)
    if kind == ParameterType.PARAMETER_DOUBLE:
        d.floating_point_range = [FloatingPointRange(from_value=param.low, to_value=param.high,
                                                     step=0.0)]
    elif kind == ParameterType.PARAMETER_INTEGER:
        d.integer_range = [IntegerRange(from_value=int(param.low), to_value=int(param.high),
                                        step=1)]
    if param.kind in ("choice", "str") and param.range_text() or (
            param.numeric and not (param.low_inclusive and param.high_inclusive)):
        d.additional_constraints = param.rule_text()
    return d


def _declare(node, specs: dict[str, Param]) -> dict:
    """Declare specs on node (their overrides applied); name -> value.

    An integer given for a floating-point parameter (`-p lambda_m:=600`, `eccentricity: 0` in a
    parameter file, Parameter("lambda_m", value=600) in parameter_overrides) is taken as that
    float. rclpy (Jazzy) has no public accessor of a node's overrides, and a DOUBLE declaration
    refuses an INTEGER override. So each float parameter is first declared with dynamic typing
    (which takes an override of any type), its value converted, and then given its typed
    descriptor (DOUBLE, range, read_only) with Node.set_descriptor, which keeps the converted
    value: from then on the parameter is statically typed as any other.
    """
    descriptors = {name: descriptor(p) for name, p in specs.items()}
    floats = [name for name, p in specs.items() if p.kind == "float"]
    node.declare_parameters("", [(name, float(specs[name].default),
                                  ParameterDescriptor(dynamic_typing=True)) for name in floats])
    for name in floats:
        given = node.get_parameter(name)
        value = given.value
        if isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, float):
            raise InvalidParameterTypeException(given, Parameter.Type.DOUBLE.name)
        node.set_descriptor(name, descriptors[name],
                            Parameter(name, Parameter.Type.DOUBLE, value).get_parameter_value())
    node.declare_parameters("", [(name, p.default, descriptors[name])
                                 for name, p in specs.items() if name not in floats])
    return {name: node.get_parameter(name).value for name in specs}


class ParameterSet:
    """Declares a node's parameters and validates every change.

    specs: name -> Param (declare_parameters gives the table's rows of a node). Each value is
    checked by its row; the mission keys also by MissionConfig's rules between keys (merged over
    its defaults); extra_check(values) may raise ValueError for a node's own rule between keys.
    on_change(names) runs after a successful change.
    """

    def __init__(self, node, specs: dict[str, Param],
                 extra_check: Callable[[dict], None] | None = None, node_name: str = ""):
        self.node = node
        self.node_name = node_name or node.get_name()
        self.specs = specs
        self.extra_check = extra_check
        self._listeners: list[Callable[[set[str]], None]] = []
        self.values = _declare(node, specs)
        self.check(self.values)  # a bad parameter file stops the node here, naming the key
        node.add_pre_set_parameters_callback(self._pre_set)
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._post_set)

    def on_change(self, callback: Callable[[set[str]], None]) -> None:
        self._listeners.append(callback)

    def __getitem__(self, name: str):
        try:
            return self.values[name]
        except KeyError:
            raise KeyError(f"{self.node_name}: {name}: not a parameter of the {self.node_name} "
                           "node (parameters.yaml lists the nodes of each key)") from None

    def mission_config(self, **changes) -> MissionConfig:
        """The node's MissionConfig: its declared mission keys over the defaults, checked by
        every rule; reading a key the node does not declare raises UndeclaredParameter (the
        node would run on a default the parameter file cannot change)."""
        mission = {k: v for k, v in self.values.items() if k in schema.BY_NAME}
        mission.update(changes)
        return node_config(self.node_name, mission)

    def check(self, values: dict) -> None:
        """Raise ValueError (naming the key) unless these values make a valid set."""
        for name, value in values.items():
            param = self.specs.get(name)
            if param is not None and not param.mission:
                param.check(value)
        mission = {k: v for k, v in values.items() if k in schema.BY_NAME}
        _DEFAULTS.replace(**mission)  # MissionConfig.__post_init__: the rows and the rules
        check_ros2_control(values)
        if self.extra_check is not None:
            self.extra_check(values)

    def _coerce(self, parameter: Parameter) -> Parameter:
        param = self.specs.get(parameter.name)
        if (param is not None and param.kind == "float"
                and parameter.type_ == Parameter.Type.INTEGER):
            return Parameter(parameter.name, Parameter.Type.DOUBLE, float(parameter.value))
        return parameter

    def _pre_set(self, parameters: list[Parameter]) -> list[Parameter]:
        return [self._coerce(p) for p in parameters]

    def _on_set(self, parameters: list[Parameter]) -> SetParametersResult:
        candidate = dict(self.values)
        for p in parameters:
            if p.name in self.specs:
                candidate[p.name] = p.value
        try:
            self.check(candidate)
        except ValueError as exc:
            self.node.get_logger().warning(f"parameter change refused: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _post_set(self, parameters: list[Parameter]) -> None:
        changed = set()
        for p in parameters:
            if p.name in self.specs:
                self.values[p.name] = p.value
                changed.add(p.name)
        if changed:
            for callback in self._listeners:
                callback(changed)


class UndeclaredParameter(LookupError):
    """A node read a mission key it does not declare (not an AttributeError: getattr with a
    default would take that as absent and go on with the default)."""


_MISSION_FIELDS = frozenset(schema.KEYS)


class _NodeConfig(MissionConfig):
    """A MissionConfig whose undeclared keys (type(self).declared) cannot be read once it is
    built; replace() keeps the node's view."""

    declared: frozenset = frozenset()
    node_name = ""

    def __getattribute__(self, name):
        if name in _MISSION_FIELDS:
            values = object.__getattribute__(self, "__dict__")
            cls = type(self)
            if values.get("_built") and name not in cls.declared:
                raise UndeclaredParameter(
                    f"{cls.node_name}: {name}: read by the {cls.node_name} node, which does "
                    f"not declare it: parameters.yaml must list {cls.node_name} in its nodes")
        return object.__getattribute__(self, name)

    def replace(self, **changes):
        values = {k: self.__dict__[k] for k in schema.KEYS}
        values.update(changes)
        return _built(type(self), values)

    def as_dict(self) -> dict:
        """The declared keys only (what the node knows of the mission)."""
        return {k: self.__dict__[k] for k in schema.KEYS if k in type(self).declared}

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.as_dict()})"

    def __eq__(self, other) -> bool:
        return type(other) is type(self) and other.as_dict() == self.as_dict()

    def __hash__(self) -> int:
        return hash(tuple(self.as_dict().items()))


def _built(cls, values: dict):
    cfg = cls(**values)
    object.__setattr__(cfg, "_built", True)
    return cfg


_NODE_CONFIGS: dict[str, type] = {}


def node_config(node_name: str, declared: dict) -> MissionConfig:
    """A MissionConfig of node_name's declared mission values over the defaults (every rule
    checked), whose other keys raise UndeclaredParameter when read."""
    cls = _NODE_CONFIGS.get(node_name)
    if cls is None:
        cls = _NODE_CONFIGS[node_name] = type(
            f"MissionConfig_{node_name}", (_NodeConfig,),
            {"declared": frozenset(schema.mission_keys(node_name)), "node_name": node_name,
             "__module__": __name__})
    unknown = set(declared) - cls.declared
    if unknown:
        raise UndeclaredParameter(f"{node_name}: {', '.join(sorted(unknown))}: not declared by "
                                  f"the {node_name} node")
    return _built(cls, {**{k: getattr(_DEFAULTS, k) for k in schema.KEYS}, **declared})


def declare_parameters(node, node_name: str,
                       extra_check: Callable[[dict], None] | None = None) -> ParameterSet:
    """Declare every parameter the table gives node_name on node (descriptors, checks: see the
    module docstring); a node's one call. extra_check: its own rule between keys, if any."""
    return ParameterSet(node, schema.node_parameters(node_name), extra_check, node_name)


def mission_keys(node_name: str) -> tuple[str, ...]:
    """The MissionConfig keys the table gives node_name (what to pass it, mission_overrides)."""
    return schema.mission_keys(node_name)


def mission_overrides(cfg: MissionConfig, keys: Iterable[str]) -> list[Parameter]:
    """parameter_overrides for a node from a MissionConfig (for nodes built in-process), each
    in its key's type (MissionConfig(lambda_m=600) holds an int)."""
    return [Parameter(k, value=schema.coerce(k, getattr(cfg, k))) for k in keys]


def check_ros2_control(values: dict) -> None:
    """The ros2_control output is a velocity command; a dynamic deployment's brake stage
    (MODE_BRAKE: the motor idle, the tether paying out against a friction force) has none, and
    0 would stop a velocity joint mid-payout: the combination is refused by name."""
    if values.get("ros2_control_controller_name") and values.get("deployment") == "dynamic":
        raise ValueError("ros2_control_controller_name: the ros2_control output is a velocity "
                         "command, and deployment 'dynamic' pays out against a friction brake "
                         "(MODE_BRAKE), which a velocity joint cannot do: use deployment "
                         "'static' or 'none' with ros2_control, or leave the name empty")


# -- the nodes' keys in parameter files --------------------------------------------------------
#: The node classes that read the mission's parameter file: (module, class); their NODE_NAMEs
#: are the table's nodes (test_param_files). Every node of every command (mission, hil: the
#: reel driver; state_source: the estimator), so that one file serves them all.
NODE_MODULES = (("plant", "PlantNode"), ("controller", "ControllerNode"),
                ("release_logic", "ReleaseLogicNode"), ("recorder", "RecorderNode"),
                ("estimator", "EstimatorNode"), ("reel_driver", "ReelDriverNode"))


def node_specs() -> dict[str, dict[str, Param]]:
    """{node name: its parameters (Params)}, from the table."""
    return {node: schema.node_parameters(node) for node in schema.NODES}


def node_parameter_keys() -> dict[str, frozenset]:
    """{node name: the keys it declares that are not mission keys} (core.config.split_parameters
    takes it to place a file's node-level keys)."""
    return schema.node_level_keys()


def check_node_parameters(node: str, values: dict, specs: dict | None = None) -> dict:
    """A node's node-level values from a parameter file, each in its declared type (an integer
    for a float taken as that float; PyYAML's 1e9, a string, as the number ROS 2 reads) and
    checked by its row, as the node would take them: raise ValueError 'NODE: KEY: ...' where
    the node would refuse one. Returns the converted values."""
    specs = schema.node_parameters(node) if specs is None else specs
    out = {}
    for key, value in values.items():
        param = specs.get(key)
        if param is None:
            raise ValueError(f"{node}: {key}: not a parameter of the {node} node")
        if param.mission:
            raise ValueError(f"{node}: {key}: a mission key, for every node (--set, or under "
                             "/** in a parameter file)")
        try:
            out[key] = param.coerce(value)
            param.check(out[key])
        except ValueError as exc:
            raise ValueError(f"{node}: {exc}") from None
    return out


def check_file_parameters(node_values: dict[str, dict]) -> dict[str, dict]:
    """Every node's node-level values from a parameter file (core.config.split_parameters),
    checked and converted as each node would (check_node_parameters)."""
    return {node: check_node_parameters(node, v) for node, v in node_values.items()}


def agreed_value(values: dict[str, dict], key: str, nodes: Iterable[str] | None = None):
    """Take key out of these nodes' values (default: all) and return the one value they give
    it (None if none does): a value every node must share (time_mode, speedup). ValueError
    'KEY: the nodes must agree, got ...' if they differ."""
    given = {node: v.pop(key) for node, v in values.items()
             if (nodes is None or node in nodes) and key in v}
    if len(set(given.values())) > 1:
        raise ValueError(f"{key}: the nodes must agree, got "
                         + ", ".join(f"{node} {v!r}" for node, v in given.items()))
    return next(iter(given.values())) if given else None
