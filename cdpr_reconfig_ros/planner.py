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
(cable sets at poses), :meth:`Planner.path` (moves) and :meth:`.auto_pose.AutoPose._grid_margins`
(the auto-pose grid). A failed plan carries no steps, only the reason of the first blocking step.
The plan and its steps are :mod:`.plans`.
"""

from __future__ import annotations

import heapq
import time
from dataclasses import replace

import numpy as np

from . import configuration as cfg
from .auto_pose import AutoPose
from .budget import Budget, BudgetExhausted
from .errors import InputError
from .kinematics import Pose
from .motion import PathCheck, check_path, midpoint, path_samples
from .plans import Move, Plan, Reconfigure, Route, same_pose, step_counts, steps_of
from .robot import OBJECTIVES, RobotModel
from .sequence import StateEvaluator, StateInfo, StepSequence, search_many
from .transition import transition_candidates


class Planner:
    """Search state of one planning call: evaluators (one per pose), path checks and searches are
    cached; ``pose_evaluations`` counts the path samples and the auto-pose grid poses
    (:class:`.auto_pose.AutoPose` adds those)."""

    def __init__(self, robot: RobotModel, max_cables: int, objective: str, budget: Budget):
        self.robot, self.max_cables, self.objective, self.budget = robot, max_cables, objective, budget
        self.settings = robot.planner
        self._evaluators: dict[Pose, StateEvaluator] = {}
        self._paths: dict = {}
        self._searches: dict = {}
        self.pose_evaluations = 0  # path samples and auto-pose grid poses

    def evaluator(self, pose: Pose) -> StateEvaluator:
        if pose not in self._evaluators:
            self._evaluators[pose] = StateEvaluator(self.robot, pose, self.objective, budget=self.budget)
        return self._evaluators[pose]

    @property
    def explored(self) -> int:
        return sum(len(e.cache) for e in self._evaluators.values()) + self.pose_evaluations

    def state(self, cables, pose: Pose) -> StateInfo:
        return self.evaluator(pose)([frozenset(cables)])[0]

    def path(self, cables: cfg.Configuration, a: Pose, b: Pose) -> PathCheck:
        key = (frozenset(cables), a, b)
        if key not in self._paths:
            self.budget.charge(path_samples(a, b, self.settings.path_spacing))
            self._paths[key] = check_path(
                self.robot, cfg.canonical(cables), a, b, self.settings.path_spacing, self.objective
            )
            self.pose_evaluations += self._paths[key].samples
        return self._paths[key]

    def search(self, start, goal, pose: Pose, best: bool | None = None) -> StepSequence:
        return self.searches(start, goal, [pose], best)[0]

    def searches(self, start, goal, poses: list[Pose], best: bool | None = None) -> list[StepSequence]:
        """start -> goal at each pose (cached); the new ones run in lockstep (:func:`search_many`)."""
        best = self.objective != "any" if best is None else best
        keys = [(frozenset(start), frozenset(goal), pose, best) for pose in poses]
        new = list(dict.fromkeys(k for k in keys if k not in self._searches))
        found = search_many(
            [self.evaluator(k[2]) for k in new],
            start,
            goal,
            self.max_cables,
            self.settings.one_cable_per_frame_anchor,
            best,
        )
        self._searches.update(zip(new, found, strict=False))
        return [self._searches[k] for k in keys]

    def transitions(self, a, b) -> list[cfg.Configuration]:
        return transition_candidates(
            self.robot, a, b, self.max_cables, self.settings.seed, self.settings.max_transition_candidates
        )

    # -- routes with given reconfiguration poses --------------------------------------------
    def segment(self, ca, ya: Pose, cb, yb: Pose, depth: int) -> tuple[Route | None, list[str]]:
        """Best route from (ca, ya) to (cb, yb), or None with the failure reasons."""
        if same_pose(ya, yb):
            seq = self.search(ca, cb, ya)
            if seq.found:
                return Route([Reconfigure(ya, seq)], seq.bottleneck), []
            return None, [seq.blocked] if seq.blocked else []
        failures: list[str] = []
        best: Route | None = None
        tra = self.transitions(ca, cb)
        options = [("final configuration", cfg.canonical(cb)), ("initial configuration", cfg.canonical(ca))]
        options += [(f"transition configuration {i + 1}/{len(tra)} (Eq. 26)", t) for i, t in enumerate(tra)]
        unique: dict = {}
        for label, moving in options:
            unique.setdefault(frozenset(moving), (label, moving))
        options = list(unique.values())
        movings = [moving for _, moving in options]
        for i in self._best_first(ca, ya, movings, cb, yb, lambda: best):  # noqa: B023 - read late on purpose: the best route so far
            label, moving = options[i]
            route, why = self._via(ca, ya, moving, cb, yb)
            if route is None:
                failures.append(f"moving in the {label} {cfg.format_cables(moving)}: {why}")
                continue
            if moving in tra and frozenset(moving) not in (frozenset(ca), frozenset(cb)):
                route.transitions.append(moving)  # a real transition: neither end's set
            if self.objective == "any":
                return route, []
            if best is None or route.score > best.score:
                best = route
        if best is not None or depth <= 0:
            return best, failures
        return self._split(ca, ya, cb, yb, depth, tra, failures)

    def _best_first(self, ca, ya, movings, cb, yb, best):
        """Indices of the configurations ``movings`` to try, best upper bound of a route's score
        first (ties in the given order), while a bound can beat ``best()``'s score (branch and bound).

        The bound of M is min(margin of C_a at y_a, M at y_a, M at y_b, C_b at y_b) and, once M
        comes to the front, its path check along y_a -> y_b: a path is checked only when it can
        matter. Objective "any" tries every configuration in order.
        """
        if self.objective == "any":
            yield from range(len(movings))
            return
        heap = [(-b, i, False) for i, b in enumerate(self._end_bounds(ca, ya, movings, cb, yb))]
        heapq.heapify(heap)
        while heap:
            negative, i, checked = heapq.heappop(heap)
            bound = -negative
            if best() is not None and bound <= best().score:
                return
            if checked or bound == -np.inf:  # -inf: _via reports why M fails
                yield i
                continue
            heapq.heappush(heap, (-min(bound, self.path(movings[i], ya, yb).bottleneck), i, True))

    def _end_bounds(self, ca, ya, movings, cb, yb) -> list[float]:
        """min(margin C_a at y_a, M at y_a, M at y_b, C_b at y_b) per configuration M (-inf above
        max_cables), the sets at each pose evaluated in one call."""
        fits = [frozenset(m) for m in movings if len(m) <= self.max_cables]
        at_a = dict(zip(fits, self.evaluator(ya)(fits), strict=False))
        at_b = dict(zip(fits, self.evaluator(yb)(fits), strict=False))
        ends = min(self.state(ca, ya).margin, self.state(cb, yb).margin)
        return [min(ends, at_a[m].margin, at_b[m].margin) if m in at_a else -np.inf for m in map(frozenset, movings)]

    def _via(self, ca, ya, moving, cb, yb) -> tuple[Route | None, str | None]:
        if len(moving) > self.max_cables:
            return None, f"{len(moving)} cables exceed max_cables={self.max_cables}"
        path = self.path(moving, ya, yb)
        if not path.ok:
            assert path.first_failure is not None  # not ok: a sample failed
            p = path.first_failure.position
            return None, f"not minimal-stable along the move, first at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m"
        first = self.search(ca, moving, ya)
        if not first.found:
            return None, f"at the initial pose: {first.blocked}"
        second = self.search(moving, cb, yb)
        if not second.found:
            return None, f"at the final pose: {second.blocked}"
        legs = [Reconfigure(ya, first), Move(cfg.canonical(moving), ya, yb, path), Reconfigure(yb, second)]
        return Route(legs, min(first.bottleneck, path.bottleneck, second.bottleneck)), None

    def _split(self, ca, ya, cb, yb, depth, tra, failures):
        mid = midpoint(ya, yb)
        for moving in tra[:3]:
            if not self.state(moving, mid).minimal_stable:
                continue
            left, _ = self.segment(ca, ya, moving, mid, depth - 1)
            right, _ = self.segment(moving, mid, cb, yb, depth - 1) if left else (None, [])
            if left and right:
                route = Route(
                    left.legs + right.legs,
                    min(left.score, right.score),
                    left.transitions + [moving] + right.transitions,
                )
                return route, []
        return None, failures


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
