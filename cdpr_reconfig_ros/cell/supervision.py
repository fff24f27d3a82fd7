"""Supervision of a running execution (no ROS): the control loop's watchdog and the dead-man
watch of an action goal's client."""

from __future__ import annotations

from collections.abc import Hashable, Set
from dataclasses import dataclass, field


@dataclass
class Watchdog:
    """Tells a control loop that missed its ticks for longer than ``timeout`` [s]."""

    timeout: float
    last: float | None = None  # time of the last tick [s, monotonic]

    def tick(self, now: float) -> float | None:
        """Record a tick at ``now`` [s]; the gap since the last one when it exceeds the timeout, else None."""
        gap = None if self.last is None else now - self.last
        self.last = now
        return gap if gap is not None and gap > self.timeout else None


@dataclass
class ClientWatch:
    """The dead-man watch of a goal: the endpoints (any hashable ids) that could be its client, as
    seen when it arrived; the client is gone once none of them is there any more. A watch that saw
    no endpoint yet (a slow discovery) takes the first ones it sees."""

    watchers: set = field(default_factory=set)

    def gone(self, present: Set[Hashable]) -> bool:
        """Whether the client is gone, given the endpoints ``present`` now."""
        if not self.watchers:
            self.watchers = set(present)
            return False
        return not self.watchers & present
