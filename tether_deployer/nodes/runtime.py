"""How the nodes run: executors, spinning, a node's main(), lifecycle autostart, stamps.

run_node is every node's main() (init, refuse a parameter the node does not declare,
spin until SIGINT / SIGTERM, clean up in the right order, an exit code); make_executor and
spin_until are shared with the one-process runner, the tests and the benchmarks, because rclpy
7.1's EventsExecutor must always be spun with a finite timeout (spin_until says why).
autostart brings a lifecycle node up by itself; stamp_to_ns reads a builtin_interfaces/Time
as the integer nanoseconds the mission rules use.
"""

from __future__ import annotations

import gc
import sys

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor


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


def refuse_undeclared_overrides(node, argv) -> None:
    """ValueError naming the first parameter argv's --ros-args give the node that it does not
    declare (onboard.overrides: rclpy would drop it silently); a section for every node may
    also name any key of the table (core.schema: another node's)."""
    from ..core.schema import KEYS, NODE_BY_NAME
    from ..onboard.overrides import parameter_overrides, undeclared_message, undeclared_override

    bad = undeclared_override(parameter_overrides(argv), node.get_fully_qualified_name(),
                              node.has_parameter, {*KEYS, *NODE_BY_NAME})
    if bad is not None:
        raise ValueError(undeclared_message(bad, node.get_name()))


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
        refuse_undeclared_overrides(node, sys.argv if args is None else args)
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
