"""The robot's current state as a cell without a pose sensor knows it, and whether it is safe.

From winch readings (attached connections, measured free lengths l_i [m], measured tensions
f_i [N]) the configuration is the attached set and the pose is estimated by forward kinematics
(:mod:`.forward_kinematics`, warm-started). The state is minimal-stable *as measured* when

* the measured tensions balance the platform at the estimated pose: |A^T f + w| within
  ``force_tolerance`` [N] for the force and ``force_tolerance`` x 1 m [N m] for the moment;
* every tension lies in [f_min, f_max] (within :data:`LIMIT_TOLERANCE`);
* no eigenvalue of K = K_O + K_G (+ dead load), evaluated with the *measured* tensions, is
  negative (zero within the criterion's eigenvalue tolerance).

The platform is *held* when the pose is observable, the tensions balance it and K has no
negative eigenvalue, whatever the limits: a state outside [f_min, f_max] after a fault is held
(and recoverable, :mod:`.recovery`), a lost or swinging platform is not. When the lengths do not
determine the pose (rank < 6, e.g. four cables left), balance and K cannot be evaluated; the
platform counts as held when the tensions can carry its weight (their sum, which bounds their
resultant, reaches m g), and the state is not minimal-stable as measured: its pose is unknown.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import configuration as cfg
from ..kinematics import cable_geometry, external_wrench
from ..robot import RobotModel
from ..stability.criterion import zero_tolerance
from ..stability.forward_kinematics import PoseEstimate, estimate_pose
from ..stability.stiffness import eigenvalues, stiffness_matrix
from ..vocabulary import Fault

FORCE_TOLERANCE = 2.0  # N (and N m per m of moment): default equilibrium residual allowed
LIMIT_TOLERANCE = 1e-6  # relative to f_max: a measured tension this far beyond a limit is on it (a plan's f_min)


@dataclass(frozen=True)
class WinchFault:
    """A winch reporting a fault, with the connection it has (or had, when the cable broke)."""

    winch_id: int
    fault: Fault
    connection: cfg.Cable | None
    attached: bool

    def describe(self) -> str:
        where = f"{self.connection[0]}:{self.connection[1]}" if self.connection else "no known connection"
        if not self.attached:
            where += ", detached"
        if self.fault == Fault.WINCH_JAM:
            return f"winch {self.winch_id} ({where}) is jammed: its drum cannot pay cable in or out"
        return f"winch {self.winch_id} ({where}) has a broken cable"


@dataclass(frozen=True)
class MeasuredState:
    """Attached cables (order of the readings), their measured lengths [m] and tensions [N], and
    the winches reporting a fault."""

    cables: cfg.Configuration
    lengths: np.ndarray
    tensions: np.ndarray
    faults: tuple[WinchFault, ...] = ()


@dataclass(frozen=True)
class StateAssessment:
    """The estimated pose and the measured state's criterion; ``reason`` is None when minimal-stable."""

    cables: cfg.Configuration
    estimate: PoseEstimate
    residual_force: float  # N
    residual_moment: float  # N m
    eigenvalues: np.ndarray  # (6,) with the measured tensions
    reason: str | None
    faults: tuple[WinchFault, ...] = ()
    tensions: tuple[float, ...] = ()  # N, measured, order of ``cables``
    held_reason: str | None = "not assessed"  # why the platform is not held (None: held)

    @property
    def minimal_stable(self) -> bool:
        return self.reason is None

    @property
    def held(self) -> bool:
        return self.held_reason is None


def assess(
    robot: RobotModel,
    state: MeasuredState,
    position: np.ndarray,
    rotation: np.ndarray,
    force_tolerance: float = FORCE_TOLERANCE,
) -> StateAssessment:
    """Estimate the pose (warm start ``position``, ``rotation``) and check the measured state."""
    cables = tuple(state.cables)
    if not cables:
        empty = estimate_pose(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), position, rotation)
        none = "no cable is attached"
        return StateAssessment(cables, empty, np.inf, np.inf, np.full(6, np.nan), none, state.faults, (), none)
    a, b = cfg.anchor_arrays(robot, cables)
    est = estimate_pose(a, b, state.lengths, position, rotation)
    geo = cable_geometry(a, b, est.position[None], est.rotation)
    f = np.asarray(state.tensions, dtype=float)
    wrench = (
        geo.structure_matrix[0] @ f + external_wrench(robot.gravity_wrench(), est.rotation, robot.center_of_mass)[0]
    )
    k = stiffness_matrix(
        geo, f[None], robot.axial_stiffness, robot.gravity_wrench(), (est.rotation @ robot.center_of_mass)[None]
    )
    lam = eigenvalues(k)[0]
    res_f, res_m = float(np.linalg.norm(wrench[:3])), float(np.linalg.norm(wrench[3:]))
    fit, unstable = _fit_reason(cables, est, res_f, res_m, force_tolerance), _unstable_reason(robot, lam)
    reason = fit or _limit_reason(robot, cables, f) or unstable
    held = (fit or unstable) if est.observable else _carry_reason(robot, f, force_tolerance)
    return StateAssessment(cables, est, res_f, res_m, lam, reason, state.faults, tuple(map(float, f)), held)


def _fit_reason(cables, est, res_f, res_m, tol) -> str | None:
    if not est.observable:
        return (
            f"the pose is not determined by the {len(cables)} measured cable lengths "
            f"(rank {est.rank} < 6 of the structure matrix), so the state cannot be checked"
        )
    if res_f > tol or res_m > tol:
        return (
            f"the measured tensions do not balance the platform at the estimated pose: residual "
            f"{res_f:.3g} N, {res_m:.3g} N m (tolerance {tol:g})"
        )
    return None


def _carry_reason(robot: RobotModel, f: np.ndarray, tol: float) -> str | None:
    """Why tensions f [N] cannot hold the platform at any pose (sum f_i < m g - ``tol``), or None."""
    total, weight = float(np.sum(np.maximum(f, 0.0))), float(np.linalg.norm(robot.gravity_wrench()))
    if total < weight - tol:
        return f"the measured tensions, {total:.1f} N in all, cannot carry the platform's weight of {weight:.1f} N"
    return None


def _limit_reason(robot, cables, f) -> str | None:
    tol = LIMIT_TOLERANCE * robot.force_max
    for (a, b), t in zip(cables, f, strict=False):
        if t < robot.force_min - tol or t > robot.force_max + tol:
            limit = f"< f_min = {robot.force_min:g} N" if t < robot.force_min else f"> f_max = {robot.force_max:g} N"
            return f"cable {a}:{b} measures {max(t, 0.0):.3f} N {limit}"
    return None


def _unstable_reason(robot, lam) -> str | None:
    tol_eig = zero_tolerance(lam[None], robot.criterion.eigenvalue_tolerance)[0]
    if lam[0] < -tol_eig:
        return f"unstable: stiffness eigenvalue {lam[0]:.6g} < 0 with the measured tensions"
    return None
