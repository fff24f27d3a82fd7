"""Experiment 1 on the simulated cell at a fast pace, shared by the execution and report tests (no ROS).

The fixtures ``robot`` and ``experiment_1`` live in ``conftest.py``."""

from __future__ import annotations

import numpy as np
from physics_cases import C_FIN, C_INIT, R_FIN, R_INIT

from cdpr_reconfig_ros.cell.execution import Cell
from cdpr_reconfig_ros.cell.setpoints import ExecutionSettings
from cdpr_reconfig_ros.cell.winch_sim import WinchSimulation
from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.operation.current_state import MeasuredState, StateAssessment, assess
from cdpr_reconfig_ros.planning.planner import plan
from cdpr_reconfig_ros.planning.plans import DETACH, PlanStep
from cdpr_reconfig_ros.stability.criterion import check

FAST = ExecutionSettings(ramp_time=0.1, move_speed=2.0)
DT = 0.02  # s, control period


def experiment_1_plan(robot):
    """The plan of experiment 1 (C_init at r_init to C_fin at r_fin, m_max 12)."""
    result = plan(robot, C_INIT, C_FIN, Pose.of(R_INIT), Pose.of(R_FIN), 12)
    assert result.success, result.message
    return result


def new_cell(robot, settings=FAST):
    """The cell with 12 winches, C_init at r_init."""
    return Cell(WinchSimulation.start(robot, 12, C_INIT, Pose.of(R_INIT)), settings, DT)


def run(cell, limit=100000):
    """Tick ``cell`` until its execution ends; the state it ended in."""
    for _ in range(limit):
        if not cell.busy:
            return cell.execution.state if cell.execution else None
        cell.tick()
    raise AssertionError("execution did not end")


def measured_at_r_init(robot) -> StateAssessment:
    """The simulated cell's state (C_init at r_init) as its winches measure it, assessed."""
    sim = WinchSimulation.start(robot, 12, C_INIT, Pose.of(R_INIT))
    rows = [r for r in sim.readings(DT) if r.connection is not None]
    state = MeasuredState(
        tuple(r.connection for r in rows), np.array([r.length for r in rows]), np.array([r.tension for r in rows])
    )
    return assess(robot, state, sim.equilibrium.position, sim.equilibrium.rotation)


def detach_plan(robot, steps, order):
    """``steps`` then detach ``order`` one by one at the last pose, each with the criterion's tensions."""
    steps = list(steps)
    pose = steps[-1].pose
    now = list(steps[-1].configuration)
    for cable in order:
        now.remove(cable)
        res = check(robot, now, pose.position)
        steps.append(PlanStep(DETACH, cable, pose, tuple(now), res.tensions, res.classification, 0.0, 0.0))
    return steps
