"""Winch-state readings as the planner's edge takes them (no ROS), shared by the tests of the
state input, the state intake, the callback guard and the planner_node tests that publish them:
a consistent message of 12 winches at a pose, one field changed, and the message read."""

import numpy as np
from physics_cases import C_INIT, R_INIT

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros.kinematics import cables_at
from cdpr_reconfig_ros.operation.state_input import measured_state
from cdpr_reconfig_ros.stability.criterion import check

N_WINCHES = 12
LEVEL = np.eye(3)


def readings(robot, cables=C_INIT, position=R_INIT):
    """A consistent message of 12 winches: the cables attached to winches 1..m with their exact
    lengths and balancing tensions at ``position``, the other winches detached."""
    a, b = cfg.anchor_arrays(robot, cables)
    lengths = cables_at(a, b, position, LEVEL)[0]
    tensions = check(robot, cables, position, (0.0, 0.0, 0.0, 1.0)).tensions
    m = len(cables)
    return {
        "ids": list(range(1, N_WINCHES + 1)),
        "attached": [True] * m + [False] * (N_WINCHES - m),
        "connections": list(cables) + [(0, 0)] * (N_WINCHES - m),
        "lengths": list(lengths) + [0.0] * (N_WINCHES - m),
        "tensions": list(tensions) + [0.0] * (N_WINCHES - m),
        "faults": [0] * N_WINCHES,
    }


def changed(base, key, index, value):
    """A copy of the readings ``base`` with ``base[key][index]`` set to ``value``."""
    out = {k: list(v) for k, v in base.items()}
    out[key][index] = value
    return out


def read(robot, r, known=None):
    """The readings ``r`` through the planner's intake (``measured_state``; ``known``: winch -> cable)."""
    return measured_state(
        robot, *(r[k] for k in ("ids", "attached", "connections", "lengths", "tensions", "faults")), known
    )
