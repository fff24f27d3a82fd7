"""``bringup`` restarts a node that dies (issue 26), over DDS with both nodes as child processes:
bad respawn options are refused before a node starts; a planner SIGKILLed during an execution
comes back while the simulation keeps its process, its execution and its winch states; a planner
that keeps dying, or one with a bad parameter, ends bringup with exit 5 naming it and why; a stop
waits for the simulation to exit before it stops the planner. The policy in the library and the
launch file: ``test_respawn_policy.py``."""

import json
import os
import signal
import time
from pathlib import Path

from conftest import CLI, run_cli
from physics_cases import C_FIN, C_INIT, R_FIN, R_INIT

from cdpr_reconfig_ros import configuration as cfg

PARAMS = """\
/**/planner_node:
  ros__parameters:
    state_timeout: 1.0
/**/winch_sim_node:
  ros__parameters:
    auto_execute: false
    ramp_time: {ramp}
    move_speed: 2.0
"""
READY = "bringup: planner_node and winch_sim_node ready"


# -- bringup's options -----------------------------------------------------------------------------
def test_bringup_refuses_bad_respawn_options_before_it_starts_a_node(ros_env):
    for args, field in (
        (["--respawn-limit", "-2"], "--respawn-limit"),
        (["--respawn-delay", "nan"], "--respawn-delay"),
    ):
        res = run_cli(ros_env, "bringup", *args, timeout=30)
        assert res.returncode == 2 and field in res.stderr, res.stderr
        assert "ready" not in res.stdout and "Traceback" not in res.stderr


# -- over DDS --------------------------------------------------------------------------------------
def children(pid: int) -> dict[str, int]:
    """The node processes bringup ``pid`` runs now, by console script name."""
    found = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            cmdline = (stat.parent / "cmdline").read_bytes().split(b"\0")
        except OSError:  # gone meanwhile
            continue
        if int(fields[1]) == pid:
            for name in ("planner_node", "winch_sim_node"):
                if any(part.endswith(name.encode()) for part in cmdline):
                    found[name] = int(stat.parent.name)
    return found


def start_bringup(ros_process, tmp_path, *options, ramp=0.05, params=None):
    path = tmp_path / "nodes.yaml"
    path.write_text(params or PARAMS.format(ramp=ramp))
    bringup = ros_process([CLI, "bringup", "--params", str(path), *options], ready=READY, timeout_sec=60)
    pids = children(bringup.popen.pid)
    assert set(pids) == {"planner_node", "winch_sim_node"}, pids
    return bringup, pids


def wait_until(predicate, timeout_sec, what, proc):
    deadline = time.monotonic() + timeout_sec
    while not predicate():
        assert time.monotonic() < deadline, f"no {what} within {timeout_sec} s:\n{proc.output()}"
        time.sleep(0.05)


def json_result(proc) -> dict:
    """bringup's --json object: the lines from the last ``{`` on."""
    start = max(i for i, line in enumerate(proc.lines) if line == "{")
    return json.loads("\n".join(proc.lines[start:]))


def test_a_planner_killed_during_an_execution_comes_back_and_the_simulation_runs_on(
    ros_process, ros_node, ros_env, tmp_path
):
    from ros_cells import Observer

    bringup, pids = start_bringup(ros_process, tmp_path, "--json", ramp=0.5)
    obs = Observer(ros_node, "respawn_observer")
    goal = ["--goal", cfg.format_cables(C_FIN), "--goal-position", ",".join(map(str, R_FIN)), "--max-cables", "12"]
    planned = run_cli(ros_env, "request", *goal)
    assert planned.returncode == 0, planned.stdout + planned.stderr
    execute = ros_process([CLI, "execute", "--json"], ready=" done: ", timeout_sec=60)  # step 0 done: running

    os.kill(pids["planner_node"], signal.SIGKILL)
    killed, seen = time.monotonic(), len(obs.states)
    line = bringup.wait_for_line("bringup: planner_node exited", 10)
    assert line == "bringup: planner_node exited with code -9; restarting it in 1 s (restart 1 of 5)"
    bringup.wait_for_line("bringup: planner_node ready again (restart 1)", 30)
    obs.spin_until(lambda: len(obs.states) > seen + 50, 10, "winch states after the kill")  # 50 Hz: >= 1 s
    assert execute.wait(120) == 0, execute.output()  # the execution ran to its end: the sim was not stopped
    result = json.loads(execute.output()[execute.output().index("{") :])
    assert set(map(tuple, result["final_configuration"])) == set(C_FIN)
    now = children(bringup.popen.pid)
    assert now["winch_sim_node"] == pids["winch_sim_node"] and now["planner_node"] != pids["planner_node"]
    assert bringup.popen.poll() is None and time.monotonic() - killed < 120

    back = ["--goal", cfg.format_cables(C_INIT), "--goal-position", ",".join(map(str, R_INIT)), "--max-cables", "12"]
    answered = run_cli(ros_env, "request", *back)  # the restarted planner answers, from the live state
    assert answered.returncode == 0 and "ERROR_NONE" in answered.stdout, answered.stdout + answered.stderr

    bringup.popen.send_signal(signal.SIGTERM)
    assert bringup.wait(30) == 0, bringup.output()
    final = json_result(bringup)
    assert final["exit_codes"] == {"planner_node": 0, "winch_sim_node": 0}
    assert final["restarts"]["winch_sim_node"] == [] and len(final["restarts"]["planner_node"]) == 1
    assert final["restarts"]["planner_node"][0]["exit_code"] == -9
    assert final["restarts"]["planner_node"][0]["delay_s"] == 1.0


def test_a_planner_that_keeps_dying_ends_bringup_with_5_after_the_limit(ros_process, tmp_path):
    bringup, pids = start_bringup(ros_process, tmp_path, "--respawn-limit", "1", "--respawn-delay", "0.2")
    os.kill(pids["planner_node"], signal.SIGKILL)
    assert "(restart 1 of 1)" in bringup.wait_for_line("bringup: planner_node exited with code -9", 10)
    bringup.wait_for_line("bringup: planner_node ready again (restart 1)", 30)
    restarted = children(bringup.popen.pid)["planner_node"]
    assert restarted != pids["planner_node"]
    os.kill(restarted, signal.SIGKILL)
    assert bringup.wait(30) == 5, bringup.output()
    out = bringup.output()
    assert out.count("restarting it in") == 1 and "bringup: bringup:" not in out
    assert "bringup: planner_node exited with code -9: " in out
    assert "not restarted: its limit of 1 restart reached; exit codes planner_node -9, winch_sim_node 0" in out
    assert "restarts planner_node 1, winch_sim_node 0" in out


def test_a_bad_parameter_is_not_restarted_and_said_once(ros_process, tmp_path):
    params = PARAMS.format(ramp=0.05).replace("state_timeout: 1.0", "state_timeout: -1.0")
    path = tmp_path / "bad.yaml"
    path.write_text(params)
    bringup = ros_process([CLI, "bringup", "--params", str(path)])
    assert bringup.wait(60) == 5, bringup.output()
    out = bringup.output()
    assert "restarting" not in out and "bringup: bringup:" not in out and "Traceback" not in out
    final = [line for line in bringup.lines if line.startswith("bringup: ")]
    assert len(final) == 1, out
    assert final[0].startswith("bringup: planner_node exited with code 2 before it was ready: planner_node: ")
    assert "state_timeout" in final[0] and "not restarted: exit code 2 is bad parameters" in final[0]


def test_a_stop_waits_for_the_simulation_to_exit_before_it_stops_the_planner(ros_process, tmp_path):
    bringup, pids = start_bringup(ros_process, tmp_path)
    os.kill(pids["winch_sim_node"], signal.SIGSTOP)  # it cannot act on the SIGTERM until SIGCONT
    try:
        bringup.popen.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline:  # a bringup stopping both at once loses its planner in < 1 s
            assert children(bringup.popen.pid).get("planner_node") == pids["planner_node"], bringup.output()
            time.sleep(0.1)
    finally:
        os.kill(pids["winch_sim_node"], signal.SIGCONT)
    assert bringup.wait(30) == 0, bringup.output()
    assert "exit codes planner_node 0, winch_sim_node 0" in bringup.output()
    assert "restarting" not in bringup.output()
