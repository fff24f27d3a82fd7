"""Reconfiguration planner (Sec. 4, Eqs. 18-26, Fig. 3): from C_init at y_init to C_fin at y_fin.

A plan alternates *reconfigurations* at a pose (one cable per step, :mod:`.sequence`) and
*moves* in a fixed configuration along a straight path (:mod:`.motion`). With the given poses
(the paper's setting) the planner tries, for the configuration M in which the platform moves from
y_init to y_fin (Eqs. 20-21):

1. M = C_fin: reconfigure everything at y_init, then move (the workspaces overlap, Eq. 19 false);
2. M = C_init: move first, reconfigure at y_fin;
3. M = C_tra from the Eq. (26) heuristic and its tie-break variants (Sec. 4.2.1).

Objective "any" takes the first plan; a margin objective keeps the plan whose weakest state
(along sequences and sampled paths) has the largest margin, by branch and bound: candidates in
order of an upper bound from their end states, a path checked only once its candidate leads, the
search stopped once no bound beats the best route. When none works the path is split at
its midpoint with a further transition configuration there (recursion of Sec. 4.1), up to
``max_transition_depth``. ``auto_pose`` instead chooses the reconfiguration poses on a grid around
the straight path (the paper's future work), adding moves in C_init and C_fin to reach them;
grid margins are cached per cable set, candidate poses searched in lockstep waves (:mod:`.auto_pose`).
The planner evaluates the criterion in three places only: :func:`.sequence.evaluate_many`
(cable sets at poses), :meth:`search.Planner.path` (moves) and :meth:`.auto_pose.AutoPose._grid_margins`
(the auto-pose grid). A failed plan carries no steps, only the reason of the first blocking step.
The plan and its steps are :mod:`.plans`.
"""

from __future__ import annotations

import time
from dataclasses import replace

from .. import configuration as cfg
from ..budget import Budget, BudgetExhausted
from ..errors import InputError
from ..kinematics import Pose
from ..robot import OBJECTIVES, RobotModel
from .auto_pose import AutoPose
from .plans import Plan, step_counts
from .routes import steps_of
from .search import Planner


def _checked_request(
    robot: RobotModel, initial, final, initial_pose: Pose, final_pose: Pose, max_cables, objective
) -> tuple[cfg.Configuration, cfg.Configuration, int, str]:
    """Validated (initial, final, m_max, objective); InputError for malformed input."""
    initial = cfg.validate(robot, initial, "initial")
    final = cfg.validate(robot, final, "final")
    for name, cables in (("initial", initial), ("final", final)):
        cfg.require_one_cable_per_frame_anchor(robot, cables, name)
    for name, pose in (("initial_pose", initial_pose), ("final_pose", final_pose)):
        robot.require_inside(pose.position, name)
    m_max = robot.max_cables if max_cables in (None, 0) else max_cables
    if isinstance(m_max, bool) or not isinstance(m_max, int) or m_max < 1:
        raise InputError("max_cables", f"must be an integer >= 1, got {max_cables!r}")
    objective = objective or robot.planner.objective
    if objective not in OBJECTIVES:
        raise InputError("objective", f"must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    return initial, final, m_max, objective


class Attempt:
    """One planning call: the checked request (InputError for malformed input), its
    :class:`Planner` and clock; builds the call's :class:`.plans.Plan` answers."""

    def __init__(
        self, robot: RobotModel, initial, final, initial_pose, final_pose, max_cables, objective, budget, auto_pose
    ):
        self.t0 = time.perf_counter()
        self.initial, self.final, m_max, objective = _checked_request(
            robot, initial, final, initial_pose, final_pose, max_cables, objective
        )
        self.planner = Planner(robot, m_max, objective, budget or Budget.of(robot.planner))
        self.base = Plan(False, "", m_max, self.initial, self.final, initial_pose, final_pose, objective, auto_pose)

    def failed(self, message: str) -> Plan:
        return self.answer(message=message)

    def succeeded(self, steps, message: str, **fields) -> Plan:
        return self.answer(success=True, message=message, steps=tuple(steps), **fields)

    def answer(self, **fields) -> Plan:
        return replace(
            self.base,
            states_explored=self.planner.explored,
            planning_time_s=time.perf_counter() - self.t0,
            **fields,
        )


def plan(
    robot: RobotModel,
    initial,
    final,
    initial_pose: Pose,
    final_pose: Pose,
    max_cables: int | None = None,
    auto_pose: bool = False,
    objective: str | None = None,
    budget: Budget | None = None,
) -> Plan:
    """Plan C_init at ``initial_pose`` -> C_fin at ``final_pose`` (the reconfiguration poses).

    Raises InputError for malformed input (unknown or non-integer anchors, duplicates, a frame
    anchor used twice while ``one_cable_per_frame_anchor`` is on, a pose outside the frame box, bad
    max_cables or objective); a request that is well formed but has no plan, or exhausts the
    ``budget`` (default: the robot's planner.budget_s / budget_evaluations), returns ``success=False``.
    """
    run = Attempt(robot, initial, final, initial_pose, final_pose, max_cables, objective, budget, auto_pose)
    planner, initial, final = run.planner, run.initial, run.final
    try:
        blocked = ends_failure(planner, (("initial", initial, initial_pose), ("final", final, final_pose)))
        if blocked:
            return run.failed(blocked)
        route, failures = _search(planner, initial, final, initial_pose, final_pose, auto_pose)
    except BudgetExhausted as exc:
        differ = len(set(initial) ^ set(final))
        return run.failed(exc.budget.message(exc, f" (C_init and C_fin differ by {differ} cables)"))
    if route is None:
        shown = failures[:3] + ([f"... and {len(failures) - 3} more options fail"] if len(failures) > 3 else [])
        return run.failed("no stable reconfiguration sequence: " + "; ".join(shown))
    steps = steps_of(planner.state(initial, initial_pose), initial_pose, route.legs)
    n_cable, n_move = step_counts(steps)
    return run.succeeded(
        steps,
        f"{n_cable} cable steps, {n_move} moves, {len(route.transitions)} transition configuration(s)",
        transitions=tuple(route.transitions),
        bottleneck=route.score,
    )


def ends_failure(planner: Planner, ends) -> str | None:
    """Why no plan can start or end at the (name, cables, pose) ``ends`` (too many cables, an end not
    minimal-stable), or None."""
    for name, cables, _ in ends:
        if len(cables) > planner.max_cables:
            return f"the {name} configuration has {len(cables)} cables, more than max_cables={planner.max_cables}"
    for name, cables, pose in ends:
        if not planner.state(cables, pose).minimal_stable:
            reason = planner.evaluator(pose).reason(frozenset(cables))
            return f"the {name} configuration is not minimal-stable at the {name} pose: {reason}"
    return None


def _search(planner: Planner, initial, final, initial_pose: Pose, final_pose: Pose, auto_pose: bool):
    """(route or None, failure reasons) between two minimal-stable ends."""
    if auto_pose:
        return AutoPose(planner, initial_pose, final_pose).route(initial, final)
    return planner.segment(initial, initial_pose, final, final_pose, planner.settings.max_transition_depth)
