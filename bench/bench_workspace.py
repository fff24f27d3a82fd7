"""Benchmark: minimal-stable workspace of the paper's C_init (Sec. 5) at depth 3, 1 mm tolerance,
the exact reference path (SVD ranks) and the fast path side by side.

Target: < 0.06 s on one core (issue 19), volume 19.858 m^3 (642 directions, Eq. 17 by line search and triangulation).
Run: make bench (or .venv/bin/python bench/bench_workspace.py)
"""

from common import C_INIT, ROBOT_FILE, exact, fast_path, median_time, pin_one_core, side_by_side

from cdpr_reconfig_ros.robot import load_robot
from cdpr_reconfig_ros.stability.workspace import compute_workspace


def main() -> None:
    pin_one_core()
    print(fast_path())
    robot = load_robot(ROBOT_FILE)
    times, hulls = {}, {}
    for path, model in (("reference", exact(robot)), ("fast", robot)):
        times[path], hulls[path] = median_time(
            lambda model=model: compute_workspace(model, C_INIT, kind="minimal-stable", depth=3, tolerance=1e-3)
        )
    ws = hulls["fast"]
    same = (hulls["reference"].distances == ws.distances).all()
    print(
        f"W_ms(C_init) depth 3 ({len(ws.directions)} directions), tolerance 1 mm: {ws.evaluations} evaluations, "
        f"volume {ws.volume:.4f} m^3, area {ws.area:.4f} m^2, same hull as the reference: {same}"
    )
    print("  " + side_by_side("median of 5", times["reference"], times["fast"], "s", "< 0.06 s"))


if __name__ == "__main__":
    main()
