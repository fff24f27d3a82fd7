"""Shared benchmark helpers: one core, median timing, the exact reference path, the paper's scenario."""

import dataclasses
import os
import statistics
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ROBOT_FILE = ROOT / "config" / "copacabana.yaml"
SCENARIOS_FILE = ROOT / "config" / "scenarios.yaml"
C_INIT = ((1, 1), (3, 2), (4, 3), (8, 4), (9, 5), (11, 6), (12, 7), (16, 8))
R_INIT = (1.35, 2.0, 1.83)
RUNS = 5


def pin_one_core() -> None:
    """Run on one core, as the targets are stated (BLAS threads are 1 core by then too)."""
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})


def cpu_seconds(pid: int) -> float:
    """utime + stime of process ``pid`` and its threads [s] (/proc/PID/stat fields 14 and 15)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def fast_path() -> str:
    """Which fast path the criterion runs: the compiled kernel (built by make venv) or numpy."""
    from cdpr_reconfig_ros.stability import kernel

    if kernel.library() is None:
        return f"fast path: numpy ({kernel.ENV}=numpy, or the kernel is not built)"
    return f"fast path: compiled kernel {kernel.library_path().name}"


def median_time(fn, runs: int = RUNS):
    """(median CPU time [s] of the process over ``runs`` calls, last result). CPU time, not wall
    time: on a machine shared with other work it counts only this process's time on its core."""
    times, result = [], None
    for _ in range(runs):
        t0 = time.process_time()
        result = fn()
        times.append(time.process_time() - t0)
    return statistics.median(times), result


def exact(robot):
    """The robot with the criterion's exact reference path (SVD ranks for every system)."""
    return dataclasses.replace(robot, criterion=dataclasses.replace(robot.criterion, exact=True))


def side_by_side(label: str, reference: float, fast: float, unit: str, target: str, rate: bool = False) -> str:
    """One line: the reference and the fast figure and the speed-up (a rate: fast / reference,
    else a time: reference / fast)."""
    speedup = fast / reference if rate else reference / fast
    fmt = ",.0f" if rate else ".3f"
    return (
        f"{label}: reference {reference:{fmt}} {unit}, fast {fast:{fmt}} {unit}, {speedup:.1f}x faster "
        f"(target {target})"
    )
