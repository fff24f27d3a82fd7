"""Motion only when asked (issue 15, cell side), over real DDS with every node in its own process:
a restarted winch_sim_node does not execute the latched plan of the earlier run, a plan id is
executed at most once (topic or action), a plan without an id is not auto-executed, bad plan
messages are refused with the field named and the node keeps serving, a second winch_sim_node
(and a second bringup) in the domain refuses to start naming the first, replay refuses while live
nodes are up (``--force``, ``--namespace``), SIGTERM during an execution exits 0 within seconds.
The library and in-process parts are in ``test_motion_guards.py``."""

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from physics_cases import C_FIN, C_INIT

from cdpr_reconfig_ros import names

rclpy = pytest.importorskip("rclpy")
from cdpr_reconfig_interfaces.msg import ExecutionStatus, ReconfigurationPlan  # noqa: E402
from ros_cells import Observer, plan_with_id, send_goal, start_sim, wait_result  # noqa: E402

from cdpr_reconfig_ros.nodes import conversions as conv  # noqa: E402
from cdpr_reconfig_ros.nodes.qos import LATCHED  # noqa: E402

BIN = Path(sys.executable).parent
CLI = str(BIN / "cdpr-reconfig")
PLAN_TOPIC = names.absolute(names.RECONFIGURATION_PLAN)
SIM_FQN = names.absolute(names.WINCH_SIM_NODE)
CELL_NODES = (names.PLANNER_NODE, names.WINCH_SIM_NODE)
WAIT = 5.0  # s: single_instance_wait where a test needs the refusal at start (discovery took up to 3 s here)


def wait_line(proc, text, timeout_sec=20.0, since=0):
    """The first output line of ``proc`` from line ``since`` on (read so far or later) containing ``text``."""
    deadline = time.monotonic() + timeout_sec
    while True:
        found = next((line for line in proc.lines[since:] if text in line), None)
        if found is not None:
            return found
        assert time.monotonic() < deadline, f"no {text!r} within {timeout_sec} s:\n{proc.output()}"
        time.sleep(0.05)


def executing_since(obs, index):
    return [s for s in obs.statuses[index:] if s.state == ExecutionStatus.STATE_EXECUTING]


# -- restart, plan identity ---------------------------------------------------------------------------
def test_a_restarted_sim_does_not_execute_the_latched_plan_and_a_plan_id_runs_once(ros_node, ros_process, experiment_1):
    plan = experiment_1
    obs = Observer(ros_node, "restart_observer")
    pub = obs.node.create_publisher(ReconfigurationPlan, PLAN_TOPIC, LATCHED)
    first = start_sim(ros_process)
    pub.publish(plan_with_id(plan, "run-1", obs.node))  # made after the sim started: executed
    final = obs.final_state()
    assert final.state == ExecutionStatus.STATE_DONE and final.plan_id == "run-1", final.message
    first.stop()
    assert first.popen.returncode == 0, first.output()

    seen = len(obs.statuses)
    second = start_sim(ros_process)  # a new process; the plan "run-1" is still latched on the topic
    line = wait_line(second, "plan run-1 on /cdpr/reconfiguration_plan not auto-executed")
    assert "before this node started" in line and "execute_latched_on_start is false" in line
    obs.spin_until(lambda: "not auto-executed" in obs.statuses[-1].message, 10, "the restarted sim's idle status")
    assert obs.statuses[-1].state == ExecutionStatus.STATE_IDLE and obs.statuses[-1].plan_id == ""
    obs.spin_until(lambda: obs.states and obs.attached() == set(C_INIT), 10, "winch states of the new sim")

    pub.publish(plan_with_id(plan, "", obs.node))  # no identity: not auto-executed
    assert "no plan_id" in wait_line(second, "plan (without plan_id) on /cdpr/reconfiguration_plan not auto")
    assert not executing_since(obs, seen) and obs.attached() == set(C_INIT)

    goal = plan_with_id(plan, "run-1", obs.node)  # an operator asks for it: executed once
    _, handle = send_goal(obs, goal, lambda m: None)
    assert wait_result(obs, handle).result.success
    obs.spin_until(lambda: obs.statuses[-1].state == ExecutionStatus.STATE_DONE, 10, "done status")
    assert obs.statuses[-1].plan_id == "run-1"
    _, again = send_goal(obs, goal, lambda m: None)
    result = wait_result(obs, again, 20).result
    assert not result.success and "plan run-1 refused: this cell took it before" in result.message
    assert "at most once" in result.message and set(conv.cables_of(result.final_configuration)) == set(C_FIN)
    done_at = len(obs.statuses)
    pub.publish(plan_with_id(plan, "run-1", obs.node))  # the same id on the topic, freshly stamped
    assert "took it before" in wait_line(second, "plan run-1 on /cdpr/reconfiguration_plan not executed")
    assert not executing_since(obs, done_at) and second.popen.poll() is None


def test_bad_plan_messages_are_refused_naming_the_field_and_the_node_keeps_serving(ros_node, ros_process, experiment_1):
    plan = experiment_1
    sim = start_sim(ros_process)
    obs = Observer(ros_node, "bad_plan_client")

    def refused(mutate, plan_id):
        msg = plan_with_id(plan, plan_id, obs.node)
        mutate(msg)
        _, handle = send_goal(obs, msg, lambda m: None)
        result = wait_result(obs, handle, 20).result
        assert not result.success and result.final_state == ExecutionStatus.STATE_REFUSED
        return result.message

    def unknown_anchor(msg):
        msg.steps[1].cable.frame_anchor = 99

    def nan_tension(msg):
        msg.steps[2].tensions[0] = math.nan

    def short_tensions(msg):
        msg.steps[1].tensions = list(msg.steps[1].tensions)[:-1]

    def outside(msg):
        msg.steps[3].pose.position.z = 50.0

    assert "steps[1].cable: unknown frame anchor 99" in refused(unknown_anchor, "bad-1")
    assert "steps[2].tensions: must be finite" in refused(nan_tension, "bad-2")
    assert "steps[1].tensions" in refused(short_tensions, "bad-3")
    assert "steps[3].pose.position" in refused(outside, "bad-4")
    topic_plan = plan_with_id(plan, "bad-topic", obs.node)
    unknown_anchor(topic_plan)
    obs.node.create_publisher(ReconfigurationPlan, PLAN_TOPIC, LATCHED).publish(topic_plan)
    assert "unknown frame anchor 99" in wait_line(sim, "plan bad-topic on /cdpr/reconfiguration_plan not executed")
    assert not executing_since(obs, 0) and obs.attached() == set(C_INIT)
    _, handle = send_goal(obs, plan_with_id(plan, "good-1", obs.node), lambda m: None)  # still serving
    assert wait_result(obs, handle).result.success
    assert sim.popen.poll() is None and "Traceback" not in sim.output()


# -- one instance per name ------------------------------------------------------------------------------
REFUSED, ACCEPTED = "plans are refused while it is there", "left the graph; plans are accepted again"


def duplicate_watch(sim) -> str | None:
    """What ``sim`` last logged about another node of its name: REFUSED, ACCEPTED or None."""
    return next((w for line in reversed(sim.lines) for w in (REFUSED, ACCEPTED) if w in line), None)


def test_a_second_sim_in_the_domain_exits_2_naming_the_first(ros_node, ros_process, experiment_1):
    first = start_sim(ros_process)
    elsewhere = start_sim(ros_process, "-r", "__ns:=/other_cell")  # another namespace is another cell
    assert "/other_cell/winch_sim_node" in wait_line(elsewhere, "winch_sim_node ready")
    second = ros_process([str(BIN / "winch_sim_node"), "--ros-args", "-p", f"single_instance_wait:={WAIT}"])
    assert second.wait(30) == 2, second.output()
    assert f"start refused: another node {SIM_FQN} is running" in second.output()
    assert len([line for line in second.lines if line.strip()]) == 1, second.output()
    obs = Observer(ros_node, "single_instance_observer")
    seen = len(obs.states)
    obs.spin_until(lambda: len(obs.states) > seen + 10, 10, "the first sim still publishing")
    assert first.popen.poll() is None and elsewhere.popen.poll() is None

    # A node of the name that appears after the start (here one started with the check off: a
    # discovery slower than the check looks the same to the first) is seen on the graph later,
    # and the first refuses every plan while it is there. The first may have seen the second
    # during its start-up check: wait until it saw it leave (the message names no process).
    obs.spin_until(lambda: duplicate_watch(first) != REFUSED, 20, "the first seeing the second leave")
    mark = len(first.lines)
    unchecked = start_sim(ros_process, "-p", "single_instance_wait:=0.0")
    assert f"another node {SIM_FQN} is running" in wait_line(first, REFUSED, since=mark)
    _, handle = send_goal(obs, plan_with_id(experiment_1, "twice-1", obs.node), lambda m: None)
    wait_result(obs, handle, 20)  # each matched server takes the goal: the unchecked one runs it
    refusal = wait_line(first, "plan twice-1 refused", since=mark)
    domain = os.environ["ROS_DOMAIN_ID"]
    assert refusal.endswith(f"another node {SIM_FQN} is running in ROS_DOMAIN_ID {domain} (both would execute it)")
    mark = len(first.lines)
    unchecked.stop()
    assert unchecked.popen.returncode == 0, unchecked.output()
    wait_line(first, ACCEPTED, since=mark)
    first.stop()
    assert first.popen.returncode == 0, first.output()


def test_a_second_bringup_fails_and_the_first_keeps_running(ros_node, ros_process, ros_env, tmp_path):
    first = ros_process([CLI, "bringup"], ready="bringup: planner_node and winch_sim_node ready", timeout_sec=60)
    params = tmp_path / "nodes.yaml"
    params.write_text(
        "".join(f"/**/{node}:\n  ros__parameters:\n    single_instance_wait: {WAIT}\n" for node in CELL_NODES)
    )
    second = subprocess.run(
        [CLI, "bringup", "--params", str(params)],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=90,
        stdin=subprocess.DEVNULL,
    )
    assert second.returncode == 5, second.stdout + second.stderr
    refused = [n for n in CELL_NODES if f"{n} exited with code 2 before it was ready" in second.stdout]
    assert refused, second.stdout  # whichever of the two noticed its twin first
    assert f"another node {names.absolute(refused[0])} is running" in second.stdout
    assert "Traceback" not in second.stdout
    obs = Observer(ros_node, "bringup_observer")
    obs.spin_until(lambda: len(obs.states) > 10, 20, "the first bringup's winch states")
    assert first.popen.poll() is None
    first.popen.send_signal(signal.SIGTERM)
    assert first.wait(20) == 0, first.output()
    assert "exit codes planner_node 0, winch_sim_node 0" in first.output(), first.output()


# -- replay ---------------------------------------------------------------------------------------------
def recorded_bag(path, plan):
    """A bag of an earlier run (the package's own writer, real CDR): the plan "recorded-1", stamped then."""
    from rclpy.serialization import serialize_message

    from cdpr_reconfig_ros.bag.writer import BagWriter
    from cdpr_reconfig_ros.nodes.qos import profile_dict

    msg = conv.plan_msg(plan, "copacabana", "world")
    msg.plan_id, msg.header.stamp.sec = "recorded-1", 1_700_000_000
    writer = BagWriter(path)
    writer.add_topic(PLAN_TOPIC, "cdpr_reconfig_interfaces/msg/ReconfigurationPlan", [profile_dict(LATCHED)])
    writer.write(PLAN_TOPIC, serialize_message(msg), 1_700_000_000 * 10**9)
    writer.close()
    return path


def run_cli(ros_env, *args, timeout=60):
    return subprocess.run(
        [CLI, *args], env=ros_env, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL
    )


def test_replay_refuses_while_live_nodes_run_and_force_or_namespace_never_move_the_cell(
    ros_node, ros_process, ros_env, tmp_path, experiment_1
):
    bag = recorded_bag(tmp_path / "earlier_run", experiment_1)
    sim = start_sim(ros_process)
    obs = Observer(ros_node, "replay_observer")
    review = []
    obs.node.create_subscription(ReconfigurationPlan, "/review/reconfiguration_plan", review.append, LATCHED)

    refused = run_cli(ros_env, "replay", str(bag))
    assert refused.returncode == 3, refused.stdout + refused.stderr
    assert "replay: refused" in refused.stdout and SIM_FQN in refused.stdout and "--force" in refused.stdout
    assert "recorded-1" not in sim.output()

    aside = run_cli(ros_env, "replay", str(bag), "--namespace", "/review", "--delay", "3", "--json")
    assert aside.returncode == 0, aside.stdout + aside.stderr
    assert "publishing /cdpr/reconfiguration_plan as /review/reconfiguration_plan" in aside.stdout
    obs.spin_until(lambda: review, 10, "the plan under /review")
    assert review[-1].plan_id == "recorded-1" and "recorded-1" not in sim.output()

    bad = run_cli(ros_env, "replay", str(bag), "--namespace", "review")
    assert bad.returncode == 2 and "--namespace" in bad.stderr

    forced = run_cli(ros_env, "replay", str(bag), "--force", "--delay", "3")
    assert forced.returncode == 0, forced.stdout + forced.stderr
    assert "--force: publishing although" in forced.stdout and SIM_FQN in forced.stdout
    line = wait_line(sim, "plan recorded-1 on /cdpr/reconfiguration_plan not auto-executed")
    assert "before this node started" in line  # the recorded plan is old: the live cell holds
    assert not executing_since(obs, 0) and obs.attached() == set(C_INIT) and sim.popen.poll() is None


# -- signals ----------------------------------------------------------------------------------------------
def test_sigterm_during_an_execution_exits_0_within_seconds(ros_node, ros_process, experiment_1):
    sim = start_sim(ros_process, "-p", "ramp_time:=2.0")
    obs = Observer(ros_node, "sigterm_client")
    feedback = []
    send_goal(obs, plan_with_id(experiment_1, "long-1", obs.node), lambda m: feedback.append(m.feedback))
    obs.spin_until(lambda: any(f.step_complete and f.step_index >= 1 for f in feedback), 30, "step 1 done")
    started = time.monotonic()
    sim.popen.send_signal(signal.SIGTERM)
    assert sim.wait(15) == 0, sim.output()
    assert time.monotonic() - started < 5.0
    assert "Traceback" not in sim.output()
