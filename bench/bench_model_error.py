"""Robustness of the closed-loop execution to model error: experiment 1 executed on a simulated cell
that is not its robot file (library level, no DDS).

Sweeps one kind of error at a time (frame and platform anchors, platform mass, E*A, encoder
offsets) over levels of its sigma, SEEDS seeds per level, with the plan of the tension-margin
objective and of "any" (the first sequence found). Per run: completed (DONE at C_fin), the worst
tension margin to [f_min, f_max] over every control tick (N; negative: beyond a limit, the
attaching/detaching cable counted against [0, f_max]), the largest deviation from the planned
tensions [N], and the true final pose error [mm]. Prints a table and the largest level of each
sweep at which >= 95 % of the seeds complete; writes out/model_error.png (--figure PATH elsewhere).

Run: nice python bench/bench_model_error.py [--seeds 20] [--jobs 1]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from multiprocessing import Pool
from pathlib import Path

import numpy as np
from common import ROBOT_FILE, ROOT, SCENARIOS_FILE

from cdpr_reconfig_ros.cell.execution import DONE, Cell
from cdpr_reconfig_ros.cell.model_error import ModelError
from cdpr_reconfig_ros.cell.setpoints import ExecutionSettings
from cdpr_reconfig_ros.cell.winch_sim import WinchSimulation
from cdpr_reconfig_ros.planning.planner import plan
from cdpr_reconfig_ros.robot import load_robot
from cdpr_reconfig_ros.scenario import load_scenario

FAST = ExecutionSettings(ramp_time=0.1, move_speed=2.0)
DT = 0.02  # s
# sweep -> (ModelError fields set to the level, levels, unit scale for printing, unit)
SWEEPS = {
    "anchors": (("anchor", "platform_anchor"), (0.0, 0.002, 0.004, 0.006, 0.008, 0.01), 1e3, "mm"),
    "mass": (("mass",), (0.0, 0.025, 0.05, 0.075, 0.1), 1e2, "%"),
    "stiffness": (("stiffness",), (0.0, 0.05, 0.1, 0.2), 1e2, "%"),
    "encoder offsets": (("length_offset",), (0.0, 0.002, 0.004, 0.006, 0.008, 0.01), 1e3, "mm"),
}
OBJECTIVES = ("tension-margin", "any")
PNG = ROOT / "out" / "model_error.png"  # --figure docs/model_error.png updates the docs' figure


def setup(objective: str):
    """Robot (with ``objective``), scenario and the plan of experiment 1."""
    robot = load_robot(ROBOT_FILE)
    robot = dataclasses.replace(robot, planner=dataclasses.replace(robot.planner, objective=objective))
    sc = load_scenario(robot, SCENARIOS_FILE, "experiment_1")
    result = plan(robot, sc.initial, sc.final, sc.initial_pose, sc.final_pose, sc.max_cables)
    assert result.success, result.message
    return robot, sc, result


def execute(robot, sc, steps, error: ModelError) -> tuple[bool, float, float, float]:
    """(completed, worst tension margin [N], largest deviation from plan [N], final pose error [m])."""
    try:
        sim = WinchSimulation.start(robot, sc.max_cables, sc.initial, sc.initial_pose, error)
    except ValueError:  # the true cell is not minimal-stable at the start
        return False, float("nan"), float("nan"), float("nan")
    cell = Cell(sim, FAST, DT)
    ex = cell.execute(steps)
    margin, deviation = np.inf, 0.0
    while cell.busy:
        cell.tick()
        seg = ex.segment
        st = ex.status()
        f = np.array(st.tensions)
        low = np.array([0.0 if seg is not None and c == seg.ramping else robot.force_min for c in st.configuration])
        margin = min(margin, float(np.min(np.minimum(f - low, robot.force_max - f))))
        deviation = max(deviation, float(np.max(np.abs(f - np.array(st.planned_tensions)))))
    done = cell.status().state == DONE
    final = np.linalg.norm(sim.equilibrium.position - np.asarray(sc.final_pose.position)) if done else np.nan
    return done, margin, deviation, float(final)


def job(args):
    objective, sweep, level, seed = args
    robot, sc, result = SETUPS[objective]
    fields = SWEEPS[sweep][0]
    error = ModelError(**{f: level for f in fields}, seed=seed)
    return (objective, sweep, level, seed), execute(robot, sc, result.steps, error)


SETUPS: dict = {}


def init() -> None:
    for objective in OBJECTIVES:
        SETUPS[objective] = setup(objective)


def summarise(results: dict, seeds: int) -> list[dict]:
    rows = []
    for objective in OBJECTIVES:
        for sweep, (_, levels, scale, unit) in SWEEPS.items():
            for level in levels:
                runs = [results[(objective, sweep, level, s)] for s in range(seeds if level else 1)]
                done = np.array([r[0] for r in runs])
                finals = [r[3] for r in runs if r[0]]
                rows.append(
                    dict(
                        objective=objective,
                        sweep=sweep,
                        level=level,
                        label=f"{level * scale:g} {unit}",
                        completed=float(done.mean()),
                        margin=float(np.nanmin([r[1] for r in runs])),
                        deviation=float(np.nanmax([r[2] for r in runs])),
                        final=float(np.max(finals)) if finals else float("nan"),
                    )
                )
    return rows


def plot(rows: list[dict], figure: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(SWEEPS), figsize=(4 * len(SWEEPS), 6.5), squeeze=False)
    for k, (sweep, (_, _, scale, unit)) in enumerate(SWEEPS.items()):
        for objective, style in zip(OBJECTIVES, ("o-", "s--"), strict=True):
            sel = [r for r in rows if r["sweep"] == sweep and r["objective"] == objective]
            x = [r["level"] * scale for r in sel]
            axes[0, k].plot(x, [100 * r["completed"] for r in sel], style, label=objective)
            axes[1, k].plot(x, [r["margin"] for r in sel], style, label=objective)
        axes[0, k].axhline(95, color="grey", lw=0.8)
        axes[0, k].set_title(f"{sweep} (sigma)")
        axes[0, k].set_ylim(-5, 105)
        axes[1, k].axhline(0, color="red", lw=0.8)
        axes[1, k].set_xlabel(f"sigma [{unit}]")
    axes[0, 0].set_ylabel("experiment 1 completed [%]")
    axes[1, 0].set_ylabel("worst tension margin [N]")
    axes[0, 0].legend()
    fig.suptitle("Closed-loop execution of experiment 1 under model error (20 seeds per level)")
    fig.tight_layout()
    figure.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(figure, dpi=90)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument(
        "--figure", type=Path, default=PNG, help=f"where the plot goes (default {PNG.relative_to(ROOT)})"
    )
    args = parser.parse_args()
    jobs = [
        (objective, sweep, level, seed)
        for objective in OBJECTIVES
        for sweep, (_, levels, _, _) in SWEEPS.items()
        for level in levels
        for seed in range(args.seeds if level else 1)
    ]
    t0 = time.perf_counter()
    with Pool(args.jobs, initializer=init) as pool:
        results = dict(pool.imap_unordered(job, jobs, chunksize=4))
    rows = summarise(results, args.seeds)
    print(f"{len(jobs)} executions in {time.perf_counter() - t0:.0f} s ({args.jobs} processes)")
    print(f"{'objective':15} {'sweep':16} {'sigma':>7} {'done':>6} {'margin N':>9} {'|f-plan| N':>10} {'pose mm':>8}")
    for r in rows:
        print(
            f"{r['objective']:15} {r['sweep']:16} {r['label']:>7} {100 * r['completed']:5.0f}% "
            f"{r['margin']:9.1f} {r['deviation']:10.1f} {1e3 * r['final']:8.2f}"
        )
    for objective in OBJECTIVES:
        for sweep in SWEEPS:
            sel = [r for r in rows if r["sweep"] == sweep and r["objective"] == objective]
            upto = "no level"
            for r in sel:
                if r["completed"] < 0.95:
                    break
                upto = r["label"] + (" (the largest tried)" if r is sel[-1] else "")
            print(f"{objective}, {sweep}: >= 95 % of the seeds complete up to sigma {upto}")
    plot(rows, args.figure)
    print(f"plot: {args.figure}")


if __name__ == "__main__":
    main()
