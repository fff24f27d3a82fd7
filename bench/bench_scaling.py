"""Benchmark: how planning cost grows with the work, on random scenarios of a larger robot.

Robot: a 12 x 8 x 6 m frame with 24 frame anchors (the corners and edge midpoints of the
rectangle at z = 0, 3 and 6 m), the reference platform (8 anchors, 20 kg) and cable limits.
Scenarios: a random minimal-stable C_init of 8 cables at a random y_init, and C_fin = C_init with
k/2 cables swapped for others (|C_init delta C_fin| = k = 4 ... 16), minimal-stable at a y_fin
2-6 m away; m_max = min(8 + k/2, 16). Each plan (given poses, --auto-pose, and the goal given as
the pose y_fin: the planner chooses the final set, ``goal_pose.plan_to_pose``) runs in a child
process, stopped after CAP_S seconds. Then the hull of one C_init against the icosphere depth.

Prints one row per case and per k the median over the scenarios. Run: .venv/bin/python
bench/bench_scaling.py (part of make bench; a few minutes).
"""

import multiprocessing
import statistics
import time

import numpy as np
from common import ROBOT_FILE, pin_one_core

from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.planning.goal_pose import plan_to_pose
from cdpr_reconfig_ros.planning.planner import plan
from cdpr_reconfig_ros.robot import load_robot, robot_from_dict
from cdpr_reconfig_ros.stability.criterion import evaluate, pad_configurations
from cdpr_reconfig_ros.stability.workspace import compute_workspace

SWAPS = (4, 8, 12, 16)  # |C_init delta C_fin|
SCENARIOS_PER_SWAP = 8
CAP_S = 20.0  # s per plan
DEPTHS = (2, 3, 4, 5)
SEED = 7
MODES = ("given poses", "auto-pose", "goal by pose")


def large_robot():
    """The 12 x 8 x 6 m robot of this benchmark, otherwise as config/copacabana.yaml."""
    ring = [(0, 0), (6, 0), (12, 0), (12, 4), (12, 8), (6, 8), (0, 8), (0, 4)]
    anchors = {
        i + 1: [float(x), float(y), float(z)]
        for i, (z, (x, y)) in enumerate((z, p) for z in (0.0, 3.0, 6.0) for p in ring)
    }
    base = load_robot(ROBOT_FILE)
    return robot_from_dict(
        {
            "name": "large",
            "frame": {"anchors": anchors, "bounds": {"min": [0, 0, 0], "max": [12, 8, 6]}},
            "platform": {
                "mass": base.mass,
                "anchors": dict(zip(base.platform_ids, base.platform_anchors.tolist(), strict=False)),
            },
            "cables": {
                "force_min": base.force_min,
                "force_max": base.force_max,
                "youngs_modulus": base.youngs_modulus,
                "diameter": base.diameter,
                "max_cables": 16,
            },
        }
    )


def anchor_sets(robot, rng, count, m):
    """``count`` random sets of m cables on distinct frame anchors."""
    return [
        tuple(
            (int(a), int(b))
            for a, b in zip(
                rng.choice(robot.frame_ids, m, replace=False), rng.choice(robot.platform_ids, m), strict=False
            )
        )
        for _ in range(count)
    ]


def minimal_stable(robot, sets, position) -> np.ndarray:
    a, b, mask = pad_configurations(robot, sets)
    r = np.broadcast_to(np.asarray(position, float), (len(sets), 3))
    return evaluate(robot, a, b, mask, r, np.eye(3)).minimal_stable


def scenario(robot, rng, k):
    """(C_init, C_fin, y_init, y_fin) with |C_init delta C_fin| = k, both ends minimal-stable."""
    while True:
        y0 = rng.uniform([3.0, 2.5, 2.0], [9.0, 5.5, 4.0])
        step = rng.normal(size=3)
        y1 = np.clip(y0 + rng.uniform(2.0, 6.0) * step / np.linalg.norm(step), [2, 2, 1.5], [10, 6, 4.5])
        candidates = anchor_sets(robot, rng, 400, 8)
        good = [c for c, ok in zip(candidates, minimal_stable(robot, candidates, y0), strict=False) if ok]
        if not good:
            continue
        start = good[0]
        finals = [swap(robot, rng, start, k // 2) for _ in range(400)]
        ok = [c for c, fine in zip(finals, minimal_stable(robot, finals, y1), strict=False) if fine]
        if ok:
            return start, ok[0], Pose.of(y0), Pose.of(y1)


def swap(robot, rng, cables, n):
    """``cables`` with n of them replaced by cables on frame anchors it does not use."""
    keep = [cables[i] for i in sorted(rng.choice(len(cables), len(cables) - n, replace=False))]
    free = [a for a in robot.frame_ids if a not in {c[0] for c in cables}]
    new = [
        (int(a), int(b))
        for a, b in zip(rng.choice(free, n, replace=False), rng.choice(robot.platform_ids, n), strict=False)
    ]
    return tuple(keep + new)


def _run(queue, robot, case, m_max, mode):
    c0, c1, y0, y1 = case
    t0 = time.process_time()
    if mode == "goal by pose":
        result = plan_to_pose(robot, c0, y0, y1, m_max)
    else:
        result = plan(robot, c0, c1, y0, y1, m_max, mode == "auto-pose")
    queue.put((time.process_time() - t0, result.states_explored, result.success))


def capped_plan(robot, case, m_max, mode):
    """(CPU time [s], evaluations, success) of one plan (a mode of MODES), or (None, None, None) after CAP_S."""
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=_run, args=(queue, robot, case, m_max, mode))
    child.start()
    child.join(CAP_S)
    if child.is_alive():
        child.terminate()
        child.join()
        return None, None, None
    return queue.get()


def _case(t, count, success) -> str:
    if t is None:
        return f"> {CAP_S:g} s"
    return f"{t:.2f} s, {count:,} evaluations, {'plan' if success else 'no plan'}"


def _cell(times, counts, wins) -> str:
    done = [t for t in times if t is not None]
    if not done:
        return f"all > {CAP_S:g} s"
    evaluations = statistics.median([c for c in counts if c])
    shown = f"{statistics.median(done):.2f} s (max {max(done):.2f}), {evaluations:,.0f} evaluations"
    return (
        shown
        + f", {sum(bool(w) for w in wins)}/{len(wins)} plans"
        + (f", {len(times) - len(done)} > {CAP_S:g} s" if len(done) < len(times) else "")
    )


def main() -> None:
    pin_one_core()
    robot = large_robot()
    rng = np.random.default_rng(SEED)
    print(
        f"robot: 12 x 8 x 6 m frame, {len(robot.frame_ids)} frame anchors, {len(robot.platform_ids)} platform "
        f"anchors; {SCENARIOS_PER_SWAP} random scenarios per k; CPU time per plan, cap {CAP_S:g} s"
    )
    first = None
    for k in SWAPS:
        m_max = min(8 + k // 2, 16)
        rows = {mode: ([], [], []) for mode in MODES}
        for _ in range(SCENARIOS_PER_SWAP):
            case = scenario(robot, rng, k)
            first = first or case
            for mode in MODES:
                for column, value in zip(rows[mode], capped_plan(robot, case, m_max, mode), strict=True):
                    column.append(value)
            print(f"  k = {k:2d}: " + "; ".join(f"{mode} {_case(*(c[-1] for c in rows[mode]))}" for mode in MODES))
        print(f"k = {k:2d}, m_max {m_max}, median: " + "; ".join(f"{mode} {_cell(*rows[mode])}" for mode in MODES))
    for depth in DEPTHS:
        t0 = time.process_time()
        ws = compute_workspace(robot, first[0], depth=depth, start=first[2].position)
        print(
            f"hull of a C_init, depth {depth} ({len(ws.directions)} directions): {time.process_time() - t0:.2f} s, "
            f"{ws.evaluations:,} evaluations"
        )


if __name__ == "__main__":
    main()
