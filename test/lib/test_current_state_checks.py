"""The measured state's checks at their boundaries and in their words (current_state, no ROS).

Measured states are built here from first principles: the cable lengths of a pose computed from
the anchors, and the tensions the criterion balances the platform with there (C_init at r_init:
768-837 N). The eigenvalue check is reached through :func:`current_state.assess` with soft cables
(E = 1 MPa, E A = 28 N: the axial stiffness no longer hides the rest of K) and the centre of mass
above the platform's centre, which makes the platform an inverted pendulum; its threshold is also
tested on :func:`current_state._unstable_reason` itself, where an eigenvalue can sit exactly on it.
"""

import math

import numpy as np
import pytest
from physics_cases import C_INIT, R_INIT, cable_lengths, reference_dict, structure_matrix, variant

from cdpr_reconfig_ros.cell.plant import CableSet, Load, gradient_hessian, unstretched_for
from cdpr_reconfig_ros.configuration import anchor_arrays
from cdpr_reconfig_ros.operation.current_state import (
    LIMIT_TOLERANCE,
    MeasuredState,
    WinchFault,
    _unstable_reason,
    assess,
)
from cdpr_reconfig_ros.stability.criterion import check
from cdpr_reconfig_ros.vocabulary import Fault

WARM = np.asarray(R_INIT) + [0.01, -0.01, 0.01]  # the estimate's warm start, 1.7 cm off


def balanced(robot, cables=C_INIT):
    """C_init's lengths at r_init (unrotated) and the criterion's balancing tensions there."""
    res = check(robot, cables, R_INIT)
    assert res.minimal_stable, res.reason
    return cable_lengths(robot, cables, R_INIT, np.eye(3)), np.array(res.tensions)


def assessed(robot, cables, lengths, tensions, **kwargs):
    return assess(robot, MeasuredState(tuple(cables), lengths, tensions), WARM, np.eye(3), **kwargs)


def with_limits(**limits):
    """The reference robot with other tension limits [N] (f_ref between them)."""
    cables = {**reference_dict()["cables"], **limits}
    robot = variant(cables=cables, criterion={"reference_tension": (cables["force_min"] + cables["force_max"]) / 2})
    assert (robot.force_min, robot.force_max) == (cables["force_min"], cables["force_max"])  # the exact floats
    return robot


def solve_float(f, target, start):
    """A float x near ``start`` with f(x) == target exactly (f increasing), stepping by ulps."""
    x = start
    for _ in range(200):
        y = f(x)
        if y == target:
            return x
        x = math.nextafter(x, math.inf if y < target else -math.inf)
    raise AssertionError(f"no float x with f(x) == {target!r} near {start!r}")


# -- WinchFault.describe -------------------------------------------------------------------------------
def test_a_winch_fault_is_described_with_its_connection_or_none():
    broke = WinchFault(3, Fault.CABLE_BREAK, (9, 5), False)
    assert broke.describe() == "winch 3 (9:5, detached) has a broken cable"
    lost = WinchFault(7, Fault.CABLE_BREAK, None, False)
    assert lost.describe() == "winch 7 (no known connection, detached) has a broken cable"
    jam = WinchFault(4, Fault.WINCH_JAM, (12, 7), True)
    assert jam.describe() == "winch 4 (12:7) is jammed: its drum cannot pay cable in or out"
    idle_jam = WinchFault(11, Fault.WINCH_JAM, None, True)
    assert idle_jam.describe() == "winch 11 (no known connection) is jammed: its drum cannot pay cable in or out"


# -- no cable attached -------------------------------------------------------------------------------
def test_a_state_without_cables_keeps_its_faults_and_has_no_tensions(robot):
    """Every cable broke: the assessment still carries the winches' faults (what the operator is
    told) and no tension; it is neither minimal-stable nor held."""
    faults = (WinchFault(1, Fault.CABLE_BREAK, (1, 1), False), WinchFault(2, Fault.CABLE_BREAK, None, False))
    result = assess(robot, MeasuredState((), np.zeros(0), np.zeros(0), faults), WARM, np.eye(3))
    assert result.faults == faults
    assert result.tensions == ()
    assert result.reason == result.held_reason == "no cable is attached"
    assert not result.minimal_stable and not result.held


# -- the equilibrium residual: the moment at its tolerance ----------------------------------------------
def test_a_moment_residual_exactly_at_the_tolerance_is_allowed(robot):
    """Tensions changed along a direction that keeps the force balanced (null space of the force
    rows of A^T) leave a pure moment residual; the tolerance equal to it is allowed, the default
    2 N m below it refuses the state."""
    lengths, tensions = balanced(robot)
    at = structure_matrix(robot, C_INIT, R_INIT, np.eye(3))
    _, _, vt = np.linalg.svd(at[:3])
    null = vt[3:]  # (5, 8): tension changes with no net force
    delta = null[np.argmax(np.linalg.norm(at[3:] @ null.T, axis=0))]
    delta *= 3.0 / np.linalg.norm(at[3:] @ delta)  # 3 N m of moment, 0 N of force
    result = assessed(robot, C_INIT, lengths, tensions + delta)
    assert result.residual_moment == pytest.approx(3.0, rel=1e-6) and result.residual_force < 1e-9
    assert result.reason.startswith("the measured tensions do not balance the platform")
    assert "(tolerance 2)" in result.reason
    exact = assessed(robot, C_INIT, lengths, tensions + delta, force_tolerance=result.residual_moment)
    assert exact.residual_moment == result.residual_moment
    assert exact.minimal_stable and exact.held, exact.reason


# -- the tension limits ---------------------------------------------------------------------------------
def test_a_tension_exactly_on_the_widened_upper_limit_is_allowed_and_one_ulp_beyond_is_not(robot):
    """f_max chosen so that f_max + LIMIT_TOLERANCE f_max is the largest measured tension exactly."""
    lengths, tensions = balanced(robot)
    top = float(tensions.max())
    f_max = solve_float(lambda x: x + LIMIT_TOLERANCE * x, top, top / (1 + LIMIT_TOLERANCE))
    assert top - f_max > 0.5 * LIMIT_TOLERANCE * f_max  # well beyond a tolerance relative to 1/f_max
    on = with_limits(force_max=f_max)
    result = assessed(on, C_INIT, lengths, tensions)
    assert result.minimal_stable, result.reason
    beyond = tensions.copy()
    i = int(np.argmax(tensions))
    beyond[i] = math.nextafter(top, math.inf)
    result = assessed(on, C_INIT, lengths, beyond)
    a, b = C_INIT[i]
    assert result.reason == f"cable {a}:{b} measures {beyond[i]:.3f} N > f_max = {f_max:g} N"
    assert result.held  # beyond a limit, but balanced and stable


def test_a_tension_exactly_on_the_widened_lower_limit_is_allowed_and_one_ulp_below_is_not(robot):
    """f_min chosen so that f_min - LIMIT_TOLERANCE f_max is the smallest measured tension exactly."""
    lengths, tensions = balanced(robot)
    low, tol = float(tensions.min()), LIMIT_TOLERANCE * robot.force_max
    f_min = solve_float(lambda x: x - tol, low, low + tol)
    on = with_limits(force_min=f_min)
    result = assessed(on, C_INIT, lengths, tensions)
    assert result.minimal_stable, result.reason
    below = tensions.copy()
    i = int(np.argmin(tensions))
    below[i] = math.nextafter(low, -math.inf)
    result = assessed(on, C_INIT, lengths, below)
    a, b = C_INIT[i]
    assert result.reason == f"cable {a}:{b} measures {below[i]:.3f} N < f_min = {f_min:g} N"


@pytest.mark.parametrize("reading, shown", [(0.4, "0.400"), (-0.3, "0.000")])
def test_a_slack_ninth_cable_is_refused_with_its_reading(robot, reading, shown):
    """A ninth cable (17:1) measuring 0.4 N leaves the platform balanced (0.4 N of residual) but
    lies below f_min = 5 N; a negative reading (a sensor offset) is shown as 0 N."""
    lengths, tensions = balanced(robot)
    cables = (*C_INIT, (17, 1))
    extra = cable_lengths(robot, [(17, 1)], R_INIT, np.eye(3))
    result = assessed(robot, cables, np.append(lengths, extra), np.append(tensions, reading))
    assert result.estimate.observable and result.residual_force == pytest.approx(abs(reading), rel=1e-6)
    assert result.reason == f"cable 17:1 measures {shown} N < f_min = 5 N"
    assert result.held


# -- the stiffness eigenvalues with the measured tensions ----------------------------------------------
def tall_soft(height):
    """Soft cables (E = 1 MPa) and the centre of mass ``height`` m above the platform's centre."""
    return variant(cables={"youngs_modulus": 1e6}, platform={"center_of_mass": [0.0, 0.0, height]})


def plant_eigenvalues(robot, lengths, tensions):
    """Eigenvalues of K from the plant's Hessian of the potential (an independent computation):
    K = hess U - sum (E A / l0 - E A / l) A_i A_i^T, l0 the unstretched lengths of the tensions."""
    a, b = anchor_arrays(robot, C_INIT)
    cs = CableSet(a, b, unstretched_for(lengths, tensions, robot.axial_stiffness), robot.axial_stiffness)
    _, hess = gradient_hessian(cs, Load(robot.gravity_wrench(), robot.center_of_mass), np.asarray(R_INIT), np.eye(3))
    at = structure_matrix(robot, C_INIT, R_INIT, np.eye(3))
    dk = robot.axial_stiffness / cs.unstretched - robot.axial_stiffness / lengths
    return np.linalg.eigvalsh(hess - (at * dk) @ at.T)


def test_a_measured_state_that_tips_over_is_unstable_and_not_held():
    """With soft cables and the centre of mass 2 m up, K has one negative eigenvalue (tipping
    about one axis; -m g h per metre of h): the balanced state within the limits is refused and not
    held, the message showing that eigenvalue."""
    robot = tall_soft(2.0)
    lengths, tensions = balanced(variant(cables={"youngs_modulus": 1e6}))  # c on the gravity line: same tensions
    result = assessed(robot, C_INIT, lengths, tensions)
    lam = result.eigenvalues
    np.testing.assert_allclose(lam, plant_eigenvalues(robot, lengths, tensions), rtol=1e-6, atol=1e-6)
    assert lam[0] < -10.0 < 10.0 < lam[1]  # one negative eigenvalue only
    expected = f"unstable: stiffness eigenvalue {lam[0]:.6g} < 0 with the measured tensions"
    assert result.reason == result.held_reason == expected
    assert not result.minimal_stable and not result.held
    assert robot.force_min <= tensions.min() and tensions.max() <= robot.force_max
    assert result.residual_force < 1e-9 and result.residual_moment < 1e-9


def test_a_measured_state_on_the_edge_of_tipping_counts_as_stable():
    """The height of the centre of mass where the smallest eigenvalue crosses zero (bisection):
    there it is within the zero tolerance (1e-9 of the largest), which counts as zero, so the state
    is minimal-stable; 1 mm higher it is unstable."""
    lengths, tensions = balanced(variant(cables={"youngs_modulus": 1e6}))

    def smallest(height):
        return assessed(tall_soft(height), C_INIT, lengths, tensions)

    lo, hi = 1.5, 2.0  # stable, unstable
    assert smallest(lo).eigenvalues[0] > 0 > smallest(hi).eigenvalues[0]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        result = smallest(mid)
        tol = 1e-9 * np.abs(result.eigenvalues).max()
        if abs(result.eigenvalues[0]) < 0.5 * tol:
            break
        lo, hi = (mid, hi) if result.eigenvalues[0] > 0 else (lo, mid)
    else:
        raise AssertionError("no height with a zero eigenvalue found")
    assert result.minimal_stable and result.held, result.reason
    tipping = smallest(mid + 1e-3)
    assert tipping.eigenvalues[0] < -tol and tipping.reason.startswith("unstable: stiffness eigenvalue")


def test_the_eigenvalue_threshold_is_the_zero_tolerance_exactly(robot):
    """_unstable_reason on given eigenvalues: the zero tolerance is 1e-9 of the largest |lambda|
    (here 1000: 1e-6); an eigenvalue at -tol is zero, one ulp below is negative; only the smallest
    (first) eigenvalue is checked and shown."""
    tol = robot.criterion.eigenvalue_tolerance * 1000.0
    lam = np.array([-tol, 2.0, 3.0, 4.0, 5.0, 1000.0])
    assert _unstable_reason(robot, lam) is None
    assert _unstable_reason(robot, np.array([0.0, 2.0, 3.0, 4.0, 5.0, 1000.0])) is None
    assert _unstable_reason(robot, np.array([0.5 * tol, 2.0, 3.0, 4.0, 5.0, 1000.0])) is None
    lam[0] = math.nextafter(-tol, -math.inf)
    assert _unstable_reason(robot, lam) == f"unstable: stiffness eigenvalue {lam[0]:.6g} < 0 with the measured tensions"
    negative = np.array([-5.0, 2.0, 3.0, 4.0, 5.0, 1000.0])
    assert _unstable_reason(robot, negative) == "unstable: stiffness eigenvalue -5 < 0 with the measured tensions"
