"""First contact over DDS: every console script of the package started from the venv as a new user
would, with nothing sourced (no ament index, no venv on PATH): it reaches its ready line, prints no
traceback, and stops with exit 0 on SIGTERM; SIGQUIT prints a node's stacks and it goes on; a
context shut down without a wake-up still ends the spin; without FASTDDS_BUILTIN_TRANSPORTS set,
no Fast DDS shared-memory error (without DDS: ``test_console_scripts.py``)."""

import fcntl
import os
import signal
import sys
from contextlib import contextmanager

import pytest
from bare_scripts import BIN, STARTS, bare_env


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


#: How many participants' shared-memory ports :func:`shm_ports_held` holds.
HELD_PORTS = 4


@contextmanager
def shm_ports_held(domain: int):
    """Hold the shared-memory ports the first participants of ``domain`` take, as a process using
    them does: Fast DDS's shared-memory transport takes a port by an exclusive lock on
    /dev/shm/fastrtps_port<port>_el (unicast ports 7411 + 250 domain + 2 i, the RTPS port mapping),
    and a port it cannot lock prints ``Failed init_port ...: open_and_lock_file failed``."""
    paths = [f"/dev/shm/fastrtps_port{7411 + 250 * domain + 2 * i}_el" for i in range(HELD_PORTS)]
    fds = []
    try:
        for path in paths:
            fds.append(os.open(path, os.O_CREAT | os.O_RDONLY, 0o666))
            fcntl.flock(fds[-1], fcntl.LOCK_EX | fcntl.LOCK_NB)
        yield
    finally:
        for fd, path in zip(fds, paths, strict=False):
            os.close(fd)
            os.unlink(path)


def unset_transports_env() -> dict:
    """``bare_env()`` without FASTDDS_BUILTIN_TRANSPORTS, discovery OFF (this process alone):
    under LOCALHOST rmw_fastrtps adds the shared-memory transport whatever the variable says."""
    env = {**bare_env(), "ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF"}
    del env["FASTDDS_BUILTIN_TRANSPORTS"]
    return env


@pytest.mark.parametrize("script", ["planner_node", "winch_sim_node"])
def test_a_node_started_without_fastdds_transports_prints_no_shared_memory_error(script, ros_process):
    env = unset_transports_env()
    with shm_ports_held(int(env["ROS_DOMAIN_ID"])):
        proc = ros_process([BIN / script], ready=f"{script} ready", timeout_sec=60, env=env)
        proc.popen.send_signal(signal.SIGTERM)
        assert proc.wait(15) == 0, proc.output()
    assert "open_and_lock_file" not in proc.output(), proc.output()


def test_a_ros_command_started_without_fastdds_transports_prints_no_shared_memory_error(ros_process):
    env = unset_transports_env()
    with shm_ports_held(int(env["ROS_DOMAIN_ID"])):
        proc = ros_process([BIN / "cdpr-reconfig", "status", "--timeout", "0.5"], env=env)
        assert proc.wait(60) == 4, proc.output()  # no node answered: its client node ran
    assert "open_and_lock_file" not in proc.output(), proc.output()
