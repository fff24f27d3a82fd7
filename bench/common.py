"""Shared benchmark helpers: one core, best-of timing, the paper's scenario."""

import os
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ROBOT_FILE = ROOT / "config" / "copacabana.yaml"
SCENARIOS_FILE = ROOT / "config" / "scenarios.yaml"
C_INIT = ((1, 1), (3, 2), (4, 3), (8, 4), (9, 5), (11, 6), (12, 7), (16, 8))
R_INIT = (1.35, 2.0, 1.83)


def pin_one_core() -> None:
    """Run on one core, as the targets are stated (BLAS threads are 1 core by then too)."""
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})


def best_of(fn, runs: int):
    """(best wall time [s], last result) of ``runs`` calls."""
    best, result = float("inf"), None
    for _ in range(runs):
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
    return best, result
