"""A held state whose pose the lengths do not determine (no ROS): the reference robot's C_init at
r_init after the four lower cables (frame anchors 1-8) broke hangs on the four upper ones. The
physics holds it (a stable equilibrium); four measured lengths give the structure matrix rank 4
< 6, so the pose, and with it every check, is unknown: the answers say that, not "lost"."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from execution_cases import DT, new_cell
from physics_cases import C_FIN, C_INIT, R_FIN

from cdpr_reconfig_ros.cell.winch_sim import CABLE_BREAK
from cdpr_reconfig_ros.operation.recovery import reading_state
from cdpr_reconfig_ros.operation.request import Request, answer
from cdpr_reconfig_ros.operation.state_input import assess_checked
from cdpr_reconfig_ros.vocabulary import ErrorCode

RECOVER = Request((), None, None, 0, False, True)
LOWER = tuple(c for c in C_INIT if c[0] <= 8)


@pytest.fixture(scope="module")
def hanging(robot):
    """The cell with the lower cables broken, and the winch ids -> connections before."""
    cell = new_cell(robot)
    known = {w.winch_id: w.connection for w in cell.sim.attached()}
    for cable in LOWER:
        cell.inject(cell.sim.winch_of(cable).winch_id, CABLE_BREAK)
    return cell, known


def measured(robot, cell, known, scale: float = 1.0):
    readings = [dataclasses.replace(r, tension=scale * r.tension) for r in cell.sim.readings(DT)]
    eq = cell.sim.equilibrium
    return assess_checked(robot, reading_state(robot, readings, known), eq.position, eq.rotation)


def test_four_lower_cables_broken_the_platform_hangs_held_on_the_upper_four(robot, hanging):
    cell, _ = hanging
    assert len(LOWER) == 4 and cell.sim.configuration() == tuple(sorted(set(C_INIT) - set(LOWER)))
    eq = cell.sim.equilibrium
    assert eq.held and eq.status == "stable" and np.all(eq.tensions > 0)


def test_the_state_is_held_but_its_pose_is_not_observable(robot, hanging):
    state = measured(robot, *hanging)
    assert not state.estimate.observable and state.estimate.rank == 4
    assert state.held, state.held_reason
    assert not state.minimal_stable and "not determined by the 4 measured cable lengths (rank 4 < 6" in state.reason


def test_recover_says_the_pose_is_unknown_not_that_the_platform_is_lost(robot, hanging):
    reply = answer(robot, RECOVER, measured(robot, *hanging), 12)
    assert reply.code == ErrorCode.NO_PLAN and reply.code != ErrorCode.PLATFORM_LOST, reply.message
    assert "does not hold" not in reply.message and "not determined" in reply.message
    assert "rank 4 < 6" in reply.message and "nothing can be planned" in reply.message
    assert "held" in reply.message and "broken cable" in reply.message
    assert reply.plan is None or not reply.plan.steps


def test_a_request_to_c_fin_is_refused_without_pointing_to_recover(robot, hanging):
    reply = answer(robot, Request(C_FIN, R_FIN, (0.0, 0.0, 0.0, 1.0), 0, False), measured(robot, *hanging), 12)
    assert reply.code == ErrorCode.STATE_NOT_STABLE and reply.plan is None
    assert "rank 4 < 6" in reply.message and "recover" not in reply.message


def test_tensions_that_cannot_carry_the_weight_are_not_held(robot, hanging):
    """Without a pose the one check left is the load: |sum f_i u_i| <= sum f_i must reach m g."""
    state = measured(robot, *hanging, scale=0.5)  # 136 N in all for a 196.2 N platform
    assert not state.held and "cannot carry the platform's weight" in state.held_reason
    reply = answer(robot, RECOVER, state, 12)
    assert reply.code == ErrorCode.PLATFORM_LOST and "does not hold the platform" in reply.message
