"""Provenance of plans: the planner's record of the plans it issued, and the rules by which a cell
admits a plan to execution (no ROS imports).

A plan is known by its ``plan_id`` and the digest of its content (the nodes hash a canonical text
of the message's fields, :func:`digest`). The planner records every plan it issues (:class:`PlanRecord`); before a
cell executes a plan it asks the planner serving it, and :func:`refusal` applies the rules, in
this order (the first that fails names the refusal):

* ``foreign``: the plan's ``robot_name`` is not the cell's robot;
* ``no_id``: the plan has no ``plan_id`` (a hand-made plan);
* ``unverified``: no planner answered (none serves the cell, or it did not answer in time);
* ``unknown``: the planner never issued this ``plan_id`` (a replayed plan, one of an earlier
  planner run, a hand-made one);
* ``altered``: the planner issued this ``plan_id`` with other content;
* ``stale``: the planner issued it more than ``max_age`` s ago (by the planner's own clock).

With ``drill`` (an operator override of the simulation, for drills) only ``foreign`` applies.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import dataclass

from ..vocabulary import Verdict

#: Plans the planner remembers (the oldest is forgotten first): far more than any cell executes
#: within a plan's age bound.
RECORD_CAPACITY = 1024
RULES = ("foreign", "no_id", "unverified", "unknown", "altered", "stale")


def digest(content: bytes) -> str:
    """The digest of a plan's canonical content (SHA-256, hex)."""
    return hashlib.sha256(content).hexdigest()


@dataclass(frozen=True)
class Check:
    """The planner's answer about one plan: its verdict and the plan's age [s] (0 unless issued)."""

    verdict: Verdict
    age: float = 0.0

    @property
    def message(self) -> str:
        if self.verdict == Verdict.ISSUED:
            return f"issued by this planner {self.age:.1f} s ago"
        if self.verdict == Verdict.ALTERED:
            return "this planner issued the plan_id with other content"
        return "this planner never issued the plan_id"


class PlanRecord:
    """The plans one planner run issued: plan_id -> (digest, issue time [s, monotonic])."""

    def __init__(self, capacity: int = RECORD_CAPACITY):
        self.capacity = capacity
        self._issued: OrderedDict[str, tuple[str, float]] = OrderedDict()

    def __len__(self) -> int:
        return len(self._issued)

    def issue(self, plan_id: str, content_digest: str, now: float) -> None:
        """Record a plan issued at ``now`` [s]."""
        self._issued[plan_id] = (content_digest, now)
        self._issued.move_to_end(plan_id)
        while len(self._issued) > self.capacity:
            self._issued.popitem(last=False)

    def check(self, plan_id: str, content_digest: str, now: float) -> Check:
        """What this planner says of a plan shown to it at ``now`` [s]."""
        entry = self._issued.get(plan_id) if plan_id else None
        if entry is None:
            return Check(Verdict.UNKNOWN)
        if entry[0] != content_digest:
            return Check(Verdict.ALTERED)
        return Check(Verdict.ISSUED, max(0.0, now - entry[1]))


@dataclass(frozen=True)
class Refusal:
    """Why a cell does not execute a plan: the rule (one of :data:`RULES`) and its reason."""

    rule: str
    reason: str

    def __str__(self) -> str:
        return f"provenance rule '{self.rule}': {self.reason}"


def refusal(
    cell_robot: str,
    plan_robot: str,
    plan_id: str,
    check: Check | None,
    max_age: float,
    drill: bool = False,
    unanswered: str = "no planner answered",
) -> Refusal | None:
    """The first provenance rule a plan breaks (see the module doc), or None when it may run.
    ``check`` is the planner's answer (None: ``unanswered`` says why there is none)."""
    if plan_robot != cell_robot:
        return Refusal("foreign", f"it was made for robot {plan_robot!r}, this cell is {cell_robot!r}")
    if drill:
        return None
    if not plan_id:
        return Refusal("no_id", "it has no plan_id (no planner issued it)")
    if check is None:
        return Refusal("unverified", f"{unanswered}; only a plan its planner vouches for is executed")
    if check.verdict == Verdict.UNKNOWN:
        return Refusal(
            "unknown",
            "the planner serving this cell never issued it (a replayed plan, one of an earlier planner run, or "
            "a hand-made one); request a new plan",
        )
    if check.verdict == Verdict.ALTERED:
        return Refusal("altered", "its content differs from the plan the planner issued under this plan_id")
    if check.age > max_age:
        return Refusal(
            "stale", f"the planner issued it {check.age:.1f} s ago (plan_max_age {max_age:g} s); request a new plan"
        )
    return None
