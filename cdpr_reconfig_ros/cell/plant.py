"""The simulated plant: a platform hanging in elastic cables, in static equilibrium.

Cable i runs from frame anchor a_i (K0) to platform anchor b_i (KP) with unstretched length
l0_i [m]. It pulls with f_i = k_i max(0, l_i - l0_i), k_i = E*A/l0_i [N/m], and cannot push;
l_i = |a_i - r - R b_i|. The pose y = (r, R) is a minimum of the potential [J]::

    U(y) = -F^T (r + R c) + sum_i 1/2 k_i max(0, l_i - l0_i)^2,      F = m g (K0), c in KP,

found by a damped Newton method with the analytic gradient and Hessian in the local chart
y = (dr, dtheta), r <- r + dr, R <- exp([dtheta]x) R (the chart of :mod:`.stiffness`)::

    grad U = -(A^T f + w)                               (minus the wrench of Eq. 3)
    hess U = sum_i J_i^T (k_i u_i u_i^T + f_i (I - u_i u_i^T)/l_i) J_i,  J_i = [-I, [p_i]x]
             - sum_i f_i (sym(u_i p_i^T) - (u_i . p_i) I)    (rotation block)
             - (sym(F (Rc)^T) - (F . Rc) I)                  (rotation block)

with u_i the unit vector from platform to frame anchor and p_i = R b_i. At an equilibrium
hess U equals the criterion's K = K_O + K_G (+ dead load) except that K_O there uses
k_i = E*A/l_i (the stretched length); nothing here imports that module, so the two are an
independent cross-check. Pose and tensions come out of this physics only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics import cables_at, cross, rotation_vector_matrix, skew

STABLE, LABILE, UNSTABLE, LOST = "stable", "labile", "unstable", "lost"
GRADIENT_TOLERANCE = 1e-9  # |grad U| relative to the load scale sum|f| + |F| [N]
ZERO_EIGENVALUE = 1e-9  # eigenvalues of hess U within this times the largest |eigenvalue| are zero
MAX_ITERATIONS = 60
MAX_STEP = 0.25  # m / rad: a Newton step is scaled down to at most this


@dataclass(frozen=True)
class CableSet:
    """The attached cables: anchors a (m, 3) in K0, b (m, 3) in KP, unstretched lengths l0 (m,) [m]."""

    frame_anchors: np.ndarray
    platform_anchors: np.ndarray
    unstretched: np.ndarray
    axial_stiffness: float  # E*A [N]


@dataclass(frozen=True)
class Load:
    """The platform's weight F = m g [N] (K0) acting at the centre of mass c [m] (KP)."""

    force: np.ndarray
    center_of_mass: np.ndarray


@dataclass(frozen=True)
class CableForces:
    """Cable state at one pose: lengths l (m,) [m], unit vectors u and arms p = R b (m, 3),
    tensions f (m,) [N], axial stiffness df/dl (m,) [N/m] (0 for slack cables)."""

    lengths: np.ndarray
    unit_vectors: np.ndarray
    arms: np.ndarray
    tensions: np.ndarray
    stiffness: np.ndarray


@dataclass(frozen=True)
class Equilibrium:
    """Result of :func:`solve_equilibrium`. ``status``: stable | labile | unstable | lost."""

    position: np.ndarray  # (3,) m, K0
    rotation: np.ndarray  # (3, 3)
    tensions: np.ndarray  # (m,) N
    lengths: np.ndarray  # (m,) m, stretched free lengths
    eigenvalues: np.ndarray  # (6,) of hess U, ascending (N/m, N m/rad); NaN when lost
    gradient_norm: float  # |grad U| at the result [N, N m]
    iterations: int
    status: str
    message: str

    @property
    def held(self) -> bool:
        """True when the platform rests in a (minimal-)stable equilibrium."""
        return self.status in (STABLE, LABILE)


def cable_forces(cables: CableSet, position: np.ndarray, rotation: np.ndarray) -> CableForces:
    """Lengths, directions and tensions f = k max(0, l - l0) of the cables at a pose."""
    lengths, units, arms = cables_at(cables.frame_anchors, cables.platform_anchors, position, rotation)
    k = cables.axial_stiffness / cables.unstretched
    stretch = lengths - cables.unstretched
    taut = stretch > 0.0
    return CableForces(lengths, units, arms, np.where(taut, k * stretch, 0.0), np.where(taut, k, 0.0))


def potential(cables: CableSet, load: Load, position: np.ndarray, rotation: np.ndarray) -> float:
    """U(y) [J]: gravity potential plus the elastic energy of the taut cables."""
    state = cable_forces(cables, position, rotation)
    stretch = np.maximum(state.lengths - cables.unstretched, 0.0)
    elastic = 0.5 * np.sum(cables.axial_stiffness / cables.unstretched * stretch**2)
    return float(elastic - load.force @ (position + rotation @ load.center_of_mass))


def gradient_hessian(cables: CableSet, load: Load, position: np.ndarray, rotation: np.ndarray):
    """grad U (6,) and hess U (6, 6) in the chart (dr, dtheta) at the pose (see module doc)."""
    return _derivatives(cable_forces(cables, position, rotation), load, rotation)


def _derivatives(s: CableForces, load: Load, rotation: np.ndarray):
    """grad U and hess U from the cable state ``s`` at the pose of ``rotation``."""
    u, p, f = s.unit_vectors, s.arms, s.tensions
    moments = cross(p, u)
    arm = rotation @ load.center_of_mass
    wrench = np.concatenate([f @ u + load.force, f @ moments + cross(arm, load.force)])
    jac = np.concatenate([np.broadcast_to(-np.eye(3), (len(f), 3, 3)), skew(p)], axis=2)  # (m, 3, 6)
    proj = np.eye(3) - u[:, :, None] * u[:, None, :]
    inner = s.stiffness[:, None, None] * u[:, :, None] * u[:, None, :] + (f / s.lengths)[:, None, None] * proj
    hess = np.einsum("mia,mij,mjb->ab", jac, inner, jac)
    up = u[:, :, None] * p[:, None, :]
    rot = -np.einsum("m,mij->ij", f, 0.5 * (up + up.transpose(0, 2, 1))) + np.sum(f * np.sum(u * p, axis=1)) * np.eye(3)
    fc = np.outer(load.force, arm)
    rot -= 0.5 * (fc + fc.T) - float(load.force @ arm) * np.eye(3)
    hess[3:, 3:] += rot
    return -wrench, hess


def _classify(eigenvalues: np.ndarray) -> str:
    tol = ZERO_EIGENVALUE * max(float(np.max(np.abs(eigenvalues))), 1e-300)
    if eigenvalues[0] < -tol:
        return UNSTABLE
    return LABILE if eigenvalues[0] <= tol else STABLE


def _newton_step(grad: np.ndarray, hess: np.ndarray) -> np.ndarray:
    """Newton direction, Levenberg-Marquardt-shifted where hess U is not positive definite."""
    lam = np.linalg.eigvalsh(hess)
    scale = max(float(np.max(np.abs(lam))), 1.0)
    shift = 0.0 if lam[0] > 1e-12 * scale else 1e-6 * scale - lam[0]
    step = -np.linalg.solve(hess + shift * np.eye(6), grad)
    size = float(np.linalg.norm(step))
    return step if size <= MAX_STEP else step * (MAX_STEP / size)


def _apply(position, rotation, step):
    return position + step[:3], rotation_vector_matrix(step[3:]) @ rotation


def solve_equilibrium(
    cables: CableSet,
    load: Load,
    position: np.ndarray,
    rotation: np.ndarray,
    bounds: tuple[np.ndarray, np.ndarray],
) -> Equilibrium:
    """Static equilibrium from a warm start (r, R), by damped Newton with Armijo backtracking.

    ``bounds`` (lo, hi) [m] is the region the platform may occupy; leaving it, failing to
    descend, or not converging in MAX_ITERATIONS is reported as status "lost" (never silently).
    """
    r, rot = np.asarray(position, dtype=float).copy(), np.asarray(rotation, dtype=float).copy()
    scale = float(np.linalg.norm(load.force))
    message = "converged"
    for it in range(MAX_ITERATIONS + 1):
        state = cable_forces(cables, r, rot)
        grad, hess = _derivatives(state, load, rot)
        tol = GRADIENT_TOLERANCE * (scale + float(np.sum(state.tensions)))
        if np.linalg.norm(grad) <= tol:
            lam = np.linalg.eigvalsh(hess)
            return Equilibrium(
                r, rot, state.tensions, state.lengths, lam, float(np.linalg.norm(grad)), it, _classify(lam), message
            )
        if it == MAX_ITERATIONS:
            message = f"no equilibrium after {MAX_ITERATIONS} Newton iterations (|grad U| = {np.linalg.norm(grad):.3g})"
            break
        step = _newton_step(grad, hess)
        u0, slope = potential(cables, load, r, rot), float(grad @ step)
        t = 1.0
        while t > 1e-10:
            r_t, rot_t = _apply(r, rot, t * step)
            if potential(cables, load, r_t, rot_t) <= u0 + 1e-4 * t * slope + 1e-12 * abs(u0):
                break
            t *= 0.5
        else:
            message = "the potential does not decrease along the Newton direction"
            break
        r, rot = r_t, rot_t
        lo, hi = bounds
        if np.any(r < lo) or np.any(r > hi):
            message = f"the platform left the region {lo.tolist()}..{hi.tolist()} m (at {np.round(r, 3).tolist()})"
            break
    s = cable_forces(cables, r, rot)
    return Equilibrium(
        r, rot, s.tensions, s.lengths, np.full(6, np.nan), float("nan"), it, LOST, "platform lost: " + message
    )


def unstretched_for(lengths: np.ndarray, tensions: np.ndarray, axial_stiffness: float) -> np.ndarray:
    """l0 [m] with E*A/l0 (l - l0) = f at the lengths l [m]: l0 = E*A l / (E*A + f)."""
    return axial_stiffness * lengths / (axial_stiffness + np.asarray(tensions, dtype=float))


def unstretched_at(
    frame_anchors: np.ndarray,
    platform_anchors: np.ndarray,
    position,
    rotation: np.ndarray,
    tensions,
    axial_stiffness: float,
) -> np.ndarray:
    """l0 [m] of cables a (m, 3) K0 -> b (m, 3) KP that pull ``tensions`` [N] at the pose."""
    lengths = cables_at(frame_anchors, platform_anchors, position, rotation)[0]
    return unstretched_for(lengths, tensions, axial_stiffness)
