"""Start ``planner_node`` and ``winch_sim_node`` as child processes with one ROS 2 parameter file
(what ``ros2 launch cdpr_reconfig_ros reconfiguration.launch.py`` does where ``launch`` exists),
report when both are ready, and stop both on Ctrl-C or SIGTERM. Each node refuses to start while
another of its name runs in the domain, so a second bring-up fails (the node's line says why)
and leaves the first untouched."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from .. import names
from ..errors import InputError
from ..yamlfile import load_yaml

NODES = (names.PLANNER_NODE, names.WINCH_SIM_NODE)
READY = "ready"  # both nodes log "<name> ready: ..." once they serve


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


class Bringup:
    """The two node processes; output lines are prefixed with the node name and echoed."""

    def __init__(self, params_file: str, echo=print):
        if not Path(params_file).is_file():
            raise InputError("--params", f"no such parameter file: {params_file}")
        check_params_file(params_file)
        self.echo, self.ready = echo, {name: threading.Event() for name in NODES}
        self.last_line = dict.fromkeys(NODES, "")
        self.procs = {
            name: subprocess.Popen(
                [executable(name), "--ros-args", "--params-file", params_file],
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
                bufsize=1,
                stdin=subprocess.DEVNULL,
                start_new_session=True,
            )
            for name in NODES
        }
        self.readers = {n: threading.Thread(target=self._read, args=(n,), daemon=True) for n in NODES}
        for t in self.readers.values():
            t.start()

    def _read(self, name: str) -> None:
        for line in self.procs[name].stdout or ():  # a pipe (Popen stdout=PIPE)
            line = line.rstrip("\n")
            if f"{name} {READY}" in line:
                self.ready[name].set()
            if line.strip():
                self.last_line[name] = line.strip()
            self.echo(f"[{name}] {line}")

    def wait_ready(self, timeout: float) -> None:
        """Wait until both nodes are ready; raises InputError when one exits first (with its last
        line, e.g. why it refused to start) or ``timeout`` [s] passes."""
        deadline = time.monotonic() + timeout
        while not all(event.is_set() for event in self.ready.values()):
            name = self.failed()
            if name is not None:
                self.readers[name].join(timeout=2)  # its last lines (the output ends with the process)
                raise InputError(
                    "bringup",
                    f"{name} exited with code {self.procs[name].returncode} before it was ready: "
                    f"{self.last_line[name] or '(no output)'}",
                )
            if time.monotonic() > deadline:
                late = [n for n, event in self.ready.items() if not event.is_set()]
                raise InputError("bringup", f"{', '.join(late)} not ready within {timeout:g} s")
            time.sleep(0.1)

    def failed(self) -> str | None:
        """The node that exited, if any."""
        return next((n for n, p in self.procs.items() if p.poll() is not None), None)

    def stop(self, timeout: float = 10.0) -> dict[str, int]:
        """SIGTERM to both (a clean rclpy shutdown, also where SIGINT is ignored, as in background
        jobs of scripts), SIGKILL after ``timeout`` (SIGQUIT first: the node prints its threads'
        stacks, which say where it hangs); their exit codes."""
        for p in self.procs.values():
            if p.poll() is None:
                os.kill(p.pid, signal.SIGTERM)
        codes = {}
        for name, p in self.procs.items():
            try:
                codes[name] = p.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.echo(f"bringup: {name} did not stop within {timeout:g} s of SIGTERM; its stacks, then killed")
                dump_stacks_then_kill(p)
                codes[name] = p.wait()
        for t in self.readers.values():
            t.join(timeout=2)
        return codes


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
