"""Fault campaign on experiment 1 (library level, no DDS): seeded cable breaks and winch jams.

Each scenario (seed s): experiment 1's plan executes on the simulated cell (12 winches); at a
random control tick a random attached winch breaks its cable or jams. The execution goes on
(a break stops it, a jam goes unnoticed until a limit trips) and ends in one of:

* completed: the plan reached C_fin anyway;
* recovered: the platform was held; the recovery plan (``request --recover``) executed, then a
  new request to C_fin at r_fin was planned and executed to C_fin;
* held: the platform was held (a safe stop), but no recovery or no plan to C_fin exists (why);
* lost: the platform fell. Each loss is checked: the remaining cables must have no stable
  equilibrium in the frame box (damped Newton from the pose before the fault, r_init, r_fin and
  ``LOSS_STARTS`` seeded positions); a stable one found is a failed check (exit 1).

The model error of issue 17 item 1 is not on this branch: every scenario runs without it.
Usage: ``.venv/bin/python bench/bench_faults.py [--scenarios 120] [--seed 0]``.
"""

from __future__ import annotations

import argparse
import collections
import sys
import time

import numpy as np
from common import ROBOT_FILE, SCENARIOS_FILE

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros.cell.execution import DONE, Cell
from cdpr_reconfig_ros.cell.plant import solve_equilibrium
from cdpr_reconfig_ros.cell.setpoints import ExecutionSettings
from cdpr_reconfig_ros.cell.winch_sim import CABLE_BREAK, WINCH_JAM, WinchSimulation
from cdpr_reconfig_ros.operation.recovery import reading_state
from cdpr_reconfig_ros.operation.request import Request, answer
from cdpr_reconfig_ros.operation.state_input import assess_checked
from cdpr_reconfig_ros.planning.planner import plan
from cdpr_reconfig_ros.robot import load_robot
from cdpr_reconfig_ros.scenario import load_scenario
from cdpr_reconfig_ros.vocabulary import ErrorCode

DT = 0.05  # s, control period
SETTINGS = ExecutionSettings(ramp_time=0.5, move_speed=1.0)
LOSS_STARTS = 20  # seeded start positions of the loss check


def run(cell: Cell, limit: int = 100000) -> None:
    for _ in range(limit):
        if not cell.busy:
            return
        cell.tick()
    raise RuntimeError("execution did not end")


def assessment(robot, cell: Cell, known: dict):
    """The measured state as planner_node sees it (warm start: the simulated pose)."""
    eq = cell.sim.equilibrium
    return assess_checked(robot, reading_state(robot, cell.sim.readings(DT), known), eq.position, eq.rotation)


def execute(cell: Cell, steps) -> bool:
    cell.execute(steps)
    run(cell)
    return cell.execution.state == DONE


def goal_request(sc, state) -> Request:
    """C_fin at r_fin, or at the current pose when the platform is there within max_pose_error."""
    goal = sc.final_pose
    near = np.linalg.norm(state.estimate.position - goal.position) <= SETTINGS.max_pose_error
    return (
        Request(sc.final, None, None, 0, False)
        if near
        else Request(sc.final, goal.position, goal.orientation, 0, False)
    )


def new_cell(robot, sc) -> Cell:
    return Cell(WinchSimulation.start(robot, sc.max_cables, sc.initial, sc.initial_pose), SETTINGS, DT)


def scenario(robot, sc, steps, total_ticks: int, seed: int, timings: list) -> tuple[str, str, str]:
    """(fault, outcome, detail) of one seeded scenario; appends each recovery's planning time [s] to ``timings``."""
    rng = np.random.default_rng(seed)
    fault = (CABLE_BREAK, WINCH_JAM)[int(rng.integers(2))]
    cell = new_cell(robot, sc)
    cell.execute(steps)
    for _ in range(int(rng.integers(1, total_ticks))):
        cell.tick()
    attached = cell.sim.attached()
    winch = attached[int(rng.integers(len(attached)))]
    known = {w.winch_id: w.connection for w in attached}
    before = cell.sim.equilibrium
    cable, step = winch.connection, cell.execution.index
    cell.inject(winch.winch_id, fault)
    run(cell)
    what = f"{fault} {cable[0]}:{cable[1]} (winch {winch.winch_id}) in step {step}"
    if not cell.sim.equilibrium.held:
        found = stable_equilibrium(cell.sim, sc, before, rng)
        verdict = "CHECK FAILED: a stable equilibrium exists at " + str(found) if found else "no stable equilibrium"
        return fault, "lost", f"{what}: {verdict}"
    if cell.execution.state == DONE and cfg.as_set(cell.sim.configuration()) == cfg.as_set(sc.final):
        return fault, "completed", what
    state = assessment(robot, cell, known)
    t0 = time.perf_counter()
    rec = answer(robot, Request((), None, None, 0, False, True), state, sc.max_cables)
    timings.append(time.perf_counter() - t0)
    if rec.code != ErrorCode.NONE:
        return fault, "held", f"{what}: recovery {rec.code.name}: {rec.message}"
    if not execute(cell, rec.plan.steps):
        return fault, "held", f"{what}: recovery plan not executed: {cell.status().message}"
    state = assessment(robot, cell, known)
    to_goal = answer(robot, goal_request(sc, state), state, sc.max_cables)
    if to_goal.code != ErrorCode.NONE:
        return (
            fault,
            "held",
            f"{what}: recovered ({len(rec.plan.steps) - 1} steps), then {to_goal.code.name}: {to_goal.message}",
        )
    if not execute(cell, to_goal.plan.steps):
        return fault, "held", f"{what}: the plan to C_fin stopped: {cell.status().message}"
    return (
        fault,
        "recovered",
        f"{what}: {len(rec.plan.steps) - 1} recovery step(s), {len(to_goal.plan.steps) - 1} to C_fin",
    )


def stable_equilibrium(sim: WinchSimulation, sc, before, rng) -> list | None:
    """A held equilibrium of the remaining cables from any of the loss check's starts, or None."""
    lo, hi = sim.robot.bounds_min, sim.robot.bounds_max
    starts = [before.position, np.array(sc.initial_pose.position), np.array(sc.final_pose.position)]
    starts += list(lo + (hi - lo) * rng.random((LOSS_STARTS, 3)))
    if not sim.attached():
        return None
    for position in starts:
        eq = solve_equilibrium(sim.cable_set(), sim.load(), position, before.rotation, sim.bounds())
        if eq.held:
            return np.round(eq.position, 4).tolist()
    return None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", type=int, default=120)
    parser.add_argument("--seed", type=int, default=0, help="first seed")
    args = parser.parse_args()
    robot = load_robot(ROBOT_FILE)
    sc = load_scenario(robot, SCENARIOS_FILE, "experiment_1")
    result = plan(robot, sc.initial, sc.final, sc.initial_pose, sc.final_pose, sc.max_cables)
    cell = new_cell(robot, sc)
    cell.execute(result.steps)
    total = 0
    while cell.busy:
        cell.tick()
        total += 1
    t0 = time.perf_counter()
    counts, lines, timings = collections.Counter(), [], []
    for seed in range(args.seed, args.seed + args.scenarios):
        fault, outcome, detail = scenario(robot, sc, result.steps, total, seed, timings)
        counts[fault, outcome] += 1
        lines.append(f"  seed {seed:>4} {outcome:<9} {detail}")
    elapsed = time.perf_counter() - t0
    print("\n".join(lines))
    outcomes = ("completed", "recovered", "held", "lost")
    print(
        f"\n{args.scenarios} scenarios of experiment 1 ({total} control ticks unfaulted, dt {DT:g} s), no model error"
    )
    print(f"{'fault':<12}" + "".join(f"{o:>11}" for o in outcomes))
    for fault in (CABLE_BREAK, WINCH_JAM):
        print(f"{fault:<12}" + "".join(f"{counts[fault, o]:>11}" for o in outcomes))
    failed = sum("CHECK FAILED" in line for line in lines)
    print(f"losses checked: {sum(counts[f, 'lost'] for f in (CABLE_BREAK, WINCH_JAM))}, failed checks: {failed}")
    print(
        f"recovery requests: {len(timings)}, planning time median {np.median(timings):.3f} s, max {max(timings):.3f} s"
    )
    print(f"campaign time: {elapsed:.1f} s")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
