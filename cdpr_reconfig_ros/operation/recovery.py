"""Faults at the current pose (no ROS): what a jammed winch allows, and recovery plans.

What the faults leave of the cell (:func:`cell_faults`): a broken cable's winch and a jammed
free winch are out of service (no cable can be attached to them); a jammed winch that holds its
cable keeps it at a fixed unstretched length l0.

**Jam rule.** At a fixed pose a jammed cable's length, hence its tension f_j = E*A/l0 (l - l0),
is fixed: a plan may keep the cable attached when every state of it is minimal-stable with f_j
fixed at its measured value and the other tensions distributed around it (:func:`held_states`);
the cell then never ramps the jammed winch (its set-point is its own l0). Along a move l changes
and f_j with it, and detaching would ramp f_j to 0 N: both are refused, naming the winch.

**Recovery** (:func:`recover`): from the measured state at the estimated pose, even outside
[f_min, f_max] (a tension above f_max after a break), the shortest sequence of one-cable steps
(at most :data:`RECOVERY_DEPTH`) to a set that holds the pose minimal-stably, with the healthy
winches only and the jammed cables kept (tensions fixed); every state on the way is held
(solvable, K without negative eigenvalue) and violates the limits by no more than the current
state does ("no state worse than the current one"). Among the shortest, the largest margin of
the objective wins. A state that is already minimal-stable needs no step.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from .. import configuration as cfg
from ..cell.setpoints import violation
from ..kinematics import Pose, cable_geometry, external_wrench, quaternion_to_matrix
from ..planning.plans import ATTACH, DETACH, START, Plan, PlanStep
from ..robot import RobotModel
from ..stability.criterion import pad_configurations, zero_tolerance
from ..stability.forces import distribute, wrench_of
from ..stability.solvability import solvability
from ..stability.stiffness import eigenvalues, stiffness_matrix
from ..vocabulary import Classification, ErrorCode, Fault
from .current_state import MeasuredState, StateAssessment
from .state_input import measured_state

RECOVERY_DEPTH = 2  # cable steps a recovery plan may take to restore the limits
VIOLATION_TOLERANCE = 1e-9  # relative to f_max: a state "no worse" may exceed the current violation by this


@dataclass(frozen=True)
class CellFaults:
    """Usable winches (healthy, or jammed holding a cable) and the jammed cables' measured tensions [N]."""

    usable_winches: int
    jammed: dict  # cable -> N
    jammed_winch: dict  # cable -> winch id
    faults: tuple = ()  # the assessment's WinchFaults


def cell_faults(assessment: StateAssessment, n_winches: int) -> CellFaults:
    """What the winch faults of ``assessment`` leave of a cell of ``n_winches``."""
    measured = dict(zip(assessment.cables, assessment.tensions, strict=False))
    jammed = {
        f.connection: f
        for f in assessment.faults
        if f.fault == Fault.WINCH_JAM and f.attached and f.connection is not None  # attached: connected
    }
    out_of_service = len(assessment.faults) - len(jammed)
    return CellFaults(
        n_winches - out_of_service,
        {c: float(measured[c]) for c in jammed},
        {c: f.winch_id for c, f in jammed.items()},
        assessment.faults,
    )


@dataclass(frozen=True)
class HeldState:
    """A cable set at a pose with some tensions fixed: the tensions that balance the platform
    (the others nearest f_ref within the limits, or the closed form when none are), whether it
    is held and minimal-stable, and why not."""

    cables: cfg.Configuration  # canonical
    tensions: tuple[float, ...]  # N
    min_eigenvalue: float  # of K with these tensions (NaN: not solvable)
    violation: float  # N: largest distance of a tension outside [f_min, f_max] (0 within, inf: unsolvable)
    held: bool  # solvable and no negative eigenvalue, limits aside
    reason: str | None  # None: minimal-stable
    classification: str  # Classification label (infeasible: outside the limits or unsolvable)
    inside: float = 0.0  # N: smallest distance of a tension to a limit when within them

    @property
    def minimal_stable(self) -> bool:
        return self.reason is None

    @property
    def tension_margin(self) -> float:
        """N: distance to the nearest limit, negative when violated."""
        return -self.violation if self.violation > 0 else self.inside

    def margin(self, objective: str) -> float:
        """The objective's margin (tension margin [N] or smallest eigenvalue); -inf when not minimal-stable."""
        if not self.minimal_stable:
            return -np.inf
        return self.min_eigenvalue if objective == "eigenvalue-margin" else self.tension_margin


def held_states(robot: RobotModel, sets, pose: Pose, fixed: dict, slack: float = 0.0) -> list[HeldState]:
    """:class:`HeldState` of each cable set at ``pose``; cables in ``fixed`` (cable -> N) pull
    their given tension, the others are distributed against the rest of the wrench (one batch).
    A set with no tensions in [f_min, f_max] gets the ones nearest f_ref within the limits
    widened by ``slack`` [N] (the lower one not below 0 N) when there are such."""
    sets = [cfg.canonical(s) for s in sets]
    if not sets:
        return []
    states = _held_batch(robot, sets, pose, fixed, 0.0)
    if slack > 0:
        redo = [i for i, h in enumerate(states) if h.violation > 0]
        for i, h in zip(redo, _held_batch(robot, [sets[i] for i in redo], pose, fixed, slack), strict=False):
            if h.violation <= slack:
                states[i] = h
    return states


def _held_batch(robot: RobotModel, sets, pose: Pose, fixed: dict, slack: float) -> list[HeldState]:
    if not sets:
        return []
    a, b, mask = pad_configurations(robot, sets)
    n, m = mask.shape
    rot = quaternion_to_matrix(pose.orientation)
    geo = cable_geometry(a, b, np.tile(np.asarray(pose.position, float), (n, 1)), rot, mask)
    pinned = np.array([[j < len(s) and s[j] in fixed for j in range(m)] for s in sets], dtype=bool)
    f_pinned = np.array([[fixed.get(s[j], 0.0) if j < len(s) else 0.0 for j in range(m)] for s in sets])
    at = geo.structure_matrix
    rots = np.broadcast_to(rot, (n, 3, 3))
    w = external_wrench(robot.gravity_wrench(), rots, robot.center_of_mass) + wrench_of(at, f_pinned)
    free = mask & ~pinned
    at_free = at * free[:, None, :]
    crit = robot.criterion
    solv = solvability(at_free, w, crit.rank_tolerance, crit.exact)
    forces = distribute(
        at_free,
        w,
        solv,
        max(robot.force_min - slack, 0.0) * free,
        (robot.force_max + slack) * free,
        robot.reference_tension * free,
        crit.force_method,
    )
    f = np.where(pinned, f_pinned, forces.tensions * free)
    lam = eigenvalues(
        stiffness_matrix(geo, f, robot.axial_stiffness, robot.gravity_wrench(), rots @ robot.center_of_mass)
    )
    tol = zero_tolerance(lam, crit.eigenvalue_tolerance)
    return [
        _held(robot, sets[i], f[i, : len(sets[i])], lam[i], tol[i], bool(solv.solvable[i] and not geo.degenerate[i]))
        for i in range(n)
    ]


def _held(robot: RobotModel, cables, f, lam, tol, solvable: bool) -> HeldState:
    tensions = tuple(float(x) for x in f)
    if not solvable:
        why = "the cables cannot balance the platform's weight at this pose (Eq. 10)"
        return HeldState(cables, tensions, float("nan"), np.inf, False, why, Classification.INFEASIBLE.label)
    below, above = robot.force_min - f, f - robot.force_max
    outside = violation(robot, f)
    held = bool(lam[0] >= -tol)
    reason, label = None, Classification.STABLE if lam[0] > tol else Classification.LABILE
    if outside > 0:
        label = Classification.INFEASIBLE
        j = int(np.argmax(np.maximum(below, above)))
        side = f"< f_min = {robot.force_min:g} N" if below[j] > above[j] else f"> f_max = {robot.force_max:g} N"
        reason = f"cable {cables[j][0]}:{cables[j][1]} needs {f[j]:.2f} N {side}"
    elif not held:
        reason, label = f"unstable: stiffness eigenvalue {lam[0]:.6g} < 0 (Eq. 15)", Classification.UNSTABLE
    inside = float(min((-below).min(), (-above).min())) if outside == 0 else 0.0
    return HeldState(cables, tensions, float(lam[0]), outside, held, reason, label.label, inside)


def pinned_plan(robot: RobotModel, plan: Plan, faults: CellFaults) -> tuple[Plan | None, str | None]:
    """``plan`` with the jammed cables' tensions fixed in every state (tensions and criterion
    values replaced), or None and why: the first step not minimal-stable that way (see the jam rule)."""
    steps = list(plan.steps)
    for step in steps:
        kept = set(faults.jammed) - set(step.configuration)
        if kept:
            c = sorted(kept)[0]
            return None, f"it detaches {c[0]}:{c[1]} of jammed winch {faults.jammed_winch[c]} (a ramp to 0 N)"
        if step.action not in (START, ATTACH, DETACH):
            c = sorted(faults.jammed)[0]
            return (
                None,
                f"it moves the platform, which changes the tension of {c[0]}:{c[1]} "
                f"of jammed winch {faults.jammed_winch[c]}",
            )
    states = held_states(robot, [s.configuration for s in steps], steps[0].pose, faults.jammed)
    for i, (step, state) in enumerate(zip(steps, states, strict=False)):
        if not state.minimal_stable:
            fixed = ", ".join(f"{a}:{b} at {t:.2f} N" for (a, b), t in sorted(faults.jammed.items()))
            return (
                None,
                f"step {i} ({step.action} {cfg.format_cables(state.cables)}) with {fixed} fixed: {state.reason}",
            )
    replaced = tuple(_step(s.action, s.cable, s.pose, h) for s, h in zip(steps, states, strict=False))
    return replace(plan, steps=replaced), None


def _step(action: str, cable, pose: Pose, state: HeldState) -> PlanStep:
    return PlanStep(
        action,
        cable,
        pose,
        state.cables,
        state.tensions,
        state.classification,
        state.min_eigenvalue,
        state.tension_margin,
    )


@dataclass(frozen=True)
class Recovery:
    """A recovery's answer: the error code, the message and the plan when one was made."""

    code: ErrorCode
    message: str
    plan: Plan | None = None


def recover(robot: RobotModel, assessment: StateAssessment, n_winches: int, objective: str | None = None) -> Recovery:
    """The recovery plan from the measured state (see the module doc), or why none exists:
    ERROR_PLATFORM_LOST when the measured state does not hold the platform, ERROR_NO_PLAN
    when its pose is unknown (held, but the lengths do not determine it) or no sequence within
    :data:`RECOVERY_DEPTH` steps restores the limits."""
    t0 = time.perf_counter()
    objective = objective or robot.planner.objective
    if not assessment.held:
        return Recovery(
            ErrorCode.PLATFORM_LOST, f"the measured state does not hold the platform: {assessment.held_reason}"
        )
    if not assessment.estimate.observable:
        return Recovery(ErrorCode.NO_PLAN, _unobservable(robot, assessment))
    faults = cell_faults(assessment, n_winches)
    here = Pose.of_matrix(assessment.estimate.position, assessment.estimate.rotation)
    current = cfg.canonical(assessment.cables)
    start = _measured(robot, assessment)
    m_max = min(robot.max_cables, faults.usable_winches)

    def plan(success: bool, message: str, states: list[HeldState], explored: int = 0) -> Plan:
        steps = [_step(START, None, here, start)]
        for before, after in zip([start] + states, states, strict=False):
            added, removed = set(after.cables) - set(before.cables), set(before.cables) - set(after.cables)
            action, (cable,) = (ATTACH, added) if added else (DETACH, removed)
            steps.append(_step(action, cable, here, after))
        final = states[-1].cables if states else current
        margins = [s.margin(objective) for s in states] or [start.margin(objective)]
        return Plan(
            success, message, m_max, current, final, here, here, objective, False,
            steps=tuple(steps) if success else (), bottleneck=min(margins) if success else None,
            states_explored=explored, planning_time_s=time.perf_counter() - t0,
        )  # fmt: skip

    usable = f"{faults.usable_winches} usable winches"
    if start.minimal_stable:
        msg = (
            f"the current state {cfg.format_cables(current)} already holds the pose minimal-stably ({usable}): no step"
        )
        return Recovery(ErrorCode.NONE, msg, plan(True, msg, []))
    stuck = _jammed_outside(robot, faults)
    if stuck:
        return Recovery(ErrorCode.NO_PLAN, stuck, plan(False, stuck, []))
    path, explored, closest = _shortest(robot, current, here, faults, start.violation, m_max, objective)
    if path is None:
        why = (
            f"no sequence of at most {RECOVERY_DEPTH} cable steps from {cfg.format_cables(current)} "
            f"({start.reason}) restores the limits with the {usable} and no state worse than the current one"
        )
        if closest is not None:
            why += f"; the closest, {cfg.format_cables(closest.cables)}: {closest.reason}"
        return Recovery(ErrorCode.NO_PLAN, why, plan(False, why, [], explored))
    msg = (
        f"recovery in {len(path)} cable step(s) from {cfg.format_cables(current)} ({start.reason}) to "
        f"{cfg.format_cables(path[-1].cables)}, minimal-stable at the current pose ({usable})"
    )
    return Recovery(ErrorCode.NONE, msg, plan(True, msg, path, explored))


def _unobservable(robot: RobotModel, assessment: StateAssessment) -> str:
    """Why nothing is planned from a held state whose pose the measured lengths do not determine."""
    n, rank = len(assessment.cables), assessment.estimate.rank
    after = "; ".join(f.describe() for f in assessment.faults)
    return (
        f"the platform is held by its {n} cables {cfg.format_cables(assessment.cables)} as far as their tensions "
        f"tell ({sum(assessment.tensions):.1f} N in all, its weight {np.linalg.norm(robot.gravity_wrench()):.1f} N), "
        f"but the pose is not determined by their {n} measured lengths (rank {rank} < 6 of the structure matrix), "
        "so nothing can be planned from it" + (f" (after {after})" if after else "")
    )


def _jammed_outside(robot: RobotModel, faults: CellFaults) -> str | None:
    """Why no step at this pose can restore the limits: a jammed cable is itself outside them."""
    for cable, f in sorted(faults.jammed.items()):
        if not robot.force_min <= f <= robot.force_max:
            return (
                f"the cable {cable[0]}:{cable[1]} of jammed winch {faults.jammed_winch[cable]} measures {f:.2f} N, "
                f"outside [{robot.force_min:g}, {robot.force_max:g}] N: at the current pose its tension cannot "
                "change (only a move could, and a jammed winch's cable is not moved)"
            )
    return None


def _measured(robot: RobotModel, assessment: StateAssessment) -> HeldState:
    """The current state as a HeldState: the measured tensions and eigenvalues (held: checked before)."""
    measured = dict(zip(assessment.cables, assessment.tensions, strict=False))
    cables = cfg.canonical(assessment.cables)
    lam = assessment.eigenvalues
    tol = zero_tolerance(lam[None], robot.criterion.eigenvalue_tolerance)[0]
    return _held(robot, cables, np.array([measured[c] for c in cables]), lam, tol, True)


def _neighbours(robot: RobotModel, cables: frozenset, jammed, m_max: int) -> list[frozenset]:
    """Sets one cable step away: attach a new cable (m < m_max, one per frame anchor when the
    robot says so) or detach one that is not jammed."""
    out = [cables - {c} for c in sorted(cables) if c not in jammed]
    if len(cables) < m_max:
        used = {a for a, _ in cables}
        for a in robot.frame_ids:
            if robot.planner.one_cable_per_frame_anchor and a in used:
                continue
            out += [cables | {(a, b)} for b in robot.platform_ids if (a, b) not in cables]
    return out


def _shortest(robot, current, here, faults, worst: float, m_max: int, objective: str):
    """Breadth-first over one-cable steps at ``here``, each level in one batch: (the HeldStates
    of the path to the best minimal-stable set of the first level that has one, or None; sets
    evaluated; the admissible set closest to the limits, for the message). A set is admissible
    when it is held, no cable of it has to push (a tension below 0 N: a slack cable holds nothing,
    however small the violation of the limits) and it violates the limits by at most ``worst`` [N]."""
    root = frozenset(current)
    slack = VIOLATION_TOLERANCE * robot.force_max  # N
    parent: dict = {root: None}
    info: dict = {}
    level, explored, closest = [root], 0, None
    for _ in range(RECOVERY_DEPTH):
        kids: dict = {}
        for s in level:
            for k in _neighbours(robot, s, faults.jammed, m_max):
                if k not in parent:
                    kids.setdefault(k, s)
        parent.update(kids)
        explored += len(kids)
        level = []
        for kid, h in zip(kids, held_states(robot, list(kids), here, faults.jammed, worst), strict=False):
            if h.held and min(h.tensions, default=0.0) >= -slack and h.violation <= worst + slack:
                info[kid] = h
                level.append(kid)
                if closest is None or h.violation < closest.violation:
                    closest = h
        done = [k for k in level if info[k].minimal_stable]
        if done:
            path = [max(done, key=lambda k: (info[k].margin(objective), cfg.canonical(k)))]
            while parent[path[-1]] != root:
                path.append(parent[path[-1]])
            return [info[k] for k in reversed(path)], explored, closest
        if not level:
            break
    return None, explored, closest


def _one_step(a: frozenset, b: frozenset) -> bool:
    return len(a ^ b) == 1


def reading_state(robot: RobotModel, readings, known: dict | None = None) -> MeasuredState:
    """The validated measured state of a simulation's winch readings (:class:`.winch_sim.WinchReading`),
    as planner_node takes it from /cdpr/winch_states (``known``: winch id -> connection it had)."""
    return measured_state(
        robot,
        [r.winch_id for r in readings],
        [r.connection is not None for r in readings],
        [r.connection or (0, 0) for r in readings],
        [r.length for r in readings],
        [r.tension for r in readings],
        [int(Fault.of(r.fault)) for r in readings],
        known,
    )
