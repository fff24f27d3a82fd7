"""A reconfiguration request against the current state: validated, checked, planned.

The planner node's whole answer, without ROS: a request (goal configuration, optional goal pose,
m_max, auto-pose) is checked in this order, and the first failure is the answer, named by an
error code of ``PlanReconfiguration.srv`` (:class:`.vocabulary.ErrorCode`):

1. ERROR_STATE_NOT_STABLE: the current state, as measured, is not minimal-stable (see
   :mod:`.current_state`; after a fault the message points to ``recover``);
2. ERROR_INVALID_REQUEST naming the field: empty goal, unknown anchor id, duplicate connection,
   a frame anchor used twice (when ``planner.one_cable_per_frame_anchor``), a non-finite goal
   position, a non-unit quaternion, a goal position outside ``frame.bounds``, max_cables smaller
   than the current or the goal set or more than the usable winches (a broken cable's winch and
   a jammed free winch are out of service; max_cables 0 is capped at the usable winches);
3. ERROR_WINCH_FAULT naming the winch: a jammed winch holds its cable and the request moves the
   platform or drops that cable (:mod:`.recovery`, the jam rule);
4. ERROR_GOAL_NOT_STABLE: the goal configuration is not minimal-stable at the goal pose;
5. ERROR_NO_PLAN with the planner's blocking step, or the planning budget's account when it ran
   out (the message names the setting to raise); ERROR_WINCH_FAULT when a state of the plan is
   not minimal-stable with a jammed cable's tension fixed; otherwise ERROR_NONE and the plan
   from the current configuration at the estimated pose.

A ``recover`` request (empty goal) is answered by :func:`.recovery.recover` instead:
ERROR_PLATFORM_LOST, ERROR_NO_PLAN with the reason (also for a held state whose pose the
measured lengths do not determine), or the recovery plan.

A *goal by pose* (an empty goal with a goal pose) skips 4: the planner chooses the final
configuration (:mod:`.goal_pose`); ERROR_NO_PLAN says when no candidate holds the pose (naming
the best one and why it fails) or none is reachable.

:class:`Admission` is the planner's request queue: one request is planned at a time, at most
``depth`` wait, any further one is answered ERROR_BUSY at once with the queue length.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from .. import configuration as cfg
from ..budget import Budget
from ..errors import InputError
from ..kinematics import Pose, unit_quaternion
from ..planning.goal_pose import plan_to_pose
from ..planning.planner import plan
from ..planning.plans import Plan, same_pose
from ..robot import RobotModel
from ..stability.criterion import check
from ..vocabulary import ErrorCode
from .current_state import StateAssessment
from .recovery import CellFaults, cell_faults, pinned_plan, recover


@dataclass(frozen=True)
class Request:
    """What the service receives: goal cables, goal pose (None: the current pose), m_max (0: the
    robot's), auto-pose."""

    goal: cfg.Configuration
    goal_position: tuple[float, ...] | None  # (x, y, z)
    goal_orientation: tuple[float, ...] | None  # (x, y, z, w)
    max_cables: int
    auto_pose: bool
    recover: bool = False  # a recovery plan from the measured state instead (goal empty)


@dataclass(frozen=True)
class Answer:
    """The service's answer: an error code, a message, and the plan when one was made."""

    code: ErrorCode
    message: str
    plan: Plan | None = None

    @property
    def success(self) -> bool:
        return self.code == ErrorCode.NONE


class Admission:
    """The request queue of one planner: ``enter`` admits a request (None) while fewer than
    ``depth`` wait besides the one being planned, else returns the ERROR_BUSY answer; every
    admitted request calls ``leave`` once answered. Used from one thread (the node's executor)."""

    def __init__(self, depth: int):
        self.depth = depth
        self.pending = 0  # admitted and not yet answered: the one being planned and those waiting

    def enter(self) -> Answer | None:
        waiting = max(self.pending - 1, 0)
        if self.pending > self.depth:
            return Answer(
                ErrorCode.BUSY,
                f"the planner is busy: 1 request is being planned and {waiting} wait "
                f"(queue_depth {self.depth}); call again later",
            )
        self.pending += 1
        return None

    def leave(self) -> None:
        self.pending -= 1


def current_pose(assessment: StateAssessment) -> Pose:
    """The estimated pose as a library pose (quaternion x, y, z, w)."""
    return Pose.of_matrix(assessment.estimate.position, assessment.estimate.rotation)


def validate(
    robot: RobotModel, request: Request, current: cfg.Configuration, here: Pose, n_winches: int
) -> tuple[cfg.Configuration, Pose, int]:
    """The goal set, goal pose and m_max of a well-formed request; raises InputError naming the field."""
    if not request.goal and request.goal_position is None:
        raise InputError("goal_configuration", "is empty: name at least one cable, or give a goal pose")
    goal = cfg.validate(robot, request.goal, "goal_configuration") if request.goal else ()
    cfg.require_one_cable_per_frame_anchor(robot, goal, "goal_configuration")
    pose = here if request.goal_position is None else _goal_pose(robot, request.goal_position, request.goal_orientation)
    m_max = request.max_cables or robot.max_cables
    for name, cables in (("current", current), ("goal", goal)):
        if m_max < len(cables):
            raise InputError("max_cables", f"{m_max} is smaller than the {name} configuration's {len(cables)} cables")
    if m_max > n_winches:
        raise InputError("max_cables", f"{m_max} exceeds the {n_winches} winches of the cell")
    return goal, pose, m_max


def _goal_pose(robot: RobotModel, position: tuple[float, ...], orientation) -> Pose:
    robot.require_inside(position, "goal_pose.position")
    return Pose(tuple(float(x) for x in position), unit_quaternion(orientation, "goal_pose.orientation"))


def answer(
    robot: RobotModel,
    request: Request,
    assessment: StateAssessment,
    n_winches: int,
    objective: str | None = None,
    budget: Budget | None = None,
) -> Answer:
    """Check the current state and the request, then plan (see the module doc for the order)."""
    if request.recover:
        return _recovery(robot, request, assessment, n_winches, objective)
    faults = cell_faults(assessment, n_winches)
    if not assessment.minimal_stable:
        hint = ""
        if assessment.faults:
            hint = f" (after {'; '.join(f.describe() for f in assessment.faults)})"
            recoverable = assessment.held and assessment.estimate.observable  # else recover cannot plan either
            hint += "; a recover request plans back into the limits" if recoverable else ""
        return Answer(
            ErrorCode.STATE_NOT_STABLE,
            f"the current state {cfg.format_cables(assessment.cables)} is not "
            f"minimal-stable as measured: {assessment.reason}{hint}",
        )
    here = current_pose(assessment)
    if not request.max_cables:
        request = replace(request, max_cables=min(robot.max_cables, faults.usable_winches))
    try:
        goal, goal_pose, m_max = validate(robot, request, assessment.cables, here, faults.usable_winches)
    except InputError as exc:
        return Answer(ErrorCode.INVALID_REQUEST, str(exc))
    if not goal:
        return _answer_goal_pose(robot, assessment.cables, here, goal_pose, m_max, faults, objective, budget)
    jam = _jam_refusal(faults, goal, goal_pose, here, request.auto_pose)
    if jam:
        return Answer(ErrorCode.WINCH_FAULT, jam)
    at_goal = check(robot, goal, goal_pose.position, goal_pose.orientation)
    if not at_goal.minimal_stable:
        return Answer(
            ErrorCode.GOAL_NOT_STABLE,
            f"the goal configuration {cfg.format_cables(goal)} is not "
            f"minimal-stable at the goal pose: {at_goal.reason}",
        )
    try:
        result = plan(robot, assessment.cables, goal, here, goal_pose, m_max, request.auto_pose, objective, budget)
    except InputError as exc:  # the current state breaks a planner rule (e.g. a frame anchor used twice)
        return Answer(ErrorCode.INVALID_REQUEST, f"cannot plan from the current state: {exc}")
    if not result.success:
        return Answer(ErrorCode.NO_PLAN, result.message, result)
    if faults.jammed:
        pinned, why = pinned_plan(robot, result, faults)
        if pinned is None:
            return Answer(ErrorCode.WINCH_FAULT, f"the plan found cannot keep the jammed cable(s): {why}")
        result = pinned
    return Answer(ErrorCode.NONE, result.message, result)


def _answer_goal_pose(
    robot: RobotModel, current, here: Pose, goal_pose: Pose, m_max, faults: CellFaults, objective, budget
) -> Answer:
    """Goal by pose: the planner chooses the final configuration (:func:`.goal_pose.plan_to_pose`);
    not while a winch is jammed (the chosen route would move or drop its cable)."""
    if faults.jammed_winch:
        winch = min(faults.jammed_winch.values())
        name = next(f.describe() for f in faults.faults if f.winch_id == winch)
        return Answer(
            ErrorCode.WINCH_FAULT,
            f"{name}; a goal by pose is not planned while a winch is jammed: name a goal configuration "
            "that keeps its cable at the current pose, or recover first",
        )
    try:
        result = plan_to_pose(robot, current, here, goal_pose, m_max, objective, budget)
    except InputError as exc:  # the current state breaks a planner rule (e.g. a frame anchor used twice)
        return Answer(ErrorCode.INVALID_REQUEST, f"cannot plan from the current state: {exc}")
    return Answer(ErrorCode.NONE if result.success else ErrorCode.NO_PLAN, result.message, result)


def _jam_refusal(
    faults: CellFaults, goal: cfg.Configuration, goal_pose: Pose, here: Pose, auto_pose: bool
) -> str | None:
    """Why the jam rule forbids the request (a move, or a jammed cable left out of the goal), or None."""
    for cable, winch in sorted(faults.jammed_winch.items()):
        name = next(f.describe() for f in faults.faults if f.winch_id == winch)
        if cable not in goal:
            return f"{name}; the goal must keep its cable (detaching it would ramp a jammed winch to 0 N)"
        if auto_pose or not same_pose(goal_pose, here):
            return (
                f"{name}; its tension would change along a move: only reconfigurations at the current pose are planned"
            )
    return None


def _recovery(
    robot: RobotModel, request: Request, assessment: StateAssessment, n_winches: int, objective: str | None
) -> Answer:
    if request.goal:
        return Answer(
            ErrorCode.INVALID_REQUEST,
            "goal_configuration: must be empty in a recover request (the recovery chooses the set)",
        )
    result = recover(robot, assessment, n_winches, objective)
    return Answer(result.code, result.message, result.plan)
