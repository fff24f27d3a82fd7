"""The one ``main`` of every node: ``--help``, init, spin, exit cleanly on SIGINT/SIGTERM."""

from __future__ import annotations

import faulthandler
import os
import signal
import sys
import time
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from ..errors import InputError
from ..stability import kernel
from .api import help_text, parameter_rows
from .parameters import ParamSpec

#: s, the longest the executor waits before it looks at the context again (see :func:`run`).
WAKE_PERIOD = 0.5
#: s, the longest a node's own stop (``begin_stop``) may take after SIGINT/SIGTERM.
STOP_GRACE = 3.0
#: s the node keeps spinning after its stop, so that its last replies and messages reach their readers.
STOP_LINGER = 0.5
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
HELP_FLAGS = ("-h", "--help")
BROKEN_PIPE = 141  # 128 + SIGPIPE, as the command line exits when its output pipe closes
#: Fast DDS transports where FASTDDS_BUILTIN_TRANSPORTS is unset (as in ``make demo``): UDP alone, no
#: shared-memory port files in /dev/shm and none of their ``open_and_lock_file failed`` errors.
DEFAULT_DDS_TRANSPORTS = "UDPv4"


def default_dds_transports() -> None:
    """Set FASTDDS_BUILTIN_TRANSPORTS to :data:`DEFAULT_DDS_TRANSPORTS` unless it is set; before
    the first ``rclpy.init`` of the process (Fast DDS reads it when a participant is made)."""
    os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", DEFAULT_DDS_TRANSPORTS)


def run(make_node, name: str, args=None, parameters: Callable[[], list[ParamSpec]] = list) -> int:
    """Spin ``make_node()`` until SIGINT/SIGTERM (exit 0); bad parameters, files or
    ``CDPR_RECONFIG_KERNEL`` exit 2 with one line. ``args`` is a command line (``sys.argv`` by
    default); with ``-h`` or ``--help`` anywhere in it, also after ``--ros-args``, the node's
    ``parameters()`` are printed and it exits 0 without starting ROS.

    One thread: a callback that waits (the planner's service, the simulation's action) is a
    coroutine awaiting a future, in a reentrant callback group. rclpy's multi-threaded executor
    busy-waits while a mutually exclusive group is busy, starves the other threads of the GIL and
    cost the idle simulation 7 % of a core more.

    The signals are this function's, not rclpy's: SIGINT and SIGTERM only set a flag, which the
    loop reads between callbacks, so a node can finish its stop over DDS before its context goes:
    a node with a ``begin_stop(why)`` method is asked to stop (the simulation holds its execution
    and publishes its final status) and spun until the predicate it returns is true, at most
    :data:`STOP_GRACE` s. A timer of :data:`WAKE_PERIOD` with nothing to do makes ``spin_once``
    return at least that often, so the flag is seen however quiet the node is (a bounded
    ``spin_once`` would make a timer per call: 2 % of a core more for each node). SIGQUIT prints
    every thread's Python stack to stderr and the node goes on (what ``bringup`` sends a node that
    does not stop, before it kills it).
    """
    if any(arg in HELP_FLAGS for arg in (sys.argv if args is None else args)[1:]):
        return _print_help(name, parameters)
    default_dds_transports()
    faulthandler.register(signal.SIGQUIT, all_threads=True)
    signals: list[int] = []
    previous = {sig: signal.signal(sig, lambda signum, _frame: signals.append(signum)) for sig in STOP_SIGNALS}
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = executor = None
    try:
        executor = SingleThreadedExecutor()
        kernel.library()  # a bad CDPR_RECONFIG_KERNEL refuses the start, not each later request
        node = make_node()  # logs "<name> ready"
        node.create_timer(WAKE_PERIOD, lambda: None)  # see the docstring: a wake-up, no work
        executor.add_node(node)
        while not signals and node.context.ok():
            executor.spin_once()
        begin_stop = getattr(node, "begin_stop", None)
        if signals and begin_stop is not None:
            done = begin_stop(f"{signal.Signals(signals[0]).name} received")
            deadline = time.monotonic() + STOP_GRACE
            while not done() and time.monotonic() < deadline and node.context.ok():
                executor.spin_once()
            linger = time.monotonic() + STOP_LINGER  # what the stop sent is delivered before the context goes
            while time.monotonic() < linger and node.context.ok():
                executor.spin_once()
    except InputError as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:  # noqa: BLE001 - re-raised unless the context was shut down under it
        if rclpy.ok():
            raise
    finally:
        if executor is not None:
            _after_shutdown(lambda: executor.shutdown(timeout_sec=2.0))
        if node is not None:
            _after_shutdown(node.destroy_node)
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0


def _print_help(name: str, parameters: Callable[[], list[ParamSpec]]) -> int:
    """``--help``: 0; 2 with one line when the defaults cannot be made (no robot file); 141 when
    stdout's reader went away (``| head``), quietly (the recipe of the Python docs, signal module)."""
    try:
        print(help_text(name, parameter_rows(parameters())), flush=True)
    except InputError as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return BROKEN_PIPE
    return 0


def _after_shutdown(step) -> None:
    """Run a clean-up step; errors of an already shut-down context are expected and ignored."""
    try:
        step()
    except Exception:  # noqa: BLE001
        if rclpy.ok():
            raise
