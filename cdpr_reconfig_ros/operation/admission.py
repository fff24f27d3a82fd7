"""Which plans a cell takes (no ROS): the policy ``winch_sim_node`` applies before a plan runs.

* each ``plan_id`` at most once (the execution the cell made of it is kept for the message);
* none while another node of the cell's name is on the graph, or while the node stops;
* from the plan topic (``auto_execute``) only a plan with a ``plan_id`` made after the node
  started, unless latched plans of an earlier run are allowed;
* only a plan whose steps fit the robot (:func:`checked_steps`);
* only a plan the planner serving the cell vouches for (:mod:`.provenance`; a drill checks the
  robot name only).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .. import configuration as cfg
from ..cell.execution import PlanExecution
from ..errors import InputError
from ..planning.plans import PlanStep
from ..robot import RobotModel
from .provenance import Check, Refusal, refusal


@dataclass
class PlanAdmission:
    """The cell's robot, when the node started [ns, its clock], and the plans it took."""

    robot_name: str
    started_ns: int
    latched_on_start: bool = False  # also auto-execute a plan stamped before the start
    drill: bool = False  # drill_accept_unverified_plans: no planner needs to vouch
    taken: dict[str, PlanExecution] = field(default_factory=dict)

    def not_startable(self, plan_id: str, duplicate: str | None = None, stopping: str | None = None) -> str | None:
        """Why no plan of this id can start now (taken before, a ``duplicate`` node, ``stopping``), or None."""
        if plan_id in self.taken:
            return f"this cell took it before ({self.taken[plan_id].message}); a plan is executed at most once"
        if duplicate:
            return f"{duplicate} (both would execute it)"
        return stopping

    def not_auto_executed(self, plan_id: str, stamp_ns: int) -> str | None:
        """Why a plan from the topic, stamped ``stamp_ns`` [ns], is not executed on its own, or None."""
        if not plan_id:
            return "it has no plan_id (a plan without an identity could run twice); execute it through the action"
        age = (self.started_ns - stamp_ns) / 1e9
        if age > 0 and not self.latched_on_start:
            return (
                f"it was made {age:.1f} s before this node started (a latched plan of an earlier run) and "
                "execute_latched_on_start is false; execute it through the action if it is wanted"
            )
        return None

    def asks_planner(self, plan_robot: str, plan_id: str) -> bool:
        """Whether the planner's word is needed (the rules before it cannot refuse the plan already)."""
        return not self.drill and bool(plan_id) and plan_robot == self.robot_name

    def provenance(
        self, plan_robot: str, plan_id: str, check: Check | None, max_age: float, unanswered: str = ""
    ) -> Refusal | None:
        """The provenance rule the plan breaks, given the planner's answer (None: ``unanswered``)."""
        return refusal(self.robot_name, plan_robot, plan_id, check, max_age, self.drill, unanswered)

    def take(self, plan_id: str, execution: PlanExecution) -> None:
        """Remember a plan the cell made an execution of (an id-less plan is not remembered)."""
        if plan_id:
            self.taken[plan_id] = execution


def checked_steps(robot: RobotModel, steps: list[PlanStep], success: bool, message: str) -> list[PlanStep]:
    """The steps of a plan as received, checked against the robot (anchors, tension counts, poses
    inside ``frame.bounds``); raises InputError naming the field (``steps[i].cable``, ...)."""
    if not success or not steps:
        raise InputError("plan", f"not a successful plan ({message or 'no steps'})")
    for i, step in enumerate(steps):
        field = f"steps[{i}]"
        cfg.validate(robot, step.configuration, f"{field}.configuration")
        if step.cable is not None:
            cfg.validate(robot, (step.cable,), f"{field}.cable")
        if len(step.tensions) != len(step.configuration):
            raise InputError(f"{field}.tensions", f"{len(step.tensions)} tensions for {len(step.configuration)} cables")
        robot.require_inside(step.pose.position, f"{field}.pose.position")
    return steps
