"""Benchmark: minimal-stable workspace of the paper's C_init (Sec. 5) at depth 3, 1 mm tolerance.

Target: < 1 s on one core (642 directions, Eq. 17 by line search and triangulation).
Run: python bench/bench_workspace.py
"""

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cdpr_reconfig_ros.robot import load_robot  # noqa: E402
from cdpr_reconfig_ros.workspace import compute_workspace  # noqa: E402

C_INIT = ((1, 1), (3, 2), (4, 3), (8, 4), (9, 5), (11, 6), (12, 7), (16, 8))
RUNS = 5


def main() -> None:
    robot = load_robot(ROOT / "config" / "copacabana.yaml")
    best, ws = float("inf"), None
    for _ in range(RUNS):
        t0 = time.perf_counter()
        ws = compute_workspace(robot, C_INIT, kind="minimal-stable", depth=3, tolerance=1e-3)
        best = min(best, time.perf_counter() - t0)
    print(
        f"W_ms(C_init) depth 3 ({len(ws.directions)} directions), tolerance 1 mm: best of {RUNS} "
        f"{best:.3f} s, {ws.evaluations} evaluations, {ws.evaluations / best:,.0f} evaluations/s, "
        f"volume {ws.volume:.4f} m^3, area {ws.area:.4f} m^2 (target < 1 s)"
    )


if __name__ == "__main__":
    main()
