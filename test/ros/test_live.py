"""``cdpr-reconfig live`` over DDS: the Foxglove WebSocket relay, seen from clients of the Foxglove
protocol (``foxglove_client.py``), against ``bringup --live``: channels advertised with the bags'
``ros2msg`` schemas, WinchStates and MarkerArray decoded during an execution, every winch state a
DDS subscriber sees also relayed while another client reads nothing and a third vanishes, a late
client gets the latched plan, the layout's paths resolve on the relayed messages; and the
bad-input cases (exit 2). Without ROS: ``test_live_relay.py``."""

import json
import re
import socket
import subprocess
import sys
import threading
import time
from functools import partial
from pathlib import Path

import pytest
from conftest import run_cli
from foxglove_client import LAYOUT, FoxgloveClient
from physics_cases import C_FIN

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros import names
from cdpr_reconfig_ros.vocabulary import ExecutionState

BIN = Path(sys.executable).parent
CLI = str(BIN / "cdpr-reconfig")
WINCH_STATES, MARKERS = names.absolute(names.WINCH_STATES), names.absolute(names.MARKERS)
PLAN, STATUS = names.absolute(names.RECONFIGURATION_PLAN), names.absolute(names.EXECUTION_STATUS)
ROBOT, LATER = names.absolute(names.ROBOT_DESCRIPTION), names.absolute("live_test_later")
PARAMS = """\
/**/planner_node:
  ros__parameters:
    state_timeout: 1.0
/**/winch_sim_node:
  ros__parameters:
    auto_execute: false
    ramp_time: 0.2
    move_speed: 2.0
"""


cli = partial(run_cli, timeout=90)


@pytest.mark.parametrize(
    "args, field",
    [
        (["--port", "70000"], "--port"),
        (["--port", "-1"], "--port"),
        (["--host", "cell.example"], "--host"),
        (["--topics", "cdpr/*"], "--topics"),
        (["--topics", "/cdpr/[a"], "--topics"),
        (["--topics", "/cdpr/a b"], "--topics"),
    ],
)
def test_bad_options_are_named_and_exit_2(ros_env, args, field):
    done = cli(ros_env, "live", *args, timeout=30)
    assert done.returncode == 2, done.stdout + done.stderr
    assert f"cdpr-reconfig live: error: {field}:" in done.stderr and "Traceback" not in done.stderr


def test_a_port_in_use_is_named_and_exits_2(ros_env):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        done = cli(ros_env, "live", "--port", str(port), timeout=30)
    assert done.returncode == 2, done.stdout + done.stderr
    assert f"--port: cannot listen on 127.0.0.1:{port}" in done.stderr and "Traceback" not in done.stderr


def test_a_non_integer_port_exits_2(ros_env):
    done = cli(ros_env, "live", "--port", "http", timeout=30)
    assert done.returncode == 2 and "--port: invalid int value" in done.stderr


def test_bringup_with_a_bad_live_port_exits_2_before_starting_anything(ros_env):
    done = cli(ros_env, "bringup", "--live", "70000", timeout=30)
    assert done.returncode == 2 and "cdpr-reconfig bringup: error: --live:" in done.stderr, done.stderr
    assert "planner_node" not in done.stdout


# ----------------------------------------------------------------------------- over DDS
def _resolve(message, path: str):
    """A Foxglove message path without its topic (``.winches[3].tension``) on a decoded message."""
    value = message
    for name, index in re.findall(r"\.(\w+)(?:\[(\d+)\])?", path):
        value = getattr(value, name)
        if index:
            value = value[int(index)]
    return value


def _layout_paths(layout: dict) -> list[str]:
    paths = []
    for config in layout["configById"].values():
        paths += [p["value"] for p in config.get("paths", [])]
        paths += [config["topicPath"]] if "topicPath" in config else []
    return paths


def _line(proc, text: str, timeout: float) -> str:
    """The first line of ``proc`` (read so far or later) containing ``text``."""
    deadline = time.monotonic() + timeout
    while not (found := [line for line in proc.lines if text in line]):
        assert time.monotonic() < deadline, f"no {text!r} within {timeout} s:\n{proc.output()}"
        time.sleep(0.05)
    return found[0]


def _stamp(msg) -> int:
    """A message's header stamp [ns]."""
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_a_run_watched_live(ros_process, ros_node, ros_env, tmp_path):
    from cdpr_reconfig_interfaces.msg import WinchStates
    from std_msgs.msg import String

    from cdpr_reconfig_ros.nodes.qos import LATCHED, STATE

    params = tmp_path / "nodes.yaml"
    params.write_text(PARAMS)
    bringup = ros_process(
        [CLI, "bringup", "--params", str(params), "--live", "0"],
        ready="bringup: planner_node and winch_sim_node ready",
        timeout_sec=60,
    )
    url = re.search(r"ws://[\d.]+:\d+", _line(bringup, "live: serving ws://", 30))[0]

    watcher = FoxgloveClient(url)
    assert watcher.subprotocol in ("foxglove.sdk.v1", "foxglove.websocket.v1")
    watcher.wait_for(lambda: {WINCH_STATES, MARKERS, STATUS, PLAN, ROBOT} <= set(watcher.topics()), 30, "channels")
    assert not any("/_action/" in t for t in watcher.topics())
    from cdpr_reconfig_ros.bag.definitions import full_text

    states = watcher.topics()[WINCH_STATES]
    assert (states["encoding"], states["schemaEncoding"]) == ("cdr", "ros2msg")
    assert states["schemaName"] == "cdpr_reconfig_interfaces/msg/WinchStates"
    assert states["schema"] == full_text("cdpr_reconfig_interfaces/msg/WinchStates")  # what a bag embeds
    watcher.subscribe(WINCH_STATES, MARKERS, STATUS)

    slow = FoxgloveClient(url)  # subscribes, then never reads again
    slow.wait_for(lambda: {WINCH_STATES, MARKERS} <= set(slow.topics()), 30, "the channels")
    slow.subscribe(WINCH_STATES, MARKERS)
    vanished = FoxgloveClient(url)  # subscribes, then its socket is gone without a goodbye
    vanished.wait_for(lambda: WINCH_STATES in vanished.topics(), 30, "the channels")
    vanished.subscribe(WINCH_STATES)
    vanished.pump(0.3)
    vanished.ws.socket.close()

    goal = cfg.format_cables(C_FIN)
    answered = cli(ros_env, "request", "--goal", goal, "--goal-position", "4.05,2,1.83", "--max-cables", "12")
    assert answered.returncode == 0, answered.stdout + answered.stderr
    node, executor = ros_node("live_test_publisher")  # a topic that appears later is advertised then
    node.create_publisher(String, LATER, LATCHED).publish(String(data="later"))
    published = []  # the winch states' stamps as a DDS subscriber sees them, beside the relay
    node.create_subscription(WinchStates, WINCH_STATES, lambda m: published.append(_stamp(m)), STATE)
    stop = threading.Event()
    spinner = threading.Thread(target=lambda: [executor.spin_once(timeout_sec=0.1) for _ in iter(stop.is_set, True)])
    spinner.start()
    watcher.wait_for(lambda: LATER in watcher.topics(), 30, "the channel of a topic that appeared later")
    assert watcher.topics()[LATER]["schemaName"] == "std_msgs/msg/String"
    started = len(watcher.received(WINCH_STATES))
    executed = subprocess.Popen(
        [CLI, "execute", "--json"], env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    watcher.wait_for(lambda: executed.poll() is not None, 120, "the end of the execution")
    assert executed.returncode == 0, executed.communicate()
    watcher.pump(1.0)
    stop.set()
    spinner.join(10)

    during = [watcher.decode(m) for m in watcher.received(WINCH_STATES)[started:]]
    relayed = [_stamp(m) for m in during]
    assert len(during) > 100 and relayed == sorted(relayed)
    seen = [t for t in published if relayed[0] <= t <= relayed[-1]]
    assert len(seen) > 100 and set(seen) <= set(relayed)  # with a slow client attached the relay lost none
    last = during[-1]
    assert len(last.winches) == 12
    attached = {(w.connection.frame_anchor, w.connection.platform_anchor) for w in last.winches if w.attached}
    assert attached == set(C_FIN) and all(w.tension > 0 for w in last.winches if w.attached)
    markers = watcher.decode(watcher.received(MARKERS)[-1])
    cables = next(m for m in markers.markers if m.ns == "cables")
    assert len(cables.points) == 2 * len(C_FIN) and len(cables.colors) == len(cables.points)
    assert markers.markers[0].header.frame_id == "world"
    statuses = [watcher.decode(m) for m in watcher.received(STATUS)]
    assert ExecutionState.EXECUTING in {s.state for s in statuses} and statuses[-1].state == ExecutionState.DONE

    late = FoxgloveClient(url)  # after the run: gets the latched plan, status and robot description
    late.wait_for(lambda: {PLAN, STATUS, ROBOT} <= set(late.topics()), 30, "the latched channels")
    late.subscribe(PLAN, STATUS, ROBOT)
    late.wait_for(lambda: all(late.received(t) for t in (PLAN, STATUS, ROBOT)), 10, "the latched messages")
    plan = late.decode(late.received(PLAN)[-1])
    assert plan.success and len(plan.steps) == 18 and plan.plan_id == statuses[-1].plan_id
    assert late.decode(late.received(STATUS)[-1]).state == ExecutionState.DONE
    assert "copacabana" in late.decode(late.received(ROBOT)[-1]).data

    decoded = {WINCH_STATES: last, MARKERS: markers, STATUS: statuses[-1], PLAN: plan}
    for path in _layout_paths(json.loads(LAYOUT.read_text())):
        topic, rest = re.match(r"(/[\w/]+)(.*)", path).groups()
        assert _resolve(decoded[topic], rest) is not None, path

    slow.close()
    watcher.close()
    late.close()
    bringup.popen.send_signal(2)  # Ctrl-C
    assert bringup.wait(30) == 0, bringup.output()
    summary = _line(bringup, "live: relayed", 10)
    assert "; 0 dropped (relay queue full)" in summary, summary
