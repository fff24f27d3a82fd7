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
grid margins are cached per cable set, candidate poses searched in lockstep waves.
The planner evaluates the criterion in three places only: :func:`.sequence.evaluate_many`
(cable sets at poses), :meth:`_Planner.path` (moves) and :meth:`_Planner._grid_margins` (the
auto-pose grid). A failed plan carries no steps, only the reason of the first blocking step.
"""

from __future__ import annotations

import heapq
import itertools
import time
from dataclasses import dataclass, field, replace

import numpy as np

from . import configuration as cfg
from .budget import CHUNK, Budget, BudgetExhausted
from .criterion import CLASSES, evaluate_pairs
from .errors import InputError
from .kinematics import Pose
from .motion import PathCheck, check_path, midpoint, path_samples
from .robot import OBJECTIVES, RobotModel
from .sequence import StateEvaluator, StateInfo, StepSequence, next_states, search_many
from .transition import transition_candidates

START, ATTACH, DETACH, MOVE = "start", "attach", "detach", "move"
SAME_POSE = 1e-9  # m / quaternion component


@dataclass(frozen=True)
class PlanStep:
    """One step; ``configuration`` is the set after the step (canonical order) at ``pose``."""

    action: str
    cable: cfg.Cable | None
    pose: Pose
    configuration: cfg.Configuration
    tensions: tuple[float, ...]  # N, order of ``configuration``; the ones that were checked
    classification: str
    min_eigenvalue: float
    tension_margin: float  # N
    path_samples: int = 0  # moves: poses checked along the straight path (<= path_spacing apart)

    def to_dict(self) -> dict:
        return {
            "action": self.action,
            "cable": None if self.cable is None else list(self.cable),
            "position": list(self.pose.position),
            "orientation": list(self.pose.orientation),
            "configuration": [list(c) for c in self.configuration],
            "tensions": list(self.tensions),
            "classification": self.classification,
            "min_eigenvalue": self.min_eigenvalue,
            "tension_margin": self.tension_margin,
            "path_checked": self.action == MOVE,
            "path_samples": self.path_samples,
        }


@dataclass(frozen=True)
class Plan:
    success: bool
    message: str
    max_cables: int
    initial: cfg.Configuration
    final: cfg.Configuration
    initial_pose: Pose
    final_pose: Pose
    objective: str
    auto_pose: bool
    transitions: tuple[cfg.Configuration, ...] = ()
    steps: tuple[PlanStep, ...] = ()
    bottleneck: float | None = None  # weakest margin of the plan (objective's unit)
    states_explored: int = 0
    planning_time_s: float = 0.0

    def to_dict(self) -> dict:
        """The JSON object of ``cdpr-reconfig plan`` (docs/contract.md)."""
        return {
            "success": self.success,
            "message": self.message,
            "max_cables": self.max_cables,
            "initial": [list(c) for c in self.initial],
            "final": [list(c) for c in self.final],
            "initial_position": list(self.initial_pose.position),
            "final_position": list(self.final_pose.position),
            "objective": self.objective,
            "auto_pose": self.auto_pose,
            "transitions": [[list(c) for c in t] for t in self.transitions],
            "bottleneck": self.bottleneck,
            "states_explored": self.states_explored,
            "planning_time_s": self.planning_time_s,
            "steps": [s.to_dict() for s in self.steps],
        }


@dataclass(frozen=True)
class _Reconfigure:
    pose: Pose
    sequence: StepSequence


@dataclass(frozen=True)
class _Move:
    cables: cfg.Configuration
    start: Pose
    end: Pose
    path: PathCheck


@dataclass
class _Route:
    legs: list
    score: float
    transitions: list = field(default_factory=list)


def _same(a: Pose, b: Pose) -> bool:
    return np.allclose(a.position, b.position, atol=SAME_POSE) and np.allclose(
        a.orientation, b.orientation, atol=SAME_POSE
    )


class _Planner:
    """Search state of one planning call: evaluators (one per pose) and path checks are cached."""

    def __init__(self, robot: RobotModel, max_cables: int, objective: str, budget: Budget):
        self.robot, self.max_cables, self.objective, self.budget = robot, max_cables, objective, budget
        self.settings = robot.planner
        self._evaluators: dict[Pose, StateEvaluator] = {}
        self._paths: dict = {}
        self._searches: dict = {}
        self._grid_cache: dict = {}  # (set, orientation) -> margins (n,) on the auto-pose grid, NaN: not yet
        self.grid = np.zeros((0, 3))  # auto-pose candidate positions [m]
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
    def segment(self, ca, ya: Pose, cb, yb: Pose, depth: int) -> tuple[_Route | None, list[str]]:
        """Best route from (ca, ya) to (cb, yb), or None with the failure reasons."""
        if _same(ya, yb):
            seq = self.search(ca, cb, ya)
            return (_Route([_Reconfigure(ya, seq)], seq.bottleneck), []) if seq.found else (None, [seq.blocked])
        failures: list[str] = []
        best: _Route | None = None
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

    def _via(self, ca, ya, moving, cb, yb) -> tuple[_Route | None, str | None]:
        if len(moving) > self.max_cables:
            return None, f"{len(moving)} cables exceed max_cables={self.max_cables}"
        path = self.path(moving, ya, yb)
        if not path.ok:
            p = path.first_failure.position
            return None, f"not minimal-stable along the move, first at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m"
        first = self.search(ca, moving, ya)
        if not first.found:
            return None, f"at the initial pose: {first.blocked}"
        second = self.search(moving, cb, yb)
        if not second.found:
            return None, f"at the final pose: {second.blocked}"
        legs = [_Reconfigure(ya, first), _Move(cfg.canonical(moving), ya, yb, path), _Reconfigure(yb, second)]
        return _Route(legs, min(first.bottleneck, path.bottleneck, second.bottleneck)), None

    def _split(self, ca, ya, cb, yb, depth, tra, failures):
        mid = midpoint(ya, yb)
        for moving in tra[:3]:
            if not self.state(moving, mid).minimal_stable:
                continue
            left, _ = self.segment(ca, ya, moving, mid, depth - 1)
            right, _ = self.segment(moving, mid, cb, yb, depth - 1) if left else (None, [])
            if left and right:
                route = _Route(
                    left.legs + right.legs,
                    min(left.score, right.score),
                    left.transitions + [moving] + right.transitions,
                )
                return route, []
        return None, failures

    # -- automatic reconfiguration poses ------------------------------------------------------
    def auto(self, ca, ya: Pose, cb, yb: Pose) -> tuple[_Route | None, list[str]]:
        """Reconfiguration poses chosen on a grid around the straight path (auto-pose); with the
        same set at both ends the direct move comes first (a detour only when it fails)."""
        if frozenset(ca) == frozenset(cb):
            route, _ = self.segment(ca, ya, cb, yb, 0)
            if route is not None:
                return route, []
        self.grid = self._grid(ya, yb)
        failures = []
        options = [("final configuration (one reconfiguration pose)", None)]
        options += [(f"transition configuration {cfg.format_cables(t)}", t) for t in self.transitions(ca, cb)]
        for label, moving in options:
            route = self._auto_via(ca, ya, moving, cb, yb)
            if route is not None:
                return route, []
            failures.append(f"no reconfiguration poses found for the {label}")
        return None, failures

    def _auto_via(self, ca, ya, moving, cb, yb) -> _Route | None:
        """Best route with reconfiguration poses from the grid; ``moving`` None: one pose for all.

        Pose pairs are tried by their bound from the sequences and the moves in C_a and C_b (all
        known from choosing the poses), so the move in ``moving`` between them is checked only
        while a pair can beat the best route (objective "any": in order, the first route wins).
        """
        keep, tries = self.settings.auto_pose_keep, self.settings.auto_pose_candidates
        if moving is None:
            pairs = [(y, y) for y in self._reconfiguration_poses(ya.orientation, ca, cb, ya, None, keep, tries)]
        else:
            firsts = self._reconfiguration_poses(ya.orientation, ca, moving, ya, None, keep, tries)
            seconds = self._reconfiguration_poses(yb.orientation, moving, cb, None, yb, keep, tries)
            pairs = [(y1, y2) for y1 in firsts for y2 in seconds]
        routes = [self._auto_route(ca, ya, moving, cb, yb, y1, y2) for y1, y2 in pairs]
        order = list(range(len(routes)))
        if self.objective != "any":
            order.sort(key=lambda i: -routes[i].score)
        best = None
        for i in order:
            route = routes[i]
            if best is not None and route.score <= best.score:
                break
            if moving is not None:
                y1, y2 = pairs[i]
                middle = self.path(moving, y1, y2)
                if not middle.ok:
                    continue
                route.legs[2:2] = [_Move(cfg.canonical(moving), y1, y2, middle)]
                route.score = min(route.score, middle.bottleneck)
            if self.objective == "any":
                return route
            if best is None or route.score > best.score:
                best = route
        return best

    def _auto_route(self, ca, ya, moving, cb, yb, y1, y2) -> _Route:
        """The route C_a: y_a -> y1, reconfigure to ``moving`` (or C_b), [at y2 to C_b], C_b: y2 -> y_b,
        without the move y1 -> y2 (added by the caller); its score so far."""
        lead, tail = self.path(ca, ya, y1), self.path(cb, y2, yb)
        first = self.search(ca, cb if moving is None else moving, y1)
        legs = [_Move(cfg.canonical(ca), ya, y1, lead), _Reconfigure(y1, first)]
        scores = [lead.bottleneck, first.bottleneck, tail.bottleneck]
        if moving is not None:
            second = self.search(moving, cb, y2)
            legs.append(_Reconfigure(y2, second))
            scores.append(second.bottleneck)
        legs.append(_Move(cfg.canonical(cb), y2, yb, tail))
        return _Route(legs, min(scores), [] if moving is None else [cfg.canonical(moving)])

    def _reconfiguration_poses(self, orientation, start, goal, come_from, go_to, keep, tries) -> list[Pose]:
        """Up to ``keep`` grid poses (best margins of start and goal first, ``tries`` at most) where
        start -> goal has a sequence and the platform can come from / go to the given pose in
        start / goal. The searches run in waves in lockstep, the first of ``keep`` poses, each
        further one twice as large (failing searches are common near symmetric poses); the poses
        found are the first ones in rank order."""
        reachable = (
            y
            for y in self._ranked(orientation, start, goal, tries)
            if (come_from is None or self.path(start, come_from, y).ok)
            and (go_to is None or self.path(goal, y, go_to).ok)
        )
        found: list[Pose] = []
        size = keep
        while len(found) < keep and (wave := list(itertools.islice(reachable, size))):
            found += [y for y, seq in zip(wave, self.searches(start, goal, wave, best=True), strict=False) if seq.found]
            size *= 2
        return found[:keep]

    def _grid(self, ya: Pose, yb: Pose) -> np.ndarray:
        """Candidate positions (n, 3) [m]: a lattice within auto_pose_radius of the straight path,
        inside the frame box, plus both end positions."""
        s = self.settings
        p0, p1 = np.asarray(ya.position), np.asarray(yb.position)
        lo, hi = np.minimum(p0, p1) - s.auto_pose_radius, np.maximum(p0, p1) + s.auto_pose_radius
        ticks = [np.arange(lo[k], hi[k] + 1e-12, s.auto_pose_spacing) for k in range(3)]
        pts = np.stack(np.meshgrid(*ticks, indexing="ij"), axis=-1).reshape(-1, 3)
        d = p1 - p0
        t = np.clip(((pts - p0) @ d) / max(d @ d, 1e-12), 0.0, 1.0)
        near = np.linalg.norm(pts - (p0 + t[:, None] * d), axis=1) <= s.auto_pose_radius + 1e-9
        inside = np.all((pts > self.robot.bounds_min) & (pts < self.robot.bounds_max), axis=1)
        return np.vstack([p0, p1, pts[near & inside]])

    def _ranked(self, orientation, start, goal, keep: int) -> list[Pose]:
        """Up to ``keep`` grid poses by the weakest of: the margins of start and goal, and the best
        first step start -> goal (symmetric poses where every first step fails rank last)."""
        steps = next_states(
            frozenset(start), frozenset(goal), self.max_cables, self.settings.one_cable_per_frame_anchor
        )
        idx = np.arange(len(self.grid))
        score = self._grid_margins([start, goal], orientation, idx).min(axis=0)
        idx, score = idx[score > -np.inf], score[score > -np.inf]  # the workspace intersection
        if steps and len(idx):
            score = np.minimum(score, self._grid_margins([k for _, _, k in steps], orientation, idx).max(axis=0))
        order = [i for i in np.argsort(-score, kind="stable") if score[i] > -np.inf][:keep]
        return [Pose.of(self.grid[idx[i]], orientation) for i in order]

    def _grid_margins(self, sets, orientation, idx: np.ndarray) -> np.ndarray:
        """Margins (len(sets), len(idx)) of cable sets at the grid positions ``idx``; every
        (set, position) is evaluated once per plan, the missing pairs in one criterion call per
        CHUNK, the budget charged before each."""
        keys = [(frozenset(c), tuple(orientation)) for c in sets]
        missing = []
        for key in dict.fromkeys(keys):
            known = self._grid_cache.setdefault(key, np.full(len(self.grid), np.nan))
            missing += [(key, j) for j in idx[np.isnan(known[idx])]]
        for start in range(0, len(missing), CHUNK):  # chunks: the budget is charged between them
            part = missing[start : start + CHUNK]
            self.budget.charge(len(part))
            unique = list(dict.fromkeys(key for key, _ in part))
            which = [unique.index(key) for key, _ in part]
            batch = evaluate_pairs(
                self.robot, [cfg.canonical(k[0]) for k in unique], which, self.grid[[j for _, j in part]], orientation
            )
            self.pose_evaluations += len(part)
            for (key, j), margin in zip(part, batch.margin(self.objective), strict=False):
                self._grid_cache[key][j] = margin
        return np.array([self._grid_cache[key][idx] for key in keys])


def _info_step(action, cable, pose: Pose, info: StateInfo, samples: int = 0) -> PlanStep:
    return PlanStep(
        action,
        cable,
        pose,
        info.cables,
        info.tensions,
        info.classification,
        info.min_eigenvalue,
        info.tension_margin,
        samples,
    )


def _steps(planner: _Planner, initial, initial_pose: Pose, legs: list) -> list[PlanStep]:
    """Expand a route into steps, each with the tensions for which it was checked."""
    steps = [_info_step(START, None, initial_pose, planner.state(initial, initial_pose))]
    for leg in legs:
        if isinstance(leg, _Move):
            if _same(leg.start, leg.end):
                continue
            b = leg.path.batch  # the move's last sample is its end pose
            steps.append(
                PlanStep(
                    MOVE,
                    None,
                    leg.end,
                    leg.cables,
                    tuple(float(x) for x in b.tensions[-1]),
                    CLASSES[b.code[-1]],
                    float(b.min_eigenvalue[-1]),
                    float(b.tension_margin[-1]),
                    leg.path.samples,
                )
            )
            continue
        states = leg.sequence.states
        for before, after in zip(states, states[1:], strict=False):
            added, removed = set(after.cables) - set(before.cables), set(before.cables) - set(after.cables)
            action, (cable,) = (ATTACH, added) if added else (DETACH, removed)
            steps.append(_info_step(action, cable, leg.pose, after))
    return steps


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
    t0 = time.perf_counter()
    initial, final, m_max, objective = _checked_request(
        robot, initial, final, initial_pose, final_pose, max_cables, objective
    )
    budget = budget or Budget.of(robot.planner)
    planner = _Planner(robot, m_max, objective, budget)
    base = Plan(False, "", m_max, initial, final, initial_pose, final_pose, objective, auto_pose)

    def failed(message: str) -> Plan:
        return replace(
            base, message=message, states_explored=planner.explored, planning_time_s=time.perf_counter() - t0
        )

    try:
        blocked = _ends_failure(planner, initial, final, initial_pose, final_pose)
        if blocked:
            return failed(blocked)
        route, failures = _search(planner, initial, final, initial_pose, final_pose, auto_pose)
    except BudgetExhausted as exc:
        differ = len(set(initial) ^ set(final))
        return failed(exc.budget.message(exc, f" (C_init and C_fin differ by {differ} cables)"))
    if route is None:
        shown = failures[:3] + ([f"... and {len(failures) - 3} more options fail"] if len(failures) > 3 else [])
        return failed("no stable reconfiguration sequence: " + "; ".join(shown))
    steps = _steps(planner, initial, initial_pose, route.legs)
    n_cable = sum(s.action in (ATTACH, DETACH) for s in steps)
    n_move = sum(s.action == MOVE for s in steps)
    return replace(
        base,
        success=True,
        message=f"{n_cable} cable steps, {n_move} moves, {len(route.transitions)} transition configuration(s)",
        transitions=tuple(route.transitions),
        steps=tuple(steps),
        bottleneck=route.score,
        states_explored=planner.explored,
        planning_time_s=time.perf_counter() - t0,
    )


def _ends_failure(planner: _Planner, initial, final, initial_pose: Pose, final_pose: Pose) -> str | None:
    """Why no plan can start or end (too many cables, an end not minimal-stable), or None."""
    ends = (("initial", initial, initial_pose), ("final", final, final_pose))
    for name, cables, _ in ends:
        if len(cables) > planner.max_cables:
            return f"the {name} configuration has {len(cables)} cables, more than max_cables={planner.max_cables}"
    for name, cables, pose in ends:
        if not planner.state(cables, pose).minimal_stable:
            reason = planner.evaluator(pose).reason(frozenset(cables))
            return f"the {name} configuration is not minimal-stable at the {name} pose: {reason}"
    return None


def _search(planner: _Planner, initial, final, initial_pose: Pose, final_pose: Pose, auto_pose: bool):
    """(route or None, failure reasons) between two minimal-stable ends."""
    if auto_pose:
        return planner.auto(initial, initial_pose, final, final_pose)
    return planner.segment(initial, initial_pose, final, final_pose, planner.settings.max_transition_depth)
