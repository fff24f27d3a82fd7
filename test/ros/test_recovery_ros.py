"""Faults and recovery over real DDS, each node in its own process and the operator's commands as
a user runs them: a cable break during experiment 1's move, ``request --recover`` (refused
while the plan executes, and before any state), the recovery executed, then a new request to
C_fin executed; a jammed winch answered by the jam rule."""

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import run_cli
from physics_cases import C_FIN, C_INIT, R_FIN, R_INIT
from ros_cells import PLANNER, Operator

from cdpr_reconfig_ros import configuration as cfg

rclpy = pytest.importorskip("rclpy")
from cdpr_reconfig_interfaces.msg import ExecutionStatus  # noqa: E402
from cdpr_reconfig_interfaces.srv import InjectFault  # noqa: E402

BIN = Path(sys.executable).parent
CLI = str(BIN / "cdpr-reconfig")
SIM = [str(BIN / "winch_sim_node"), "--ros-args", "-p", "ramp_time:=0.1", "-p", "move_speed:=0.3"]  # a 9 s move
SIM += ["-p", "auto_execute:=false"]  # the operator executes each plan
MOVE = 5  # experiment 1's move is step 5
GOAL = ["--goal", cfg.format_cables(C_FIN), "--goal-position", ",".join(map(str, R_FIN))]


def cli(ros_env, *args, timeout=120):
    """(exit code, the JSON answer) of ``cdpr-reconfig <args> --json``; no traceback ever."""
    done = run_cli(ros_env, *args, "--json", timeout=timeout)
    assert "Traceback" not in done.stdout + done.stderr, done.stdout + done.stderr
    return done.returncode, json.loads(done.stdout) if done.stdout.strip() else done.stderr


def answered(ros_env, args, code, deadline_s=20.0):
    """Call until the answer has error ``code`` (the planner's state follows the cell at 50 Hz)."""
    deadline = time.monotonic() + deadline_s
    while True:
        rc, reply = cli(ros_env, *args)
        if isinstance(reply, dict) and reply["error"] == code or time.monotonic() > deadline:
            assert isinstance(reply, dict) and reply["error"] == code, reply
            return rc, reply
        time.sleep(0.2)


def inject(op, service_caller, winch_id, fault):
    client = op.node.create_client(InjectFault, "/cdpr/sim/inject_fault")
    reply = service_caller(op.executor, client, InjectFault.Request(winch_id=winch_id, fault=fault))
    assert reply.success, reply.message
    return reply.message


def test_break_during_the_move_recover_execute_then_c_fin(ros_node, ros_process, ros_env, service_caller):
    planner = ros_process(PLANNER, ready="planner_node ready")
    rc, reply = cli(ros_env, "request", "--recover")
    assert rc == 3 and reply["error"] == "ERROR_NOT_READY" and not reply["steps"], reply  # no state yet
    sim = ros_process(SIM, ready="winch_sim_node ready")
    op = Operator(ros_node, "recovery_operator")
    rc, reply = answered(ros_env, ["request", *GOAL], "ERROR_NONE")
    assert rc == 0 and reply["steps"][MOVE]["action"] == "move", reply
    execute = subprocess.Popen(
        [CLI, "execute", "--json"], env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        op.spin_until(
            lambda: op.statuses and op.statuses[-1].step_index == MOVE and op.statuses[-1].step_progress > 0.2,
            60,
            "the platform halfway along the move",
        )
        rc, busy = cli(ros_env, "request", "--recover")
        assert rc == 3 and busy["error"] == "ERROR_EXECUTING" and "cancel" in busy["message"], busy
        assert op.statuses[-1].state == ExecutionStatus.STATE_EXECUTING  # the refusal changed nothing
        assert "cable-break on winch 1 (1:1)" in inject(op, service_caller, 1, InjectFault.Request.FAULT_CABLE_BREAK)
        out, err = execute.communicate(timeout=60)
    finally:
        execute.kill()
    assert execute.returncode == 3 and "execution stopped" in json.loads(out)["message"], out + err
    rc, recovery = answered(ros_env, ["request", "--recover"], "ERROR_NONE")
    assert rc == 0 and recovery["steps"][0]["action"] == "start", recovery
    assert (1, 1) not in map(tuple, recovery["steps"][0]["configuration"])
    rc, done = cli(ros_env, "execute")
    assert rc == 0 and done["success"], done
    rc, reply = answered(ros_env, ["request", *GOAL], "ERROR_NONE")
    assert rc == 0, reply
    rc, done = cli(ros_env, "execute")
    assert rc == 0 and done["success"], done
    assert cfg.as_set(map(tuple, done["final_configuration"])) == cfg.as_set(C_FIN)
    for node in (planner, sim):
        assert node.popen.poll() is None and "Traceback" not in node.output()


def test_a_jam_is_answered_by_the_jam_rule(ros_node, ros_process, ros_env, service_caller):
    ros_process(PLANNER, ready="planner_node ready")
    ros_process(SIM, ready="winch_sim_node ready")
    op = Operator(ros_node, "jam_operator")
    assert "winch-jam on winch 5 (9:5)" in inject(op, service_caller, 5, InjectFault.Request.FAULT_WINCH_JAM)
    rc, moved = answered(ros_env, ["request", *GOAL], "ERROR_WINCH_FAULT")
    assert rc == 3 and "winch 5 (9:5) is jammed" in moved["message"] and "goal must keep" in moved["message"]
    far = ["--goal", cfg.format_cables(C_INIT), "--goal-position", f"{R_INIT[0] + 0.2},{R_INIT[1]},{R_INIT[2]}"]
    rc, moved = cli(ros_env, "request", *far)
    assert rc == 3 and moved["error"] == "ERROR_WINCH_FAULT" and "along a move" in moved["message"], moved
    rc, held = cli(ros_env, "request", "--recover")
    assert rc == 0 and held["error"] == "ERROR_NONE" and "no step" in held["message"], held
    assert len(held["steps"]) == 1
