"""The one way a node's callback fails: the exception is counted and logged (at most every
LOG_PERIOD per callback), the callback's own error reply is sent, and the node keeps serving.

Errors after a shutdown signal are part of the clean stop: they pass silently."""

from __future__ import annotations

import inspect
import time
from collections import Counter

LOG_PERIOD = 5.0  # s: a callback that keeps failing is logged at most this often


class CallbackGuard:
    """Wraps the callbacks of ``node`` (an rclpy node); ``errors`` counts exceptions per callback name."""

    def __init__(self, node):
        self.node = node
        self.errors: Counter = Counter()
        self._logged: dict[str, float] = {}  # callback name -> when last logged (monotonic, s)

    def wrap(self, name: str, callback, on_error=None):
        """``callback`` (plain or a coroutine function) whose exceptions go to :meth:`failed`, which
        hands them to ``on_error(exc, *args)`` for the reply (its return value is the callback's)."""
        if inspect.iscoroutinefunction(callback):

            async def guarded_coroutine(*args):
                try:
                    return await callback(*args)
                except Exception as exc:  # noqa: BLE001 - a callback never ends the node
                    return self.failed(name, exc, on_error, args)

            return guarded_coroutine

        def guarded(*args):
            try:
                return callback(*args)
            except Exception as exc:  # noqa: BLE001 - a callback never ends the node
                return self.failed(name, exc, on_error, args)

        return guarded

    def failed(self, name: str, exc: Exception, on_error=None, args=()):
        """Count and log ``exc`` of callback ``name``; ``on_error(exc, *args)``, or None after a shutdown signal."""
        if not self.node.context.ok():
            return None
        self.errors[name] += 1
        now, last = time.monotonic(), self._logged.get(name)
        if last is None or now - last >= LOG_PERIOD:
            self._logged[name] = now
            self.node.get_logger().error(
                f"{name} callback failed ({self.errors[name]} so far, {sum(self.errors.values())} in all "
                f"callbacks): {type(exc).__name__}: {exc}"
            )
        return on_error(exc, *args) if on_error else None
