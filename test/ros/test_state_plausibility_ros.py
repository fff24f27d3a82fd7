"""planner_node under implausible winch states, over real DDS (the node in its own process, the
states from a test publisher at 50 Hz): a stamp an hour ahead or behind, stamp 0, frame ``map``,
stamps going backwards, and two consistent states 0.25 m apart taking turns on one publisher are
rejected naming the field; requests answer ERROR_INVALID_STATE with the reason, the estimate is
never published with a rejected state's stamp (nor at the other source's pose), the log line
counts the rejections per kind, and the good states are planned from again afterwards."""

import re
import time

import numpy as np
import pytest
from physics_cases import C_INIT, R_INIT, reference_robot
from ros_cells import PLANNER, goal_request
from state_readings import readings
from winch_state_messages import states_msg

rclpy = pytest.importorskip("rclpy")
from cdpr_reconfig_interfaces.msg import WinchStates  # noqa: E402
from cdpr_reconfig_interfaces.srv import PlanReconfiguration  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402

from cdpr_reconfig_ros import names  # noqa: E402
from cdpr_reconfig_ros.nodes.qos import SERVICE, STATE  # noqa: E402
from cdpr_reconfig_ros.operation.state_intake import Limits  # noqa: E402
from cdpr_reconfig_ros.vocabulary import ErrorCode  # noqa: E402

PERIOD = 0.02  # s between the test publisher's ticks (50 Hz)
HOUR = 3600 * 10**9  # ns
HERE = goal_request(C_INIT)  # the current set at the current pose: a cheap good request
OTHER = (0.25, 0.0, 0.0)  # m: the second source's platform, from r_init (the smallest cable change)


class Bench:
    """The test publisher of winch states and the planner's client, spun on this thread; records
    the stamps [ns] of the states that must be rejected and every estimate (stamp -> position)."""

    def __init__(self, ros_node):
        self.cell, _ = ros_node("plausibility_cell")
        self.pub = self.cell.create_publisher(WinchStates, names.absolute(names.WINCH_STATES), STATE)
        self.node, self.executor = ros_node("plausibility_operator")
        self.client = self.node.create_client(
            PlanReconfiguration, names.absolute(names.PLAN_RECONFIGURATION), qos_profile=SERVICE
        )
        self.estimated: dict[int, tuple[float, float, float]] = {}
        self.node.create_subscription(PoseStamped, names.absolute(names.ESTIMATED_POSE), self._on_pose, 1000)
        self.bad: set[int] = set()
        self.good: set[int] = set()

    def _on_pose(self, msg):
        p = msg.pose.position
        self.estimated[msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec] = (p.x, p.y, p.z)

    def play(self, ticks: int, make) -> None:
        """``ticks`` ticks of PERIOD; each publishes ``make(now_ns)``: (readings, stamp, frame, bad) tuples."""
        for _ in range(ticks):
            deadline = time.monotonic() + PERIOD
            for r, stamp, frame, bad in make(self.cell.get_clock().now().nanoseconds):
                self.pub.publish(states_msg(r, stamp, frame))
                (self.bad if bad else self.good).add(stamp)
            while (left := deadline - time.monotonic()) > 0:
                self.executor.spin_once(timeout_sec=left)

    def taken(self, feed, timeout=30.0) -> None:
        """Play ``feed`` until the planner estimated one of this bench's good states (the
        publisher is matched: states published before are lost)."""
        deadline = time.monotonic() + timeout
        while not self.good & set(self.estimated):
            assert time.monotonic() < deadline, "no estimate of this bench's states"
            self.play(5, feed)

    def ask(self, service_caller):
        return service_caller(self.executor, self.client, HERE, call_timeout_sec=30.0, attempts=2)

    def until(self, service_caller, code, pattern="", feed=None, timeout=30.0):
        """Ask (playing ``feed`` for 5 ticks between the calls) until the answer has ``code`` and
        its message matches ``pattern`` (re.search); the last answer."""
        deadline = time.monotonic() + timeout
        while True:
            if feed is not None:
                self.play(5, feed)
            reply = self.ask(service_caller)
            if (reply.error_code == code and re.search(pattern, reply.message)) or time.monotonic() > deadline:
                return reply
            if feed is None:
                self.executor.spin_once(timeout_sec=0.05)


@pytest.fixture(scope="module")
def planner():
    from conftest import running

    with running(PLANNER, "planner_node ready", 30) as proc:
        yield proc


def cases(robot):
    """(label, the bad phase's messages per tick, a pattern of the answer's reason, its kind)."""
    good, other = readings(robot), readings(robot, C_INIT, np.add(R_INIT, OTHER))
    changes = np.abs(np.subtract(other["lengths"], good["lengths"]))
    lim = Limits()
    i = next(k for k, c in enumerate(changes) if c > lim.max_cable_speed * PERIOD + lim.cable_length_slack)
    a, b = C_INIT[i]
    hour = r"header\.stamp: 3[56]\d\d\.\d{3} s "  # an hour less or more the delivery time
    return [
        (
            "an hour ahead",
            lambda now: [(good, now + HOUR, "world", True)],
            hour + r"ahead of the planner's clock \(max_stamp_lead 0\.5 s\)",
            "header.stamp",
        ),
        (
            "an hour behind",
            lambda now: [(good, now - HOUR, "world", True)],
            hour + r"behind the planner's clock \(max_stamp_age 1 s\)",
            "header.stamp",
        ),
        ("stamp 0", lambda now: [(good, 0, "world", True)], r"header\.stamp: is 0 \(unset\)", "header.stamp"),
        (
            "frame map",
            lambda now: [(good, now, "map", True)],
            re.escape("header.frame_id: 'map' is not the robot's frame 'world'"),
            "header.frame_id",
        ),
        (
            "backwards",
            lambda now: [(good, now, "world", False), (good, now - 300 * 10**6, "world", True)],
            re.escape("header.stamp: 0.300 s before the last accepted state's: the stamps go backwards"),
            "header.stamp",
        ),
        (
            "two sources",
            lambda now: [(good, now, "world", False), (other, now + round(PERIOD * 1e9), "world", True)],
            re.escape(
                f"winches[{i}].cable_length: winch {i + 1} ({a}:{b}) changed by {changes[i]:.4g} m in 0.020 s "
                "since the last accepted state"
            ),
            "winches[].cable_length",
        ),
    ]


LABELS = [c[0] for c in cases(reference_robot())]


@pytest.mark.parametrize("label", LABELS)
def test_an_implausible_state_is_rejected_and_never_estimated(planner, ros_node, service_caller, label):
    robot = reference_robot()
    _, bad, pattern, kind = next(c for c in cases(robot) if c[0] == label)
    good = readings(robot)

    def healthy(now):
        return [(good, now, "world", False)]

    bench = Bench(ros_node)
    bench.taken(healthy)
    first = bench.until(service_caller, ErrorCode.NONE, feed=healthy)
    assert first.success, first.message
    bench.play(25, bad)  # half a second; the last message published is a bad one
    reply = bench.until(service_caller, ErrorCode.INVALID_STATE, pattern, timeout=10.0)
    assert reply.error_code == ErrorCode.INVALID_STATE and not reply.success, (label, reply.message)
    assert re.match(
        r"the last winch-state message \(\d+\.\d\d s ago, \d+ rejected in a row\) was rejected: ", reply.message
    )
    assert re.search(pattern, reply.message), reply.message
    assert reply.plan.plan_id == "" and not reply.plan.steps
    back = bench.until(service_caller, ErrorCode.NONE, feed=healthy)  # good states are taken again
    assert back.success, (label, back.message)
    start = back.plan.steps[0].pose.position
    assert np.allclose([start.x, start.y, start.z], R_INIT, atol=1e-6)  # planned from the good state
    for _ in range(10):
        bench.executor.spin_once(timeout_sec=0.02)
    assert bench.estimated and not bench.bad & set(bench.estimated), f"an estimate carries a rejected stamp ({label})"
    assert all(np.allclose(p, R_INIT, atol=1e-6) for p in bench.estimated.values()), "an estimate of the other state"
    assert planner.popen.poll() is None and "Traceback" not in planner.output()
    if label in ("frame map", "two sources"):  # the only case of its kind: its first rejection is logged
        line = next(
            x for x in planner.lines if "winch state rejected, the last good one is kept" in x and re.search(pattern, x)
        )
        assert "[rejected so far: " in line and f"{kind} 1" in line, line
