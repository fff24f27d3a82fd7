"""The simulated cell's safety holds, each at its boundary, built from the physics (no ROS).

Where a limit is a setting, the physics gives the value (a platform that settles off its pose
beside a jammed winch, a cable that lags its ramp in a softer true cable stock) and the setting
is put a millionth either side of it: inside, the cell goes on; outside, it stops as the rule
says, at that step or tick and in its words. The rules (:mod:`cdpr_reconfig_ros.cell.execution`,
:mod:`cdpr_reconfig_ros.cell.setpoints`):

* before a step, the state after it solved in the file's physics is held (labile counts, unstable
  does not), with tensions in [f_min, f_max] (widened by ``tension_tolerance`` * f_max), within
  max_pose_error / max_orientation_error of the planned pose; so is the plan's start;
* during a step every measured tension is within its limits (the cable being attached or
  detached [0, f_max], the attached one [f_min, f_max] at the end of its ramp) and the measured
  pose within the pose limits of the set-point, else the cell holds;
* a platform the plant does not hold during a tick is a fault.
"""

import dataclasses
import math

import numpy as np
import pytest
from execution_cases import DT, FAST, new_cell, run
from physics_cases import C_INIT, R_INIT, reference_dict, structure_matrix, variant
from scipy.linalg import null_space
from scipy.spatial.transform import Rotation

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros.cell import setpoints as sp
from cdpr_reconfig_ros.cell.execution import DONE, EXECUTING, FAULT, HOLDING, REFUSED, Cell
from cdpr_reconfig_ros.cell.model_error import ModelError, TrueCell, true_cell
from cdpr_reconfig_ros.cell.plant import LABILE, STABLE, UNSTABLE, CableSet, Load, gradient_hessian, solve_equilibrium
from cdpr_reconfig_ros.cell.winch_sim import WINCH_JAM, WinchSimulation
from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.planning.plans import DETACH, MOVE, START, PlanStep
from cdpr_reconfig_ros.stability.criterion import check

INSIDE, OUTSIDE = 1.0 + 1e-6, 1.0 - 1e-6  # a limit just above / just below the value it is set to
LOOSE = {"max_pose_error": 10.0, "max_orientation_error": 10.0, "tension_tolerance": 1000.0}  # never trips


def state_step(robot, action, cable, position, cables, rotation=None) -> PlanStep:
    """A plan step into ``cables`` at the pose, with the criterion's tensions there."""
    pose = Pose.of(position, rotation)
    res = check(robot, cables, pose.position, pose.orientation)
    assert res.minimal_stable, res.reason
    return PlanStep(action, cable, pose, cfg.canonical(cables), res.tensions, res.classification, 0.0, 0.0)


def move_index(steps) -> int:
    return next(i for i, s in enumerate(steps) if s.action == MOVE)


# -- before a step: held ---------------------------------------------------------------------------
@pytest.mark.parametrize(("below", "status"), [(0.0, LABILE), (0.001, UNSTABLE)])
def test_the_state_after_a_step_is_held_when_labile_and_refused_when_unstable(below, status):
    """The platform hanging from one cable on a platform anchor ``below`` m under its centre of
    mass: at it the platform turns freely (zero eigenvalues, labile: held), 1 mm under it the
    platform tips (rotational stiffness -m g d = -0.196 N m/rad: refused)."""
    anchors = dict(reference_dict()["platform"]["anchors"])
    anchors[9] = [0.0, 0.0, -below]
    robot = variant(platform={"anchors": anchors})
    cables, weight = ((10, 9),), robot.mass * 9.81
    a, b = cfg.anchor_arrays(robot, cables)
    length = 1.5
    position = a[0] - b[0] - (0.0, 0.0, length)
    l0 = np.array([robot.axial_stiffness * length / (robot.axial_stiffness + weight)])
    eq = solve_equilibrium(
        CableSet(a, b, l0, robot.axial_stiffness),
        Load(robot.gravity_wrench(), robot.center_of_mass),
        position,
        np.eye(3),
        (robot.bounds_min - 1.0, robot.bounds_max + 1.0),
    )
    assert eq.status == status and eq.tensions[0] == pytest.approx(weight, rel=1e-9)
    step = PlanStep(DETACH, (1, 1), Pose.of(eq.position), cables, (weight,), status, 0.0, 0.0)
    why = sp.precheck(robot, step, eq, FAST)
    if status == UNSTABLE:
        assert eq.eigenvalues[0] == pytest.approx(-weight * below, rel=1e-3)
        assert why == f"the state after it is not held: unstable (min eigenvalue {eq.eigenvalues[0]:.4g})"
    else:
        assert why is None


# -- before a step: the attached cable's tension ---------------------------------------------------------
def attach_with(robot, experiment_1, tension: float) -> tuple[PlanStep, PlanStep]:
    """Experiment 1's START and first ATTACH (5:3 at r_init), the attached cable's planned tension
    moved to ``tension`` [N] along the null space of A^T (the other 8 stay in their limits)."""
    start, attach = experiment_1.steps[:2]
    cables = cfg.as_cables(attach.configuration)
    k = cables.index(tuple(attach.cable))
    null = null_space(structure_matrix(robot, cables, np.asarray(attach.pose.position), np.eye(3)))
    direction = null @ null[k]  # the projection of e_k onto the null space
    tensions = np.asarray(attach.tensions) + (tension - attach.tensions[k]) / direction[k] * direction
    others = np.delete(tensions, k)
    assert others.min() > robot.force_min + 100 and others.max() < robot.force_max - 100
    return start, dataclasses.replace(attach, tensions=tuple(float(f) for f in tensions))


@pytest.mark.parametrize("inside", [True, False], ids=["inside", "outside"])
def test_an_attach_whose_cable_would_settle_below_f_min_is_refused(robot, experiment_1, inside):
    """Tension tolerance 1e-3: the floor is f_min - 1.6 N = 3.4 N; the cable planned 0.05 N above it
    is attached (the ramp ends there), 0.05 N below it the step is refused."""
    settings = dataclasses.replace(FAST, tension_tolerance=1e-3)
    floor = robot.force_min - settings.tension_tolerance * robot.force_max
    target = floor + (0.05 if inside else -0.05)
    start, attach = attach_with(robot, experiment_1, target)
    cell = new_cell(robot, settings)
    ex = cell.execute([start, attach])
    run(cell)
    if inside:
        assert ex.state == DONE, ex.message
        measured = cell.sim.tension(attach.cable)
        assert measured == pytest.approx(target, abs=1e-6) and measured < robot.force_min
    else:
        assert ex.state == REFUSED and ex.completed == 1
        assert ex.message == (
            "step 1 (attach 5:3) refused, holding the current state: the state after it violates a tension "
            f"limit: cable 5:3 at {target:.2f} N beyond f_min = 5 N"
        )
        assert attach.cable not in cell.sim.configuration()


# -- before a step: the pose it settles at ----------------------------------------------------------------
SHORT = np.add(R_INIT, (0.005, 0.0, 0.0))  # m: a 5 mm move of C_init


def jammed_short_move(robot, settings):
    """C_init moving 5 mm in x with the winch of 9:5 jammed before the plan starts; the execution
    after it stopped, and the equilibrium the cell's pre-check solves for the end of the move
    (computed here: the planned l0 at the end pose, the jammed winch's l0 as it is)."""
    start, move = state_step(robot, START, None, R_INIT, C_INIT), state_step(robot, MOVE, None, SHORT, C_INIT)
    cell = new_cell(robot, settings)
    jammed = cell.sim.winch_of((9, 5))
    cell.inject(jammed.winch_id, WINCH_JAM)
    cables = cfg.as_cables(move.configuration)
    l0 = sp.unstretched(robot, cables, move.pose.position, np.eye(3), move.tensions)
    l0[cables.index((9, 5))] = jammed.unstretched
    eq = solve_equilibrium(
        CableSet(*cfg.anchor_arrays(robot, cables), l0, robot.axial_stiffness),
        Load(robot.gravity_wrench(), robot.center_of_mass),
        np.asarray(move.pose.position, dtype=float),
        np.eye(3),
        cell.sim.bounds(),
    )
    ex = cell.execute([start, move])
    run(cell)
    return ex, move, eq


@pytest.mark.parametrize("limit", ["max_pose_error", "max_orientation_error"])
def test_a_move_that_would_settle_off_its_pose_by_the_limit_runs_and_beyond_it_is_refused(robot, limit):
    """Beside the jammed cable the end of the move settles 0.79 mm / 0.113 deg off (default
    limits 5 mm / 0.01 rad pass it); the limit under test is put just above and just below."""
    probe, move, eq = jammed_short_move(robot, dataclasses.replace(FAST, **LOOSE))
    dp, dq = sp.pose_errors(move.pose, eq.position, eq.rotation)
    assert eq.held and 7.8e-4 < dp < 7.9e-4 and 1.9e-3 < dq < 2.0e-3
    assert probe.state == DONE, probe.message
    error = dp if limit == "max_pose_error" else dq
    inside = dataclasses.replace(FAST, **{limit: error * INSIDE})
    ex, _, _ = jammed_short_move(robot, inside)
    assert ex.state != REFUSED and ex.completed == 2, ex.message  # the move ran to its end
    outside = dataclasses.replace(FAST, **{limit: error * OUTSIDE})
    ex, _, _ = jammed_short_move(robot, outside)
    assert ex.state == REFUSED and ex.completed == 1
    assert ex.message.endswith(
        f"refused, holding the current state: the platform would settle {dp * 1000:.2f} mm / "
        f"{math.degrees(dq):.3f} deg from the planned pose (max_pose_error {outside.max_pose_error * 1000:g} mm)"
    )


@pytest.mark.parametrize("limit", ["max_pose_error", "max_orientation_error"])
def test_a_plan_starting_off_the_measured_pose_by_the_limit_starts_and_beyond_it_is_refused(robot, limit):
    """The plan's START 3 mm off in x, or turned 4 mrad about z, from where the cell measures C_init."""
    if limit == "max_pose_error":
        first = state_step(robot, START, None, np.add(R_INIT, (0.003, 0.0, 0.0)), C_INIT)
    else:
        first = state_step(robot, START, None, R_INIT, C_INIT, Rotation.from_rotvec((0.0, 0.0, 0.004)).as_quat())
    probe = new_cell(robot, dataclasses.replace(FAST, **LOOSE)).execute([first])
    assert probe.state == EXECUTING
    dp, dq = sp.pose_errors(first.pose, *probe.measured_pose)
    error = dp if limit == "max_pose_error" else dq
    assert error == pytest.approx(0.003 if limit == "max_pose_error" else 0.004, rel=1e-6)
    inside = new_cell(robot, dataclasses.replace(FAST, **{limit: error * INSIDE})).execute([first])
    assert inside.state == EXECUTING, inside.message
    settings = dataclasses.replace(FAST, **{limit: error * OUTSIDE})
    outside = new_cell(robot, settings).execute([first])
    assert outside.state == REFUSED and outside.message.startswith("plan refused: its initial pose (")
    assert outside.message.endswith(
        f"(error {dp * 1000:.2f} mm, {math.degrees(dq):.3f} deg; max_pose_error {settings.max_pose_error * 1000:g} mm)"
    )


# -- during a step: the attached cable at the end of its ramp -----------------------------------------------
SOFT = ModelError(stiffness=0.3, seed=7)  # the true cable stock: E*A x 0.666


def soft_attach(robot, experiment_1, tolerance: float, readings=None):
    """Experiment 1's first attach, 5:3 planned at f_min + 0.3 N, on a cell whose cables are a third
    softer than the robot file says; ``readings`` collects 5:3's measured tension per ramp tick."""
    start, attach = attach_with(robot, experiment_1, robot.force_min + 0.3)
    settings = dataclasses.replace(FAST, tension_tolerance=tolerance)
    cell = Cell(WinchSimulation.start(robot, 12, C_INIT, Pose.of(R_INIT), SOFT), settings, DT)
    ex = cell.execute([start, attach])
    while cell.busy:
        cell.tick()
        if readings is not None and attach.cable in cell.sim.configuration():
            readings.append(cell.sim.tension(attach.cable))
    return ex, attach


def test_the_attached_cable_is_held_to_f_min_at_the_end_of_its_ramp_not_before(robot, experiment_1):
    """The pre-check (the file's physics) sees 5.3 N; in the softer cell the cable lags its ramp
    and ends below f_min. With the tolerance just wide enough the attach completes though every
    earlier tick read the cable further below f_min (it is ramping: [0, f_max]); just narrower, the
    cell holds at the ramp's last tick."""
    assert true_cell(robot, 12, SOFT).robot.youngs_modulus == pytest.approx(0.666 * robot.youngs_modulus, rel=1e-3)
    readings: list[float] = []
    probe, attach = soft_attach(robot, experiment_1, 1.0, readings)
    assert probe.state == DONE, probe.message
    end = probe.reports[1].tensions[cfg.as_cables(attach.configuration).index((5, 3))]
    assert 4.5 < end < robot.force_min and readings[-1] == end
    tolerance = (robot.force_min - end) / robot.force_max
    assert min(readings[:-1]) < end  # the ramping ticks read less: exempt from f_min
    ex, _ = soft_attach(robot, experiment_1, tolerance * INSIDE)
    assert ex.state == DONE, ex.message
    ex, _ = soft_attach(robot, experiment_1, tolerance * OUTSIDE)
    assert ex.state == HOLDING and ex.tick_in_step == len(ex.segment) and ex.completed == 1
    assert ex.message == f"holding in step 1 (attach 5:3): cable 5:3 at {end:.2f} N beyond f_min = 5 N"


# -- during a move: tensions and pose beside a winch that jams ------------------------------------------------
def jam_during_move(robot, plan, settings, cable, log=None):
    """Experiment 1 with the winch of ``cable`` jammed 10 ticks into the move; ``log`` collects
    (step, tick, measured tensions, position error, orientation error) of every tick after."""
    cell = new_cell(robot, dataclasses.replace(FAST, **settings))
    ex = cell.execute(plan.steps)
    move = move_index(plan.steps)
    while cell.busy and (ex.index < move or ex.tick_in_step < 10):
        cell.tick()
    assert (ex.index, ex.tick_in_step) == (move, 10), ex.message
    cell.inject(cell.sim.winch_of(cable).winch_id, WINCH_JAM)
    while cell.busy:
        cell.tick()
        if log is not None and ex.segment is not None and ex.state == EXECUTING:
            status = ex.status()
            log.append(
                (ex.index, ex.tick_in_step, np.array(status.tensions), status.position_error, status.orientation_error)
            )
    return ex


@pytest.fixture(scope="module")
def jam_logs(robot, experiment_1):
    """Per jammed cable, the ticks of the move after the jam with every limit out of the way."""
    logs = {}
    for cable in ((9, 5), (5, 3)):
        log: list = []
        jam_during_move(robot, experiment_1, LOOSE, cable, log)
        logs[cable] = [row for row in log if row[0] == move_index(experiment_1.steps)]
    return logs


def first_beyond(log, value) -> int:
    """Index in ``log`` of the first tick whose value(row) > 0, all earlier ones <= 0."""
    return next(i for i, row in enumerate(log) if value(row) > 0)


@pytest.mark.parametrize(("cable", "limit"), [((9, 5), "f_max"), ((5, 3), "f_min")])
def test_a_tension_beyond_its_limit_by_the_tolerance_holds_the_cell_at_that_tick(
    robot, experiment_1, jam_logs, cable, limit
):
    """The first tick after the jam: a measured tension beyond f_max (top cable 9:5 jammed: 9:5
    itself at 7831 N) or f_min (lower cable 5:3 jammed: 5:3 slack at 0 N). The tolerance set just
    above its excess lets that tick pass (the cell holds later), just below holds the cell there."""
    log = jam_logs[cable]

    def excess(row):  # N beyond the limit under test
        f = row[2]
        return f.max() - robot.force_max if limit == "f_max" else robot.force_min - f.min()

    k = first_beyond(log, excess)
    tolerance = excess(log[k]) / robot.force_max
    assert 0 < tolerance < 10
    ex = jam_during_move(robot, experiment_1, {**LOOSE, "tension_tolerance": tolerance * OUTSIDE}, cable)
    assert ex.state == HOLDING and (ex.index, ex.tick_in_step) == log[k][:2]
    assert ex.message.startswith(f"holding in step {log[k][0]} (move to (") and f"beyond {limit} = " in ex.message
    ex = jam_during_move(robot, experiment_1, {**LOOSE, "tension_tolerance": tolerance * INSIDE}, cable)
    assert (ex.index, ex.tick_in_step) > log[k][:2], ex.message  # passed tick k


@pytest.mark.parametrize("limit", ["max_pose_error", "max_orientation_error"])
def test_a_pose_error_beyond_its_limit_holds_the_cell_at_that_tick(robot, experiment_1, jam_logs, limit):
    """The first tick whose measured pose is more than 1 mm (1 mrad) off the set-point beside the
    jammed lower cable 5:3 (the error grows by about 0.3 mm, 0.65 mrad a tick): that error set just
    above as the limit lets the tick pass, just below holds the cell there."""
    log = jam_logs[(5, 3)]
    column = 3 if limit == "max_pose_error" else 4
    k = first_beyond(log, lambda row: row[column] - 1e-3)
    error = log[k][column]
    assert k > 0  # earlier ticks of the jammed move passed
    assert all(row[column] < error * OUTSIDE for row in log[:k])
    ex = jam_during_move(robot, experiment_1, {**LOOSE, limit: error * OUTSIDE}, (5, 3))
    assert ex.state == HOLDING and (ex.index, ex.tick_in_step) == log[k][:2]
    dp, dq = log[k][3], log[k][4]
    assert ex.message.endswith(f"platform {dp * 1000:.2f} mm / {math.degrees(dq):.3f} deg from the planned pose")
    ex = jam_during_move(robot, experiment_1, {**LOOSE, limit: error * INSIDE}, (5, 3))
    assert (ex.index, ex.tick_in_step) > log[k][:2], ex.message


# -- during a step: a platform the plant does not hold -----------------------------------------------------
UPPER = cfg.canonical(((9, 5), (11, 6), (12, 7), (16, 8)))  # C_init's upper cables: the platform hangs
LOW = (1.35, 2.0, 1.6)  # m: 0.23 m below r_init, where hanging from UPPER is least stable


def tipping_height(robot) -> float:
    """The height [m] of the centre of mass above the platform's origin at which UPPER at LOW stops
    being stable (smallest eigenvalue of hess U through 0; the Hessian is affine in it)."""
    res = check(robot, UPPER, LOW)
    a, b = cfg.anchor_arrays(robot, UPPER)
    cables = CableSet(a, b, sp.unstretched(robot, UPPER, LOW, np.eye(3), res.tensions), robot.axial_stiffness)

    def smallest(h):
        load = Load(robot.gravity_wrench(), np.array([0.0, 0.0, h]))
        return np.linalg.eigvalsh(gradient_hessian(cables, load, np.asarray(LOW), np.eye(3))[1])[0]

    lo, hi = 0.0, 1.0
    assert smallest(lo) > 0 > smallest(hi)
    while hi - lo > 1e-12:
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if smallest(mid) > 0 else (lo, mid)
    return lo


@pytest.mark.parametrize("above", [-0.001, 0.001], ids=["below", "above"])
def test_a_platform_that_tips_during_a_move_is_a_fault(robot, above):
    """The platform hangs from C_init's four upper cables and moves down 0.23 m, where hanging is
    least stable. The true platform carries a load the robot file does not know, which puts its
    centre of mass h above the origin (upright, it moves no tension and no pose): 1 mm below the
    height at which it tips at the end of the move it arrives (done), 1 mm above it tips there:
    the plant finds no equilibrium near the saddle the last set-point leaves it on (lost), a fault."""
    h = tipping_height(robot) + above
    assert 0.26 < h < 0.27
    sim = WinchSimulation.start(robot, 12, UPPER, Pose.of(R_INIT))
    sim.truth = TrueCell(variant(platform={"center_of_mass": [0.0, 0.0, h]}), sim.truth.offsets)
    sim.equilibrium = sim.solve()
    assert sim.equilibrium.status == STABLE
    cell = Cell(sim, dataclasses.replace(FAST, move_speed=0.5), DT)
    steps = [state_step(robot, START, None, R_INIT, UPPER), state_step(robot, MOVE, None, LOW, UPPER)]
    ex = cell.execute(steps)
    run(cell)
    if above < 0:
        assert ex.state == DONE, ex.message
        assert cell.sim.equilibrium.status == STABLE and cell.sim.equilibrium.eigenvalues[0] > 0
        return
    assert ex.state == FAULT and ex.tick_in_step == len(ex.segment) == 23  # at the last tick, at LOW
    assert not cell.sim.equilibrium.held
    assert ex.message.startswith(
        "step 1 (move to (1.3500, 2.0000, 1.6000) m, q = (0.0000, 0.0000, 0.0000, 1.0000)): "
        f"{cell.sim.equilibrium.status} platform: "
    )
