"""Transition configuration heuristic (Sec. 4.2.1, Eq. 26).

For the union U = C_init u C_fin, each cable's distance d_i = |a_i - mean_j a_j| of its frame
anchor from the mean frame anchor of U (the mean counts every cable of U, as Eq. 26 does); the
cables are taken in descending d_i until m_max are chosen, skipping a cable whose frame anchor
is already used (the paper's practical restriction). Equal distances (within 1e-9 m) are ties;
the paper breaks them at random, here a seeded shuffle makes the choice reproducible, and
further tie-break variants are offered in seeded order for the planner to try.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from ..configuration import Configuration, canonical
from ..robot import RobotModel

TIE_TOLERANCE = 1e-9  # m


def anchor_distances(robot: RobotModel, union: Configuration) -> np.ndarray:
    """d_i of Eq. (26) [m] for the cables of ``union``."""
    a = np.array([robot.frame_anchor(c[0]) for c in union])
    return np.linalg.norm(a - a.mean(axis=0), axis=1)


def transition_candidates(
    robot: RobotModel, initial: Iterable, final: Iterable, max_cables: int, seed: int, limit: int
) -> list[Configuration]:
    """Up to ``limit`` distinct transition configurations, the seeded Eq. (26) choice first."""
    union = canonical(set(initial) | set(final))
    d = anchor_distances(robot, union)
    rng = np.random.default_rng(seed)
    found: list[Configuration] = []
    for _ in range(8 * max(limit, 1)):
        config = _greedy(union, d, rng.random(len(union)), max_cables)
        if config not in found:
            found.append(config)
        if len(found) >= limit:
            break
    return found


def _greedy(union: Configuration, d: np.ndarray, tie_keys: np.ndarray, max_cables: int) -> Configuration:
    levels = np.round(d / TIE_TOLERANCE) * TIE_TOLERANCE
    order = np.lexsort((tie_keys, -levels))  # descending distance, ties by the seeded keys
    chosen, anchors = [], set()
    for i in order:
        a, _ = union[i]
        if a in anchors:
            continue
        chosen.append(union[i])
        anchors.add(a)
        if len(chosen) == max_cables:
            break
    return canonical(chosen)
