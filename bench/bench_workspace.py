"""Benchmark: minimal-stable workspace of the paper's C_init (Sec. 5) at depth 3, 1 mm tolerance.

Target: < 1 s on one core (642 directions, Eq. 17 by line search and triangulation).
Run: make bench (or .venv/bin/python bench/bench_workspace.py)
"""

from common import C_INIT, ROBOT_FILE, best_of, pin_one_core

from cdpr_reconfig_ros.robot import load_robot
from cdpr_reconfig_ros.workspace import compute_workspace

RUNS = 5


def main() -> None:
    pin_one_core()
    robot = load_robot(ROBOT_FILE)
    best, ws = best_of(lambda: compute_workspace(robot, C_INIT, kind="minimal-stable", depth=3, tolerance=1e-3), RUNS)
    print(
        f"W_ms(C_init) depth 3 ({len(ws.directions)} directions), tolerance 1 mm: best of {RUNS} "
        f"{best:.3f} s, {ws.evaluations} evaluations, {ws.evaluations / best:,.0f} evaluations/s, "
        f"volume {ws.volume:.4f} m^3, area {ws.area:.4f} m^2 (target < 1 s)"
    )


if __name__ == "__main__":
    main()
