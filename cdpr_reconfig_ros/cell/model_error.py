"""Model error: a seeded "true" cell that differs from the robot file, as a real cell differs from its model.

The simulated plant's physics uses the perturbed robot; the planner, forward kinematics and the
execution's set-points know only the robot file. Standard deviations (all default 0 = exact):

* ``anchor`` [m]: Gaussian error on every coordinate of every frame anchor (K0);
* ``platform_anchor`` [m]: the same on the platform anchors (KP);
* ``mass``: relative error of the platform mass, m_true = m (1 + mass N(0, 1));
* ``stiffness``: relative error of E*A (one factor for all cables, one cable stock);
* ``length_offset`` [m]: each winch's encoder offset, l_read = l_true + offset (and l0 likewise).

Relative factors are clipped to at least 0.1, so a large sigma cannot make a mass or stiffness vanish.
With every sigma 0 the true robot is the robot file itself and the offsets are 0.0 (bit for bit).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .. import configuration as cfg
from ..errors import InputError
from ..kinematics import cables_at
from ..robot import RobotModel
from ..stability.forward_kinematics import estimate_pose

MIN_FACTOR = 0.1  # smallest relative mass or stiffness factor drawn
START_ITERATIONS = 50  # fixed-point iterations of the start pose
LIMITS = {"anchor": 1.0, "platform_anchor": 1.0, "mass": 1.0, "stiffness": 1.0, "length_offset": 1.0}  # m or relative
FIELDS = tuple(LIMITS)


def sigma_problem(name: str, value) -> str | None:
    """Why ``value`` is not a standard deviation of model error ``name``, or None."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return f"must be a finite number, got {value!r}"
    if not 0.0 <= value <= LIMITS[name]:
        return f"must be in [0, {LIMITS[name]:g}], got {value!r}"
    return None


@dataclass(frozen=True)
class ModelError:
    """Standard deviations of the model error (see module doc) and the seed of its draw."""

    anchor: float = 0.0  # m
    platform_anchor: float = 0.0  # m
    mass: float = 0.0  # relative
    stiffness: float = 0.0  # relative, of E*A
    length_offset: float = 0.0  # m
    seed: int = 0

    def __post_init__(self):
        for name in FIELDS:
            why = sigma_problem(name, getattr(self, name))
            if why:
                raise InputError(f"model_error_{name}", why)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed < 2**63:
            raise InputError("model_error_seed", f"must be an integer in [0, 2^63), got {self.seed!r}")

    @property
    def exact(self) -> bool:
        return all(getattr(self, name) == 0.0 for name in FIELDS)


EXACT = ModelError()


@dataclass(frozen=True)
class TrueCell:
    """The cell as it really is: its robot and each winch's encoder offset [m] (index winch_id - 1)."""

    robot: RobotModel
    offsets: np.ndarray


def _factor(rng: np.random.Generator, sigma: float) -> float:
    return max(MIN_FACTOR, 1.0 + sigma * float(rng.standard_normal()))


def true_cell(robot: RobotModel, n_winches: int, error: ModelError) -> TrueCell:
    """The perturbed robot and encoder offsets of ``n_winches`` winches, drawn from ``error.seed``."""
    if error.exact:
        return TrueCell(robot, np.zeros(n_winches))
    rng = np.random.default_rng(error.seed)
    frame = robot.frame_anchors + error.anchor * rng.standard_normal(robot.frame_anchors.shape)
    platform = robot.platform_anchors + error.platform_anchor * rng.standard_normal(robot.platform_anchors.shape)
    mass = robot.mass * _factor(rng, error.mass)
    youngs = robot.youngs_modulus * _factor(rng, error.stiffness)
    offsets = error.length_offset * rng.standard_normal(n_winches)
    perturbed = dataclasses.replace(
        robot, frame_anchors=frame, platform_anchors=platform, mass=mass, youngs_modulus=youngs
    )
    return TrueCell(perturbed, offsets)


def start_pose(robot: RobotModel, cell: TrueCell, cables, winch_ids, position, rotation):
    """The true pose (position [m], rotation matrix) at which forward kinematics in ``robot`` reads
    the given pose from the encoders of ``winch_ids`` holding ``cables``: where the cell's own
    controller has brought the platform before a plan starts. The given pose when the cell is exact."""
    position, rotation = np.asarray(position, dtype=float), np.asarray(rotation, dtype=float)
    if cell.robot is robot:
        return position, rotation
    nominal, true = cfg.anchor_arrays(robot, cables), cfg.anchor_arrays(cell.robot, cables)
    offsets = cell.offsets[np.asarray(winch_ids) - 1]
    r, rot = position.copy(), rotation.copy()
    for _ in range(START_ITERATIONS):
        read = cables_at(*true, r, rot)[0] + offsets
        est = estimate_pose(*nominal, read, position, rotation)
        r, rot = r + position - est.position, rotation @ est.rotation.T @ rot
        if np.linalg.norm(position - est.position) < 1e-12:
            break
    return r, rot
