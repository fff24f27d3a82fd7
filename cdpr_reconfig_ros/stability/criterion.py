"""The stability criterion of a pose for a cable set (Secs. 3.3-3.5, Eqs. 10, 13-17), batched.

A pose is *minimal-stable* (Eq. 17) when rank A^T = rank [A^T | w_P] (Eq. 10), the tensions lie in
[f_min, f_max] (the paper writes f_i > 0; the limits are what a winch can hold), and no eigenvalue
of K is negative; it is *stable* (Eq. 16) when all eigenvalues are positive. An eigenvalue counts
as zero when |lambda| <= eigenvalue_tolerance * max|lambda| (default 1e-9: the elastic
eigenvalues are ~1e6 N/m, pendulum-like geometric ones ~1e1 N/m, round-off ~1e-9 N/m).
The wrench w_P is gravity acting at the centre of mass.

One call evaluates N (pose, cable set) pairs: N poses of one configuration
(:func:`evaluate_poses`, for workspaces) or N configurations at one pose
(:func:`evaluate_configurations`) or N (set, position) pairs (:func:`evaluate_pairs`, for the
planner); sets of different sizes are padded. Ranks come from the fast path of
:mod:`.solvability` (Gram matrix, exact SVD for unclear rows), and a pose whose sym(K) minus
2 * eigenvalue_tolerance * |sym(K)|_F I has a Cholesky factor is stable beyond doubt (every
eigenvalue exceeds twice the zero tolerance) without its eigenvalues, which are computed on first
access; ``criterion.exact`` selects the exact reference path (SVD ranks and eigenvalues for every
system). Both classify alike (``test/``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from itertools import chain

import numpy as np

from .. import configuration as cfg
from ..choices import FORCE_METHODS
from ..kinematics import cable_geometry, external_wrench, quaternion_to_matrix, quaternions_to_matrices
from ..linalg import positive_definite
from ..numfmt import fixed
from ..robot import RobotModel
from ..vocabulary import Classification
from . import kernel
from .forces import distribute
from .solvability import solvability
from .stiffness import stiffness_matrix

STABLE, LABILE, UNSTABLE, INFEASIBLE = (
    c.label for c in (Classification.STABLE, Classification.LABILE, Classification.UNSTABLE, Classification.INFEASIBLE)
)


@dataclass(frozen=True)
class BatchEvaluation:
    """Criterion for N (pose, cable set) pairs; cable axis m is padded where ``mask`` is False."""

    mask: np.ndarray  # (N, m) bool
    rank: np.ndarray  # (N,) rank A^T
    rank_extended: np.ndarray  # (N,) rank [A^T | w]
    solvable: np.ndarray  # (N,) Eq. (10)
    degenerate: np.ndarray  # (N,) a cable of zero length
    tensions: np.ndarray  # (N, m) [N]; checked tensions where feasible, closed form otherwise
    tensions_feasible: np.ndarray  # (N,)
    stiffness: np.ndarray  # (N, 6, 6) sym(K) [N/m, N, N m/rad]; zero where infeasible
    code: np.ndarray  # (N,) Classification value
    force_min: float
    force_max: float
    lp_fallbacks: int

    @cached_property
    def eigenvalues(self) -> np.ndarray:
        """(N, 6) ascending eigenvalues of sym(K); NaN where infeasible (computed on first access)."""
        lam = np.full((len(self.code), 6), np.nan)
        idx = np.flatnonzero(self.tensions_feasible)
        if idx.size:
            lam[idx] = np.linalg.eigvalsh(self.stiffness[idx])
        return lam

    @property
    def minimal_stable(self) -> np.ndarray:
        return self.code <= Classification.LABILE

    @property
    def stable(self) -> np.ndarray:
        return self.code == Classification.STABLE

    @property
    def min_eigenvalue(self) -> np.ndarray:
        return self.eigenvalues[:, 0]

    @cached_property
    def tension_margin(self) -> np.ndarray:
        """Smallest distance [N] of a tension to f_min or f_max (negative: violated; computed once)."""
        d = np.minimum(self.tensions - self.force_min, self.force_max - self.tensions)
        return np.where(self.mask, d, np.inf).min(axis=1)

    def margin(self, objective: str) -> np.ndarray:
        """Stability margin (N,) of each pair: -inf where not minimal-stable, else the tension
        margin [N] ("tension-margin", "any") or the smallest eigenvalue of K ("eigenvalue-margin")."""
        value = self.min_eigenvalue if objective == "eigenvalue-margin" else self.tension_margin
        return np.where(self.minimal_stable, value, -np.inf)


def zero_tolerance(eigenvalues: np.ndarray, relative: float) -> np.ndarray:
    """Per row of eigenvalues (N, 6): |lambda| at or below this counts as zero (Eqs. 13-15)."""
    return relative * np.nanmax(np.abs(eigenvalues), axis=1, initial=0.0)


def evaluate(
    robot: RobotModel,
    frame_anchors: np.ndarray,
    platform_anchors: np.ndarray,
    mask: np.ndarray,
    positions: np.ndarray,
    rotations: np.ndarray,
    method: str | None = None,
) -> BatchEvaluation:
    """Criterion for N pairs: anchors (N, m, 3) or (m, 3), mask (N, m), r (N, 3) [m], R (N, 3, 3) or (3, 3).

    The fast path runs in the compiled kernel when it is built (:mod:`.kernel`), the rows it hands
    back and the exact reference path in numpy."""
    method = method or robot.criterion.force_method
    lib = None if robot.criterion.exact or method not in FORCE_METHODS else kernel.library()
    if lib is None:
        return _evaluate_numpy(robot, frame_anchors, platform_anchors, mask, positions, rotations, method)
    r = np.atleast_2d(np.asarray(positions, dtype=float))
    n = r.shape[0]
    mask = np.asarray(mask, dtype=bool)
    mask = mask if mask.ndim == 2 else np.broadcast_to(mask, (n, mask.shape[-1]))
    rows = kernel.evaluate_rows(
        lib, robot, frame_anchors, platform_anchors, mask, r, rotations, newton=method == "nearest-feasible"
    )
    code, sym, tensions = rows.code.astype(int), rows.stiffness, rows.tensions
    unclear = np.flatnonzero(code == kernel.CODE_EIGENVALUES)
    if unclear.size:
        code[unclear] = _classify(sym[unclear], robot.criterion.eigenvalue_tolerance, exact=True)
    rank, rank_extended, degenerate, lp_fallbacks = np.full(n, 6), np.full(n, 6), np.zeros(n, bool), 0
    feasible = code != Classification.INFEASIBLE
    idx = np.flatnonzero(code == kernel.CODE_DEFER)
    if idx.size:  # a zero-length cable, rank not certified by G, the LP: the numpy path, at the batch's scale
        a, b, rot = _take(frame_anchors, idx), _take(platform_anchors, idx), _take(rotations, idx)
        rest = _evaluate_numpy(robot, a, b, mask[idx], r[idx], rot, method, rows.scale)
        rank[idx], rank_extended[idx], degenerate[idx] = rest.rank, rest.rank_extended, rest.degenerate
        tensions[idx], feasible[idx], sym[idx], code[idx] = (
            rest.tensions,
            rest.tensions_feasible,
            rest.stiffness,
            rest.code,
        )
        lp_fallbacks = rest.lp_fallbacks
    return BatchEvaluation(
        mask=mask,
        rank=rank,
        rank_extended=rank_extended,
        solvable=rank == rank_extended,
        degenerate=degenerate,
        tensions=tensions,
        tensions_feasible=feasible,
        stiffness=sym,
        code=code,
        force_min=robot.force_min,
        force_max=robot.force_max,
        lp_fallbacks=lp_fallbacks,
    )


def _take(x, idx: np.ndarray) -> np.ndarray:
    """Rows idx of per-row anchors or rotations (N, k, 3); shared ones (k, 3) as they are."""
    x = np.asarray(x)
    return x[idx] if x.ndim == 3 else x


def _evaluate_numpy(
    robot: RobotModel,
    frame_anchors: np.ndarray,
    platform_anchors: np.ndarray,
    mask: np.ndarray,
    positions: np.ndarray,
    rotations: np.ndarray,
    method: str,
    scale: float | None = None,
) -> BatchEvaluation:
    """:func:`evaluate` in numpy; ``scale`` [N]: the tolerance scale of a larger batch (``forces.distribute``)."""
    settings = robot.criterion
    geo = cable_geometry(frame_anchors, platform_anchors, positions, rotations, mask)
    n = geo.lengths.shape[0]
    rot = np.broadcast_to(rotations, (n, 3, 3))
    load = robot.gravity_wrench()
    w = external_wrench(load, rot, robot.center_of_mass)
    at = geo.structure_matrix
    solv = solvability(at, w, settings.rank_tolerance, settings.exact)
    present = geo.mask.astype(float)
    forces = distribute(
        at,
        w,
        solv,
        robot.force_min * present,
        robot.force_max * present,
        robot.reference_tension * present,
        method,
        scale,
    )
    feasible = forces.feasible & ~geo.degenerate
    code_infeasible = int(Classification.INFEASIBLE)
    arm = np.broadcast_to(np.asarray(rotations, dtype=float) @ robot.center_of_mass, (n, 3))  # R c [m]
    if 2 * np.count_nonzero(feasible) > n:  # mostly feasible: K of every row, no copy of the batch
        sym = _symmetric_stiffness(robot, geo, forces.tensions, load, arm)
        sym[~feasible] = 0.0
        code = np.where(feasible, _classify(sym, settings.eigenvalue_tolerance, settings.exact), code_infeasible)
    else:
        idx = np.flatnonzero(feasible)
        sym, code = np.zeros((n, 6, 6)), np.full(n, code_infeasible)
        if idx.size:
            sym[idx] = _symmetric_stiffness(robot, geo.take(idx), forces.tensions[idx], load, arm[idx])
            code[idx] = _classify(sym[idx], settings.eigenvalue_tolerance, settings.exact)
    return BatchEvaluation(
        mask=geo.mask,
        rank=solv.rank,
        rank_extended=solv.rank_extended,
        solvable=solv.solvable,
        degenerate=geo.degenerate,
        tensions=forces.tensions * geo.mask,
        tensions_feasible=feasible,
        stiffness=sym,
        code=code,
        force_min=robot.force_min,
        force_max=robot.force_max,
        lp_fallbacks=forces.lp_fallbacks,
    )


def _symmetric_stiffness(robot: RobotModel, geo, tensions: np.ndarray, load: np.ndarray, arm: np.ndarray) -> np.ndarray:
    """sym(K) (N, 6, 6) of Eq. (4) at tensions (N, m) [N] with the load (6,) at arms R c (N, 3) [m]."""
    k = stiffness_matrix(geo, tensions, robot.axial_stiffness, load, arm)
    return 0.5 * (k + k.transpose(0, 2, 1))


def _classify(sym: np.ndarray, tolerance: float, exact: bool) -> np.ndarray:
    """Classification codes (N,) of symmetric stiffness matrices (N, 6, 6) (Eqs. 13-15).

    Fast path: sym - 2 tolerance |sym|_F I positive definite means every eigenvalue exceeds
    2 tolerance |sym|_F >= 2 tolerance max|lambda|, twice the zero tolerance: stable. The other
    matrices (all of them with ``exact``) are classified from their eigenvalues.
    """
    code = np.full(len(sym), int(Classification.STABLE))
    if exact:
        unclear = np.arange(len(sym))
    else:
        shift = 2.0 * tolerance * np.sqrt(np.sum(sym * sym, axis=(1, 2)))
        unclear = np.flatnonzero(~positive_definite(sym - shift[:, None, None] * np.eye(6)))
    if unclear.size:
        lam = np.linalg.eigvalsh(sym[unclear])
        zero_tol = zero_tolerance(lam, tolerance)[:, None]
        negative = np.any(lam < -zero_tol, axis=1)
        zero = np.any(np.abs(lam) <= zero_tol, axis=1)
        code[unclear] = np.where(
            negative, Classification.UNSTABLE, np.where(zero, Classification.LABILE, code[unclear])
        )
    return code


def rotation_of(orientation) -> np.ndarray:
    """Rotation matrices of quaternions (x, y, z, w): (3, 3) for one, (N, 3, 3) for (N, 4); None: identity."""
    if orientation is None:
        return np.eye(3)
    q = np.asarray(orientation, dtype=float)
    if q.ndim == 1:
        return quaternion_to_matrix(q)
    return quaternions_to_matrices(q)


def evaluate_poses(
    robot: RobotModel, cables: cfg.Configuration, positions, orientation=None, method: str | None = None
) -> BatchEvaluation:
    """Criterion of one configuration at N positions (N, 3) [m]; orientation (4,) or (N, 4) as (x, y, z, w)."""
    a, b = cfg.anchor_arrays(robot, cables)
    r = np.atleast_2d(np.asarray(positions, dtype=float))
    return evaluate(robot, a, b, np.ones((r.shape[0], len(cables)), bool), r, rotation_of(orientation), method)


def pad_configurations(
    robot: RobotModel, configurations: Sequence[cfg.Configuration]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Anchors (N, m_pad, 3) and mask (N, m_pad) of N configurations of different sizes."""
    sizes = np.array([len(c) for c in configurations])
    mask = np.arange(sizes.max()) < sizes[:, None]
    a, b = np.zeros(mask.shape + (3,)), np.zeros(mask.shape + (3,))
    ids = chain.from_iterable(chain.from_iterable(configurations))  # a1, b1, a2, b2, ...
    a[mask], b[mask] = cfg.anchor_arrays(robot, np.fromiter(ids, dtype=int, count=2 * int(sizes.sum())))
    return a, b, mask


def evaluate_configurations(
    robot: RobotModel, configurations: Sequence[cfg.Configuration], position, orientation=None, method=None
) -> BatchEvaluation:
    """Criterion of N configurations at one pose: position (3,) [m], orientation (x, y, z, w)."""
    n = len(configurations)
    return evaluate_pairs(
        robot, configurations, np.arange(n), np.broadcast_to(np.asarray(position, float), (n, 3)), orientation, method
    )


def evaluate_pairs(
    robot: RobotModel, configurations: Sequence[cfg.Configuration], which, positions, orientation=None, method=None
) -> BatchEvaluation:
    """Criterion of N pairs (configurations[which[i]], positions[i]): which (N,) int, positions
    (N, 3) [m], orientation (x, y, z, w) for all (4,) or per pair (N, 4)."""
    a, b, mask = pad_configurations(robot, configurations)
    which = np.asarray(which, dtype=int)
    r = np.asarray(positions, dtype=float).reshape(-1, 3)
    return evaluate(robot, a[which], b[which], mask[which], r, rotation_of(orientation), method)


@dataclass(frozen=True)
class PoseCheck:
    """The criterion of one configuration at one pose, as ``cdpr-reconfig check`` reports it."""

    cables: cfg.Configuration
    position: tuple[float, ...]  # (x, y, z)
    orientation: tuple[float, ...]  # (x, y, z, w)
    rank: int
    rank_extended: int
    solvable: bool
    tensions: tuple[float, ...] | None  # N, order of ``cables``
    tensions_feasible: bool
    eigenvalues: tuple[float, ...] | None
    classification: str
    reason: str | None

    @property
    def stable(self) -> bool:
        return self.classification == STABLE

    @property
    def minimal_stable(self) -> bool:
        return self.classification in (STABLE, LABILE)

    @property
    def min_eigenvalue(self) -> float | None:
        return None if self.eigenvalues is None else self.eigenvalues[0]

    def to_dict(self) -> dict:
        """The JSON object of ``cdpr-reconfig check`` (docs/contract.md)."""
        return {
            "cables": [list(c) for c in self.cables],
            "position": list(self.position),
            "orientation": list(self.orientation),
            "rank": self.rank,
            "rank_extended": self.rank_extended,
            "solvable": self.solvable,
            "tensions": None if self.tensions is None else list(self.tensions),
            "tensions_feasible": self.tensions_feasible,
            "eigenvalues": None if self.eigenvalues is None else list(self.eigenvalues),
            "classification": self.classification,
            "stable": self.stable,
            "minimal_stable": self.minimal_stable,
            "reason": self.reason,
        }


def pose_check(batch: BatchEvaluation, i: int, cables, position, orientation, robot: RobotModel) -> PoseCheck:
    """Entry i of a batch as a :class:`PoseCheck` with the reason when it is not stable."""
    m = len(cables)
    cls = Classification(int(batch.code[i])).label
    tensions = batch.tensions[i, :m]
    feasible = bool(batch.tensions_feasible[i])
    lam = batch.eigenvalues[i]
    reason = _reason(batch, i, cables, tensions, lam, cls, robot)
    return PoseCheck(
        cables=tuple(cables),
        position=tuple(float(x) for x in position),
        orientation=tuple(float(x) for x in (orientation if orientation is not None else (0, 0, 0, 1))),
        rank=int(batch.rank[i]),
        rank_extended=int(batch.rank_extended[i]),
        solvable=bool(batch.solvable[i]),
        tensions=tuple(float(x) for x in tensions) if batch.solvable[i] else None,
        tensions_feasible=feasible,
        eigenvalues=None if cls == INFEASIBLE else tuple(float(x) for x in lam),
        classification=cls,
        reason=reason,
    )


def _reason(batch, i, cables, tensions, lam, cls, robot) -> str | None:
    if cls == STABLE:
        return None
    if batch.degenerate[i]:
        return "a cable has zero length (platform anchor on its frame anchor)"
    if not batch.solvable[i]:
        return (
            f"not solvable: rank [A^T|w] = {batch.rank_extended[i]} > rank A^T = {batch.rank[i]}; "
            "the cables cannot balance the platform's weight at this pose (Eq. 10)"
        )
    if cls == INFEASIBLE:
        low = int(np.argmin(tensions - robot.force_min))
        high = int(np.argmax(tensions - robot.force_max))
        if tensions[low] - robot.force_min <= robot.force_max - tensions[high]:
            j, limit = low, f"< f_min = {robot.force_min:g} N"
        else:
            j, limit = high, f"> f_max = {robot.force_max:g} N"
        a, b = cables[j]
        return (
            f"no tensions in [{robot.force_min:g}, {robot.force_max:g}] N balance the wrench; "
            f"the equilibrium nearest to f_ref = {robot.reference_tension:g} N needs cable {a}:{b} "
            f"at {fixed(tensions[j])} N {limit}"
        )
    tol = zero_tolerance(lam[None], robot.criterion.eigenvalue_tolerance)[0]
    if cls == UNSTABLE:
        return f"unstable: eigenvalue {lam[0]:.6g} < 0 of the stiffness matrix (Eq. 15)"
    n_zero = int(np.sum(np.abs(lam) <= tol))
    return f"labile: {n_zero} eigenvalue(s) zero within {tol:.3g} (Eq. 14); minimal-stable but not stable"


def check(robot: RobotModel, cables: cfg.Configuration, position, orientation=None, method=None) -> PoseCheck:
    """Evaluate one configuration at one pose (position [m], orientation x, y, z, w)."""
    cables = cfg.validate(robot, cables)
    batch = evaluate_poses(robot, cables, [position], orientation, method)
    return pose_check(batch, 0, cables, position, orientation, robot)
