"""The search state of one planning call (:class:`Planner`): criterion evaluators per pose, path
checks and sequence searches (cached), and the routes between two cable sets at given poses
(Sec. 4.1: move in C_fin or C_init, or via transition configurations, split recursively).
:mod:`.planner` makes the call, :mod:`.auto_pose` chooses the poses on top of it.
"""

from __future__ import annotations

import heapq

import numpy as np

from .. import configuration as cfg
from ..budget import Budget
from ..kinematics import Pose
from ..robot import RobotModel
from .motion import PathCheck, check_path, midpoint, path_samples
from .plans import same_pose
from .routes import Move, Reconfigure, Route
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
