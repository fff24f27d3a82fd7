"""Planning budget, poses inside the frame box, one cable per frame anchor, honest counts."""

from __future__ import annotations

import dataclasses
import itertools
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from physics_cases import C_FIN, C_INIT, R_FIN, R_INIT, ROBOT_FILE

from cdpr_reconfig_ros import cli
from cdpr_reconfig_ros.budget import CHUNK, Budget, BudgetExhausted
from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.planning.planner import plan
from cdpr_reconfig_ros.planning.sequence import StateEvaluator

CENTRE = (2.7, 2.0, 1.83)
# Two minimal-stable sets at CENTRE differing by 16 cables on 16 different frame anchors: the
# state space at one pose is large (bench/bench_budget.py: several seconds on one core).
BIG_A = ((3, 1), (4, 3), (6, 4), (9, 8), (10, 2), (15, 7), (18, 6), (20, 5))
BIG_B = ((1, 8), (2, 5), (7, 3), (11, 4), (12, 2), (13, 1), (14, 7), (17, 6))


def test_evaluation_limit_ends_the_plan_with_its_progress(robot):
    result = plan(robot, C_INIT, C_FIN, Pose.of(R_INIT), Pose.of(R_FIN), 12, budget=Budget(60.0, 100))
    assert not result.success and not result.steps
    assert "planning budget exhausted" in result.message and "limit of 100 evaluations" in result.message
    assert "raise planner.budget_evaluations" in result.message and "differ by 16 cables" in result.message
    assert 0 < result.states_explored <= 100
    assert plan(robot, C_INIT, C_FIN, Pose.of(R_INIT), Pose.of(R_FIN), 12, budget=Budget(60.0, 10**6)).success


def test_budget_limits_and_progress():
    budget = Budget(1.0, 100)
    budget.charge(60)
    with pytest.raises(BudgetExhausted) as exc:
        budget.charge(41)
    assert exc.value.limit == "evaluations" and exc.value.pending == 41 and budget.used == 60
    late = Budget(0.5, 10**6, started=time.perf_counter() - 0.6)
    with pytest.raises(BudgetExhausted) as exc:
        late.charge(1)
    assert exc.value.limit == "time" and "wall-time limit of 0.5 s" in late.message(exc.value)


def test_large_batches_are_charged_in_chunks(robot):
    """A batch larger than CHUNK stops after the chunks the budget allows, keeping their results."""
    union = sorted(set(C_INIT) | set(C_FIN))
    states = [frozenset(c) for c in itertools.islice(itertools.combinations(union, 8), CHUNK + 500)]
    evaluator = StateEvaluator(robot, Pose.of(R_INIT), "tension-margin", budget=Budget(60.0, CHUNK + 100))
    with pytest.raises(BudgetExhausted):
        evaluator(states)
    assert evaluator.budget.used == CHUNK and len(evaluator.cache) == CHUNK


def _big_plan_args(*extra: str) -> list[str]:
    return [
        "plan",
        "--robot",
        str(ROBOT_FILE),
        "--initial",
        ",".join(f"{a}:{b}" for a, b in BIG_A),
        "--final",
        ",".join(f"{a}:{b}" for a, b in BIG_B),
        "--initial-position",
        "2.7,2,1.83",
        "--final-position",
        "2.7,2,1.83",
        "--max-cables",
        "16",
        *extra,
    ]


def test_budget_from_the_command_line(capsys):
    rc = cli.main(_big_plan_args("--budget-evaluations", "60", "--json"))
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and not out["success"]
    assert "limit of 60 evaluations" in out["message"] and "--budget-evaluations" in out["message"]
    assert cli.main(_big_plan_args("--budget-s", "30", "--json")) == 0
    assert json.loads(capsys.readouterr().out)["success"]


@pytest.mark.parametrize("option, value", [("--budget-s", "nan"), ("--budget-s", "-1"), ("--budget-evaluations", "0")])
def test_bad_budget_options_exit_2(option, value, capsys):
    rc = cli.main(["plan", "--robot", str(ROBOT_FILE), "--scenario", "experiment_1", f"{option}={value}"])
    assert rc == 2 and option in capsys.readouterr().err


def test_time_budget_stops_a_plan_whose_time_is_up(robot):
    t0 = time.perf_counter()
    spent = Budget(1.0, 10**9, started=time.perf_counter() - 1.5)  # as if 1.5 s had passed
    result = plan(robot, BIG_A, BIG_B, Pose.of(CENTRE), Pose.of(CENTRE), 16, budget=spent)
    assert time.perf_counter() - t0 < 1.0
    assert not result.success and "planning budget exhausted" in result.message
    assert "wall-time limit of 1 s" in result.message and "raise planner.budget_s" in result.message


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process [s] (/proc/PID/stat fields 14 and 15)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _wait_until_computing(pid: int, timeout: float) -> None:
    """Poll until the process has mapped PyYAML's C extension (imported by this package after
    trimesh, whose optional imports swallow a KeyboardInterrupt) and then spent 0.5 s of CPU
    time (its remaining imports take far less): it is inside the computation."""
    deadline = time.monotonic() + timeout
    while "yaml/_yaml" not in Path(f"/proc/{pid}/maps").read_text():
        assert time.monotonic() < deadline, f"{pid} did not load PyYAML within {timeout} s"
        time.sleep(0.02)
    start = _cpu_seconds(pid)
    while _cpu_seconds(pid) - start < 0.5:
        assert time.monotonic() < deadline, f"{pid} did not compute within {timeout} s"
        time.sleep(0.02)


def test_ctrl_c_exits_130_with_one_line():
    """Interrupted while it computes a depth-6 workspace hull (40,962 directions, many seconds)."""
    args = ["workspace", "--robot", str(ROBOT_FILE), "--cables", "1:1,3:2,4:3,8:4,9:5,11:6,12:7,16:8", "--depth", "6"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "cdpr_reconfig_ros.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    _wait_until_computing(proc.pid, 60)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 130 and out == ""
    assert err == "cdpr-reconfig: interrupted\n"


@pytest.mark.parametrize(
    "args, field, bound",
    [
        (["--final-position=4.05,2,-1"], "--final-position", "below frame.bounds.min z = 0 m"),
        (["--initial-position=1.35,4.5,1"], "--initial-position", "above frame.bounds.max y = 4 m"),
    ],
)
def test_plan_poses_outside_the_frame_exit_2(args, field, bound, capsys):
    base = {"--initial-position": "1.35,2,1.83", "--final-position": "4.05,2,1.83"}
    for a in args:
        base.pop(a.split("=")[0])
    rc = cli.main(
        [
            "plan",
            "--robot",
            str(ROBOT_FILE),
            "--initial",
            "1:1,3:2,4:3,8:4,9:5,11:6,12:7,16:8",
            "--final",
            "8:1,4:2,5:3,7:4,16:5,12:6,13:7,15:8",
            *[f"{k}={v}" for k, v in base.items()],
            *args,
        ]
    )
    err = capsys.readouterr().err
    assert rc == 2 and field in err and bound in err


def test_check_pose_outside_the_frame_exits_2(capsys):
    rc = cli.main(
        ["check", "--robot", str(ROBOT_FILE), "--cables", "1:1,3:2,4:3,8:4,9:5,11:6,12:7,16:8", "--position=1.35,2,-3"]
    )
    assert rc == 2 and "z = -3 m is below frame.bounds.min z = 0 m" in capsys.readouterr().err


def test_library_plan_refuses_poses_outside_the_frame(robot):
    with pytest.raises(InputError) as err:
        plan(robot, C_INIT, C_FIN, Pose.of(R_INIT), Pose.of((4.05, 2.0, -1.0)))
    assert err.value.field == "final_pose"


def test_auto_pose_moves_stay_inside_the_frame(robot):
    result = plan(robot, C_INIT, C_FIN, Pose.of(R_INIT), Pose.of(R_FIN), 8, auto_pose=True)
    assert result.success
    for step in result.steps:
        assert all(robot.bounds_min <= step.pose.position) and all(step.pose.position <= robot.bounds_max)


def test_one_cable_per_frame_anchor_is_checked_for_both_ends(robot, capsys):
    twice = C_INIT + ((1, 2),)
    with pytest.raises(InputError) as err:
        plan(robot, twice, C_FIN, Pose.of(R_INIT), Pose.of(R_FIN))
    assert err.value.field == "initial" and "frame anchor 1 is used twice" in err.value.message
    with pytest.raises(InputError) as err:
        plan(robot, C_INIT, C_FIN + ((8, 2),), Pose.of(R_INIT), Pose.of(R_FIN))
    assert err.value.field == "final"
    rc = cli.main(["check", "--robot", str(ROBOT_FILE), "--cables", "1:1,1:2,3:3", "--position", "1,2,1"])
    assert rc == 2 and "planner.one_cable_per_frame_anchor" in capsys.readouterr().err
    free = dataclasses.replace(robot, planner=dataclasses.replace(robot.planner, one_cable_per_frame_anchor=False))
    assert plan(free, twice, C_INIT, Pose.of(R_INIT), Pose.of(R_INIT)).success


def test_a_move_in_one_set_counts_no_transition(robot):
    result = plan(robot, C_INIT, C_INIT, Pose.of(R_INIT), Pose.of((1.45, 2.0, 1.83)))
    assert result.success and result.transitions == ()
    assert [s.action for s in result.steps] == ["start", "move"]
    assert result.message == "0 cable steps, 1 moves, 0 transition configuration(s)"


def test_auto_pose_with_nothing_to_do_adds_no_moves(robot):
    result = plan(robot, C_INIT, C_INIT, Pose.of(R_INIT), Pose.of(R_INIT), auto_pose=True)
    assert result.success and [s.action for s in result.steps] == ["start"]


def test_the_paper_plan_still_counts_its_transition(robot):
    result = plan(robot, C_INIT, C_FIN, Pose.of(R_INIT), Pose.of(R_FIN), 12)
    assert result.success and len(result.transitions) == 1
    assert set(result.transitions[0]) not in (set(C_INIT), set(C_FIN))
