"""Cable force distributions for A^T f + w = 0 (Eq. 3), batched over N systems.

Two methods, both on the reduced system of Sec. 3.3 (w projected onto range(A^T), so
rank-deficient A^T never breaks them):

* ``closed-form``: the paper's choice, Pott's closed form with the pseudo-inverse of Eq. (11),
  f = f_ref - A^T+ (w + A^T f_ref). It is the equilibrium nearest to f_ref and ignores the limits,
  so it can leave [f_min, f_max] where feasible tensions exist.
* ``nearest-feasible`` (default): the tensions in [f_min, f_max] nearest to f_ref,
  min |f - f_ref|^2 s.t. A^T f = -w, f_min <= f <= f_max. It equals the closed form whenever that
  one is feasible, and it answers "infeasible" only with proof: a Farkas certificate mu with
  min_{f in box} mu^T (A^T f + w) > 0, or scipy's HiGHS LP for the rare undecided system.

The nearest-feasible solver maximises the concave dual q(mu) = min_{f in box} 1/2|f - f_ref|^2 +
mu^T (A^T f + w), whose minimiser is f(mu) = clip(f_ref - A mu), by a semismooth Newton method
with a Levenberg-Marquardt term and backtracking, all N systems at once. Near the optimum q
changes below its round-off, so a full step that halves the residual |A^T f + w| is accepted
too; a system without ascent would repeat itself, so it leaves the iteration at once (the LP
decides it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .solvability import Solvability

MAX_NEWTON_ITERATIONS = 40
RESIDUAL_TOLERANCE = 1e-10  # equilibrium |A^T f + w| relative to max(|w|, f_max)


@dataclass(frozen=True)
class ForceDistribution:
    """Tensions f (N, m) [N] (0 for padded cables); ``feasible`` (N,) means f lies in the limits
    and balances the wrench. For infeasible systems f is the closed form (for diagnosis)."""

    tensions: np.ndarray
    feasible: np.ndarray
    lp_fallbacks: int = 0


def wrench_of(structure: np.ndarray, tensions: np.ndarray) -> np.ndarray:
    """A^T f (N, 6) [N, N m] of tensions f (N, m) [N]."""
    return (structure @ tensions[..., None])[..., 0]


def closed_form(
    structure: np.ndarray, reduced_wrench: np.ndarray, solv: Solvability, f_ref: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (11) closed form on the reduced system: f = f_ref - A^T+ (w_r + A^T f_ref), (N, m), and
    y = G^+ (w_r + A^T f_ref) (N, 6), so that f = f_ref - A y; ``reduced_wrench`` is
    w_r = ``solv.project(w)``, A^T+ = (A^T)^T G^+ (:meth:`Solvability.gram_solve`)."""
    y = solv.gram_solve(reduced_wrench + wrench_of(structure, f_ref))
    return f_ref - (y[:, None, :] @ structure)[:, 0, :], y


def _within(f: np.ndarray, lo: np.ndarray, hi: np.ndarray, scale: float) -> np.ndarray:
    tol = 1e-9 * scale
    return np.all((f >= lo - tol) & (f <= hi + tol), axis=1)


def distribute(
    structure: np.ndarray,
    wrench: np.ndarray,
    solv: Solvability,
    lower: np.ndarray,
    upper: np.ndarray,
    f_ref: np.ndarray,
    method: str = "nearest-feasible",
    scale: float | None = None,
) -> ForceDistribution:
    """Tensions for N systems A^T (N, 6, m), w (N, 6) with per-cable limits lower/upper (N, m) [N].

    Padded cables have lower = upper = f_ref = 0. Unsolvable systems (Eq. 10 false) are infeasible.
    The tolerances scale with max(f_max, |w|, 1 N) of the batch; ``scale`` [N] gives that of a
    larger batch these systems were taken from (the rows the compiled kernel hands back).
    """
    if scale is None:
        scale = max(float(np.max(upper, initial=0.0)), float(np.max(np.linalg.norm(wrench, axis=1), initial=0.0)), 1.0)
    w_r = solv.project(wrench)
    f_cf, y = closed_form(structure, w_r, solv, f_ref)
    solvable = solv.solvable
    if method == "closed-form":
        ok = solvable & _within(f_cf, lower, upper, scale)
        return ForceDistribution(f_cf, ok)
    if method != "nearest-feasible":
        raise ValueError(f"unknown force method {method!r}")

    tensions = f_cf.copy()
    feasible = solvable & _within(f_cf, lower, upper, scale)
    todo = np.flatnonzero(solvable & ~feasible)
    # y is the first Newton step's direction from mu = 0 without its damping: a Farkas certificate
    # for most clearly infeasible systems, which then skip the Newton iteration
    todo = todo[~_certifies((structure[todo], w_r[todo], lower[todo], upper[todo], None), y[todo], scale)]
    fallbacks = 0
    if todo.size:
        f_new, status = _dual_newton(structure[todo], w_r[todo], lower[todo], upper[todo], f_ref[todo], scale, y[todo])
        solved = status == 1
        tensions[todo[solved]] = f_new[solved]
        feasible[todo[solved]] = True
        for k in todo[status == 0]:
            fallbacks += 1
            f_lp = _lp_nearest(structure[k], w_r[k], lower[k], upper[k], f_ref[k])
            if f_lp is not None:
                tensions[k], feasible[k] = f_lp, True
    return ForceDistribution(tensions, feasible, fallbacks)


def _norm(x: np.ndarray) -> np.ndarray:
    """Euclidean norms of the rows of x (n, k): np.linalg.norm(x, axis=1) without its per-call overhead."""
    return np.sqrt((x * x).sum(axis=1))


def _dual_point(system, mu):
    """At k trial points mu (n, k, 6) per system: the dual minimiser f(mu) = clip(f_ref - A mu),
    its unclipped z (n, k, m), the gradient g = A^T f + w (n, k, 6) and the dual value q (n, k)."""
    at, w, lo, hi, f_ref = system
    z = f_ref[:, None] - mu @ at
    f = np.minimum(np.maximum(z, lo[:, None]), hi[:, None])
    g = f @ at.transpose(0, 2, 1) + w[:, None]
    d = f - f_ref[:, None]
    q = 0.5 * (d * d).sum(axis=2) + (mu * g).sum(axis=2)
    return z, f, g, q


def _certifies(system, mu, scale):
    """Farkas test: min over the box of mu^T (A^T f + w) > 0 proves that no f in the box balances w."""
    at, w, lo, hi, _ = system
    s = (mu[:, None, :] @ at)[:, 0, :]
    inf = (mu * w).sum(axis=1) + np.minimum(lo * s, hi * s).sum(axis=1)
    return inf > 1e-11 * scale * _norm(mu)


STEP_SIZES = 0.5 ** np.arange(1, 17)  # backtracking after t = 1 fails, all tried in one batched call


def _line_search(system, mu, step, q, g):
    """Step length t: 1 when the full step passes the Armijo test q(mu + step) >= q(mu) + 1e-4 slope
    or, where q no longer resolves the ascent (near the optimum q changes below its round-off),
    halves the residual |g|; else the largest t in STEP_SIZES passing Armijo; 0 if none (the LP decides)."""
    slope = (g * step).sum(axis=1)
    t = np.zeros(len(mu))
    _, _, g_full, q_full = (x[:, 0] for x in _dual_point(system, (mu + step)[:, None, :]))
    full = (q_full >= q + 1e-4 * slope) | (_norm(g_full) <= 0.5 * _norm(g))
    t[full] = 1.0
    idx = np.flatnonzero(~full)
    if not idx.size:
        return t
    sub = tuple(x[idx] for x in system)
    trial = mu[idx, None, :] + STEP_SIZES[None, :, None] * step[idx, None, :]
    ok = _dual_point(sub, trial)[3] >= q[idx, None] + 1e-4 * STEP_SIZES[None, :] * slope[idx, None]
    t[idx] = np.where(ok.any(axis=1), STEP_SIZES[np.argmax(ok, axis=1)], 0.0)
    return t


def _newton_step(system, z, g, scale):
    """Levenberg-Marquardt-damped semismooth Newton step (n, 6) on the dual from z and g."""
    at, _, lo, hi, _ = system
    free = (z > lo) & (z < hi)
    h = (at * free[:, None, :]) @ at.transpose(0, 2, 1)
    # Levenberg-Marquardt term ~|g|: bounded steps far away, Newton's rate as g -> 0.
    reg = 1e-4 * _norm(g) / scale * (np.trace(h, axis1=1, axis2=2) + 1.0) + 1e-12
    return np.linalg.solve(h + reg[:, None, None] * np.eye(6), g[..., None])[..., 0]


def _dual_newton(at, w, lo, hi, f_ref, scale, mu0):
    """Semismooth Newton ascent on the dual from mu0 (n, 6); status per system: 1 solved, -1
    certified infeasible, 0 undecided (no ascent, or MAX_NEWTON_ITERATIONS reached). The closed
    form's y is the dual optimum without the limits, so the limits' correction is what remains."""
    n = at.shape[0]
    mu = np.array(mu0, dtype=float)
    f = np.minimum(np.maximum(f_ref, lo), hi)
    status = np.zeros(n, dtype=int)
    tol = RESIDUAL_TOLERANCE * scale
    active = np.arange(n)
    system = (at, w, lo, hi, f_ref)
    for _ in range(MAX_NEWTON_ITERATIONS):
        mu_a = mu[active]
        z, f_a, g, q = (x[:, 0] for x in _dual_point(system, mu_a[:, None, :]))
        f[active] = f_a
        done = _norm(g) <= tol
        certified = ~done & _certifies(system, mu_a, scale)
        step = _newton_step(system, z, g, scale)
        # A (nearly) singular h (too few free cables) makes the step follow its null space d;
        # when q grows without bound along d, d itself is a Farkas certificate.
        certified |= ~done & _certifies(system, step, scale)
        t = _line_search(system, mu_a, step, q, g)
        mu[active] = mu_a + t[:, None] * step
        status[active[done]], status[active[certified]] = 1, -1
        # no ascent (t = 0) leaves mu, hence every later iteration, unchanged: undecided now
        keep = ~(done | certified) & (t > 0)
        if not keep.any():
            break
        active, system = active[keep], tuple(x[keep] for x in system)
    return f, status


def _lp_nearest(at, w, lo, hi, f_ref):
    """Exact fallback: the L1-nearest tensions to f_ref in the limits (HiGHS LP), or None."""
    from scipy.optimize import linprog  # rare; imported here to keep start-up fast

    m = at.shape[1]
    # variables f, d+ , d-:  f - f_ref = d+ - d-,  min sum(d+ + d-)
    c = np.concatenate([np.zeros(m), np.ones(2 * m)])
    eye = np.eye(m)
    a_eq = np.block([[at, np.zeros((6, 2 * m))], [eye, -eye, eye]])
    b_eq = np.concatenate([-w, f_ref])
    bounds = [(lo[i], hi[i]) for i in range(m)] + [(0, None)] * (2 * m)
    res = linprog(c, A_eq=a_eq, b_eq=b_eq, bounds=bounds, method="highs")
    return res.x[:m] if res.status == 0 else None
