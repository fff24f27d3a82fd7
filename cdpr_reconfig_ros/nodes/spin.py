"""The one ``main`` of every node: init, spin a multi-threaded executor, exit cleanly."""

from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor

from ..errors import InputError


def run(make_node, name: str, args=None, threads: int = 4) -> int:
    """Spin ``make_node()`` until SIGINT/SIGTERM (exit 0); bad parameters or files exit 2 with one line.
    ``threads`` 1 is a single-threaded executor (rclpy's multi-threaded one busy-waits while a
    mutually exclusive group is busy and starves the other threads of the GIL)."""
    rclpy.init(args=args)
    node = executor = None
    try:
        node = make_node()
        executor = SingleThreadedExecutor() if threads == 1 else MultiThreadedExecutor(num_threads=threads)
        executor.add_node(node)
        _spin(executor)
    except InputError as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if executor is not None:
            executor.shutdown(timeout_sec=2.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _spin(executor) -> None:
    """Spin until shutdown. A SIGINT/SIGTERM shuts the context down from the signal handler, and
    the executor may then fail building its next wait set ("context is not valid") instead of
    raising ExternalShutdownException: that is a clean stop too."""
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:  # noqa: BLE001 - re-raised unless the context was shut down under it
        if rclpy.ok():
            raise
