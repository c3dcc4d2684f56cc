"""What the three nodes share: parameter declarations, validation, QoS profiles, main().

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

import gc
import math
import sys
from collections.abc import Callable, Iterable

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..core import schema
from ..core.config import KEYS, MissionConfig

LOCKSTEP = "lockstep"
REALTIME = "realtime"
TIME_MODES = (LOCKSTEP, REALTIME)

# -- topics -------------------------------------------------------------------------------------
STATE_TOPIC = "tether/state"
CAPSULE_POSITION_TOPIC = "tether/capsule_position"
TENSION_TOPIC = "tether/tension"
COMMAND_TOPIC = "reel/command"
SEPARATION_TOPIC = "separation"
CLOCK_TOPIC = "/clock"
DIAGNOSTICS_TOPIC = "/diagnostics"
ORBITAL_FRAME = "orbital"

# -- QoS ------------------------------------------------------------------------------------------
# tether/state (and the capsule position / tension samples that go with it):
#   realtime: sensor-like, BEST_EFFORT, KEEP_LAST 5, VOLATILE. A late sample is worth less than
#             the next one; a reel controller must act on the newest state, never on a backlog.
#   lockstep: RELIABLE, KEEP_LAST 10, VOLATILE. Each state is answered by exactly one command; a
#             lost sample would stall the protocol until the plant's resend, so none is lost.
# Publisher and subscriber must use the same profile: a RELIABLE subscription does not match a
# BEST_EFFORT publisher, so every node takes time_mode and picks the profile from it.
STATE_QOS = {
    REALTIME: QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5,
                         reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE),
    LOCKSTEP: QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE),
}
# reel/command and /<controller>/commands: RELIABLE, KEEP_LAST 10, VOLATILE (a command must arrive;
# a stale one is rejected by its sequence number, so no history is kept for late joiners).
COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
# separation: RELIABLE + TRANSIENT_LOCAL, KEEP_LAST 1: the one event of the mission, also delivered
# to a subscriber that joins after it was published.
SEPARATION_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                            reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL)
# /clock: BEST_EFFORT, KEEP_LAST 1, as rclpy's and rclcpp's time sources subscribe to it.
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                       reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.VOLATILE)

# /diagnostics: RELIABLE, KEEP_LAST 10, VOLATILE (diagnostic_updater's default; a status is
# superseded by the next one, published every diagnostics_period_s of wall time).
DIAGNOSTICS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)

# -- parameters -----------------------------------------------------------------------------------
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


# -- validation of received messages -------------------------------------------------------------
# (field, low, high): the physically possible range of each TetherState number. A sample outside
# it, or not finite, is refused by every node that receives it (counted, logged, in diagnostics).
STATE_BOUNDS = (
    ("alpha_rad", -math.pi, math.pi),
    ("alpha_rate_rad_s", -0.1, 0.1),          # libration rates are ~1e-3 rad/s
    ("length_m", 0.0, 1.0e7),
    ("length_rate_mps", -1.0e3, 1.0e3),
    ("reel_length_m", 0.0, 1.0e7),
    ("reel_rate_mps", -1.0e3, 1.0e3),
    ("tension_n", 0.0, 1.0e7),
    ("true_anomaly_rad", -1.0e9, 1.0e9),
    ("true_anomaly_rate_rad_s", 0.0, 0.01),
    ("orbit_radius_m", 6.0e6, 1.0e9),
    ("amplitude_estimate_rad", 0.0, math.pi),
)


def check_state(m) -> str | None:
    """None if this TetherState is finite and physically possible, else the reason (one line)."""
    # Fast path (every state, every node): STATE_BOUNDS written out; False for any NaN.
    if (-3.141592653589793 <= m.alpha_rad <= 3.141592653589793
            and -0.1 <= m.alpha_rate_rad_s <= 0.1 and 0.0 <= m.length_m <= 1.0e7
            and -1.0e3 <= m.length_rate_mps <= 1.0e3 and 0.0 <= m.reel_length_m <= 1.0e7
            and -1.0e3 <= m.reel_rate_mps <= 1.0e3 and 0.0 <= m.tension_n <= 1.0e7
            and -1.0e9 <= m.true_anomaly_rad <= 1.0e9
            and 0.0 <= m.true_anomaly_rate_rad_s <= 0.01
            and 6.0e6 <= m.orbit_radius_m <= 1.0e9
            and 0.0 <= m.amplitude_estimate_rad <= 3.141592653589793):
        return None
    return _state_fault(m)


def _state_fault(msg) -> str | None:
    for name, low, high in STATE_BOUNDS:
        value = getattr(msg, name)
        if not low <= value <= high:  # False for NaN too
            if not math.isfinite(value):
                return f"{name} not finite ({value})"
            return f"{name} = {value:g} outside [{low:g}, {high:g}]"
    return None


def check_finite(msg, names: Iterable[str]) -> str | None:
    """None if these float fields of msg are all finite, else the reason."""
    for name in names:
        value = getattr(msg, name)
        if not math.isfinite(value):
            return f"{name} not finite ({value})"
    return None


# -- diagnostics ----------------------------------------------------------------------------------
OK, WARN, ERROR = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR)


def diagnostic_status(name: str, level: int, message: str, values: dict,
                      hardware_id: str = "tether_deployer") -> DiagnosticStatus:
    s = DiagnosticStatus()
    s.level = bytes([level]) if isinstance(level, int) else level
    s.name = name
    s.message = message
    s.hardware_id = hardware_id
    s.values = [KeyValue(key=str(k), value=_text(v)) for k, v in values.items()]
    return s


def _text(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v).lower() if isinstance(v, bool) else str(v)


class Diagnostics:
    """Publishes node.diagnostics() (a list of DiagnosticStatus) on /diagnostics every
    diagnostics_period_s of wall time, and at once on publish(). Costs nothing per step."""

    def __init__(self, node, period_s: float):
        self.node = node
        self.published = 0
        self._pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DIAGNOSTICS_QOS)
        self._timer = node.create_timer(period_s, self.publish)

    def publish(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.status = list(self.node.diagnostics())
        self._pub.publish(msg)
        self.published += 1

    def set_period(self, period_s: float) -> None:
        self._timer.cancel()
        self.node.destroy_timer(self._timer)
        self._timer = self.node.create_timer(period_s, self.publish)


class Throttle:
    """Log at most once per period_s of wall time per key (a fault repeated every step does not
    flood the log); the count of suppressed messages goes with the next one."""

    def __init__(self, logger, period_s: float = 2.0):
        self.logger = logger
        self.period_s = period_s
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}

    def warning(self, key: str, text: str) -> None:
        import time

        now = time.monotonic()
        if now - self._last.get(key, -1.0e9) < self.period_s:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return
        n = self._suppressed.pop(key, 0)
        self._last[key] = now
        self.logger.warning(text + (f" (and {n} more since the last report)" if n else ""))


def autostart(node) -> None:
    """Lifecycle nodes: configure and activate now if the parameter autostart is true."""
    if node.params["autostart"]:
        node.trigger_configure()
        node.trigger_activate()


def stamp_to_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def make_executor(kind: str = "events", context=None):
    """'events' (rclpy.experimental EventsExecutor) or 'single' (SingleThreadedExecutor)."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    if kind == "single":
        return SingleThreadedExecutor(context=context)
    raise ValueError(f"executor must be 'events' or 'single', got {kind!r}")


SPIN_SLICE_S = 1.0


def spin_until(spinner, future, context, timeout_s: float | None = None) -> bool:
    """Spin until future is done, the context shuts down or timeout_s (None: no limit) passes.

    Works around a defect of rclpy 7.1's EventsExecutor: with no timeout (spin(), or
    spin_until_future_complete(f) without timeout_sec) it never fires timers and busy-waits. So
    it is always given a finite timeout, in slices of SPIN_SLICE_S. True if future is done.
    """
    import time

    deadline = None if timeout_s is None else time.monotonic() + timeout_s
    while context.ok() and not future.done():
        left = SPIN_SLICE_S if deadline is None else min(SPIN_SLICE_S,
                                                          deadline - time.monotonic())
        if left <= 0.0:
            break
        spinner.spin_until_future_complete(future, timeout_sec=left)
    return future.done()


def run_node(node_class, args=None, executor: str = "events") -> int:
    """main() of a node: init, spin until Ctrl-C (SIGINT) / SIGTERM or shutdown, clean up.
    Returns the exit code.

    The signals only set a flag (a future the spin waits on) instead of rclpy's default
    KeyboardInterrupt: raised inside a callback while the EventsExecutor converts its argument,
    that surfaces as pybind11's "Unable to convert call argument" RuntimeError and an exit
    code 1 (seen about once in five SIGINTs in test_faults_processes). The spin then ends at
    its next slice, within SPIN_SLICE_S.
    """
    import signal

    from rclpy.signals import SignalHandlerOptions
    from rclpy.task import Future

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = Future()

    def on_signal(_signum, _frame):
        if not stop.done():
            stop.set_result(True)

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    node = spinner = None
    try:
        node = node_class()
        # Everything built so far (rclpy, numpy, the node) lives as long as the process: a full
        # collection of it takes about 10 ms here, a pause in the answer path of a real-time
        # node. Frozen, the collector looks only at what the callbacks allocate.
        gc.collect()
        gc.freeze()
        spinner = make_executor(executor)
        spinner.add_node(node)
        spin_until(spinner, stop, rclpy.get_default_context())
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, InvalidParameterValueException, InvalidParameterTypeException) as exc:
        print(f"{getattr(node_class, 'NODE_NAME', node_class.__name__)}: {exc}", file=sys.stderr)
        return 1
    except Exception:
        if rclpy.ok():
            raise
        # Ctrl-C shut the context down while a callback was publishing: a clean stop.
    finally:
        # The executor before the node: it still holds the node's subscriptions and timers
        # (destroyed under it, the controller once aborted at exit with a corrupted heap,
        # "malloc_consolidate(): unaligned fastbin chunk detected").
        for close in (None if spinner is None else spinner.shutdown,
                      None if node is None else node.destroy_node):
            if close is None:
                continue
            try:
                close()
            except Exception:  # noqa: BLE001 - a handle already gone at Ctrl-C is a clean stop
                if rclpy.ok():
                    raise
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0
