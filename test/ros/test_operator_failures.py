"""The operator's commands fail fast and honestly, against real nodes in their own processes over
DDS: a request is sent exactly once (a slow planning service sees one call although the command
timed out), an anchor id outside uint16 is refused before anything is sent, SIGTERM to
``execute`` cancels at the end of the step (exit 130), ``execute`` gives up within seconds when
the simulation is killed under it (exit 4, naming what vanished), ``status`` names the node that
is missing (exit 4), and output into a closed pipe ends quietly (exit 141, no traceback) for every
command."""

import json
import os
import re
import signal
import sys
import threading
import time
from functools import partial
from pathlib import Path

import pytest
from conftest import run_cli
from physics_cases import C_FIN, ROBOT_FILE

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros import names
from cdpr_reconfig_ros.errors import NoAnswer
from cdpr_reconfig_ros.nodes.operator import VANISHED_AFTER

BIN = Path(sys.executable).parent
CLI = str(BIN / "cdpr-reconfig")
PARAMS = """\
/**/planner_node:
  ros__parameters:
    state_timeout: 2.0
/**/winch_sim_node:
  ros__parameters:
    auto_execute: false
    ramp_time: 1.0
    move_speed: 0.5
"""
GOAL = ["--goal", cfg.format_cables(C_FIN), "--goal-position", "4.05,2,1.83", "--max-cables", "12"]
BROKEN_PIPE = 141


cli = partial(run_cli, timeout=120)


def into_closed_pipe(ros_env, *args, timeout=120):
    """Run the command with stdout a pipe whose reader is already gone (``| head`` after it quit)."""
    read, write = os.pipe()
    os.close(read)
    try:
        return cli(ros_env, *args, timeout=timeout, stdout=write)
    finally:
        os.close(write)


def assert_quiet_pipe_end(res):
    assert res.returncode == BROKEN_PIPE, res.stderr
    assert "Traceback" not in res.stderr and "BrokenPipe" not in res.stderr and "Exception" not in res.stderr


# ------------------------------------------------------------------ one call, one answer
@pytest.fixture
def slow_planner(ros_node):
    """A plan service in this process that takes 6 s per call and counts the calls it saw."""
    from cdpr_reconfig_interfaces.srv import PlanReconfiguration

    node, executor = ros_node("test_slow_planner")
    calls = []

    def handle(request, response):
        calls.append(time.monotonic())
        time.sleep(6.0)
        response.success, response.message = True, "slow"
        return response

    node.create_service(PlanReconfiguration, names.absolute(names.PLAN_RECONFIGURATION), handle)
    stop = threading.Event()
    spinner = threading.Thread(target=lambda: [executor.spin_once(timeout_sec=0.1) for _ in iter(stop.is_set, True)])
    spinner.start()
    yield calls
    stop.set()
    spinner.join(10)


def test_a_request_is_sent_once_and_an_id_out_of_range_never(slow_planner, ros_env):
    for goal, value in (("65544:1", "65544"), ("1:0", "0"), ("1:1,3:70000", "70000")):
        res = cli(ros_env, "request", "--goal", goal, "--timeout", "2")
        assert res.returncode == 2 and "--goal" in res.stderr and value in res.stderr, res.stderr
        assert "65535" in res.stderr
    assert slow_planner == []

    started = time.monotonic()
    res = cli(ros_env, "request", "--goal", "1:1", "--timeout", "4")  # the call takes 6 s
    assert res.returncode == 4, res.stderr
    assert time.monotonic() - started < 20  # discovery, then 4 s for the answer
    deadline = time.monotonic() + 30  # the abandoned call is served; no second one arrives
    while time.monotonic() < deadline and not (slow_planner and time.monotonic() - slow_planner[-1] > 8):
        time.sleep(0.2)
    assert len(slow_planner) == 1, slow_planner
    assert "not re-sent" in res.stderr and "may still answer" in res.stderr


def test_ctrl_c_while_a_request_waits_for_its_answer_ends_it_with_one_line(slow_planner, ros_process):
    request = ros_process([CLI, "request", "--goal", "1:1", "--timeout", "30"])
    deadline = time.monotonic() + 60
    while not slow_planner and time.monotonic() < deadline:  # the call arrived: the client spins for its answer
        time.sleep(0.05)
    assert slow_planner, request.output()
    request.popen.send_signal(signal.SIGINT)
    assert request.wait(20) == 130, request.output()
    assert request.output().strip() == "cdpr-reconfig: interrupted"


def test_a_signal_sets_the_stop_flag_and_the_spin_loop_raises_between_callbacks(ros_node):
    """The handler only sets the flag (an exception raised by a handler while rclpy's C++ layer
    runs a callback comes out as a TypeError traceback); spin_until turns it into KeyboardInterrupt."""
    from cdpr_reconfig_ros.cli.common import stop_requested
    from cdpr_reconfig_ros.nodes.operator import spin_until

    _, executor = ros_node("test_stop_flag")
    before = signal.getsignal(signal.SIGTERM)
    with stop_requested() as stop:
        os.kill(os.getpid(), signal.SIGTERM)
        assert stop  # set, nothing raised
        with pytest.raises(KeyboardInterrupt):
            spin_until(executor, lambda: False, time.monotonic() + 5, "nothing", stop=stop)
    assert signal.getsignal(signal.SIGTERM) is before
    with pytest.raises(NoAnswer):  # unset: the deadline ends the wait as before
        spin_until(executor, lambda: False, time.monotonic() + 0.2, "nothing", stop=[])


# ------------------------------------------------------------------ the cell, with nodes going away
def start_node(ros_process, params, name):
    return ros_process(
        [str(BIN / name), "--ros-args", "--params-file", str(params)], ready=f"{name} ready", timeout_sec=60
    )


def wait_for(proc, needle, timeout=120):
    return proc.wait_for_line(needle, timeout)


def status(ros_env, timeout="5"):
    res = cli(ros_env, "status", "--json", "--timeout", timeout)
    return res, json.loads(res.stdout) if res.stdout.strip() else None


def test_execute_cancels_on_sigterm_and_gives_up_on_a_vanished_simulation(ros_process, ros_env, tmp_path):
    params = tmp_path / "nodes.yaml"
    params.write_text(PARAMS)
    planner = start_node(ros_process, params, names.PLANNER_NODE)
    sim = start_node(ros_process, params, names.WINCH_SIM_NODE)
    res, snap = status(ros_env, "20")
    assert res.returncode == 0 and snap["missing"] == [], res.stderr

    assert_quiet_pipe_end(into_closed_pipe(ros_env, "status", "--timeout", "20"))
    assert_quiet_pipe_end(into_closed_pipe(ros_env, "request", *GOAL))  # planned and published all the same

    execute = ros_process([CLI, "execute", "--json"])
    wait_for(execute, "step  1/17 attach")
    execute.popen.send_signal(signal.SIGTERM)
    assert execute.wait(60) == 130, execute.output()
    out = execute.output()
    assert "cancelling" in out and "cancelled" in out and "interrupted" in out and "Traceback" not in out
    stopped = re.search(r"cancelled: cancelled (?:after|before) step (\d+) of 17", out)
    assert stopped and int(stopped[1]) <= 3 and "step  4/17" not in out, out  # at the end of its step (+1 slack)
    res, snap = status(ros_env)
    assert res.returncode == 0 and snap["execution"]["state"] != "executing", snap

    answered = cli(ros_env, "request", *GOAL)  # a new plan from where the cancelled one stopped
    assert answered.returncode == 0, answered.stderr
    execute = ros_process([CLI, "execute"])
    wait_for(execute, " done: ")
    sim.popen.kill()  # SIGKILL: no goodbye on DDS, the server stays in the graph until its lease ends
    killed = time.monotonic()
    assert execute.wait(60) == 4, execute.output()
    assert time.monotonic() - killed < VANISHED_AFTER + 10
    out = execute.output()
    assert "vanished" in out and names.absolute(names.EXECUTE_RECONFIGURATION) in out and "Traceback" not in out

    res, snap = status(ros_env, "3")
    assert res.returncode == 4, res.stderr
    assert any(line.startswith(names.WINCH_SIM_NODE) and "/cdpr/winch_states" in line for line in snap["missing"])

    start_node(ros_process, params, names.WINCH_SIM_NODE)
    planner.popen.send_signal(signal.SIGTERM)
    assert planner.wait(30) == 0
    deadline = time.monotonic() + 30  # until the planner has left the graph
    while True:
        res = cli(ros_env, "status", "--timeout", "3")
        if "planner_node is not running: no /cdpr/estimated_pose" in res.stdout or time.monotonic() > deadline:
            break
    assert res.returncode == 4 and "planner_node is not running: no /cdpr/estimated_pose" in res.stdout, res.stdout
    assert names.WINCH_SIM_NODE not in res.stdout.split("missing", 1)[1]


# ------------------------------------------------------------------ | head, every command
ROBOT = str(ROBOT_FILE)
CABLES = "1:1,3:2,4:3,8:4,9:5,11:6,12:7,16:8"
OFFLINE = {
    "check": ["check", "--robot", ROBOT, "--cables", CABLES, "--position", "1.35,2,1.83"],
    "workspace": ["workspace", "--robot", ROBOT, "--cables", CABLES, "--depth", "0"],
    "plan": ["plan", "--robot", ROBOT, "--scenario", "experiment_1"],
}


@pytest.mark.parametrize("buffered", [False, True], ids=["unbuffered", "buffered"])
@pytest.mark.parametrize("command", sorted(OFFLINE))
def test_output_into_a_closed_pipe_ends_quietly(command, buffered, ros_env):
    env = {k: v for k, v in ros_env.items() if not (buffered and k == "PYTHONUNBUFFERED")}
    assert_quiet_pipe_end(into_closed_pipe(env, *OFFLINE[command]))  # fails on print, or on the last flush


def test_bag_commands_into_a_closed_pipe_end_quietly(ros_env, tmp_path):
    from bag_cases import write_bag

    bag = write_bag(tmp_path / "bag")
    assert_quiet_pipe_end(into_closed_pipe(ros_env, "reindex", str(bag)))
    res = into_closed_pipe(ros_env, "report", str(bag), "--output", str(tmp_path / "report"))
    assert_quiet_pipe_end(res)
    res = into_closed_pipe(ros_env, "replay", str(bag), "--delay", "0", "--rate", "100")
    assert_quiet_pipe_end(res)
    res = into_closed_pipe(ros_env, "record", "--output", str(tmp_path / "rec"), timeout=60)
    assert_quiet_pipe_end(res)  # its first line fails: the bag is closed, then the quiet exit
    assert (tmp_path / "rec" / "metadata.yaml").is_file()


@pytest.mark.parametrize("command", ["request", "status", "execute", "bringup", "record", "replay", "reindex"])
def test_help_into_a_closed_pipe_ends_quietly(command, ros_env):
    env = {k: v for k, v in ros_env.items() if k != "PYTHONUNBUFFERED"}  # argparse drops a failed write itself
    assert_quiet_pipe_end(into_closed_pipe(env, command, "--help"))  # the last flush fails: ours
