"""Supervision of motion over DDS, planner_node and winch_sim_node in their own processes: an
``execute`` that gives up cancels its goal, a goal whose client is gone holds at the end of its
step (dead-man), a stalled control loop holds in place and does not resume by itself, SIGTERM
holds the execution in place and publishes its final status, and the cell runs only the plans its
planner issued (replayed, foreign, altered, hand-made, stale plans and plans nobody vouches for are
refused naming the rule)."""

from __future__ import annotations

import os
import re
import signal
import sys
import time
from functools import partial
from pathlib import Path

import pytest
from conftest import run_cli
from physics_cases import C_FIN, C_INIT, R_FIN, R_INIT, reference_robot

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros import names

pytest.importorskip("rclpy")
from cdpr_reconfig_interfaces.action import ExecuteReconfiguration  # noqa: E402
from cdpr_reconfig_interfaces.msg import ExecutionStatus, ReconfigurationPlan  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402

from cdpr_reconfig_ros.kinematics import Pose  # noqa: E402
from cdpr_reconfig_ros.nodes import conversions as conv  # noqa: E402
from cdpr_reconfig_ros.nodes.qos import FEEDBACK, LATCHED, STATUS  # noqa: E402
from cdpr_reconfig_ros.planning.planner import plan  # noqa: E402

BIN = Path(sys.executable).parent
CLI = str(BIN / "cdpr-reconfig")
PLAN_MAX_AGE = 8.0  # s
PARAMS = f"""\
/**/planner_node:
  ros__parameters:
    state_timeout: 2.0
/**/winch_sim_node:
  ros__parameters:
    auto_execute: false
    ramp_time: 1.0
    move_speed: 0.5
    watchdog_timeout: 1.0
    plan_max_age: {PLAN_MAX_AGE}
"""
GOAL = ["--goal", cfg.format_cables(C_FIN), "--goal-position", "4.05,2,1.83", "--max-cables", "12"]
HOLDING, IDLE, EXECUTING = ExecutionStatus.STATE_HOLDING, ExecutionStatus.STATE_IDLE, ExecutionStatus.STATE_EXECUTING
LAST = 17  # experiment 1: 17 steps after START


cli = partial(run_cli, timeout=120)


@pytest.fixture
def params(tmp_path):
    path = tmp_path / "nodes.yaml"
    path.write_text(PARAMS)
    return path


def start(ros_process, params, name):
    return ros_process(
        [str(BIN / name), "--ros-args", "--params-file", str(params)], ready=f"{name} ready", timeout_sec=60
    )


class Watch:
    """A test node that keeps every execution status and plan, and can send goals."""

    def __init__(self, ros_node, name):
        self.node, self.executor = ros_node(name)
        self.statuses: list[ExecutionStatus] = []
        self.plans: list[ReconfigurationPlan] = []
        self.node.create_subscription(
            ExecutionStatus, names.absolute(names.EXECUTION_STATUS), self.statuses.append, STATUS
        )
        self.node.create_subscription(
            ReconfigurationPlan, names.absolute(names.RECONFIGURATION_PLAN), self.plans.append, LATCHED
        )
        self._client: ActionClient | None = None  # made when first used: a client of its own watches a goal

    @property
    def client(self) -> ActionClient:
        if self._client is None:
            action = names.absolute(names.EXECUTE_RECONFIGURATION)
            self._client = ActionClient(self.node, ExecuteReconfiguration, action, feedback_sub_qos_profile=FEEDBACK)
        return self._client

    def spin_until(self, predicate, timeout_sec, what):
        deadline = time.monotonic() + timeout_sec
        while not predicate():
            assert time.monotonic() < deadline, f"timed out waiting for {what}"
            self.executor.spin_once(timeout_sec=0.05)

    def status(self, predicate, timeout_sec, what) -> ExecutionStatus:
        """The first status from now on for which ``predicate`` holds."""
        since = len(self.statuses)
        self.spin_until(lambda: any(predicate(s) for s in self.statuses[since:]), timeout_sec, what)
        return next(s for s in self.statuses[since:] if predicate(s))

    def new_plan(self, ros_env) -> ReconfigurationPlan:
        """Ask the planner (the command line) for experiment 1's plan from the current state."""
        seen = len(self.plans)
        done = cli(ros_env, "request", *GOAL)
        assert done.returncode == 0, done.stderr
        self.spin_until(lambda: len(self.plans) > seen, 30, "the plan on the topic")
        return self.plans[-1]

    def send(self, plan_msg):
        """Send a goal; its handle once accepted."""
        self.spin_until(self.client.server_is_ready, 30, "the action server")
        sent = self.client.send_goal_async(ExecuteReconfiguration.Goal(plan=plan_msg))
        self.spin_until(sent.done, 30, "the goal response")
        handle = sent.result()
        assert handle.accepted
        return handle

    def result(self, plan_msg, timeout_sec=30):
        result = self.send(plan_msg).get_result_async()
        self.spin_until(result.done, timeout_sec, "the result")
        return result.result().result


def executing(step_index: int, progress: float = 0.0):
    return lambda s: s.state == EXECUTING and s.step_index >= step_index and s.step_progress >= progress


def at_rest(plan_msg: ReconfigurationPlan):
    return lambda s: s.plan_id == plan_msg.plan_id and s.state != EXECUTING


def stopped_after(message: str) -> int:
    found = re.search(r"(?:after|before|in) step (\d+)", message)
    assert found, message
    return int(found[1])


# ------------------------------------------------------------------ no motion without a watcher
def test_an_execute_that_gives_up_cancels_its_goal(ros_process, ros_node, ros_env, params):
    start(ros_process, params, names.PLANNER_NODE)
    start(ros_process, params, names.WINCH_SIM_NODE)
    watch = Watch(ros_node, "give_up_watch")
    issued = watch.new_plan(ros_env)
    gave_up = cli(ros_env, "execute", "--timeout", "3")
    assert gave_up.returncode == 4, gave_up.stderr
    assert "no execution result within the timeout" in gave_up.stderr, gave_up.stderr
    assert "the goal was cancelled: the cell stops at the end of the current step" in gave_up.stderr
    final = watch.status(at_rest(issued), 30, "the cancelled execution at rest")
    assert final.state == IDLE and "cancelled after step" in final.message, final.message
    assert stopped_after(final.message) <= 5, final.message  # 3 s of 1 s ramps, the running one (+1 slack)


def test_a_goal_whose_client_is_gone_holds_at_the_end_of_its_step(ros_process, ros_node, ros_env, params):
    start(ros_process, params, names.PLANNER_NODE)
    sim = start(ros_process, params, names.WINCH_SIM_NODE)
    watch = Watch(ros_node, "deadman_watch")
    issued = watch.new_plan(ros_env)
    node, executor = ros_node("deadman_client")
    client = ActionClient(node, ExecuteReconfiguration, names.absolute(names.EXECUTE_RECONFIGURATION))
    deadline = time.monotonic() + 30
    while not client.server_is_ready():
        assert time.monotonic() < deadline
        executor.spin_once(timeout_sec=0.05)
    sent = client.send_goal_async(ExecuteReconfiguration.Goal(plan=issued))
    while not sent.done():
        assert time.monotonic() < deadline
        executor.spin_once(timeout_sec=0.05)
    assert sent.result().accepted
    watch.status(executing(1, 0.2), 30, "step 1 under way")
    client.destroy()  # the client goes away without a cancel (as a crashed operator tool's does)
    gone = time.monotonic() + 1.0
    while time.monotonic() < gone:  # rclpy destroys an entity once its executor has let go of it
        executor.spin_once(timeout_sec=0.05)
    held = watch.status(at_rest(issued), 30, "the execution at rest")
    assert held.state == HOLDING and "the goal's client is gone (dead-man)" in held.message, sim.output()
    assert stopped_after(held.message) <= 4, held.message  # at the end of the step it was in (+slack)
    last = stopped_after(held.message) - (" before step " in held.message)  # the last step done
    expected = cfg.as_set(conv.cables_of(issued.steps[last].configuration))
    assert cfg.as_set(conv.cables_of(held.configuration)) == expected, (held.message, held.steps_completed)


# ------------------------------------------------------------------ the control loop's watchdog
def test_a_stalled_control_loop_holds_in_place_and_does_not_resume(ros_process, ros_node, ros_env, params):
    start(ros_process, params, names.PLANNER_NODE)
    sim = start(ros_process, params, names.WINCH_SIM_NODE)
    watch = Watch(ros_node, "stall_watch")
    issued = watch.new_plan(ros_env)
    result = watch.send(issued).get_result_async()  # a client of the test's: no patience of its own
    watch.status(executing(2, 0.2), 60, "step 2 under way")
    os.kill(sim.popen.pid, signal.SIGSTOP)
    time.sleep(2.0)  # the stall itself, longer than watchdog_timeout
    os.kill(sim.popen.pid, signal.SIGCONT)
    held = watch.status(at_rest(issued), 30, "the execution at rest")
    assert held.state == HOLDING and "missed its ticks" in held.message, held.message
    gap = float(re.search(r"missed its ticks for ([0-9.]+) s", held.message)[1])
    assert gap >= 1.9, held.message
    index = held.step_index
    watch.spin_until(result.done, 30, "the goal's result")
    assert not result.result().result.success and "missed its ticks" in result.result().result.message
    later = watch.status(lambda s: True, 10, "a later status")  # 2 Hz: the cell stays where it held
    assert later.state == HOLDING and later.step_index == index and later.steps_completed == held.steps_completed


# ------------------------------------------------------------------ a stop holds and says so
def test_sigterm_holds_the_execution_in_place_and_publishes_its_final_status(ros_process, ros_node, ros_env, params):
    start(ros_process, params, names.PLANNER_NODE)
    sim = start(ros_process, params, names.WINCH_SIM_NODE)
    watch = Watch(ros_node, "sigterm_watch")
    issued = watch.new_plan(ros_env)
    execute = ros_process([CLI, "execute", "--json"])
    watch.status(executing(1, 0.2), 60, "step 1 under way")
    sim.popen.send_signal(signal.SIGTERM)
    final = watch.status(at_rest(issued), 30, "the final status")
    assert final.state == HOLDING, final.message
    assert "winch_sim_node is stopping (SIGTERM received)" in final.message and "holding in place" in final.message
    assert sim.wait(15) == 0, sim.output()
    assert execute.wait(30) == 3, execute.output()  # a result, not "the server vanished"
    out = execute.output()
    assert "winch_sim_node is stopping" in out and "vanished" not in out and "Traceback" not in out


# ------------------------------------------------------------------ provenance of plans
def variant(msg: ReconfigurationPlan, **changes) -> ReconfigurationPlan:
    copy = ReconfigurationPlan()
    for name in msg.get_fields_and_field_types():
        setattr(copy, name, getattr(msg, name))
    for name, value in changes.items():
        setattr(copy, name, value)
    return copy


def test_the_cell_runs_only_what_its_planner_issued(ros_process, ros_node, ros_env, params):
    planner = start(ros_process, params, names.PLANNER_NODE)
    start(ros_process, params, names.WINCH_SIM_NODE)
    watch = Watch(ros_node, "provenance_watch")
    issued = watch.new_plan(ros_env)
    altered_steps = list(issued.steps)
    tensions = list(altered_steps[1].tensions)
    tensions[0] = float(tensions[0] + 1.0)
    first = altered_steps[1]
    altered_steps[1] = type(first)(**{n: getattr(first, n) for n in first.get_fields_and_field_types()})
    altered_steps[1].tensions = tensions
    cases = {
        "unknown": variant(issued, plan_id="0123456789abcdef"),  # hand-made, under an id never issued
        "altered": variant(issued, steps=altered_steps),
        "foreign": variant(issued, robot_name="otherbot"),
        "no_id": variant(issued, plan_id=""),
    }
    for rule, msg in cases.items():
        result = watch.result(msg)
        assert not result.success and f"provenance rule '{rule}'" in result.message, (rule, result.message)
    assert not any(s.state == EXECUTING for s in watch.statuses)

    old = watch.new_plan(ros_env)  # issued, then kept past plan_max_age
    aged = time.monotonic() + PLAN_MAX_AGE + 0.5
    watch.spin_until(lambda: time.monotonic() > aged, PLAN_MAX_AGE + 30, "the plan older than plan_max_age")
    result = watch.result(old)
    assert not result.success and "provenance rule 'stale'" in result.message, result.message

    fresh = watch.new_plan(ros_env)  # the plan as issued runs
    handle = watch.send(fresh)
    watch.status(executing(1), 30, "the issued plan executing")
    cancelled = handle.cancel_goal_async()
    watch.spin_until(cancelled.done, 30, "the cancel")
    watch.status(at_rest(fresh), 30, "the cancelled execution at rest")

    planner.popen.send_signal(signal.SIGTERM)  # nobody vouches for any plan
    assert planner.wait(30) == 0
    unseen = variant(fresh, plan_id="fedcba9876543210")
    deadline = time.monotonic() + 30  # until the planner has left the graph
    while True:
        result = watch.result(unseen)
        if "provenance rule 'unverified'" in result.message or time.monotonic() > deadline:
            break
    assert not result.success and "no planner serves /cdpr/verify_plan" in result.message, result.message

    start(ros_process, params, names.PLANNER_NODE)  # a new planner run knows none of the earlier plans
    result = watch.result(old)
    assert not result.success and "provenance rule 'unknown'" in result.message, result.message


def replay_bag(path: Path, robot_name: str) -> Path:
    """A recorded run's bag (the package's own writer, real CDR): its plan, stamped now."""
    from rclpy.serialization import serialize_message

    from cdpr_reconfig_ros.bag.writer import BagWriter
    from cdpr_reconfig_ros.nodes.qos import profile_dict

    robot = reference_robot()
    made = plan(robot, C_INIT, C_FIN, Pose.of(R_INIT), Pose.of(R_FIN), 12)
    now_ns = time.time_ns()
    stamp = type(ReconfigurationPlan().header.stamp)(sec=now_ns // 10**9, nanosec=now_ns % 10**9)
    msg = conv.plan_msg(made, robot_name, "world", stamp, "recorded-run-1")
    topic = names.absolute(names.RECONFIGURATION_PLAN)
    writer = BagWriter(path)
    writer.add_topic(topic, "cdpr_reconfig_interfaces/msg/ReconfigurationPlan", [profile_dict(LATCHED)])
    for k in range(2):  # two messages 0.5 s apart: a loop of the replay is no busy loop
        writer.write(topic, serialize_message(msg), now_ns + k * 500_000_000)
    writer.close()
    return path


@pytest.mark.parametrize(("robot_name", "rule"), [("copacabana", "unknown"), ("otherbot", "foreign")])
def test_a_replayed_plan_does_not_run_on_the_live_cell(
    ros_process, ros_node, ros_env, params, tmp_path, robot_name, rule
):
    start(ros_process, params, names.PLANNER_NODE)
    start(ros_process, params, names.WINCH_SIM_NODE)
    watch = Watch(ros_node, "replay_watch")
    bag = replay_bag(tmp_path / "earlier_run", robot_name)
    ros_process([CLI, "replay", str(bag), "--force", "--loop", "--delay", "0.5"], ready="--force: publishing")
    watch.spin_until(lambda: any(p.plan_id == "recorded-run-1" for p in watch.plans), 30, "the replayed plan")
    done = cli(ros_env, "execute", "--json")
    assert done.returncode == 3, done.stdout + done.stderr
    assert f"plan recorded-run-1 refused: provenance rule '{rule}'" in done.stdout, done.stdout
    assert not any(s.state == EXECUTING for s in watch.statuses)
