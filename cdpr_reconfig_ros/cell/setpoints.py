"""Set-points and checks of one plan step on the simulated cell (pure functions, arrays in and out).

A :class:`Segment` holds per control tick the planned pose and the tensions of its cables; the
winches follow l0 = E*A l* / (E*A + f) with l* the lengths at that pose (:func:`unstretched`),
closed over the measurements by :func:`closed_loop` and :func:`internal_trim` (see
:mod:`.execution` for the control law).
:func:`ramp` builds an attach/detach (tensions linear from the previous step's plan to this one's
at a fixed pose), :func:`move` a straight path with the library's force distribution at each tick.
The checks word what is wrong, or return None: :func:`tension_violation` (limits),
:func:`off_pose` (pose error) and :func:`precheck` (the solved state after a step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import configuration as cfg
from ..kinematics import Pose, cable_geometry, cables_at, quaternion_to_matrix, quaternions_to_matrices
from ..planning.motion import along
from ..planning.plans import PlanStep
from ..robot import RobotModel
from ..stability.criterion import evaluate_poses
from ..stability.forward_kinematics import PoseEstimate, estimate_pose
from .plant import Equilibrium, unstretched_at, unstretched_for


@dataclass(frozen=True)
class ExecutionSettings:
    """Pace and limits of the execution (node parameters of the same names)."""

    ramp_time: float = 1.0  # s per attach/detach tension ramp
    move_speed: float = 0.5  # m/s along a move
    move_angular_speed: float = 0.5  # rad/s along a move
    max_pose_error: float = 0.005  # m between simulated and planned platform position
    max_orientation_error: float = 0.01  # rad between simulated and planned orientation
    tension_tolerance: float = 1e-6  # relative to f_max: slack of the tension-limit checks


@dataclass
class Segment:
    """Set-points of one step: per tick j the planned pose and tensions of ``cables``."""

    cables: cfg.Configuration
    positions: np.ndarray  # (n, 3) m
    rotations: np.ndarray  # (n, 3, 3)
    tensions: np.ndarray  # (n, len(cables)) N
    ramping: cfg.Cable | None  # the attached/detached cable (may be below f_min while ramping)
    feasible: bool = True  # moves: the library's criterion holds at every sample

    def __len__(self) -> int:
        return len(self.positions)


def orientation_error(a: np.ndarray, b: np.ndarray) -> float:
    """Rotation angle [rad] between two rotation matrices."""
    return float(math.acos(max(-1.0, min(1.0, (np.trace(a.T @ b) - 1.0) / 2.0))))


def pose_errors(pose: Pose, position: np.ndarray, rotation: np.ndarray) -> tuple[float, float]:
    """Distance [m] and angle [rad] of (position, rotation matrix) from ``pose``."""
    dp = float(np.linalg.norm(np.asarray(position) - np.asarray(pose.position)))
    return dp, orientation_error(quaternion_to_matrix(pose.orientation), rotation)


def off_pose(settings: ExecutionSettings, dp: float, dq: float) -> bool:
    """Is a pose error of dp [m], dq [rad] beyond max_pose_error or max_orientation_error?"""
    return dp > settings.max_pose_error or dq > settings.max_orientation_error


def ticks(duration: float, dt: float) -> int:
    """Control periods of ``dt`` [s] that a step of ``duration`` [s] takes (at least one)."""
    return max(1, math.ceil(duration / dt - 1e-9))


def unstretched(robot: RobotModel, cables, position, rotation: np.ndarray, tensions) -> np.ndarray:
    """l0 [m] per cable of ``cables`` that pulls ``tensions`` [N] at the pose (position [m], rotation matrix)."""
    a, b = cfg.anchor_arrays(robot, cables)
    return unstretched_at(a, b, position, rotation, tensions, robot.axial_stiffness)


def estimate(robot: RobotModel, cables, lengths, position, rotation: np.ndarray) -> PoseEstimate:
    """The pose forward kinematics in the robot file reads from the measured ``lengths`` [m] of
    ``cables`` (warm start: position [m], rotation matrix)."""
    return estimate_pose(*cfg.anchor_arrays(robot, cables), lengths, position, rotation)


def closed_loop(robot: RobotModel, cables, position, rotation, tensions, lengths, measured: tuple) -> np.ndarray:
    """l0 [m] per cable that pulls ``tensions`` [N] at the set-point pose (position [m], rotation
    matrix) from the measured ``lengths`` [m] at the ``measured`` pose (position, rotation matrix):
    l0 = E*A l / (E*A + f) with l = l_meas + l*(set-point) - l*(measured), the model's lengths l*
    moving the measured pose to the set-point."""
    a, b = cfg.anchor_arrays(robot, cables)
    target = lengths + cables_at(a, b, position, rotation)[0] - cables_at(a, b, *measured)[0]
    return unstretched_for(target, tensions, robot.axial_stiffness)


def internal_trim(robot: RobotModel, cables, measured: tuple, unstretched_now, tension_error) -> np.ndarray:
    """Change of l0 [m] per cable that removes the self-balanced part of ``tension_error`` [N]
    (measured minus set-point): its projection e on the null space of A^T at the ``measured`` pose
    (position, rotation matrix), paid out by e / k with k = E*A / l0 (a change of the tensions by
    -e that moves no wrench)."""
    position, rotation = measured
    geo = cable_geometry(*cfg.anchor_arrays(robot, cables), np.asarray(position)[None], rotation)
    _, sv, vt = np.linalg.svd(geo.structure_matrix[0])
    rank = int(np.sum(sv > 1e-9 * sv[0])) if len(sv) and sv[0] > 0 else 0
    null = vt[rank:].T
    internal = null @ (null.T @ np.asarray(tension_error, dtype=float))
    return internal * np.asarray(unstretched_now, dtype=float) / robot.axial_stiffness


def ramp(step: PlanStep, before: dict, attached: cfg.Configuration, n: int) -> Segment:
    """An attach/detach over ``n`` ticks at the step's pose: the tensions of the ``attached`` cables
    and the step's go linearly from ``before`` (cable -> N, the previous step's plan; 0 N when
    missing) to the step's planned ones (0 N for the detached cable)."""
    planned = dict(zip(cfg.as_cables(step.configuration), step.tensions, strict=False))
    s = np.arange(1, n + 1) / n
    both = cfg.canonical(set(cfg.canonical(step.configuration)) | set(attached))
    start = np.array([before.get(c, 0.0) for c in both])
    end = np.array([planned.get(c, 0.0) for c in both])
    pos = np.tile(np.asarray(step.pose.position, dtype=float), (n, 1))
    rot = np.tile(quaternion_to_matrix(step.pose.orientation), (n, 1, 1))
    return Segment(both, pos, rot, (1 - s)[:, None] * start + s[:, None] * end, step.cable_pair())


def move(robot: RobotModel, start: Pose, step: PlanStep, settings: ExecutionSettings, dt: float) -> Segment:
    """A move start -> the step's pose at move_speed / move_angular_speed, one set-point per tick of
    ``dt`` [s] after ``start``, tensions from the library's force distribution at each."""
    cables = cfg.canonical(step.configuration)
    dist = float(np.linalg.norm(np.asarray(step.pose.position) - start.position))
    angle = orientation_error(quaternion_to_matrix(step.pose.orientation), quaternion_to_matrix(start.orientation))
    n = ticks(max(dist / settings.move_speed, angle / settings.move_angular_speed), dt)
    positions, quats = along(start, step.pose, np.arange(1, n + 1) / n)
    batch = evaluate_poses(robot, cables, positions, quats)
    return Segment(
        cables,
        positions,
        quaternions_to_matrices(quats),
        batch.tensions,
        None,
        bool(batch.minimal_stable.all()),
    )


def violation(robot: RobotModel, tensions) -> float:
    """The largest distance [N] of a tension [N] outside [f_min, f_max] (0 when all are within)."""
    f = np.asarray(list(tensions), dtype=float)
    return float(max(np.max(robot.force_min - f, initial=0.0), np.max(f - robot.force_max, initial=0.0)))


def tension_violation(robot: RobotModel, cables, tensions, ramping, tolerance: float, slack: float = 0.0) -> str | None:
    """The first cable whose tension [N] is outside [f_min, f_max] (the ``ramping`` cable: [0, f_max])
    widened by ``slack`` [N] (the :func:`violation` of the state a recovery step starts from: no
    state worse than that one; 0 N below stays the floor) by more than ``tolerance`` * f_max,
    worded; None when all are within."""
    tol = tolerance * robot.force_max
    high = robot.force_max + slack
    for cable, f in zip(cables, tensions, strict=False):
        low = 0.0 if tuple(cable) == ramping else max(robot.force_min - slack, 0.0)
        if f < low - tol or f > high + tol:
            limit = f"f_max = {high:g} N" if f > high else f"f_min = {low:g} N"
            return f"cable {cable[0]}:{cable[1]} at {f:.2f} N beyond {limit}"
    return None


def precheck(
    robot: RobotModel, step: PlanStep, eq: Equilibrium, settings: ExecutionSettings, slack: float = 0.0
) -> str | None:
    """Why ``eq``, the plant's solution of the state after ``step``, is not held as planned (unstable
    or lost, a tension beyond its limits widened by ``slack`` [N], the platform off the planned
    pose); None when it is."""
    if not eq.held:
        return f"the state after it is not held: {eq.message if eq.status == 'lost' else eq.status}" + (
            f" (min eigenvalue {eq.eigenvalues[0]:.4g})" if eq.status != "lost" else ""
        )
    cables = cfg.as_cables(step.configuration)
    bad = tension_violation(robot, cables, eq.tensions, None, settings.tension_tolerance, slack)
    if bad:
        return f"the state after it violates a tension limit: {bad}"
    dp, dq = pose_errors(step.pose, eq.position, eq.rotation)
    if off_pose(settings, dp, dq):
        return (
            f"the platform would settle {dp * 1000:.2f} mm / {math.degrees(dq):.3f} deg from the planned "
            f"pose (max_pose_error {settings.max_pose_error * 1000:g} mm)"
        )
    return None
