"""Benchmark: goal given as a pose over the whole frame box (:mod:`cdpr_reconfig_ros.planning.goal_pose`).

From experiment 1's C_init at r_init with m_max 12: a 6 x 4 x 4 grid of goal positions
(identity orientation) and four rotated goals. Per goal: reached, no candidate holds it, or held
but not reached; each returned plan re-checked by the suite's independent plan checker
(``test/plan_checks.py`` ``verify``); CPU time per call on one core (median, max) and
reconfigurations per plan. Writes the top view to ``out/goal_pose_bench.png`` (``--figure PATH`` elsewhere).

Targets: every held pose reached (or docs/concepts.md names the class that is not), median < 1 s,
every call < 10 s. Run: python bench/bench_goal_pose.py (or make bench)
"""

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from common import C_INIT, R_INIT, ROBOT_FILE, ROOT, pin_one_core
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(ROOT / "test"))
from plan_checks import verify  # noqa: E402 - the suite's independent plan checker

from cdpr_reconfig_ros.kinematics import Pose  # noqa: E402
from cdpr_reconfig_ros.planning.goal_pose import plan_to_pose, reconfigurations  # noqa: E402
from cdpr_reconfig_ros.robot import load_robot  # noqa: E402

M_MAX = 12
XS, YS, ZS = (0.45, 1.35, 2.25, 3.15, 4.05, 4.95), (0.3, 1.4, 2.6, 3.7), (0.3, 1.2, 2.4, 3.5)
ROTATED = (
    ((2.7, 2.0, 1.83), ("z", 15)),
    ((4.05, 2.0, 1.83), ("z", -20)),
    ((1.35, 1.5, 1.5), ("x", 10)),
    ((3.6, 2.5, 2.2), ("y", 10)),
)
PICTURE = ROOT / "out" / "goal_pose_bench.png"  # --figure docs/goal_pose_bench.png updates the docs' figure


def goals() -> list[Pose]:
    grid = [Pose.of((x, y, z)) for x in XS for y in YS for z in ZS]
    return grid + [Pose.of(p, Rotation.from_euler(ax, deg, degrees=True).as_quat()) for p, (ax, deg) in ROTATED]


def outcome(robot, result, goal: Pose) -> str:
    if result.success:
        verify(robot, json.loads(json.dumps(result.to_dict())), C_INIT, result.final, R_INIT, goal.position, M_MAX)
        return "reached"
    return "not held" if result.message.startswith("no configuration of") else "held, not reached"


def picture(rows, figure: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    style = {"reached": ("o", "tab:green"), "not held": ("x", "tab:gray"), "held, not reached": ("s", "tab:red")}
    fig, axes = plt.subplots(1, len(ZS), figsize=(3.6 * len(ZS), 3.4), sharey=True)
    for ax, z in zip(axes, ZS, strict=True):
        for kind, (marker, colour) in style.items():
            pts = [g.position for g, k, *_ in rows[: -len(ROTATED)] if k == kind and abs(g.position[2] - z) < 1e-9]
            if pts:
                ax.scatter(*np.array(pts)[:, :2].T, marker=marker, c=colour, s=60, label=kind)
        ax.scatter([R_INIT[0]], [R_INIT[1]], marker="*", c="k", s=120, label="r_init (C_init)")
        ax.set(xlim=(0, 5.4), ylim=(0, 4), aspect="equal", title=f"goal z = {z} m", xlabel="x [m]")
    axes[0].set_ylabel("y [m]")
    legend = {label: h for ax in axes for h, label in zip(*ax.get_legend_handles_labels(), strict=True)}
    fig.legend(legend.values(), legend.keys(), loc="lower center", ncol=4, fontsize=8)
    fig.suptitle("Goal given as a pose from C_init at r_init, m_max 12 (top view, identity orientation)")
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    figure.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(figure, dpi=90)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--figure", type=Path, default=PICTURE, help=f"where the top view goes (default {PICTURE.relative_to(ROOT)})"
    )
    args = parser.parse_args()
    pin_one_core()
    robot = load_robot(ROBOT_FILE)
    start = Pose.of(R_INIT)
    plan_to_pose(robot, C_INIT, start, start, M_MAX)  # warm the lazy imports (scipy) out of the figures
    rows = []
    for goal in goals():
        t0 = time.process_time()
        result = plan_to_pose(robot, C_INIT, start, goal, M_MAX)
        cpu = time.process_time() - t0
        kind = outcome(robot, result, goal)
        rows.append((goal, kind, cpu, result.planning_time_s, reconfigurations(result.steps), result.message))
        print(f"{goal.position} {goal.orientation}: {kind}, {cpu:.2f} s CPU, {result.message[:150]}", flush=True)
    cpu = [r[2] for r in rows]
    wall = [r[3] for r in rows]
    counts = {k: sum(r[1] == k for r in rows) for k in ("reached", "not held", "held, not reached")}
    recon = [r[4] for r in rows if r[1] == "reached"]
    print(f"{len(rows)} goals ({len(rows) - len(ROTATED)} on the grid, {len(ROTATED)} rotated): {counts}")
    print(f"CPU time per call: median {statistics.median(cpu):.2f} s, max {max(cpu):.2f} s (target < 1 s, < 10 s)")
    print(f"wall time per call: median {statistics.median(wall):.2f} s, max {max(wall):.2f} s")
    print(f"reconfigurations per plan: {dict(sorted({n: recon.count(n) for n in recon}.items()))}")
    for goal, kind, *_, message in rows:
        if kind == "held, not reached":
            print(f"  held, not reached {goal.position}: {message[:300]}")
    picture(rows, args.figure)
    print(f"picture: {args.figure}")


if __name__ == "__main__":
    main()
