"""The one ``main`` of every node: init, spin, exit cleanly on SIGINT/SIGTERM."""

from __future__ import annotations

import faulthandler
import signal
import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from .. import kernel
from ..errors import InputError

#: s, the longest the executor waits before it looks at the context again (see :func:`run`).
WAKE_PERIOD = 0.5


def run(make_node, name: str, args=None) -> int:
    """Spin ``make_node()`` until SIGINT/SIGTERM (exit 0); bad parameters, files or
    ``CDPR_RECONFIG_KERNEL`` exit 2 with one line.

    One thread: a callback that waits (the planner's service, the simulation's action) is a
    coroutine awaiting a future, in a reentrant callback group. rclpy's multi-threaded executor
    busy-waits while a mutually exclusive group is busy, starves the other threads of the GIL and
    cost the idle simulation 7 % of a core more. A signal shuts the
    context down from its handler; whatever then fails because the context is gone (the next wait
    set, a publish in flight, the clean-up) is part of a clean stop, any other error is not.
    SIGQUIT prints every thread's Python stack to stderr and the node goes on (what ``bringup``
    sends a node that does not stop, before it kills it).

    A timer of :data:`WAKE_PERIOD` with nothing to do wakes the executor: rclpy's signal thread wakes
    the executors first and shuts the context down after, without waking them again, so an executor
    that looked at the context in between would wait for ever (a planner SIGKILLed by ``bringup``
    under load). A bounded ``spin_once`` would do it too, but makes a timer per callback (2 % of a
    core more for each node).
    """
    faulthandler.register(signal.SIGQUIT, all_threads=True)
    rclpy.init(args=args)
    node = executor = None
    try:
        executor = SingleThreadedExecutor()
        kernel.library()  # a bad CDPR_RECONFIG_KERNEL refuses the start, not each later request
        node = make_node()  # logs "<name> ready": a signal from then on finds the executor made
        node.create_timer(WAKE_PERIOD, lambda: None)  # see the docstring: a wake-up, no work
        executor.add_node(node)
        executor.spin()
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
    return 0


def _after_shutdown(step) -> None:
    """Run a clean-up step; errors of an already shut-down context are expected and ignored."""
    try:
        step()
    except Exception:  # noqa: BLE001
        if rclpy.ok():
            raise
