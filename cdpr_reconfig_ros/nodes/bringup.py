"""Start ``planner_node`` and ``winch_sim_node`` as child processes with one ROS 2 parameter file
(what ``ros2 launch cdpr_reconfig_ros reconfiguration.launch.py`` does where ``launch`` exists),
report when both are ready, restart a node that exits on its own (launch's respawn, with a limit
per node and a doubling back-off), and stop both on Ctrl-C or SIGTERM: the simulation first, the
planner once the simulation has stopped. Each node refuses to start while another of its name
runs in the domain, so a second bring-up fails (the node's line says why, exit code 2, which no
restart can fix) and leaves the first untouched."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from .. import names
from ..errors import InputError
from ..yamlfile import load_yaml

NODES = (names.PLANNER_NODE, names.WINCH_SIM_NODE)
#: the order of a stop: the simulation first (it holds a running execution at a safe point and
#: publishes its final status), the planner once the simulation has exited
STOP_ORDER = (names.WINCH_SIM_NODE, names.PLANNER_NODE)
READY = "ready"  # both nodes log "<name> ready: ..." once they serve (again after a restart)
BAD_START = 2  # a node's exit code for bad parameters or files, or a refused start: a restart cannot fix it
MAX_RESPAWN_DELAY = 30.0  # s, the cap of the doubling back-off
POLL_PERIOD = 0.1  # s between looks at the children


def default_params_file() -> str:
    """The installed ``config/nodes.yaml`` (ament index), else the source tree's."""
    from .parameters import default_robot_file

    return str(Path(default_robot_file()).with_name("nodes.yaml"))


def executable(name: str) -> str:
    """The console script next to this interpreter, else on PATH."""
    here = Path(sys.executable).with_name(name)
    found = str(here) if here.exists() else shutil.which(name)
    if not found:
        raise InputError("bringup", f"executable {name} not found (is cdpr_reconfig_ros installed?)")
    return found


def section_matches(key: str, node: str) -> bool:
    """Whether a parameter file's section ``key`` applies to the fully qualified ``node`` (rcl's
    rules: ``*`` one name token, ``**`` any number; a key without a leading ``/`` is in the root
    namespace)."""
    pattern = "/" + key.lstrip("/")
    regex = re.escape(pattern).replace(r"/\*\*", "(/[^/]+)*").replace(r"\*", "[^/]+")
    return re.fullmatch(regex, node) is not None


def check_params_file(path: str) -> None:
    """Refuse a parameter file with a section that matches neither node (rcl would ignore it and the
    node would run on its defaults, e.g. ``auto_execute`` true): InputError naming the section."""
    data = load_yaml(path, "--params")
    if not isinstance(data, dict):
        raise InputError("--params", f"{path}: expected a mapping of node names to ros__parameters")
    nodes = [names.absolute(name) for name in NODES]
    for key in data:
        if not any(section_matches(str(key), node) for node in nodes):
            raise InputError(
                "--params",
                f"{path}: section {key!r} matches neither {' nor '.join(nodes)}; the nodes run in the "
                f"namespace {names.NAMESPACE}: write /**/{str(key).rsplit('/', 1)[-1]}",
            )


class NotReady(Exception):
    """A node did not log that it serves within the ready timeout of its (re)start."""


class NodeLost(Exception):
    """A node exited and is not restarted (exit code 2, or its restart limit reached)."""


@dataclass(frozen=True)
class Respawn:
    """How a node that exits on its own is restarted: at most ``limit`` times per node (0: never),
    ``delay`` [s] before the first restart, doubled before each next one up to
    :data:`MAX_RESPAWN_DELAY` (or ``delay`` when that is longer). Exit code 2 is never restarted."""

    limit: int = 5
    delay: float = 1.0

    def __post_init__(self):
        if isinstance(self.limit, bool) or not isinstance(self.limit, int) or self.limit < 0:
            raise InputError("--respawn-limit", f"{self.limit!r} is not a whole number >= 0")
        if not 0.0 <= self.delay <= 3600.0:  # also NaN
            raise InputError("--respawn-delay", f"{self.delay!r} is not a number of seconds in 0..3600")

    def delay_before(self, restart: int) -> float:
        """The wait [s] before restart number ``restart`` (1 is the first) of one node."""
        doubled = self.delay * 2.0 ** min(restart - 1, 1023)  # 2.0 ** 1024 overflows
        return min(doubled, max(self.delay, MAX_RESPAWN_DELAY))

    def refusal(self, code: int, restarts: int) -> str | None:
        """Why a node that exited with ``code`` after ``restarts`` restarts is not restarted; None: restart it."""
        if code == BAD_START:
            return "exit code 2 is bad parameters or a refused start, which a restart cannot fix"
        if self.limit == 0:
            return "restarts are off (--no-respawn or --respawn-limit 0)"
        if restarts >= self.limit:
            return f"its limit of {self.limit} restart{'s' * (self.limit != 1)} reached"
        return None


def restart_line(name: str, code: int, delay: float, restart: int, limit: int) -> str:
    """The line of one restart, e.g. ``planner_node exited with code -9; restarting it in 1 s (restart 1 of 5)``."""
    return f"{name} exited with code {code}; restarting it in {delay:g} s (restart {restart} of {limit})"


@dataclass(frozen=True)
class Restart:
    """One restart of a node: the exit code of the process that ended, how long it ran [s], the wait [s]."""

    exit_code: int
    uptime_s: float
    delay_s: float


@dataclass
class Child:
    """One node process and the thread echoing its output; :meth:`start` again to restart it."""

    name: str
    cmd: list[str]
    echo: Callable[[str], None]
    proc: subprocess.Popen | None = None
    started: float = 0.0  # time.monotonic() of the latest start
    due: float | None = None  # time.monotonic() of a scheduled restart
    announced: bool = False  # "ready" said for the latest start
    last_line: str = ""
    restarts: list[Restart] = field(default_factory=list)
    ready: threading.Event = field(default_factory=threading.Event)
    reader: threading.Thread | None = None

    def start(self) -> None:
        self.ready.clear()
        self.last_line, self.due, self.announced = "", None, False
        self.proc = subprocess.Popen(
            self.cmd,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            bufsize=1,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
        self.started = time.monotonic()
        self.reader = threading.Thread(target=self._read, args=(self.proc,), daemon=True)
        self.reader.start()

    def _read(self, proc: subprocess.Popen) -> None:
        for line in proc.stdout or ():  # a pipe (Popen stdout=PIPE)
            line = line.rstrip("\n")
            if f"{self.name} {READY}" in line and proc is self.proc:
                self.ready.set()
            if line.strip():
                self.last_line = line.strip()
            self.echo(f"[{self.name}] {line}")

    def exit_code(self) -> int | None:
        """The exit code of the latest process, None while it runs."""
        return None if self.proc is None else self.proc.poll()

    def drain(self) -> None:
        """Wait [<= 2 s] for the output of the exited process (its last lines end with it)."""
        if self.reader is not None:
            self.reader.join(timeout=2)


class Bringup:
    """The two node processes, restarted per ``respawn``; output lines are prefixed with the node name
    and echoed, bringup's own lines with ``bringup:``. ``stop_requested`` (e.g. set by a signal
    handler) ends :meth:`wait_ready` and :meth:`watch`; :meth:`stop` stops the nodes."""

    def __init__(
        self,
        params_file: str,
        echo=print,
        respawn: Respawn | None = None,
        stop_requested: threading.Event | None = None,
    ):
        if not Path(params_file).is_file():
            raise InputError("--params", f"no such parameter file: {params_file}")
        check_params_file(params_file)
        self.echo, self.respawn = echo, respawn or Respawn()
        self.stop_requested = stop_requested or threading.Event()
        self.ready_timeout = 30.0  # s, set by wait_ready
        cmds = {name: [executable(name), "--ros-args", "--params-file", params_file] for name in NODES}
        self.children = {name: Child(name, cmds[name], echo) for name in NODES}
        for child in self.children.values():
            child.start()

    @property
    def procs(self) -> dict[str, subprocess.Popen]:
        """The latest process of each node."""
        return {name: child.proc for name, child in self.children.items() if child.proc is not None}

    def restarts(self) -> dict[str, list[Restart]]:
        return {name: list(child.restarts) for name, child in self.children.items()}

    def wait_ready(self, timeout: float) -> bool:
        """Wait until both nodes are ready, restarting a node that exits; False when a stop was
        requested first. Raises NotReady when a node is not ready ``timeout`` [s] after its (re)start,
        NodeLost when a node exits and is not restarted."""
        self.ready_timeout = timeout
        while not all(c.ready.is_set() and c.due is None for c in self.children.values()):
            if self.stop_requested.is_set():
                return False
            self._look()
            self.stop_requested.wait(POLL_PERIOD)
        for child in self.children.values():
            child.announced = True
        return True

    def watch(self) -> None:
        """Restart nodes that exit until a stop is requested; raises NotReady or NodeLost as
        :meth:`wait_ready` (a restarted node must be ready within the same timeout)."""
        while not self.stop_requested.is_set():
            self._look()
            self.stop_requested.wait(POLL_PERIOD)

    def _look(self) -> None:
        now = time.monotonic()
        for child in self.children.values():
            code = child.exit_code()
            if child.due is not None:
                if now >= child.due:
                    self._restart(child)
            elif code is not None:
                self._exited(child, code, now)
            elif child.ready.is_set():
                if not child.announced and child.restarts:
                    child.announced = True
                    self.echo(f"bringup: {child.name} ready again (restart {len(child.restarts)})")
            elif now - child.started > self.ready_timeout:
                after = f"restart {len(child.restarts)}" if child.restarts else "its start"
                raise NotReady(f"{child.name} not ready within {self.ready_timeout:g} s of {after}")

    def _restart(self, child: Child) -> None:
        try:
            child.start()
        except OSError as exc:  # the executable gone or not runnable since the first start
            raise NodeLost(f"{child.name} could not be restarted: {exc}") from None

    def _exited(self, child: Child, code: int, now: float) -> None:
        """Schedule the restart of ``child``, or raise NodeLost naming it and why not."""
        child.drain()
        why = self.respawn.refusal(code, len(child.restarts))
        if why is not None:
            phase = "" if child.ready.is_set() else " before it was ready"
            raise NodeLost(
                f"{child.name} exited with code {code}{phase}: {child.last_line or '(no output)'}; not restarted: {why}"
            )
        delay = self.respawn.delay_before(len(child.restarts) + 1)
        child.restarts.append(Restart(code, round(now - child.started, 3), delay))
        child.due = now + delay
        self.echo("bringup: " + restart_line(child.name, code, delay, len(child.restarts), self.respawn.limit))

    def stop(self, timeout: float = 10.0) -> dict[str, int | None]:
        """Stop the nodes in :data:`STOP_ORDER`, each after the one before has exited: SIGTERM (a
        clean rclpy shutdown, also where SIGINT is ignored, as in background jobs of scripts),
        SIGKILL after ``timeout`` [s] (SIGQUIT first: the node prints its threads' stacks, which say
        where it hangs). A scheduled restart is dropped. The exit codes of the latest processes
        (None: never started), in the order of :data:`NODES`."""
        for name in STOP_ORDER:
            child = self.children[name]
            child.due = None
            if child.proc is None:
                continue
            if child.proc.poll() is None:
                os.kill(child.proc.pid, signal.SIGTERM)
            try:
                child.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.echo(f"bringup: {name} did not stop within {timeout:g} s of SIGTERM; its stacks, then killed")
                dump_stacks_then_kill(child.proc)
                child.proc.wait()
            child.drain()
        return {name: child.exit_code() for name, child in self.children.items()}


def dump_stacks_then_kill(proc: subprocess.Popen, dump_s: float = 1.0) -> None:
    """SIGQUIT (a node of this package prints its threads' Python stacks), ``dump_s`` [s] to
    print them, then SIGKILL."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGQUIT)
        try:
            proc.wait(timeout=dump_s)
        except subprocess.TimeoutExpired:
            pass
    proc.kill()
