"""Shared pytest setup: DDS isolation and reusable ROS 2 helpers.

Isolation (done once per pytest process, in pytest_configure, before any rclpy.init):
- a ROS_DOMAIN_ID reserved for this process with ``domain_coordinator.domain_id()`` (a bound
  port per id, so concurrent test runs on one machine never share a domain);
- ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, FASTDDS_BUILTIN_TRANSPORTS=UDPv4 (no shared memory
  segments left behind, no traffic off the machine), RMW_IMPLEMENTATION=rmw_fastrtps_cpp;
- ROS_LOG_DIR in a temporary directory.
Subprocesses inherit all of that through ``ros_subprocess_env()`` / the ``ros_env`` fixture.

Helpers meant for reuse by node integration tests (as fixtures, so tests need no imports; a
test using any of them is marked ``ros`` and lives in ``test/ros``, the library tests without
them in ``test/lib``, which ``make test-fast`` runs; collection refuses a test in the other's
directory):
- ``ros_env``: the env dict for ROS subprocesses;
- ``ros_process``: start a ROS script/executable in a subprocess, wait for a readiness line,
  terminate it at teardown;
- ``ros_node``: a node in its own rclpy Context (+ executor), shut down at teardown;
- ``spin_until_future(executor, future, timeout_sec)`` and
  ``call_service(executor, client, request, ...)`` (timeout + retry): also as fixtures
  ``spin_until`` and ``service_caller``.
"""

from __future__ import annotations

import os
import queue
import subprocess
import sys
import tempfile
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

from cdpr_reconfig_ros.nodes.bringup import dump_stacks_then_kill

TEST_DIR = Path(__file__).resolve().parent
REPO_ROOT = TEST_DIR.parent

#: Environment applied to this process and to every ROS subprocess (ROS_DOMAIN_ID added later).
ROS_ISOLATION_ENV = {
    "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
    "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4",
    "RMW_IMPLEMENTATION": "rmw_fastrtps_cpp",
    "PYTHONUNBUFFERED": "1",
}
#: Variables that would widen or redirect discovery; removed.
ROS_UNSET_ENV = (
    "ROS_LOCALHOST_ONLY",
    "ROS_STATIC_PEERS",
    "FASTRTPS_DEFAULT_PROFILES_FILE",
    "FASTDDS_DEFAULT_PROFILES_FILE",
    "ROS_DISCOVERY_SERVER",
)

_domain_cm = None
_log_dir = None


def pytest_configure(config):
    global _domain_cm, _log_dir
    from domain_coordinator import domain_id

    _domain_cm = domain_id()
    did = _domain_cm.__enter__()
    os.environ["ROS_DOMAIN_ID"] = str(did)
    os.environ.update(ROS_ISOLATION_ENV)
    for name in ROS_UNSET_ENV:
        os.environ.pop(name, None)
    _log_dir = tempfile.TemporaryDirectory(prefix="cdpr-ros-log-")
    os.environ["ROS_LOG_DIR"] = _log_dir.name
    # lark-parser 0.12 (pulled in by the rosidl wheels) imports the deprecated sre_* modules.
    config.addinivalue_line("filterwarnings", "ignore:module 'sre_(parse|constants)' is deprecated:DeprecationWarning")


def pytest_unconfigure(config):
    global _domain_cm, _log_dir
    if _domain_cm is not None:
        _domain_cm.__exit__(None, None, None)
        _domain_cm = None
    if _log_dir is not None:
        _log_dir.cleanup()
        _log_dir = None


def pytest_report_header(config):
    return (
        f"ROS isolation: ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID')} "
        f"discovery={os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')} "
        f"rmw={os.environ.get('RMW_IMPLEMENTATION')}"
    )


#: The fixtures of DDS tests and of tests starting ROS processes: their users are marked ``ros``.
ROS_FIXTURES = frozenset({"ros_env", "ros_process", "ros_node", "spin_until", "service_caller", "cell"})


#: The library tests (no DDS, no node processes: `make test-fast`, the mutation runner) and the ROS tests.
LIB_DIR, ROS_DIR = TEST_DIR / "lib", TEST_DIR / "ros"


def pytest_collection_modifyitems(config, items):
    # Under pytest-xdist (--dist loadgroup) the ROS tests of one module stay on one worker: they
    # share module-scoped node processes and some build on the state an earlier test left.
    misplaced = []
    for item in items:
        if ROS_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.ros)
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))
        ros, parents = item.get_closest_marker("ros") is not None, Path(item.path).resolve().parents
        if (LIB_DIR in parents and ros) or (ROS_DIR in parents and not ros):
            misplaced.append(item.nodeid)
    if misplaced:  # test/lib runs without DDS: each test is in the directory its marker says
        raise pytest.UsageError(
            "tests in the wrong directory (the users of the ROS fixtures belong in test/ros, the others in test/lib): "
            + ", ".join(misplaced)
        )


def pytest_collection_finish(session):
    # In CI a run that collects nothing is a broken run, never a pass (pytest then exits 5,
    # and .ci/run treats every non-zero exit as a failure).
    if os.environ.get("CI") and not session.items:
        session.config.pluginmanager.get_plugin("terminalreporter").write_line(
            "ERROR: no tests collected in CI", red=True
        )


# ----------------------------------------------------------------------------- environment
CLI = str(Path(sys.executable).parent / "cdpr-reconfig")


def run_cli(ros_env: dict, *args, timeout: float = 90, stdout=subprocess.PIPE) -> subprocess.CompletedProcess:
    """``cdpr-reconfig ARGS`` in the test's ROS environment without stdin (text output captured)."""
    return subprocess.run(
        [CLI, *args], env=ros_env, stdout=stdout, stderr=subprocess.PIPE, text=True, timeout=timeout,
        stdin=subprocess.DEVNULL,
    )  # fmt: skip


def ros_subprocess_env(extra: dict | None = None) -> dict:
    """Environment for a ROS subprocess: this process's isolated env (+ ``extra``)."""
    env = dict(os.environ)
    env.update(ROS_ISOLATION_ENV)
    for name in ROS_UNSET_ENV:
        env.pop(name, None)
    env["ROS_DOMAIN_ID"] = os.environ["ROS_DOMAIN_ID"]
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO_ROOT), env.get("PYTHONPATH", "")) if p)
    if extra:
        env.update(extra)
    return env


@pytest.fixture
def ros_env() -> dict:
    return ros_subprocess_env()


# ----------------------------------------------------------------------------- subprocesses
class RosProcess:
    """A subprocess whose stdout+stderr lines are collected by a reader thread."""

    def __init__(self, args, env=None, cwd=None):
        self.args = [str(a) for a in args]
        self.popen = subprocess.Popen(
            self.args,
            env=env or ros_subprocess_env(),
            cwd=cwd or REPO_ROOT,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            bufsize=1,
        )
        self.lines: list[str] = []
        self._queue: queue.Queue = queue.Queue()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.popen.stdout:
            line = line.rstrip("\n")
            self.lines.append(line)
            self._queue.put(line)
        self._queue.put(None)

    def output(self) -> str:
        return "\n".join(self.lines)

    def wait_for_line(self, predicate, timeout_sec: float) -> str:
        """Wait until a line satisfies ``predicate`` (str -> bool, or a substring)."""
        if isinstance(predicate, str):
            needle = predicate
            predicate = lambda line: needle in line  # noqa: E731
        deadline = time.monotonic() + timeout_sec
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TimeoutError(
                    f"no matching line from {self.args} within {timeout_sec} s; output so far:\n{self.output()}"
                )
            try:
                line = self._queue.get(timeout=remaining)
            except queue.Empty:
                continue
            if line is None:
                raise RuntimeError(
                    f"{self.args} exited ({self.popen.wait()}) before the line; output:\n{self.output()}"
                )
            if predicate(line):
                return line

    def wait(self, timeout_sec: float) -> int:
        rc = self.popen.wait(timeout=timeout_sec)
        self._reader.join(timeout=5)
        return rc

    def stop(self, timeout_sec: float = 10.0) -> int | None:
        if self.popen.poll() is None:
            self.popen.terminate()
            try:
                self.popen.wait(timeout=timeout_sec)
            except subprocess.TimeoutExpired:
                dump_stacks_then_kill(self.popen)  # a node's stacks land in output(): where it hung
                self.popen.wait(timeout=timeout_sec)
        self._reader.join(timeout=5)
        return self.popen.returncode


@contextmanager
def running(args, ready: str, timeout_sec: float = 60.0):
    """A RosProcess for a module-scoped fixture: started, its ``ready`` line awaited, stopped at the end."""
    proc = RosProcess(args)
    try:
        proc.wait_for_line(ready, timeout_sec)
        yield proc
    finally:
        proc.stop()


@pytest.fixture
def ros_process():
    """Factory: ``ros_process(args, ready=None, timeout_sec=60, env=None)`` -> RosProcess.

    ``args`` is a command list; a ``.py`` path as first element is run with this interpreter.
    With ``ready`` (substring or predicate) it waits for that output line. Every process
    started is terminated at teardown.
    """
    started: list[RosProcess] = []

    def start(args, ready=None, timeout_sec: float = 60.0, env=None) -> RosProcess:
        args = list(args)
        if str(args[0]).endswith(".py"):
            args.insert(0, sys.executable)
        proc = RosProcess(args, env=env)
        started.append(proc)
        if ready is not None:
            proc.wait_for_line(ready, timeout_sec)
        return proc

    yield start
    for proc in reversed(started):
        proc.stop()


# ----------------------------------------------------------------------------- rclpy helpers
def spin_until_future(executor, future, timeout_sec: float) -> bool:
    """Spin ``executor`` until ``future`` is done or ``timeout_sec`` passed; True if done."""
    deadline = time.monotonic() + timeout_sec
    while not future.done():
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return False
        executor.spin_once(timeout_sec=min(0.1, remaining))
    return True


def call_service(
    executor, client, request, *, wait_timeout_sec: float = 60.0, call_timeout_sec: float = 5.0, attempts: int = 4
):
    """Call a service robustly: wait_for_service, then call_async with a timeout, retried.

    A reply can be lost while discovery settles (rmw_fastrtps #842), so an unanswered call is
    abandoned (``client.remove_pending_request``) and sent again. Raises TimeoutError.
    """
    deadline = time.monotonic() + wait_timeout_sec
    while not client.service_is_ready():
        if time.monotonic() > deadline:
            raise TimeoutError(f"service {client.srv_name} not available within {wait_timeout_sec} s")
        executor.spin_once(timeout_sec=0.1)
        client.wait_for_service(timeout_sec=0.1)
    for _ in range(attempts):
        future = client.call_async(request)
        if spin_until_future(executor, future, call_timeout_sec):
            return future.result()
        client.remove_pending_request(future)
    raise TimeoutError(f"no reply from {client.srv_name} after {attempts} attempts of {call_timeout_sec} s")


@pytest.fixture
def spin_until():
    return spin_until_future


@pytest.fixture
def service_caller():
    return call_service


@pytest.fixture
def ros_node():
    """Factory: ``ros_node(name)`` -> (node, executor), each in its own rclpy Context.

    Jazzy's rclpy.init() is no context manager: contexts are shut down with
    rclpy.try_shutdown() in a finally block at teardown.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    made = []

    def make(name: str):
        context = Context()
        rclpy.init(context=context)
        try:
            node = rclpy.create_node(name, context=context)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(node)
        except BaseException:
            rclpy.try_shutdown(context=context)
            raise
        made.append((context, node, executor))
        return node, executor

    try:
        yield make
    finally:
        for context, node, executor in reversed(made):
            try:
                executor.shutdown(timeout_sec=2.0)
                node.destroy_node()
            finally:
                rclpy.try_shutdown(context=context)


# -- physics fixtures shared by the library tests --------------------------------------------------
@pytest.fixture(scope="module")
def robot():
    """The reference robot (``config/copacabana.yaml``)."""
    from physics_cases import reference_robot

    return reference_robot()


@pytest.fixture(scope="module")
def experiment_1(robot):
    """The plan of experiment 1 (C_init at r_init to C_fin at r_fin, m_max 12)."""
    from execution_cases import experiment_1_plan

    return experiment_1_plan(robot)


@pytest.fixture(scope="module")
def at_r_init(robot):
    """The simulated cell's state (C_init at r_init) as its winches measure it, assessed."""
    from execution_cases import measured_at_r_init
    from physics_cases import C_INIT

    assessed = measured_at_r_init(robot)
    assert assessed.minimal_stable and assessed.held and assessed.cables == C_INIT
    return assessed


@pytest.fixture(scope="module")
def cell():
    """winch_sim_node (experiment 1's C_init at r_init, fast ramps) and planner_node as processes
    for the module (one start-up cost); the command lines are in ``ros_cells``."""
    from ros_cells import PLANNER, SIM

    procs = [RosProcess(SIM), RosProcess(PLANNER)]
    try:
        procs[0].wait_for_line("winch_sim_node ready", 30)
        procs[1].wait_for_line("planner_node ready", 30)
        yield procs
    finally:
        for p in procs:
            p.stop()
