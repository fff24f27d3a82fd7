"""First contact: every console script of the package started from the venv as a new user would,
with nothing sourced (no ament index, no venv on PATH): it reaches its ready line (or exits 0
for --help), prints no traceback, and stops with exit 0 on SIGTERM. Also the share-directory
look-up behind that (:mod:`cdpr_reconfig_ros.share`) without $AMENT_PREFIX_PATH."""

import os
import signal
import subprocess
import sys
from importlib.metadata import distribution
from pathlib import Path

import pytest

from cdpr_reconfig_ros import share
from cdpr_reconfig_ros.bag import definitions
from cdpr_reconfig_ros.errors import InputError

BIN = Path(sys.executable).parent
#: What a fresh login shell has, plus the DDS isolation of this test process (conftest.py).
BARE_VARS = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "FASTDDS_BUILTIN_TRANSPORTS", "ROS_LOG_DIR")

#: Each script's start: arguments and the line that says it is ready.
STARTS = {
    "planner_node": ([], "planner_node ready"),
    "winch_sim_node": ([], "winch_sim_node ready"),
    "cell_controller": ([], "waiting for a plan"),
    "cdpr-reconfig": (["bringup"], "bringup: planner_node and winch_sim_node ready"),
}
HELP = {"cdpr-reconfig": "usage: cdpr-reconfig", "cell_controller": "usage: cell_controller"}


def bare_env() -> dict:
    env = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/root")}
    env.update({name: os.environ[name] for name in BARE_VARS})
    return env


def no_ament_prefix(monkeypatch) -> None:
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)


def test_every_console_script_has_a_start_test():
    scripts = {e.name for e in distribution("cdpr_reconfig_ros").entry_points if e.group == "console_scripts"}
    assert scripts == set(STARTS)


@pytest.mark.parametrize("script", sorted(STARTS))
def test_a_script_started_with_nothing_sourced_serves_and_stops_on_sigterm(script, ros_process):
    args, ready = STARTS[script]
    proc = ros_process([BIN / script, *args], ready=ready, timeout_sec=60, env=bare_env())
    proc.popen.send_signal(signal.SIGTERM)
    assert proc.wait(15) == 0, proc.output()
    assert "Traceback" not in proc.output(), proc.output()
    if script == "cdpr-reconfig":
        assert "exit codes planner_node 0, winch_sim_node 0" in proc.output(), proc.output()


@pytest.mark.parametrize("script", ["planner_node", "winch_sim_node"])
def test_sigquit_prints_every_threads_stack_and_the_node_goes_on(script, ros_process):
    """What bringup (and this suite) send a node that does not stop: its stacks say where it hangs."""
    proc = ros_process([BIN / script], ready=f"{script} ready", timeout_sec=60)
    proc.popen.send_signal(signal.SIGQUIT)
    proc.wait_for_line(lambda line: "(most recent call first)" in line, 20)
    proc.wait_for_line(lambda line: "nodes/spin.py" in line and "in run" in line, 20)  # the main thread
    assert proc.popen.poll() is None
    proc.popen.send_signal(signal.SIGTERM)
    assert proc.wait(15) == 0, proc.output()


#: A node with nothing to wake it (no timer) whose context is shut down the way rclpy's signal
#: thread does it, in C and with no wake-up: the race that had bringup SIGKILL a planner under load.
SHUT_DOWN_UNWOKEN = """
import threading
import rclpy
from cdpr_reconfig_ros.nodes.spin import run

def make():
    node = rclpy.create_node("stop_probe")
    threading.Timer(0.5, rclpy.get_default_context().handle.shutdown).start()
    print("stop_probe ready", flush=True)
    return node

print("exit", run(make, "stop_probe"), flush=True)
"""


def test_a_context_shut_down_without_a_wake_up_still_ends_the_spin(ros_process):
    proc = ros_process([sys.executable, "-c", SHUT_DOWN_UNWOKEN], ready="stop_probe ready", timeout_sec=60)
    assert proc.wait(10) == 0, proc.output()
    assert proc.lines[-1] == "exit 0" and "Traceback" not in proc.output(), proc.output()


@pytest.mark.parametrize("script", ["planner_node", "winch_sim_node"])
def test_a_node_with_a_bad_kernel_choice_exits_2_naming_the_variable(script):
    env = {**bare_env(), "CDPR_RECONFIG_KERNEL": "fast"}
    res = subprocess.run([BIN / script], env=env, capture_output=True, text=True, timeout=60)
    assert res.returncode == 2, res.stdout + res.stderr
    assert res.stderr.strip() == f"{script}: CDPR_RECONFIG_KERNEL: expected one of auto, compiled, numpy, got 'fast'"
    assert "ready" not in res.stdout + res.stderr


@pytest.mark.parametrize("script", sorted(HELP))
def test_help_with_nothing_sourced_exits_0(script):
    done = subprocess.run([BIN / script, "--help"], env=bare_env(), capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr
    assert HELP[script] in done.stdout and "Traceback" not in done.stdout + done.stderr


def test_the_default_robot_file_is_found_without_the_ament_index(monkeypatch):
    from cdpr_reconfig_ros.nodes.parameters import default_robot_file

    no_ament_prefix(monkeypatch)
    path = Path(default_robot_file())
    assert path.is_file() and path.name == "copacabana.yaml"
    assert "name:" in path.read_text()


def test_message_definitions_are_found_without_the_ament_index(monkeypatch):
    no_ament_prefix(monkeypatch)
    assert definitions.msg_file("std_msgs/msg/String").read_text().strip().endswith("\nstring data")
    text = definitions.full_text("cdpr_reconfig_interfaces/msg/ReconfigurationPlan")
    assert "MSG: geometry_msgs/Pose" in text


def test_the_ament_index_comes_first(monkeypatch, tmp_path):
    (tmp_path / share.PACKAGES).mkdir(parents=True)
    (tmp_path / share.PACKAGES / "std_msgs").write_text("")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path))
    assert share.share_directory("std_msgs") == tmp_path / "share" / "std_msgs"
    assert share.share_directory("rclpy") == Path(sys.prefix) / "share" / "rclpy"  # not in the index: the venv


def test_the_search_order_is_the_index_then_this_interpreter(monkeypatch, tmp_path):
    monkeypatch.setenv("AMENT_PREFIX_PATH", os.pathsep.join([str(tmp_path / "a"), str(tmp_path / "b")]))
    assert share.prefixes()[:3] == [tmp_path / "a", tmp_path / "b", Path(sys.prefix)]


def test_nothing_installed_is_one_clear_error(monkeypatch, tmp_path):
    from cdpr_reconfig_ros.nodes.parameters import default_robot_file

    monkeypatch.setattr(share, "prefixes", lambda: [tmp_path])
    monkeypatch.setattr(share, "SOURCE_TREE", tmp_path / "src")
    with pytest.raises(share.NotInstalled, match=f"'no_such_pkg' not found in {tmp_path}$"):
        share.share_directory("no_such_pkg")
    with pytest.raises(InputError) as err:
        default_robot_file()
    assert err.value.field == "parameter robot_file" and str(tmp_path / "src" / "config" / "copacabana.yaml") in str(
        err.value
    )
    assert "\n" not in str(err.value)
