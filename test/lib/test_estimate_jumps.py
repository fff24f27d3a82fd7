"""The jump of the pose estimate when a cable set changes on a cell that is not its model (no ROS):
the new set of lengths reads another pose though the platform did not move; the execution takes
the jump out at a share dt / ramp_time per tick, so it is gone after a move of many ticks."""

import numpy as np
from execution_cases import DT, FAST
from physics_cases import C_INIT, R_INIT

from cdpr_reconfig_ros.cell.execution import Cell
from cdpr_reconfig_ros.cell.model_error import ModelError
from cdpr_reconfig_ros.cell.winch_sim import WinchSimulation
from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.planning.plans import MOVE

ERROR = ModelError(anchor=0.002, platform_anchor=0.002, mass=0.02, stiffness=0.05, length_offset=0.002, seed=3)


def untaken(ex):
    """The part of the estimate's jumps not yet taken out [m]: estimate less measured pose."""
    return float(np.linalg.norm(ex.estimate.position - ex.measured_pose[0]))


def test_the_jump_at_an_attach_is_taken_out_at_dt_over_ramp_time_per_tick(robot, experiment_1):
    steps = experiment_1.steps
    cell = Cell(WinchSimulation.start(robot, 12, C_INIT, Pose.of(R_INIT), ERROR), FAST, DT)
    ex = cell.execute(steps)
    move = next(i for i, s in enumerate(steps) if s.action == MOVE)
    while ex.index < move:
        cell.tick()
    before = untaken(ex)
    assert before > 1e-5  # the attaches before the move left a jump of the estimate
    n = 0
    while ex.index == move:
        cell.tick()
        n += 1
    share = (1.0 - DT / FAST.ramp_time) ** n  # n ticks, each taking out dt / ramp_time of the rest
    assert n > 50 and 0.99 * share < untaken(ex) / before < 1.01 * share
