"""Goal given as a pose: the planner chooses the final configuration, chaining reconfigurations.

**Candidates** (:func:`candidates`) are generated, never enumerated (20 frame anchors and 8
platform anchors allow about 5e9 assignments). Each of 24 *templates* gives every platform
anchor a wanted cable direction: its offset from the centre of mass at the goal pose, mirrored
by a sign pattern per axis (8 patterns: crossed or parallel cables in x, y and z), the vertical
part weighted 0.5, 1 or 2. One greedy assignment per template (each platform anchor once, each
frame anchor at most once, the pair whose direction fits best first) gives a set. The template
sets, the current configuration and the known configurations passed in seed a local search: for
``LOCAL_ROUNDS`` rounds the ``LOCAL_BEAM`` best sets (margin, then tension margin at the goal)
and the ``NEAR_BEAM`` best of those descending from the seeds (few cable changes: cheap to
reach) are expanded by moving one cable to an unused frame anchor. With ``max_cables`` below the
number of platform anchors, every subset of that size of the seeds is a candidate. All are
evaluated at the goal pose in batched criterion calls (about 600-1,400 per pose). The generator
misses sets with more cables than platform anchors (two cables on one platform anchor) and
assignments more than ``LOCAL_ROUNDS`` swaps away from every template.

**Ranking.** Holding candidates are tried in this order: the *good* ones (margin at least
``GOOD`` of the best) with the fewest cable changes from the current set first, then the rest by
margin; at most ``TRIES`` per station, each within ``ATTEMPT_S`` s. After the first route,
further ones are tried for ``IMPROVE_S`` s while their bound (the weaker of the start's and
their margin at the goal) beats the best route (objective "any": the first route). Routes
compare by the weakest state's margin (objective's unit, larger first), then the number of
cable steps, then moves.

**Routes** come from one :class:`.search.Planner` (its caches and budget) for the whole call:
the given poses first (:meth:`.search.Planner.segment`, Eq. 26 transition configurations
included), then reconfiguration poses on a grid (:class:`.auto_pose.AutoPose`). When no
candidate is reachable the path is **chained** through stations: waypoints on the straight
path to the goal, ``HOP`` m apart, farthest first; a station is a waypoint with a holding
candidate reachable from the current station, and the search goes on from there (at most
``MAX_STATIONS``). The plan's legs are the routes' legs, expanded as every plan's
(:func:`.routes.steps_of`): each state and move is checked as in any plan.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from .. import configuration as cfg
from ..budget import Budget, BudgetExhausted
from ..kinematics import Pose, quaternion_to_matrix
from ..robot import RobotModel
from .auto_pose import AutoPose
from .motion import along
from .planner import Attempt, ends_failure
from .plans import ATTACH, DETACH, Plan, PlanStep, same_pose, step_counts
from .routes import Move, Reconfigure, Route, steps_of
from .search import Planner
from .sequence import StateInfo

VERTICAL_WEIGHTS = (0.5, 1.0, 2.0)  # weight of the vertical part of a template direction
LOCAL_ROUNDS = 3  # rounds of one-cable swaps from the best sets
LOCAL_BEAM = 4  # best sets expanded per round
NEAR_BEAM = 2  # best sets expanded per round among the seeds and the sets swapped from them
TRIES = 8  # holding candidates tried per station
GOOD = 0.5  # fraction of the best margin that makes a holding candidate "good" (tried by fewest changes)
ATTEMPT_S = 1.5  # s of wall time for one candidate's route
IMPROVE_S = 0.5  # s spent looking for a better route after the first one
HOP = 1.0  # m between waypoints of a chain
MAX_STATIONS = 3  # intermediate stations of a chain


@dataclass(frozen=True)
class Candidate:
    """A generated configuration and its criterion at the goal pose."""

    cables: cfg.Configuration
    info: StateInfo

    @property
    def holds(self) -> bool:
        return self.info.minimal_stable


def template_sets(robot: RobotModel, pose: Pose) -> list[cfg.Configuration]:
    """One assignment platform anchor -> frame anchor per template (see the module doc), distinct."""
    rotation = quaternion_to_matrix(pose.orientation)
    offsets = (robot.platform_anchors - robot.center_of_mass) @ rotation.T
    at = np.asarray(pose.position) + robot.platform_anchors @ rotation.T
    towards = robot.frame_anchors[None, :, :] - at[:, None, :]  # (platform, frame, 3)
    towards /= np.maximum(np.linalg.norm(towards, axis=2, keepdims=True), 1e-12)
    found: dict = {}
    for signs in itertools.product((1.0, -1.0), repeat=3):
        for h in VERTICAL_WEIGHTS:
            wanted = offsets * np.array(signs) * np.array([1.0, 1.0, h])
            wanted /= np.maximum(np.linalg.norm(wanted, axis=1, keepdims=True), 1e-12)
            found.setdefault(_assign(robot, np.einsum("pfk,pk->pf", towards, wanted)), None)
    return list(found)


def _assign(robot: RobotModel, fit: np.ndarray) -> cfg.Configuration:
    """Greedy assignment by ``fit`` (platform, frame): the best-fitting free pair first, each
    platform anchor once, each frame anchor once."""
    chosen: list = []
    platforms, frames = set(), set()
    for flat in np.argsort(-fit, axis=None, kind="stable"):
        p, f = divmod(int(flat), fit.shape[1])
        if p in platforms or f in frames:
            continue
        chosen.append((robot.frame_ids[f], robot.platform_ids[p]))
        platforms.add(p)
        frames.add(f)
        if len(platforms) == fit.shape[0] or len(frames) == fit.shape[1]:
            break
    return cfg.canonical(chosen)


def swaps(robot: RobotModel, cables: cfg.Configuration) -> list[frozenset]:
    """Every set that moves one cable of ``cables`` to a frame anchor it does not use."""
    used = {a for a, _ in cables}
    free = [a for a in robot.frame_ids if a not in used]
    return [frozenset(cables) - {c} | {(a, c[1])} for c in cables for a in free]


def candidates(planner: Planner, pose: Pose, seeds=()) -> list[Candidate]:
    """Generated configurations of at most max_cables cables at ``pose``, holding ones first, by
    margin (then tension margin); ``seeds``: sets to start the local search from as well."""
    robot, m_max = planner.robot, planner.max_cables
    evaluate = planner.evaluator(pose)
    pool = [frozenset(s) for s in template_sets(robot, pose)] + [frozenset(s) for s in seeds]
    size = min(m_max, len(robot.platform_ids))
    pool = [frozenset(sub) for s in pool for sub in itertools.combinations(sorted(s), min(size, len(s)))]
    known: dict = dict(zip(pool, evaluate(pool), strict=True))

    def rank(s):
        info = known[s]
        return (info.margin, info.tension_margin)

    near = {frozenset(s) for s in seeds}  # the seeds and the sets swapped from them: few changes
    for _ in range(LOCAL_ROUNDS):
        beam = sorted(known, key=rank, reverse=True)[:LOCAL_BEAM]
        beam += sorted(near & known.keys(), key=rank, reverse=True)[:NEAR_BEAM]
        new = list(dict.fromkeys(n for s in beam for n in swaps(robot, cfg.canonical(s)) if n not in known))
        near |= {n for s in beam if s in near for n in swaps(robot, cfg.canonical(s))}
        known.update(zip(new, evaluate(new), strict=True))
    order = sorted(known, key=lambda s: (rank(s), cfg.canonical(s)), reverse=True)
    return [Candidate(cfg.canonical(s), known[s]) for s in order]


def reconfigurations(steps: tuple[PlanStep, ...] | list[PlanStep]) -> int:
    """Runs of cable steps at one pose (a MOVE ends a run)."""
    runs, inside = 0, False
    for step in steps:
        cable = step.action in (ATTACH, DETACH)
        runs += cable and not inside
        inside = cable
    return runs


@dataclass
class _Station:
    cables: cfg.Configuration
    pose: Pose


def _route(planner: Planner, a: _Station, b: _Station) -> tuple[Route | None, bool, str | None]:
    """(route a -> b or None, whether auto-pose chose its poses, why not): given poses first."""
    route, failures = planner.segment(a.cables, a.pose, b.cables, b.pose, planner.settings.max_transition_depth)
    if route is not None:
        return route, False, None
    if same_pose(a.pose, b.pose):
        return None, False, failures[0] if failures else None
    route, more = AutoPose(planner, a.pose, b.pose).route(a.cables, b.cables)
    return route, route is not None, None if route else next(iter(failures + more), None)


def _counts(route: Route) -> tuple[int, int]:
    """(cable steps, moves) of a route."""
    cable = sum(len(leg.sequence.states) - 1 for leg in route.legs if isinstance(leg, Reconfigure))
    moves = sum(1 for leg in route.legs if isinstance(leg, Move) and not same_pose(leg.start, leg.end))
    return cable, moves


def _better(x: Route, y: Route | None) -> bool:
    """Is ``x`` better than ``y``: weakest margin, then fewer cable steps, then fewer moves."""
    if y is None:
        return True
    return (-x.score, *_counts(x)) < (-y.score, *_counts(y))


def _attempts(holding: list[Candidate], current: cfg.Configuration) -> list[Candidate]:
    """The order of trying: among the *good* holding candidates (margin at least GOOD of the best
    one's) the fewest cable changes from ``current`` first (their searches are the cheapest:
    2^|C delta C'| sets at most), then by margin; at most TRIES."""
    top = holding[0].info.margin

    def key(c: Candidate):
        good = c.info.margin >= GOOD * top
        return (not good, len(set(c.cables) ^ set(current)) if good else 0, -c.info.margin)

    return sorted(holding, key=key)[:TRIES]


def _attempt(planner: Planner, a: _Station, b: _Station):
    """:func:`_route` within ATTEMPT_S s of the budget's wall time: one costly search cannot take
    the whole call; the budget's own limits still end the call (BudgetExhausted)."""
    budget = planner.budget
    whole = budget.seconds
    budget.seconds = sliced = min(whole, budget.elapsed + ATTEMPT_S)
    try:
        return _route(planner, a, b)
    except BudgetExhausted as exc:
        if exc.limit == "time" and budget.seconds == sliced and budget.elapsed < whole:
            return None, False, f"no route within one attempt's {ATTEMPT_S:g} s"
        raise
    finally:
        if budget.seconds == sliced:  # else the caller stopped the search (e.g. a node shutting down)
            budget.seconds = whole


def _reach(planner: Planner, here: _Station, pose: Pose, holding: list[Candidate]):
    """Best (route, auto_pose, candidate, why) from ``here`` to a holding candidate at ``pose``
    (None, False, None and the first failure reason when none is found). After the first route,
    further candidates are tried for IMPROVE_S s while their bound (the weaker of the start's and
    their margin) beats the best route; objective "any" takes the first."""
    start_margin = planner.state(here.cables, here.pose).margin
    best, used, chosen, why, since = None, False, None, None, None
    for c in _attempts(holding, here.cables):
        if best is not None and (
            planner.objective == "any"
            or min(start_margin, c.info.margin) <= best.score
            or (since is not None and planner.budget.elapsed - since > IMPROVE_S)
        ):
            continue
        route, auto, reason = _attempt(planner, here, _Station(c.cables, pose))
        why = why or reason
        if route is not None and _better(route, best):
            best, used, chosen = route, auto, c
            since = planner.budget.elapsed if since is None else since
    return best, used, chosen, why


def _waypoints(a: Pose, b: Pose) -> list[Pose]:
    """Poses on the straight path a -> b, HOP m apart, farthest first (b excluded)."""
    n = int(np.ceil(np.linalg.norm(np.subtract(b.position, a.position)) / HOP))
    positions, quats = along(a, b, np.arange(n - 1, 0, -1) / n)
    return [Pose.of(p, q) for p, q in zip(positions, quats, strict=True)]


def plan_to_pose(
    robot: RobotModel,
    initial,
    initial_pose: Pose,
    goal_pose: Pose,
    max_cables: int | None = None,
    objective: str | None = None,
    budget: Budget | None = None,
    known=(),
) -> Plan:
    """Plan from C_init at ``initial_pose`` to a configuration the planner chooses that holds
    ``goal_pose``; ``known``: further configurations to seed the candidates with.

    Raises InputError for malformed input (as :func:`.planner.plan`); no holding candidate, none
    reachable or an exhausted budget give ``success=False`` with the reason."""
    # the planner's checks of the initial side and both poses (the final set is the initial one here)
    run = Attempt(robot, initial, initial, initial_pose, goal_pose, max_cables, objective, budget, False)
    planner, initial, m_max, failed = run.planner, run.initial, run.planner.max_cables, run.failed
    try:
        blocked = ends_failure(planner, (("initial", initial, initial_pose),))
        if blocked:
            return failed(blocked)
        start = planner.state(initial, initial_pose)
        found = candidates(planner, goal_pose, [initial, *known])
        holding = [c for c in found if c.holds]
        if not holding:
            return failed(_none_holds(planner, goal_pose, found))
        legs, auto, chosen, stations, why = _chain(planner, _Station(initial, initial_pose), goal_pose, holding)
    except BudgetExhausted as exc:
        return failed(exc.budget.message(exc, " (goal given as a pose)"))
    if legs is None:
        best = holding[0]
        return failed(
            f"{len(holding)} configurations of <= {m_max} cables hold the goal {_where(goal_pose)}, none is "
            f"reachable from {cfg.format_cables(cfg.canonical(initial))}: best-ranked {cfg.format_cables(best.cables)} "
            f"(margin {best.info.margin:.1f}): {why}"
        )
    steps = steps_of(start, initial_pose, [leg for route in legs for leg in route.legs])
    n_cable, n_move = step_counts(steps)
    transitions = [t for route in legs for t in route.transitions] + [s.cables for s in stations]
    return run.succeeded(
        steps,
        final=chosen,
        auto_pose=auto,
        message=(
            f"goal by pose: {cfg.format_cables(chosen)} chosen of {len(holding)} holding configurations "
            f"({len(found)} generated); {reconfigurations(steps)} reconfiguration(s), {n_cable} cable steps, "
            f"{n_move} moves, {len(stations)} intermediate station(s)"
        ),
        transitions=tuple(transitions),
        bottleneck=min(route.score for route in legs),
    )


def _chain(planner: Planner, here: _Station, goal: Pose, holding: list[Candidate]):
    """(routes, auto_pose used, final set, intermediate stations, why not) from ``here`` to the goal."""
    stations: list[_Station] = []
    routes: list[Route] = []
    auto_any = False
    why = None
    while True:
        route, auto, chosen, reason = _reach(planner, here, goal, holding)
        why = why or reason
        if route is not None:
            return routes + [route], auto_any or auto, chosen.cables, stations, why
        if len(stations) >= MAX_STATIONS:
            return None, False, None, stations, why
        step = _next_station(planner, here, goal)
        if step is None:
            return None, False, None, stations, why
        (route, auto), here = step
        routes.append(route)
        stations.append(here)
        auto_any = auto_any or auto


def _next_station(planner: Planner, here: _Station, goal: Pose):
    """((route, auto_pose), station) to the farthest reachable waypoint towards the goal, or None."""
    for pose in _waypoints(here.pose, goal):
        holding = [c for c in candidates(planner, pose, [here.cables]) if c.holds]
        route, auto, chosen, _ = _reach(planner, here, pose, holding)
        if route is not None:
            return (route, auto), _Station(chosen.cables, pose)
    return None


def _where(pose: Pose) -> str:
    return "(" + ", ".join(f"{x:.3f}" for x in pose.position) + ") m"


def _none_holds(planner: Planner, pose: Pose, found: list[Candidate]) -> str:
    """The honest answer when no candidate holds the pose: the best one and why it fails."""
    best = max(found, key=lambda c: c.info.tension_margin)
    head = (
        f"no configuration of <= {planner.max_cables} cables holds {_where(pose)} ({len(found)} candidates generated)"
    )
    reason = planner.evaluator(pose).reason(frozenset(best.cables))
    if best.info.tension_margin == -np.inf:
        return f"{head}: none balances the platform's weight there; e.g. {cfg.format_cables(best.cables)}: {reason}"
    return (
        f"{head}: best tension margin {best.info.tension_margin:.1f} N with {cfg.format_cables(best.cables)}: {reason}"
    )
