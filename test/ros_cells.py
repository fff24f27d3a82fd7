"""The cell's node processes and the test nodes that talk to them over DDS, shared by the ROS
tests (``test/ros``): the command lines of planner_node and winch_sim_node, a planner client that
records the topics (``Operator``), a simulation observer (``Observer``) with the action calls, the
plan messages as planner_node publishes them and back in the JSON form of :mod:`plan_checks`."""

import shutil
import sys
import time
from pathlib import Path

import numpy as np
from cdpr_reconfig_interfaces.action import ExecuteReconfiguration
from cdpr_reconfig_interfaces.msg import CableConnection, ExecutionStatus, ReconfigurationPlan, WinchStates
from cdpr_reconfig_interfaces.srv import PlanReconfiguration
from geometry_msgs.msg import PoseStamped
from rclpy.action import ActionClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from cdpr_reconfig_ros import names
from cdpr_reconfig_ros.nodes import conversions as conv
from cdpr_reconfig_ros.nodes.qos import FEEDBACK, LATCHED
from cdpr_reconfig_ros.vocabulary import Action, Classification

BIN = Path(sys.executable).parent
SIM = [str(BIN / "winch_sim_node"), "--ros-args", "-p", "ramp_time:=0.2", "-p", "move_speed:=2.0"]  # 10 ticks a ramp
PLANNER = [str(BIN / "planner_node")]
R = PlanReconfiguration.Response
#: Every status since the start (transient local, deep).
ALL = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


# -- planner_node and its client -------------------------------------------------------------------
def goal_request(cables, position=None, orientation=(0.0, 0.0, 0.0, 1.0), max_cables=12, auto_pose=False):
    """A PlanReconfiguration request for ``cables`` (at ``position`` [m] and ``orientation`` if given)."""
    req = PlanReconfiguration.Request(
        goal_configuration=[CableConnection(frame_anchor=a, platform_anchor=b) for a, b in cables],
        use_goal_pose=position is not None,
        max_cables=max_cables,
        auto_pose=auto_pose,
    )
    if position is not None:
        p, q = req.goal_pose.position, req.goal_pose.orientation
        p.x, p.y, p.z = (float(v) for v in position)
        q.x, q.y, q.z, q.w = (float(v) for v in orientation)
    return req


class Operator:
    """A test node: the service client plus what it sees on the topics."""

    def __init__(self, ros_node, name):
        self.node, self.executor = ros_node(name)
        self.client = self.node.create_client(PlanReconfiguration, names.absolute(names.PLAN_RECONFIGURATION))
        self.plans, self.statuses, self.descriptions = [], [], []
        self.estimated, self.truth = {}, {}
        self.node.create_subscription(
            ReconfigurationPlan, names.absolute(names.RECONFIGURATION_PLAN), self.plans.append, LATCHED
        )
        self.node.create_subscription(
            ExecutionStatus, names.absolute(names.EXECUTION_STATUS), self.statuses.append, ALL
        )
        self.node.create_subscription(
            String, names.absolute(names.ROBOT_DESCRIPTION), self.descriptions.append, LATCHED
        )
        for topic, store in (
            (names.absolute(names.ESTIMATED_POSE), self.estimated),
            (names.absolute(names.PLATFORM_POSE), self.truth),
        ):
            self.node.create_subscription(PoseStamped, topic, lambda m, s=store: s.__setitem__(stamp(m), m), 1000)

    def call(self, service_caller, request, timeout=30.0):
        return service_caller(self.executor, self.client, request, call_timeout_sec=timeout, attempts=2)

    def spin_until(self, predicate, timeout_sec, what):
        deadline = time.monotonic() + timeout_sec
        while not predicate():
            assert time.monotonic() < deadline, f"timed out waiting for {what}"
            self.executor.spin_once(timeout_sec=0.05)

    def wait_done(self, since: int):
        """The status that ends the first execution started after ``statuses[since]``."""
        ended = (
            ExecutionStatus.STATE_DONE,
            ExecutionStatus.STATE_REFUSED,
            ExecutionStatus.STATE_FAULT,
            ExecutionStatus.STATE_HOLDING,
        )

        def end():
            started = next(
                (
                    i
                    for i in range(since, len(self.statuses))
                    if self.statuses[i].state == ExecutionStatus.STATE_EXECUTING
                ),
                None,
            )
            return None if started is None else next((s for s in self.statuses[started:] if s.state in ended), None)

        self.spin_until(lambda: end() is not None, 60, "the execution to end")
        return end()


def stamp(msg):
    """A message's header stamp as (sec, nanosec), which sorts in time."""
    return msg.header.stamp.sec, msg.header.stamp.nanosec


def plan_dict(msg: ReconfigurationPlan) -> dict:
    """The JSON form of a plan message, for the planner tests' independent verifier."""
    steps, pose = [], None
    for s in msg.steps:
        action = Action(s.action).label
        position = [s.pose.position.x, s.pose.position.y, s.pose.position.z]
        samples = 0
        if action == "move":
            samples = int(np.ceil(np.linalg.norm(np.subtract(position, pose)) / 0.01)) + 1
        pose = position
        steps.append(
            {
                "action": action,
                "cable": None if action in ("start", "move") else [s.cable.frame_anchor, s.cable.platform_anchor],
                "position": position,
                "orientation": [s.pose.orientation.x, s.pose.orientation.y, s.pose.orientation.z, s.pose.orientation.w],
                "configuration": [list(c) for c in conv.cables_of(s.configuration)],
                "tensions": list(s.tensions),
                "classification": Classification(s.classification).label,
                "path_checked": s.path_checked,
                "path_samples": samples,
            }
        )
    return {"success": msg.success, "message": msg.message, "steps": steps}


# -- winch_sim_node alone (the drill override: no planner vouches for the tests' plans) --------------
NODE = str(Path(sys.executable).with_name("winch_sim_node"))
# No planner runs beside these simulations: the drill override lets them execute the tests' own
# plans (robot_name is still checked); test/ros/test_supervision.py runs the cell without it.
FAST = [
    "--ros-args", "-p", "ramp_time:=0.05", "-p", "move_speed:=2.0", "-p", "rate:=50.0",
    "-p", "drill_accept_unverified_plans:=true",
]  # fmt: skip


def start_sim(ros_process, *extra):
    assert shutil.which(NODE), f"console script {NODE} missing (run make venv)"
    return ros_process([NODE, *FAST, *extra], ready="winch_sim_node ready", timeout_sec=30)


class Observer:
    """A test node collecting /cdpr/execution_status and /cdpr/winch_states."""

    def __init__(self, ros_node, name):
        self.node, self.executor = ros_node(name)
        self.statuses, self.states = [], []
        self.node.create_subscription(
            ExecutionStatus, names.absolute(names.EXECUTION_STATUS), self.statuses.append, ALL
        )
        self.node.create_subscription(WinchStates, names.absolute(names.WINCH_STATES), self.states.append, 50)

    def spin_until(self, predicate, timeout_sec, what):
        deadline = time.monotonic() + timeout_sec
        while not predicate():
            assert time.monotonic() < deadline, f"timed out waiting for {what}; last status: " + (
                self.statuses[-1].message if self.statuses else "none"
            )
            self.executor.spin_once(timeout_sec=0.05)

    def final_state(self, timeout_sec=60.0):
        end = {
            ExecutionStatus.STATE_DONE,
            ExecutionStatus.STATE_REFUSED,
            ExecutionStatus.STATE_HOLDING,
            ExecutionStatus.STATE_FAULT,
            ExecutionStatus.STATE_IDLE,
        }
        self.spin_until(
            lambda: self.statuses and self.statuses[-1].state in end and self.statuses[-1].step_count,
            timeout_sec,
            "the execution to end",
        )
        return self.statuses[-1]

    def attached(self):
        return {
            (w.connection.frame_anchor, w.connection.platform_anchor) for w in self.states[-1].winches if w.attached
        }


def plan_with_id(plan, plan_id, node):
    """The plan message as planner_node publishes it: stamped now, with its id."""
    msg = conv.plan_msg(plan, "copacabana", "world", node.get_clock().now().to_msg())
    msg.plan_id = plan_id
    return msg


def send_goal(obs, plan_steps_msg, feedback, timeout_sec=60.0):
    client = ActionClient(
        obs.node,
        ExecuteReconfiguration,
        names.absolute(names.EXECUTE_RECONFIGURATION),
        feedback_sub_qos_profile=FEEDBACK,
    )
    assert client.wait_for_server(timeout_sec=60)
    future = client.send_goal_async(ExecuteReconfiguration.Goal(plan=plan_steps_msg), feedback_callback=feedback)
    obs.spin_until(future.done, 60, "goal acceptance")
    handle = future.result()
    assert handle.accepted
    return client, handle


def wait_result(obs, handle, timeout_sec=60.0):
    future = handle.get_result_async()
    obs.spin_until(future.done, timeout_sec, "the action result")
    return future.result()
