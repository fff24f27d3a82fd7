"""Intermediate configurations at one pose (Secs. 4.2.2-4.2.3, Eqs. 23-25, Figs. 2-3).

From C^0 to C^k one cable changes per step (Eq. 24): attach a cable of C^k not yet attached or
detach a cable of C^0 that C^k does not keep (the paper's step 3), never more than m_max cables,
and every set minimal-stable at the pose (Eq. 25). The states are the sets between C^0 n C^k and
C^0 u C^k; each set is evaluated once per pose (:class:`StateEvaluator` caches across searches)
and children are evaluated in one batched criterion call (:func:`evaluate_many`, the one place
where cable sets are evaluated). Searches are generators that yield the sets they need, so
:func:`search_many` runs searches at several poses in lockstep, one criterion call per round.

* objective "any": depth-first search (the paper's Fig. 3) with the most stable child first and
  memorised dead ends, so no state is expanded twice;
* a margin objective: a best-first max-bottleneck search (Dijkstra-like, several states per
  batched call) finds the sequence whose weakest state has the largest margin (tension margin
  [N] or smallest eigenvalue of K); it proves optimality by expanding every set whose value
  exceeds the optimum, so a low optimum in a large state graph (|C^0 delta C^k| = 16: up to
  2^16 sets) is its expensive case, as a failing search, which expands every reachable set
  unless no set one step before the goal is minimal-stable (then it stops after its first call).

The paper's shortcut cases (only attaching, only detaching, Gagliardini's attach-all-first) are
not assumed to be safe: they are orders this search considers, and each of their states is checked.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from functools import cached_property, partial

import numpy as np

from .. import configuration as cfg
from ..budget import CHUNK, Budget
from ..kinematics import Pose
from ..robot import RobotModel
from ..stability.criterion import check, evaluate_pairs
from ..vocabulary import Classification
from .plans import ATTACH, DETACH

State = frozenset  # of (frame anchor, platform anchor)
LABELS = {int(c): c.label for c in Classification}


@dataclass(frozen=True)
class StateInfo:
    """The criterion of one cable set at the evaluator's pose (cables in canonical order)."""

    cables: cfg.Configuration
    classification: str
    tensions: tuple[float, ...]
    tension_margin: float  # N; negative when a tension violates a limit
    margin: float  # objective's margin, -inf when not minimal-stable
    stiffness: np.ndarray = field(compare=False, repr=False)  # (6, 6) sym(K); zero where infeasible

    @property
    def minimal_stable(self) -> bool:
        return self.margin > -np.inf

    @cached_property
    def min_eigenvalue(self) -> float:
        """Smallest eigenvalue of sym(K); NaN where infeasible (on first access: the plan's states
        read it, the many states a search only ranks do not)."""
        if self.classification == Classification.INFEASIBLE.label:
            return float("nan")
        return float(np.linalg.eigvalsh(self.stiffness)[0])


@dataclass
class StateEvaluator:
    """Evaluates cable sets at one pose, each set once; charges ``budget`` before evaluating."""

    robot: RobotModel
    pose: Pose
    objective: str
    cache: dict = field(default_factory=dict)
    budget: Budget | None = None

    def __call__(self, states: Iterable[State]) -> list[StateInfo]:
        return evaluate_many([(self, list(states))])[0]

    def reason(self, state: State) -> str | None:
        """Why a set is not stable at the pose (criterion wording); None when it is."""
        return check(self.robot, cfg.canonical(state), self.pose.position, self.pose.orientation).reason


def evaluate_many(requests: list[tuple[StateEvaluator, list[State]]]) -> list[list[StateInfo]]:
    """StateInfos of the requested sets, one list per (evaluator, sets); the sets new to each
    evaluator's cache, at all the evaluators' poses, in one criterion call per CHUNK sets, the
    evaluators' budget charged before each. Every evaluation of a cable set at a pose by the
    planner goes through here."""
    new = list(dict.fromkeys((id(ev), s) for ev, states in requests for s in states if s not in ev.cache))
    by_id = {id(ev): ev for ev, _ in requests}
    budget = next((ev.budget for ev, _ in requests if ev.budget is not None), None)
    for start in range(0, len(new), CHUNK):
        part = new[start : start + CHUNK]
        if budget is not None:
            budget.charge(len(part))
        _evaluate_part([by_id[i] for i, _ in part], [s for _, s in part])
    return [[ev.cache[s] for s in states] for ev, states in requests]


def _evaluate_part(evs: list[StateEvaluator], sets: list[State]) -> None:
    """Evaluate sets[i] at evs[i]'s pose, all in one criterion call, into the evaluators' caches."""
    configs = [cfg.canonical(s) for s in sets]
    quats = np.array([ev.pose.orientation for ev in evs])
    batch = evaluate_pairs(
        evs[0].robot,
        configs,
        np.arange(len(configs)),
        [ev.pose.position for ev in evs],
        quats[0] if (quats == quats[0]).all() else quats,
    )
    margin = batch.margin(evs[0].objective).tolist()
    tension_margin = np.where(batch.solvable, batch.tension_margin, -np.inf).tolist()
    rows = zip(evs, sets, configs, batch.code.tolist(), batch.tensions.tolist(), strict=True)
    for i, (ev, s, c, code, tensions) in enumerate(rows):
        ev.cache[s] = StateInfo(
            cables=c,
            classification=LABELS[code],
            tensions=tuple(tensions[: len(c)]),
            tension_margin=tension_margin[i],
            margin=margin[i],
            stiffness=batch.stiffness[i],
        )


@dataclass(frozen=True)
class StepSequence:
    """States C^0 ... C^k at one pose; ``found`` False carries the first blocking step, worded
    on first access (``why``: the criterion's reason is one more evaluation, and the planner
    reads it only for searches it reports, not for the many failing auto-pose candidates)."""

    found: bool
    states: tuple[StateInfo, ...]
    explored: int  # sets evaluated by this search (new to the evaluator's cache)
    bottleneck: float  # smallest margin over the states
    why: Callable[[], str] | None = field(default=None, compare=False, repr=False)

    @cached_property
    def blocked(self) -> str | None:
        """Why no sequence exists (None when found)."""
        return None if self.why is None else self.why()


def next_states(state: State, goal: State, max_cables: int, one_per_anchor: bool) -> list[tuple[str, tuple, State]]:
    """(action, cable, next set) for every allowed one-cable step (Eq. 24, m <= m_max)."""
    out = []
    if len(state) < max_cables:
        used = {a for a, _ in state}
        for c in sorted(goal - state):
            if not (one_per_anchor and c[0] in used):
                out.append((ATTACH, c, state | {c}))
    for c in sorted(state - goal):
        out.append((DETACH, c, state - {c}))
    return out


def search(
    evaluator: StateEvaluator,
    start: Iterable,
    goal: Iterable,
    max_cables: int,
    one_per_anchor: bool = True,
    best: bool | None = None,
) -> StepSequence:
    """Sequence of one-cable steps from ``start`` to ``goal`` at the evaluator's pose; ``best``
    (default: the objective is not "any") maximises the weakest margin, else the first is taken."""
    return search_many([evaluator], start, goal, max_cables, one_per_anchor, best)[0]


def search_many(evaluators, start, goal, max_cables: int, one_per_anchor: bool = True, best=None) -> list[StepSequence]:
    """:func:`search` from ``start`` to ``goal`` at the poses of several evaluators, in lockstep:
    the sets that all the searches ask for next are evaluated in one call (:func:`evaluate_many`)."""
    runs = [_search(ev, State(start), State(goal), max_cables, one_per_anchor, best) for ev in evaluators]
    results: list = [None] * len(runs)
    replies: dict = {i: None for i in range(len(runs))}
    while replies:
        asks = {}
        for i, reply in replies.items():
            try:
                asks[i] = runs[i].send(reply)
            except StopIteration as done:
                results[i] = done.value
        replies = dict(zip(asks, evaluate_many([(evaluators[i], ask) for i, ask in asks.items()]), strict=False))
    return results


LAST_STEP_CERTIFICATE = True  # prove failure from the sets one step before the goal (off: tests compare)


def _search(evaluator, start, goal, max_cables, one_per_anchor, best):
    """:func:`search` as a generator: yields the sets it needs evaluated, receives their StateInfos,
    returns the StepSequence.

    After start and goal, the first steps from start (which every search expands first) and the
    last steps into goal (:func:`last_steps`) are evaluated in one call. Every sequence ends with
    one of those last steps from a minimal-stable set, so when none is minimal-stable while a
    first step is, no sequence exists: the search stops there instead of expanding every set
    reachable from start (the expensive case of a failing search). When no first step is
    minimal-stable the walk stops at start and names that blocking step, as without the check.
    """
    before = len(evaluator.cache)
    first = yield [start, goal]
    if not first[0].minimal_stable or not first[1].minimal_stable:
        which, info = ("initial", first[0]) if not first[0].minimal_stable else ("target", first[1])
        state = start if which == "initial" else goal
        return StepSequence(
            False,
            (),
            len(evaluator.cache) - before,
            -np.inf,
            lambda: (
                f"the {which} set {cfg.format_cables(info.cables)} is not minimal-stable "
                f"here: {evaluator.reason(state)}"
            ),
        )
    expand = partial(next_states, goal=goal, max_cables=max_cables, one_per_anchor=one_per_anchor)
    if LAST_STEP_CERTIFICATE and start != goal:
        firsts = [k for _, _, k in expand(start)]
        lasts = last_steps(start, goal, max_cables, one_per_anchor)
        infos = yield firsts + [p for _, _, p in lasts]
        if any(i.minimal_stable for i in infos[: len(firsts)]) and not any(
            i.minimal_stable for i in infos[len(firsts) :]
        ):
            why = partial(_last_blocked, evaluator, start, goal, max_cables, lasts, infos[len(firsts) :])
            return StepSequence(False, (), len(evaluator.cache) - before, -np.inf, why)
    if best is None:
        best = evaluator.objective != "any"
    walk = _widest_path if best else _depth_first
    path, deepest = yield from walk(start, goal, expand)
    explored = len(evaluator.cache) - before
    if path is None:
        why = yield from _blocked(evaluator, deepest, start, goal, expand, max_cables)
        return StepSequence(False, (), explored, -np.inf, why)
    infos = yield path
    return StepSequence(True, tuple(infos), explored, min(i.margin for i in infos))


def last_steps(start: State, goal: State, max_cables: int, one_per_anchor: bool) -> list[tuple[str, tuple, State]]:
    """(action, cable, set before it) for every allowed one-cable step into ``goal`` from a set that
    a search from ``start`` can reach: attach c (c in goal - start) from goal - c, detach c (c in
    start - goal) from goal + c. A reachable set has at most max(m_max, |start|) cables (attaching
    needs fewer than m_max) and, when start uses every frame anchor once and the rule is on, so
    does it; sets outside those bounds are left out (keeping them would only weaken the test)."""
    size = max(max_cables, len(start))
    distinct = one_per_anchor and len({a for a, _ in start}) == len(start)
    out = []
    for action, c, before in [(ATTACH, c, goal - {c}) for c in sorted(goal - start)] + [
        (DETACH, c, goal | {c}) for c in sorted(start - goal)
    ]:
        if len(before) > size or (distinct and len({a for a, _ in before}) < len(before)):
            continue
        if any(kid == goal for _, _, kid in next_states(before, goal, max_cables, one_per_anchor)):
            out.append((action, c, before))
    return out


def _last_blocked(evaluator, start, goal, max_cables, lasts, infos) -> str:
    """The blocking step of a search stopped by the last-step test: the least violated set before it."""
    head = (
        f"no stable sequence from {cfg.format_cables(cfg.canonical(start))} to {cfg.format_cables(cfg.canonical(goal))}"
    )
    if not lasts:
        return f"{head}: no step allowed into the target within max_cables={max_cables} and one cable per frame anchor"
    j = int(np.argmax([i.tension_margin for i in infos]))
    action, cable, before = lasts[j]
    return (
        f"{head} (no set one step before the target is minimal-stable); blocking step {action} "
        f"{cable[0]}:{cable[1]} as the last step, from {cfg.format_cables(cfg.canonical(before))}: "
        f"{evaluator.reason(before)}"
    )


def _depth_first(start, goal, expand):
    """Depth-first search, most stable child first, dead ends memorised (a generator, as _search)."""
    dead: set = set()
    deepest = [start]

    def visit(state, depth):
        if state == goal:
            return [state]
        if state in dead:
            return None
        if depth > len(deepest[0] ^ start):
            deepest[0] = state
        kids = [k for _, _, k in expand(state)]
        infos = yield kids
        for _, kid in sorted(
            ((-i.margin, k) for i, k in zip(infos, kids, strict=False) if i.minimal_stable), key=_order
        ):
            rest = yield from visit(kid, depth + 1)
            if rest is not None:
                return [state] + rest
        dead.add(state)
        return None

    return (yield from visit(start, 0)), deepest[0]


def _order(item):
    return item[0], cfg.canonical(item[1])


SEARCH_BATCH = 2  # states expanded per criterion call while the search dives deeper


def _widest_path(start, goal, expand):
    """Best-first max-bottleneck search (Dijkstra for the bottleneck): value[S] = the largest
    weakest margin over paths start -> S, value[kid] = min(margin kid, value[S]).

    Every path ends in ``goal``, so no path beats margin(goal): open states rank by
    min(value, margin goal), then deepest first, and the search ends when no open state ranks
    above the goal's value, which is then the optimum. Open states are expanded in groups, their
    children evaluated in one call: SEARCH_BATCH states while each group reaches deeper than the
    last (a dive to the goal stays small), else every open state (a search that must widen, or
    fails and so expands everything reachable, takes few calls). A state that a later group
    reaches with a larger value is expanded again (its children are cached: no evaluation).
    On failure the deepest reached set (largest value among the farthest from ``start``) names
    the blocking step.
    """
    value_start, cap = (info.margin for info in (yield [start, goal]))
    value = {start: value_start}
    parent: dict = {}
    heap: list = []

    def push(state):
        rank = min(value[state], cap)
        heapq.heappush(heap, (-rank, -len(state ^ start), cfg.canonical(state), state, value[state]))

    push(start)
    size, reached = SEARCH_BATCH, 0
    while group := _pop_open(heap, value, value.get(goal, -np.inf), size):
        depth = max(len(s ^ start) for s in group)
        size = SEARCH_BATCH if depth > reached else len(heap) + size
        reached = max(reached, depth)
        for kid in (yield from _relax(group, expand, value, parent)):
            push(kid)
    if goal not in value:
        depth = max(len(s ^ start) for s in value)
        return None, max((s for s in value if len(s ^ start) == depth), key=lambda s: (value[s], cfg.canonical(s)))
    path = [goal]
    while path[-1] != start:
        path.append(parent[path[-1]])
    return path[::-1], goal


def _relax(group, expand, value: dict, parent: dict):
    """Evaluate the children of ``group`` in one call; the minimal-stable ones whose value
    min(margin, value[parent]) improves get it (and the parent); returns those children (a
    generator, as _search)."""
    steps = [(s, kid) for s in group for _, _, kid in expand(s)]
    kids = sorted({kid for _, kid in steps}, key=cfg.canonical)
    infos = dict(zip(kids, (yield kids), strict=False))
    improved = []
    for s, kid in steps:
        reach = min(infos[kid].margin, value[s])
        if infos[kid].minimal_stable and reach > value.get(kid, -np.inf):
            value[kid], parent[kid] = reach, s
            improved.append(kid)
    return improved


def _pop_open(heap, value, beat: float, size: int) -> list:
    """Up to ``size`` states off the heap that rank above ``beat``; entries whose state has since
    been reached with a larger value are dropped."""
    group: list = []
    while heap and len(group) < size:
        rank, _, _, state, pushed = heap[0]
        if -rank <= beat:
            break
        heapq.heappop(heap)
        if pushed == value[state]:
            group.append(state)
    return group


def _blocked(evaluator, state, start, goal, expand, max_cables):
    """The first blocking step: from the deepest reached set, the least violated next step (a
    generator, as _search, evaluating the steps; returns a function that words the message)."""
    steps = expand(state)
    done = len(state ^ start)
    total = len(start ^ goal)
    head = (
        f"no stable sequence from {cfg.format_cables(cfg.canonical(start))} to "
        f"{cfg.format_cables(cfg.canonical(goal))} (reached {done} of {total} steps, at "
        f"{cfg.format_cables(cfg.canonical(state))})"
    )
    if not steps:
        return lambda: f"{head}: no step allowed within max_cables={max_cables} and one cable per frame anchor"
    infos = yield [k for _, _, k in steps]
    j = int(np.argmax([i.tension_margin for i in infos]))
    action, cable, kid = steps[j]
    return lambda: f"{head}; blocking step {action} {cable[0]}:{cable[1]}: {evaluator.reason(kid)}"
