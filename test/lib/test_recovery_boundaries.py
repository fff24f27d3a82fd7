"""Recovery's refusals at their boundaries (operation.recovery and the measured state's checks, no ROS).

Measured states are built here by hand on the reference robot: the cable lengths of a level pose
from the anchors, and tensions that balance the weight there (A^T f + w = 0 solved with numpy, some
tensions pinned at chosen readings). Each rule is met just inside (accepted) and just outside
(refused):

* the platform-lost answer: the equilibrium residual (FORCE_TOLERANCE, 2 N), the load a state
  without a pose must carry (m g - 2 N, negative readings not counted), and the stiffness
  eigenvalue of the measured state (zero within the criterion's tolerance);
* the "held" rule of the search: a state on the way whose K has a negative eigenvalue is refused,
  one whose smallest eigenvalue is zero within the tolerance is not;
* "no state worse than the current one": a state on the way may violate the limits by at most the
  current state's violation + VIOLATION_TOLERANCE f_max (1e-9 f_max), the violation being the
  largest distance of any tension outside [f_min, f_max] (over all cables, either limit);
* the jam rule: a jammed cable on a limit is kept, beyond it nothing is planned; the search never
  detaches a jammed cable nor changes its tension; a jammed free winch is out of service; a plan
  that detaches a jammed cable or moves the platform is refused, one whose state cannot hold
  with the jammed tension fixed too.

The fault case of the search: the cell of 8 winches held C_init at P = (1.35, 2.1, 1.83) when
the cable 1:1 broke (winch 1 out of service: 7 usable winches, none free). Of the seven 6-cable
sets a first step can reach, the one without 8:4 violates the limits least (its tensions are
unique: 3:2 and 4:3 at 3.17 N, 1.83 N below f_min); attaching 1:1 again after it restores C_init.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from physics_cases import C_INIT, R_INIT, cable_lengths, structure_matrix, variant

from cdpr_reconfig_ros.cell.setpoints import violation
from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.operation.current_state import MeasuredState, WinchFault, assess
from cdpr_reconfig_ros.operation.recovery import (
    CellFaults,
    _held,
    held_states,
    pinned_plan,
    recover,
)
from cdpr_reconfig_ros.operation.request import current_pose
from cdpr_reconfig_ros.planning.planner import plan
from cdpr_reconfig_ros.planning.plans import ATTACH, DETACH, MOVE, START
from cdpr_reconfig_ros.stability.criterion import zero_tolerance
from cdpr_reconfig_ros.vocabulary import Classification, ErrorCode, Fault

# the documented tolerances, as numbers (a test computing its boundary from the module's constant
# would follow a changed constant)
RESIDUAL_TOLERANCE = 2.0  # N (N m): current_state.FORCE_TOLERANCE, the default equilibrium residual
NO_WORSE_TOLERANCE = 1e-9  # relative to f_max: recovery.VIOLATION_TOLERANCE

LEVEL = np.eye(3)
WARM = np.array([0.01, -0.01, 0.01])  # m: the pose estimate's warm start, off the true position
P = (1.35, 2.1, 1.83)
C7 = tuple(c for c in C_INIT if c != (1, 1))  # C_init after its cable 1:1 broke
BROKEN_1 = WinchFault(1, Fault.CABLE_BREAK, (1, 1), False)
CELL_8 = 8  # winches: with winch 1 out of service the 7 cables use every usable one
OVER = (12, 7)  # the cable measured above f_max
SLACK = (17, 1)  # a ninth cable measured slack beside C_init
S9 = (*C_INIT, SLACK)
C7_START = "3:2,4:3,8:4,9:5,11:6,12:7,16:8"
R_INIT_POSE = Pose.of(R_INIT)


# -- measured states by hand ------------------------------------------------------------------------
def weight(robot) -> np.ndarray:
    """The gravity wrench w [N, N m] at a level pose: [m g; c x m g]."""
    f = robot.gravity_wrench()
    return np.concatenate([f, np.cross(robot.center_of_mass, f)])


def balancing(robot, cables, position, pinned: dict) -> np.ndarray:
    """Tensions [N] (order of ``cables``) with A^T f + w = 0 at the level pose: the ``pinned``
    ones as given, the others nearest f_ref (the least-squares correction)."""
    at = structure_matrix(robot, cables, position, LEVEL)
    fixed = np.array([c in pinned for c in cables])
    f = np.full(len(cables), robot.reference_tension)
    f[fixed] = [pinned[c] for c in cables if c in pinned]
    f[~fixed] += np.linalg.lstsq(at[:, ~fixed], -weight(robot) - at @ f, rcond=None)[0]
    assert np.abs(at @ f + weight(robot)).max() < 1e-9
    return f


def measured(robot, cables, position, tensions, faults=()):
    """The assessed state of ``cables`` at the level ``position`` reading ``tensions``."""
    lengths = cable_lengths(robot, cables, position, LEVEL)
    state = MeasuredState(tuple(cables), lengths, np.asarray(tensions, dtype=float), tuple(faults))
    return assess(robot, state, np.asarray(position) + WARM, LEVEL)


def over_limit(robot, reading: float):
    """C7 at P with 12:7 reading ``reading`` [N] (above f_max), the others balancing within the limits."""
    tensions = balancing(robot, C7, P, {OVER: reading})
    others = np.delete(tensions, C7.index(OVER))
    assert robot.force_min < others.min() and others.max() < robot.force_max
    return measured(robot, C7, P, tensions, (BROKEN_1,))


def first_level(robot, state) -> dict:
    """The HeldStates one detach from C7 reaches (no free winch: only detaches), at the estimated
    pose, evaluated as the search does (one batch, in its order), keyed by the detached cable."""
    sets = [tuple(c for c in C7 if c != x) for x in sorted(C7)]
    return dict(zip(sorted(C7), held_states(robot, sets, current_pose(state), {}), strict=True))


def no_plan_from_c7(reading: float) -> str:
    """The answer when no state one detach from C7 is admissible (12:7 reading ``reading`` [N])."""
    return (
        f"no sequence of at most 2 cable steps from {C7_START} (cable 12:7 needs {reading:.2f} N > "
        "f_max = 1600 N) restores the limits with the 7 usable winches and no state worse than the current one"
    )


def soft(height: float):
    """Soft cables (E = 1 MPa) and the centre of mass ``height`` m above the platform's centre:
    the platform becomes an inverted pendulum (K loses its smallest eigenvalue as it rises)."""
    return variant(cables={"youngs_modulus": 1e6}, platform={"center_of_mass": [0.0, 0.0, height]})


def zero_crossing(smallest, lo: float, hi: float, eps: float) -> float:
    """A height in [lo, hi] where ``smallest(height)``, an eigenvalue positive at lo and negative
    at hi, lies in (-eps, 0): just below zero (bisection)."""
    assert smallest(lo) > 0 > smallest(hi)
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lam = smallest(mid)
        if -eps < lam < 0:
            return mid
        lo, hi = (mid, hi) if lam > 0 else (lo, mid)
    raise AssertionError("no height with a zero eigenvalue found")


# -- the platform-lost answer -----------------------------------------------------------------------
def test_the_platform_is_lost_just_beyond_the_force_residual_tolerance(robot):
    """C_init at r_init with tensions off along a direction that leaves no moment. The residual
    moves in steps of the tensions' float spacing (~1e-13 N): at the last one within
    RESIDUAL_TOLERANCE (2 N) the platform is held (no step needed), at the next it is
    ERROR_PLATFORM_LOST with the residual; a residual equal to the tolerance is within it."""
    tensions = balancing(robot, C_INIT, R_INIT, {})
    at = structure_matrix(robot, C_INIT, R_INIT, LEVEL)
    null = np.linalg.svd(at[3:])[2][3:]  # (5, 8): tension changes with no moment
    delta = null[np.argmax(np.linalg.norm(at[:3] @ null.T, axis=0))]
    delta /= np.linalg.norm(at[:3] @ delta)  # 1 N of force per unit

    def state(scale, **kwargs):
        lengths = cable_lengths(robot, C_INIT, R_INIT, LEVEL)
        measured_state = MeasuredState(C_INIT, lengths, tensions + scale * delta)
        return assess(robot, measured_state, np.asarray(R_INIT) + WARM, LEVEL, **kwargs)

    scale, step = RESIDUAL_TOLERANCE, 1e-13
    for _ in range(3):  # secant steps onto the tolerance
        scale *= RESIDUAL_TOLERANCE / state(scale).residual_force
    while state(scale).residual_force > RESIDUAL_TOLERANCE:
        scale -= step
    while state(scale + step).residual_force <= RESIDUAL_TOLERANCE:
        scale += step
    inside, beyond = state(scale), state(scale + step)
    assert inside.residual_force <= RESIDUAL_TOLERANCE < beyond.residual_force < RESIDUAL_TOLERANCE + 1e-12
    assert inside.residual_moment < 1e-9 and beyond.residual_moment < 1e-9
    kept = recover(robot, inside, 12)
    assert kept.code == ErrorCode.NONE and "no step" in kept.message, kept.message
    lost = recover(robot, beyond, 12)
    assert lost.code == ErrorCode.PLATFORM_LOST and lost.plan is None
    assert lost.message == (
        "the measured state does not hold the platform: the measured tensions do not balance the platform at "
        f"the estimated pose: residual {beyond.residual_force:.3g} N, {beyond.residual_moment:.3g} N m (tolerance 2)"
    )
    on = state(scale, force_tolerance=inside.residual_force)
    assert on.residual_force == inside.residual_force and on.held
    assert recover(robot, on, 12).code == ErrorCode.NONE


UPPER = ((9, 5), (11, 6), (12, 7), (16, 8))  # C_init's upper four: the pose is not determined (rank 4)


def test_a_state_without_a_pose_is_lost_one_ulp_below_carrying_the_weight(robot):
    """Four cables: only their load is checked, sum max(f_i, 0) >= m g - 2 N. Exactly there (a
    negative reading, a sensor offset, not counted) it is held, so the answer is that nothing can
    be planned without a pose; one ulp less is ERROR_PLATFORM_LOST."""
    m_g = float(np.linalg.norm(robot.gravity_wrench()))
    target = m_g - RESIDUAL_TOLERANCE
    readings = [60.0, 60.0, target - 120.0, -0.3]
    assert float(np.sum(np.maximum(readings, 0.0))) == target
    held = measured(robot, UPPER, R_INIT, readings)
    assert not held.estimate.observable and held.held, held.held_reason
    unknown = recover(robot, held, 12)
    assert unknown.code == ErrorCode.NO_PLAN and unknown.plan is None
    assert unknown.message.startswith("the platform is held by its 4 cables 9:5,11:6,12:7,16:8 as far as their")
    assert "nothing can be planned" in unknown.message
    readings[2] = math.nextafter(readings[2], 0.0)
    lost = recover(robot, measured(robot, UPPER, R_INIT, readings), 12)
    assert lost.code == ErrorCode.PLATFORM_LOST and lost.plan is None
    assert lost.message == (
        "the measured state does not hold the platform: the measured tensions, 194.2 N in all, "
        "cannot carry the platform's weight of 196.2 N"
    )


def test_the_platform_is_lost_once_the_measured_stiffness_has_a_negative_eigenvalue(robot):
    """C_init at r_init, soft cables: at the height of the centre of mass where the measured K's
    smallest eigenvalue is zero (within its tolerance) the state is held, minimal-stable, no step;
    1 mm higher it is ERROR_PLATFORM_LOST naming that eigenvalue."""
    tensions = balancing(robot, C_INIT, R_INIT, {})  # c on the gravity line: the same at any height

    def state(height):
        return measured(soft(height), C_INIT, R_INIT, tensions)

    def tolerance(height):
        return zero_tolerance(state(height).eigenvalues[None], robot.criterion.eigenvalue_tolerance)[0]

    edge = zero_crossing(lambda height: state(height).eigenvalues[0], 1.5, 2.0, 0.5 * tolerance(1.75))
    assert -tolerance(edge) < state(edge).eigenvalues[0] < 0
    kept = recover(soft(edge), state(edge), 12)
    assert kept.code == ErrorCode.NONE and "no step" in kept.message, kept.message
    tipping = state(edge + 1e-3)
    lost = recover(soft(edge + 1e-3), tipping, 12)
    assert lost.code == ErrorCode.PLATFORM_LOST and lost.plan is None
    assert lost.message == (
        "the measured state does not hold the platform: unstable: stiffness eigenvalue "
        f"{tipping.eigenvalues[0]:.6g} < 0 with the measured tensions"
    )


# -- the "held" rule of the search ------------------------------------------------------------------
def test_a_state_is_held_with_its_smallest_eigenvalue_exactly_at_minus_the_zero_tolerance(robot):
    """_held on given eigenvalues (1000 the largest: tolerance 1e-6): -tol is zero, labile and
    minimal-stable; one ulp below is negative, not held, unstable (Eq. 15)."""
    cables, f = C_INIT, balancing(robot, C_INIT, R_INIT, {})
    lam = np.array([0.0, 2.0, 3.0, 4.0, 5.0, 1000.0])
    tol = robot.criterion.eigenvalue_tolerance * 1000.0
    lam[0] = -tol
    state = _held(robot, cables, f, lam, tol, True)
    assert state.held and state.minimal_stable and state.classification == Classification.LABILE.label
    lam[0] = math.nextafter(-tol, -math.inf)
    state = _held(robot, cables, f, lam, tol, True)
    assert not state.held and state.classification == Classification.UNSTABLE.label
    assert state.reason == f"unstable: stiffness eigenvalue {lam[0]:.6g} < 0 (Eq. 15)"


def test_the_search_passes_a_state_with_a_zero_eigenvalue_and_refuses_a_negative_one(robot):
    """The fault case with soft cables and 12:7 at f_max + 3 N: only the set without 8:4 (1.83 N
    outside) is no worse. At the height where its smallest eigenvalue is zero the recovery goes
    through it (detach 8:4, attach 1:1); 1 mm higher it is not held and nothing is planned, though
    its tensions are still no worse."""
    reading = robot.force_max + 3.0

    def smallest(height):
        return first_level(soft(height), over_limit(soft(height), reading))[(8, 4)].min_eigenvalue

    edge = zero_crossing(smallest, 0.0, 0.5, 1e-10)  # the zero tolerance: 1e-9 of K's largest, > 1e-7
    through = recover(soft(edge), over_limit(soft(edge), reading), CELL_8)
    assert through.code == ErrorCode.NONE, through.message
    steps = through.plan.steps
    assert [(s.action, s.cable) for s in steps] == [(START, None), (DETACH, (8, 4)), (ATTACH, (1, 1))]
    assert -1e-10 < steps[1].min_eigenvalue < 0 and steps[1].classification == Classification.INFEASIBLE.label
    higher = edge + 1e-3
    state = over_limit(soft(higher), reading)
    assert state.held, state.held_reason
    detached = first_level(soft(higher), state)[(8, 4)]
    assert not detached.held and 0 < detached.violation <= 3.0
    refused = recover(soft(higher), state, CELL_8)
    assert refused.code == ErrorCode.NO_PLAN and not refused.plan.success and not refused.plan.steps
    assert refused.message == no_plan_from_c7(reading)


# -- "no state worse than the current one" ----------------------------------------------------------
def edge_robot(v: float):
    """The reference robot with f_max moved (by < 1 mN) so that a float reading x above it has
    (x - f_max) + NO_WORSE_TOLERANCE f_max == v exactly, as recover computes it; and x."""
    ulp = math.ulp(1600.0)
    over = math.floor((v - NO_WORSE_TOLERANCE * 1600.0) / ulp) * ulp  # a multiple of f_max's ulp
    f_max = (v - over) / NO_WORSE_TOLERANCE
    robot = variant(cables={"force_max": f_max})
    reading = robot.force_max + over
    assert (reading - robot.force_max) + NO_WORSE_TOLERANCE * robot.force_max == v
    return robot, reading


def test_no_worse_admits_a_state_exactly_at_the_tolerance_and_refuses_one_ulp_beyond(robot):
    """The fault case: the current state violates the limits by d (12:7 above f_max), the set
    without 8:4 by v (3:2 and 4:3 both v below f_min: the largest distance counts, not their sum,
    and not per cable or per limit). With d + NO_WORSE_TOLERANCE f_max == v the recovery goes
    through that set; with d one ulp less it is refused and, no other set being as good, nothing
    is planned."""
    v = first_level(robot, over_limit(robot, robot.force_max + 1.83))[(8, 4)].violation
    assert 1.83 < v < 1.84
    edge, reading = edge_robot(v)
    state = over_limit(edge, reading)
    level = first_level(edge, state)
    assert level[(8, 4)].violation == v  # f_max does not change the unique tensions of 6 cables
    assert sorted(level.values(), key=lambda h: h.violation)[1].violation > 8.0  # the next best: 3:2 detached
    through = recover(edge, state, CELL_8)
    assert through.code == ErrorCode.NONE, through.message
    assert through.message == (
        f"recovery in 2 cable step(s) from {C7_START} (cable 12:7 needs {reading:.2f} N > f_max = 1600 N) to "
        "1:1,3:2,4:3,9:5,11:6,12:7,16:8, minimal-stable at the current pose (7 usable winches)"
    )
    start, detached, attached = through.plan.steps
    assert [(s.action, s.cable) for s in (start, detached, attached)] == [
        (START, None),
        (DETACH, (8, 4)),
        (ATTACH, (1, 1)),
    ]
    worst = violation(edge, start.tensions)
    assert worst == reading - edge.force_max and worst < v == violation(edge, detached.tensions)
    tensions = dict(zip(detached.configuration, detached.tensions, strict=True))
    below = {c: edge.force_min - f for c, f in tensions.items() if f < edge.force_min}
    assert sorted(below) == [(3, 2), (4, 3)] and max(below.values()) == v and sum(below.values()) > 2 * worst
    assert max(tensions.values()) < edge.force_max  # 12:7 back within the limits
    assert violation(edge, attached.tensions) == 0.0 and attached.classification == Classification.STABLE.label
    beyond = math.nextafter(reading, 0.0)
    refused = recover(edge, over_limit(edge, beyond), CELL_8)
    assert refused.code == ErrorCode.NO_PLAN and not refused.plan.success and not refused.plan.steps
    assert refused.message == no_plan_from_c7(beyond)


def test_no_state_on_the_way_needs_a_cable_to_push(robot):
    """12:7 at f_max + 8.83 N: the set without 3:2 needs 8:4 at -3.11 N, 8.11 N below f_min, which
    the violation measure alone would admit (8.11 <= 8.83) though no cable can push (the cell
    refuses below 0 N too): the search refuses a state with a pushing cable."""
    reply = recover(robot, over_limit(robot, robot.force_max + 8.834), CELL_8)
    assert reply.code in (ErrorCode.NONE, ErrorCode.NO_PLAN), reply.message
    for step in reply.plan.steps:
        assert min(step.tensions) >= 0.0, f"{step.action} {step.cable}: {min(step.tensions):.2f} N"


# -- the jam rule -----------------------------------------------------------------------------------
def slack_ninth(robot, pinned: dict, faults=()):
    """C_init and 17:1 at r_init, 17:1 reading 0.4 N (4.6 N below f_min), ``pinned`` readings, the
    others balancing within the limits."""
    tensions = balancing(robot, S9, R_INIT, {SLACK: 0.4, **pinned})
    free = [f for c, f in zip(S9, tensions, strict=True) if c not in pinned and c != SLACK]
    assert robot.force_min < min(free) and max(free) < robot.force_max
    return measured(robot, S9, R_INIT, tensions, faults)


@pytest.mark.parametrize(
    ("cable", "winch", "limit", "outward"),
    [((12, 7), 7, "force_max", math.inf), ((1, 1), 1, "force_min", 0.0)],
    ids=["on f_max", "on f_min"],
)
def test_a_jammed_cable_on_a_limit_is_kept_and_one_ulp_beyond_nothing_is_planned(robot, cable, winch, limit, outward):
    """A jammed cable reading exactly f_max (f_min) is within the limits: the recovery keeps it at
    that tension in every state; one ulp beyond, no step at this pose can change it: ERROR_NO_PLAN."""
    on = getattr(robot, limit)
    jam = (WinchFault(winch, Fault.WINCH_JAM, cable, True),)
    kept = recover(robot, slack_ninth(robot, {cable: on}, jam), 12)
    assert kept.code == ErrorCode.NONE, kept.message
    assert len(kept.plan.steps) == 2
    for step in kept.plan.steps:
        assert dict(zip(step.configuration, step.tensions, strict=True))[cable] == on
    beyond = math.nextafter(on, outward)
    refused = recover(robot, slack_ninth(robot, {cable: beyond}, jam), 12)
    assert refused.code == ErrorCode.NO_PLAN and not refused.plan.success and not refused.plan.steps
    assert refused.message == (
        f"the cable {cable[0]}:{cable[1]} of jammed winch {winch} measures {beyond:.2f} N, outside [5, 1600] N: "
        "at the current pose its tension cannot change (only a move could, and a jammed winch's cable is not moved)"
    )


def test_the_search_never_detaches_a_jammed_cable_nor_changes_its_tension(robot):
    """1:1 reads 30 N beside the slack 17:1. On a healthy winch the best recovery detaches 17:1
    and 1:1 pulls 768 N after it; jammed, every state keeps 1:1 at its 30 N (at most 25 N of margin)
    and no step detaches it, though detaching it would leave more margin."""
    healthy = recover(robot, slack_ninth(robot, {(1, 1): 30.0}), 12)
    assert healthy.code == ErrorCode.NONE, healthy.message
    assert [(s.action, s.cable) for s in healthy.plan.steps][1] == (DETACH, SLACK)
    assert dict(zip(healthy.plan.steps[1].configuration, healthy.plan.steps[1].tensions, strict=True))[(1, 1)] > 700.0
    jam = (WinchFault(1, Fault.WINCH_JAM, (1, 1), True),)
    jammed = recover(robot, slack_ninth(robot, {(1, 1): 30.0}, jam), 12)
    assert jammed.code == ErrorCode.NONE, jammed.message
    steps = jammed.plan.steps
    assert len(steps) == 2 and all(s.cable != (1, 1) for s in steps)
    for step in steps:
        assert dict(zip(step.configuration, step.tensions, strict=True))[(1, 1)] == 30.0
    assert jammed.plan.bottleneck == pytest.approx(25.0, abs=1e-9)
    (without,) = held_states(robot, [tuple(c for c in steps[0].configuration if c != (1, 1))], R_INIT_POSE, {})
    assert without.minimal_stable and without.tension_margin > 100.0  # what detaching it would give


def test_a_jammed_free_winch_is_out_of_service_a_jammed_attached_one_keeps_its_cable(robot):
    """The same minimal-stable C_init, a jam reported by a free winch that held 17:1 before
    (detached): 11 usable winches; by the winch holding 1:1: its cable stays, 12 usable."""
    tensions = balancing(robot, C_INIT, R_INIT, {})
    free = recover(
        robot, measured(robot, C_INIT, R_INIT, tensions, (WinchFault(9, Fault.WINCH_JAM, SLACK, False),)), 12
    )
    assert free.code == ErrorCode.NONE and free.plan.max_cables == 11
    assert free.message.endswith("already holds the pose minimal-stably (11 usable winches): no step")
    held = recover(
        robot, measured(robot, C_INIT, R_INIT, tensions, (WinchFault(1, Fault.WINCH_JAM, (1, 1), True),)), 12
    )
    assert held.code == ErrorCode.NONE and held.plan.max_cables == 12
    assert held.message.endswith("already holds the pose minimal-stably (12 usable winches): no step")


def test_a_plan_that_detaches_or_moves_a_jammed_cable_is_refused_one_that_keeps_it_is_pinned(robot, experiment_1):
    """pinned_plan on planner plans at r_init with 1:1 jammed at 700 N: attaching 17:1 keeps 1:1
    (pinned at 700 N in every state); attaching 17:1 and dropping 1:1 detaches it (a ramp to 0 N);
    experiment 1 keeps 1:1 until its move, which would change 1:1's length."""
    faults = CellFaults(12, {(1, 1): 700.0}, {(1, 1): 1}, (WinchFault(1, Fault.WINCH_JAM, (1, 1), True),))
    keep = plan(robot, C_INIT, S9, R_INIT_POSE, R_INIT_POSE, 12)
    assert keep.success, keep.message
    pinned, why = pinned_plan(robot, keep, faults)
    assert why is None and [s.action for s in pinned.steps] == [s.action for s in keep.steps]
    for step in pinned.steps:
        assert dict(zip(step.configuration, step.tensions, strict=True))[(1, 1)] == 700.0
    drop = plan(robot, C_INIT, S9[1:], R_INIT_POSE, R_INIT_POSE, 12)
    assert drop.success and any(s.action == DETACH and s.cable == (1, 1) for s in drop.steps), drop.message
    assert pinned_plan(robot, drop, faults) == (None, "it detaches 1:1 of jammed winch 1 (a ramp to 0 N)")
    moving = experiment_1
    first_move = next(i for i, s in enumerate(moving.steps) if s.action == MOVE)
    assert all((1, 1) in s.configuration for s in moving.steps[: first_move + 1])
    assert pinned_plan(robot, moving, faults) == (
        None,
        "it moves the platform, which changes the tension of 1:1 of jammed winch 1",
    )


def test_a_plan_holding_with_a_jammed_cable_on_f_max_is_pinned_one_ulp_above_is_refused(robot):
    """The plan attaching 17:1 to C_init at r_init, 12:7 jammed: fixed at exactly f_max every state
    is minimal-stable (12:7 on its limit, margin 0 N); one ulp above, its first state is not."""
    keep = plan(robot, C_INIT, S9, R_INIT_POSE, R_INIT_POSE, 12)
    jam = (WinchFault(7, Fault.WINCH_JAM, OVER, True),)
    pinned, why = pinned_plan(robot, keep, CellFaults(12, {OVER: robot.force_max}, {OVER: 7}, jam))
    assert why is None
    for step in pinned.steps:
        assert dict(zip(step.configuration, step.tensions, strict=True))[OVER] == robot.force_max
        assert step.tension_margin == 0.0 and violation(robot, step.tensions) == 0.0
    above = math.nextafter(robot.force_max, math.inf)
    assert pinned_plan(robot, keep, CellFaults(12, {OVER: above}, {OVER: 7}, jam)) == (
        None,
        "step 0 (start 1:1,3:2,4:3,8:4,9:5,11:6,12:7,16:8) with 12:7 at 1600.00 N fixed: "
        "cable 12:7 needs 1600.00 N > f_max = 1600 N",
    )
