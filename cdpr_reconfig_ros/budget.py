"""The planning budget: a wall-time and an evaluation limit for one planning call.

The planner charges the budget at its evaluation choke points (cable sets at a pose, poses along
a path, auto-pose grid poses) *before* evaluating; when a limit would be passed it raises
:class:`BudgetExhausted`, which :func:`.planner.plan` turns into ``success=False`` with a message
saying how far the search got and which setting to raise.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from .schema import integer, number

MAX_BUDGET_S = 86400.0
CHUNK = 1024  # evaluations charged (and evaluated) at a time: about 0.2 s for 16-cable sets here


class BudgetExhausted(Exception):
    """A limit of the budget was reached; carries the budget (its progress), the limit and the
    number of evaluations that were about to be made."""

    def __init__(self, budget: Budget, limit: str, pending: int):
        super().__init__(limit)
        self.budget, self.limit, self.pending = budget, limit, pending  # limit "time" or "evaluations"


@dataclass
class Budget:
    """Limits of one planning call: ``seconds`` [s] of wall time, ``evaluations`` criterion
    evaluations; ``used`` counts the evaluations charged since ``started`` (perf_counter, s)."""

    seconds: float
    evaluations: int
    seconds_setting: str = "planner.budget_s"  # what a user raises to allow more time
    evaluations_setting: str = "planner.budget_evaluations"
    used: int = 0
    started: float = field(default_factory=time.perf_counter)

    @classmethod
    def of(
        cls,
        settings,
        seconds=None,
        evaluations=None,
        seconds_option: str | None = None,
        evaluations_option: str | None = None,
    ) -> Budget:
        """The robot's planner settings (``budget_s``, ``budget_evaluations``), overridden per call
        by ``seconds``/``evaluations``, which errors and messages call ``*_option`` (e.g. ``--budget-s``)."""
        s = (
            settings.budget_s
            if seconds is None
            else number(seconds, seconds_option or "budget_s", 0.0, MAX_BUDGET_S, open_low=True)
        )
        e = (
            settings.budget_evaluations
            if evaluations is None
            else integer(evaluations, evaluations_option or "budget_evaluations", 1)
        )
        return cls(
            s, e, _hint("planner.budget_s", seconds_option), _hint("planner.budget_evaluations", evaluations_option)
        )

    @property
    def elapsed(self) -> float:
        """Seconds since the budget started."""
        return time.perf_counter() - self.started

    def charge(self, n: int) -> None:
        """Account for ``n`` evaluations about to be made; BudgetExhausted when they would pass the
        evaluation limit or the time is up. Callers charge in chunks of at most CHUNK evaluations,
        so a plan overruns the time limit by one chunk at most."""
        if self.used + n > self.evaluations:
            raise BudgetExhausted(self, "evaluations", n)
        if self.elapsed > self.seconds:
            raise BudgetExhausted(self, "time", n)
        self.used += n

    def message(self, exc: BudgetExhausted, detail: str = "") -> str:
        """Why the plan stopped, how far it got and what to raise."""
        if exc.limit == "time":
            what, raise_ = f"the wall-time limit of {self.seconds:g} s", self.seconds_setting
        else:
            what, raise_ = f"the limit of {self.evaluations} evaluations", self.evaluations_setting
        return (
            f"planning budget exhausted: {what} was reached after {self.used} criterion evaluations in "
            f"{self.elapsed:.2f} s{detail}; raise {raise_} to search longer"
        )


def _hint(setting: str, option: str | None) -> str:
    return f"{setting} in the robot file or {option}" if option else setting
