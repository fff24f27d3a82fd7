"""The operator's command line against a real bring-up (both nodes as child processes over DDS):
``status``, ``request``, ``execute`` with their exit codes, the example cell controller following
the run, and ``bringup`` stopping both nodes cleanly."""

import json
import sys
from functools import partial
from pathlib import Path

from conftest import run_cli
from physics_cases import C_FIN, C_INIT

from cdpr_reconfig_ros import configuration as cfg

BIN = Path(sys.executable).parent
CLI = str(BIN / "cdpr-reconfig")
PARAMS = """\
/**/planner_node:
  ros__parameters:
    state_timeout: 1.0
/**/winch_sim_node:
  ros__parameters:
    auto_execute: false
    ramp_time: 0.05
    move_speed: 2.0
"""


cli = partial(run_cli, timeout=90)


def test_status_request_execute_and_the_cell_controller(ros_process, ros_env, tmp_path):
    params = tmp_path / "nodes.yaml"
    params.write_text(PARAMS)
    bringup = ros_process(
        [CLI, "bringup", "--params", str(params)],
        ready="bringup: planner_node and winch_sim_node ready",
        timeout_sec=40,
    )
    controller = ros_process([str(BIN / "cell_controller"), "--exit-after-plan"], ready="waiting for a plan")

    status = cli(ros_env, "status", "--json", "--timeout", "20")
    assert status.returncode == 0, status.stderr
    snap = json.loads(status.stdout)
    assert len(snap["winches"]) == 12 and snap["execution"]["state"] == "idle" and snap["missing"] == []
    attached = {tuple(w["connection"]) for w in snap["winches"] if w["attached"]}
    assert attached == set(C_INIT)
    assert abs(snap["estimated_position"][0] - 1.35) < 1e-6

    assert cli(ros_env, "request", "--goal", "1:1:1").returncode == 2  # bad input, named
    wrapped = cli(ros_env, "request", "--goal", "65544:1")  # would be anchor 8 as a uint16
    assert wrapped.returncode == 2 and "--goal" in wrapped.stderr and "65544" in wrapped.stderr
    refused = cli(ros_env, "request", "--goal", "99:1", "--json")
    assert refused.returncode == 3 and json.loads(refused.stdout)["error"] == "ERROR_INVALID_REQUEST"

    goal = cfg.format_cables(C_FIN)
    answered = cli(ros_env, "request", "--goal", goal, "--goal-position", "4.05,2,1.83", "--max-cables", "12")
    assert answered.returncode == 0, answered.stdout + answered.stderr
    assert "ERROR_NONE" in answered.stdout and "16 cable steps" in answered.stdout
    controller.wait_for_line("plan: 18 steps", 60)  # discovered and holding the plan before the execution

    executed = cli(ros_env, "execute", "--json")
    assert executed.returncode == 0, executed.stdout + executed.stderr
    result = json.loads(executed.stdout)
    assert set(map(tuple, result["final_configuration"])) == set(C_FIN)
    assert result["max_position_error"] < 1e-3 and result["max_tension_error"] < 1.0
    assert executed.stderr.count(" done: ") == 18  # progress, one line per step

    assert controller.wait(60) == 0
    out = controller.output()
    assert "plan: 18 steps" in out and "step 17/17 detach" in out and "execution done" in out

    bringup.popen.send_signal(2)  # Ctrl-C
    assert bringup.wait(20) == 0
    assert "exit codes planner_node 0, winch_sim_node 0" in bringup.output(), bringup.output()
    gone = cli(ros_env, "request", "--goal", goal, "--timeout", "1")
    assert gone.returncode == 4 and "no answer" in gone.stderr
    down = cli(ros_env, "status", "--timeout", "2")
    assert down.returncode == 4 and "winch_sim_node is not running" in down.stderr, down.stderr


def test_bringup_with_a_missing_parameter_file_is_bad_input(ros_env, tmp_path):
    res = cli(ros_env, "bringup", "--params", str(tmp_path / "nope.yaml"))
    assert res.returncode == 2 and "--params" in res.stderr and "nope.yaml" in res.stderr
