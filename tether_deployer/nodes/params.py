"""The nodes' parameters: declaration with descriptors, and the check of every change.

Parameters carry the names of core.config.MissionConfig, so one ROS 2 parameter file
(`/**: ros__parameters:`, e.g. config/aslanov2015.yaml) feeds every node and the command line.
Each node declares only the keys it uses; undeclared keys in the file are ignored by rclpy.
Every parameter has a ParameterDescriptor with its unit in the description and a range (for the
mission keys, from core.schema); values are checked again by MissionConfig's rules (the
schema's per-key ones and the cross-field ones) at start and in an on-set callback,
which refuses a bad value with the reason and leaves the node running on its old value.
An integer given for a floating-point parameter (`eccentricity: 0`, `ros2 param set ... 100`) is
taken as the float it means.
"""

from __future__ import annotations

import math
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
from ..core.config import KEYS, MissionConfig
from .topics import TIME_MODES

_DEFAULTS = MissionConfig()

# key: (description with unit, (low, high) or None, read_only), from core.schema. The ranges go
# to the ParameterDescriptors, whose ranges are inclusive: an exclusive bound (control_rate_hz in
# (0, 10000]) is given as the bound itself, and MissionConfig's check (at start and in the on-set
# callback) refuses the bound exactly.
MISSION_SPECS: dict[str, tuple[str, tuple | None, bool]] = {
    p.name: (p.long_description(), (p.low, p.high) if p.numeric else None, p.read_only)
    for p in schema.PARAMETERS}
assert set(MISSION_SPECS) == set(KEYS), "MISSION_SPECS must describe every MissionConfig key"
# What the plant (start of the tether) and the controller (the phases) need of a deployment
# (core.deployment): the plant starts the tether at deploy_start_length_m on the vertical, the
# controller runs the phases.
DEPLOYMENT_KEYS = ("deployment", "deploy_start_length_m", "deploy_rate_gain",
                   "deploy_approach_gain", "handover_length_m", "handover_s",
                   "deploy_stage1_length_m", "deploy_speed_max_mps", "deploy_accel_mps2",
                   "deploy_brake_gain_per_s", "brake_force_min_n", "brake_force_max_n")

TIME_MODE_SPEC = ("'lockstep' (plant waits for the command answering each state; simulated "
                  "time) or 'realtime' (plant, controller on wall timers scaled by speedup)",
                  None, True)
SPEEDUP_SPEC = ("real-time factor in time_mode 'realtime' [1]: simulated seconds per wall "
                "second; > 0", (1.0e-3, 1.0e6), False)


AUTOSTART_SPEC = ("lifecycle: configure and activate the node by itself at start (false: wait "
                  "for an operator's configure / activate transitions)", None, True)
DIAGNOSTICS_PERIOD_SPEC = ("publish diagnostic_msgs/DiagnosticArray on /diagnostics every this "
                           "many seconds [s, wall clock]", (1.0e-2, 3600.0), False)
STATE_TIMEOUT_PERIODS_SPEC = ("realtime: a tether/state whose stamp is older than this many "
                              "control periods behind /clock (simulated time) is stale [1]",
                              (1.0, 1.0e6), False)


def _descriptor(name: str, kind: int, description: str, bounds, read_only: bool):
    d = ParameterDescriptor(name=name, type=kind, description=description, read_only=read_only)
    if bounds is not None and kind == ParameterType.PARAMETER_DOUBLE:
        d.floating_point_range = [FloatingPointRange(from_value=float(bounds[0]),
                                                     to_value=float(bounds[1]), step=0.0)]
    elif bounds is not None and kind == ParameterType.PARAMETER_INTEGER:
        d.integer_range = [IntegerRange(from_value=int(bounds[0]), to_value=int(bounds[1]),
                                        step=1)]
    return d


def _kind(value) -> int:
    if isinstance(value, bool):
        return ParameterType.PARAMETER_BOOL
    if isinstance(value, int):
        return ParameterType.PARAMETER_INTEGER
    if isinstance(value, float):
        return ParameterType.PARAMETER_DOUBLE
    return ParameterType.PARAMETER_STRING


def _is_float(default) -> bool:
    return isinstance(default, float)


def _declare(node, specs: dict) -> dict:
    """Declare specs on node (their overrides applied); name -> value.

    An integer given for a floating-point parameter (`-p lambda_m:=600`, `eccentricity: 0` in a
    parameter file, Parameter("lambda_m", value=600) in parameter_overrides) is taken as that
    float. rclpy (Jazzy) has no public accessor of a node's overrides, and a DOUBLE declaration
    refuses an INTEGER override. So each float parameter is first declared with dynamic typing
    (which takes an override of any type), its value converted, and then given its typed
    descriptor (DOUBLE, range, read_only) with Node.set_descriptor, which keeps the converted
    value: from then on the parameter is statically typed as any other.
    """
    descriptors = {name: _descriptor(name, _kind(default), desc, bounds, ro)
                   for name, (default, desc, bounds, ro) in specs.items()}
    floats = [name for name, spec in specs.items() if _is_float(spec[0])]
    node.declare_parameters("", [(name, specs[name][0], ParameterDescriptor(dynamic_typing=True))
                                 for name in floats])
    for name in floats:
        given = node.get_parameter(name)
        value = given.value
        if isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, float):
            raise InvalidParameterTypeException(given, Parameter.Type.DOUBLE.name)
        node.set_descriptor(name, descriptors[name],
                            Parameter(name, Parameter.Type.DOUBLE, value).get_parameter_value())
    node.declare_parameters("", [(name, default, descriptors[name])
                                 for name, (default, *_rest) in specs.items()
                                 if name not in floats])
    return {name: node.get_parameter(name).value for name in specs}


class ParameterSet:
    """Declares a node's parameters and validates every change.

    specs: name -> (default, description, bounds or None, read_only). extra_check(values) may
    raise ValueError for node-specific rules; MissionConfig's rules are checked on the keys of
    MissionConfig (merged over its defaults). on_change(names) runs after a successful change.
    """

    def __init__(self, node, specs: dict, extra_check: Callable[[dict], None] | None = None):
        self.node = node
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
        return self.values[name]

    def mission_config(self, **changes) -> MissionConfig:
        """A MissionConfig of the declared mission keys over the defaults."""
        mission = {k: v for k, v in self.values.items() if k in MISSION_SPECS}
        mission.update(changes)
        return _DEFAULTS.replace(**mission)

    def check(self, values: dict) -> None:
        """Raise ValueError (naming the key) unless these values make a valid set."""
        for name, value in values.items():
            if isinstance(value, float) and not math.isfinite(value):
                raise ValueError(f"{name}: must be finite, got {value}")
        mission = {k: v for k, v in values.items() if k in MISSION_SPECS}
        _DEFAULTS.replace(**mission)  # MissionConfig.__post_init__ validates
        if "time_mode" in values and values["time_mode"] not in TIME_MODES:
            raise ValueError(f"time_mode: must be one of {', '.join(TIME_MODES)}, "
                             f"got {values['time_mode']!r}")
        check_ros2_control(values)
        if self.extra_check is not None:
            self.extra_check(values)

    def _coerce(self, parameter: Parameter) -> Parameter:
        spec = self.specs.get(parameter.name)
        if (spec is not None and _is_float(spec[0])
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


def mission_specs(keys: Iterable[str], read_only: Iterable[str] = ()) -> dict:
    """ParameterSet specs of these MissionConfig keys (defaults from MissionConfig)."""
    forced = set(read_only)
    out = {}
    for key in keys:
        desc, bounds, ro = MISSION_SPECS[key]
        out[key] = (getattr(_DEFAULTS, key), desc, bounds, ro or key in forced)
    return out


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
#: The nodes that read the mission's parameter file: (module, specs function, node class).
#: Every node of every command (mission, hil: the reel driver; state_source: the estimator), so
#: that one file serves them all; each command takes the values of the nodes it runs.
NODE_MODULES = (("plant", "plant_specs", "PlantNode"),
                ("controller", "controller_specs", "ControllerNode"),
                ("release_logic", "release_specs", "ReleaseLogicNode"),
                ("recorder", "recorder_specs", "RecorderNode"),
                ("estimator", "estimator_specs", "EstimatorNode"),
                ("reel_driver", "driver_specs", "ReelDriverNode"))


def node_specs() -> dict[str, dict]:
    """{node name: its ParameterSet specs}, from each node module's *_specs() (imported here)."""
    import importlib

    out = {}
    for module_name, specs_name, class_name in NODE_MODULES:
        module = importlib.import_module(f"{__package__}.{module_name}")
        out[getattr(module, class_name).NODE_NAME] = getattr(module, specs_name)()
    return out


def node_parameter_keys() -> dict[str, frozenset]:
    """{node name: the keys it declares that are not mission keys} (core.config.split_parameters
    takes it to place a file's node-level keys)."""
    return {node: frozenset(k for k in specs if k not in MISSION_SPECS)
            for node, specs in node_specs().items()}


def check_node_parameters(node: str, values: dict, specs: dict | None = None) -> dict:
    """A node's node-level values from a parameter file, each in its declared type (an integer
    for a float taken as that float) and within its descriptor's range, as the node would take
    them: raise ValueError 'NODE: KEY: ...' where the node would refuse one with an rclpy
    exception. Returns the converted values."""
    specs = node_specs()[node] if specs is None else specs
    out = {}
    for key, value in values.items():
        if key not in specs:
            raise ValueError(f"{node}: {key}: not a parameter of the {node} node")
        default, _desc, bounds, _ro = specs[key]
        if isinstance(value, str) and isinstance(default, (int, float)) and not isinstance(
                default, bool):
            # PyYAML reads 1e9 (no dot) as a string, ROS 2's parser as the number it means
            try:
                value = int(value) if isinstance(default, int) else float(value)
            except ValueError:
                raise ValueError(f"{node}: {key}: expected a number, got {value!r}") from None
        if isinstance(default, bool) or isinstance(default, str):
            if type(value) is not type(default):
                raise ValueError(f"{node}: {key}: expected a {type(default).__name__}, got "
                                 f"{value!r}")
        elif isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{node}: {key}: expected a number, got {value!r}")
        elif isinstance(default, int) and not isinstance(value, int):
            raise ValueError(f"{node}: {key}: expected a whole number, got {value!r}")
        elif isinstance(default, float):
            try:
                value = float(value)
            except OverflowError:
                raise ValueError(f"{node}: {key}: must be finite") from None
            if not math.isfinite(value):
                raise ValueError(f"{node}: {key}: must be finite, got {value}")
        if bounds is not None and not isinstance(value, (bool, str)) and not (
                bounds[0] <= value <= bounds[1]):
            raise ValueError(f"{node}: {key}: must be in [{schema.format_number(bounds[0])}, "
                             f"{schema.format_number(bounds[1])}], got {value}")
        out[key] = value
    if "time_mode" in out and out["time_mode"] not in TIME_MODES:
        raise ValueError(f"{node}: time_mode: must be one of {', '.join(TIME_MODES)}, "
                         f"got {out['time_mode']!r}")
    return out


def check_file_parameters(node_values: dict[str, dict]) -> dict[str, dict]:
    """Every node's node-level values from a parameter file (core.config.split_parameters),
    checked and converted as each node would (check_node_parameters)."""
    specs = node_specs()
    return {node: check_node_parameters(node, v, specs[node]) for node, v in node_values.items()}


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
