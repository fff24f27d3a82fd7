"""``bringup`` restarts a node that dies (issue 26): the policy in the library (a doubling, capped
back-off, a limit per node, exit code 2 never restarted), and over DDS with both nodes as child
processes: a planner SIGKILLed during an execution comes back while the simulation keeps its
process, its execution and its winch states; a planner that keeps dying, or one with a bad
parameter, ends bringup with exit 5 naming it and why; a stop waits for the simulation to exit
before it stops the planner. The launch file (``launch`` has no wheel here) is run against
stand-ins of the launch classes that take only the arguments Jazzy's take."""

import json
import math
import os
import signal
import sys
import time
import types
from pathlib import Path

import pytest
from conftest import CLI, run_cli
from physics_cases import C_FIN, C_INIT, R_FIN, R_INIT, ROOT

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.nodes.bringup import MAX_RESPAWN_DELAY, Respawn, restart_line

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


# -- the policy ------------------------------------------------------------------------------------
def test_the_back_off_doubles_up_to_its_cap():
    assert [Respawn(delay=1.0).delay_before(k) for k in range(1, 8)] == [1, 2, 4, 8, 16, 30, 30]
    assert MAX_RESPAWN_DELAY == 30.0
    assert Respawn(delay=0.0).delay_before(3) == 0.0
    assert Respawn(delay=45.0).delay_before(3) == 45.0  # a first delay above the cap is kept, not shortened
    assert Respawn(limit=10**6).delay_before(5000) == 30.0  # no overflow on a long run


def test_exit_code_2_and_the_limit_end_the_restarts_with_the_reason():
    policy = Respawn(limit=2)
    assert policy.refusal(-9, 0) is None and policy.refusal(1, 1) is None and policy.refusal(0, 1) is None
    assert "its limit of 2 restarts reached" == policy.refusal(-9, 2)
    assert "a restart cannot fix" in policy.refusal(2, 0)
    assert Respawn(limit=1).refusal(-11, 1) == "its limit of 1 restart reached"
    assert "--no-respawn" in Respawn(limit=0).refusal(-9, 0)
    assert restart_line("planner_node", -9, 1.0, 1, 5) == (
        "planner_node exited with code -9; restarting it in 1 s (restart 1 of 5)"
    )


@pytest.mark.parametrize(
    ("limit", "delay", "field"),
    [
        (-1, 1.0, "--respawn-limit"),
        (True, 1.0, "--respawn-limit"),
        (5, math.nan, "--respawn-delay"),
        (5, -0.5, "--respawn-delay"),
    ],
)
def test_a_bad_respawn_option_is_refused_naming_it(limit, delay, field):
    with pytest.raises(InputError) as err:
        Respawn(limit=limit, delay=delay)
    assert err.value.field == field


def test_bringup_refuses_bad_respawn_options_before_it_starts_a_node(ros_env):
    for args, field in (
        (["--respawn-limit", "-2"], "--respawn-limit"),
        (["--respawn-delay", "nan"], "--respawn-delay"),
    ):
        res = run_cli(ros_env, "bringup", *args, timeout=30)
        assert res.returncode == 2 and field in res.stderr, res.stderr
        assert "ready" not in res.stdout and "Traceback" not in res.stderr


# -- the launch file, against stand-ins of launch's classes -----------------------------------------
#: the keyword arguments of Jazzy's launch_ros Node / launch ExecuteLocal (launch 3.4) the file may use
NODE_KEYWORDS = {
    "package", "executable", "name", "namespace", "parameters", "output", "respawn", "respawn_delay",
    "respawn_max_retries", "on_exit", "sigterm_timeout", "sigkill_timeout",
}  # fmt: skip


class Entity:
    """A launch entity stand-in: records its arguments; ``allowed`` keyword names (None: any)."""

    allowed: set[str] | None = None

    def __init__(self, *args, **kwargs):
        assert self.allowed is None or set(kwargs) <= self.allowed, set(kwargs) - self.allowed
        self.args, self.kwargs = args, kwargs


class Node(Entity):
    allowed = NODE_KEYWORDS


class LogInfo(Entity):
    allowed = {"msg"}


class Shutdown(Entity):
    allowed = {"reason"}


def load_launch_file(monkeypatch):
    stand_ins = {
        "launch": {"LaunchDescription": type("LaunchDescription", (Entity,), {})},
        "launch.actions": {
            "DeclareLaunchArgument": type("DeclareLaunchArgument", (Entity,), {}),
            "LogInfo": LogInfo,
            "Shutdown": Shutdown,
        },
        "launch.substitutions": {"LaunchConfiguration": type("LaunchConfiguration", (Entity,), {})},
        "launch_ros": {},
        "launch_ros.actions": {"Node": Node},
        "ament_index_python.packages": {"get_package_share_directory": lambda package: f"/opt/share/{package}"},
    }
    for name, attributes in stand_ins.items():
        monkeypatch.setitem(sys.modules, name, types.SimpleNamespace(**attributes))
    path = ROOT / "launch" / "reconfiguration.launch.py"
    module = types.ModuleType("reconfiguration_launch")
    exec(compile(path.read_text(), str(path), "exec"), module.__dict__)
    return module


def test_the_launch_file_respawns_both_nodes_as_bringup_does(monkeypatch):
    description = load_launch_file(monkeypatch).generate_launch_description()
    nodes = {e.kwargs["executable"]: e.kwargs for e in description.args[0] if isinstance(e, Node)}
    assert set(nodes) == {"planner_node", "winch_sim_node"}
    for kwargs in nodes.values():
        assert kwargs["respawn"] is True
        assert (kwargs["respawn_delay"], kwargs["respawn_max_retries"]) == (Respawn().delay, Respawn().limit) == (1, 5)
    assert float(nodes["winch_sim_node"]["sigterm_timeout"]) == 10.0  # the time bringup gives the simulation


def test_the_launch_file_says_each_restart_and_shuts_down_when_a_node_is_not_restarted(monkeypatch):
    on_exit = load_launch_file(monkeypatch).on_exit
    running, stopping = types.SimpleNamespace(is_shutdown=False), types.SimpleNamespace(is_shutdown=True)
    handle = on_exit("planner_node")
    for k in range(1, 6):
        (said,) = handle(types.SimpleNamespace(returncode=-9), running)
        assert isinstance(said, LogInfo) and said.kwargs["msg"] == restart_line("planner_node", -9, 1.0, k, 5)
    said, shutdown = handle(types.SimpleNamespace(returncode=-9), running)
    assert isinstance(shutdown, Shutdown) and shutdown.kwargs["reason"] == said.kwargs["msg"]
    assert (
        shutdown.kwargs["reason"] == "planner_node exited with code -9; not restarted: its limit of 5 restarts reached"
    )

    bad = on_exit("winch_sim_node")(types.SimpleNamespace(returncode=2), running)
    assert isinstance(bad[-1], Shutdown) and "winch_sim_node exited with code 2" in bad[-1].kwargs["reason"]
    assert on_exit("winch_sim_node")(types.SimpleNamespace(returncode=0), stopping) is None  # launch's own stop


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
    from test_winch_sim_node import Observer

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
