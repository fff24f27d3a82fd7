"""planner_node under bad input, over real DDS (the node in its own process, hand-made winch states
from a test publisher): every malformed state is rejected naming the field while the node keeps
serving, no estimated pose is non-finite or out of frame, a replay or a second publisher is
refused, a jammed winch is never planned through, waves of 50 concurrent calls from 5 clients for
3 s are all answered while the state intake never stalls, and SIGTERM during a long search exits 0 at once."""

import math
import threading
import time

import numpy as np
import pytest
from physics_cases import C_FIN, C_INIT, R_FIN, reference_robot
from ros_cells import PLANNER, goal_request
from state_readings import changed, readings
from winch_state_messages import states_msg

rclpy = pytest.importorskip("rclpy")
from cdpr_reconfig_interfaces.msg import ReconfigurationPlan, WinchStates  # noqa: E402
from cdpr_reconfig_interfaces.srv import PlanReconfiguration  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402

from cdpr_reconfig_ros import names  # noqa: E402
from cdpr_reconfig_ros.nodes.qos import LATCHED, SERVICE, STATE  # noqa: E402
from cdpr_reconfig_ros.vocabulary import ErrorCode, Fault  # noqa: E402

RATE = 20.0  # Hz of the test's winch states
QUEUE_DEPTH = 8
STATE_TIMEOUT = 2.0  # s, the planner's state_timeout here: under load its intake may not stall for half of it


class Cell:
    """A publisher of hand-made winch states at RATE on its own thread (node ``name``)."""

    def __init__(self, ros_node, name, r, namespace=names.NAMESPACE):
        self.node, _ = ros_node(name)
        self.pub = self.node.create_publisher(WinchStates, names.absolute(names.WINCH_STATES, namespace), STATE)
        self.readings, self.published = r, []  # published: (stamp [ns], monotonic time)
        self.running = True
        self.thread = threading.Thread(target=self._loop, daemon=True)
        self.thread.start()

    def _loop(self):
        while self.running:
            stamp_ns = time.time_ns()
            self.pub.publish(states_msg(self.readings, stamp_ns))
            self.published.append((stamp_ns, time.monotonic()))
            time.sleep(1.0 / RATE)

    def stop(self):
        self.running = False
        self.thread.join(timeout=5)
        self.node.destroy_publisher(self.pub)


class Client:
    """A client node of the planning service that records every estimated pose it sees. Its QoS is
    the server's (depth 1000): every client's reply reader receives the replies to all clients and
    rclpy's default depth of 10 drops some when more than 10 calls are in flight."""

    def __init__(self, ros_node, name, namespace=names.NAMESPACE):
        self.node, self.executor = ros_node(name)
        self.client = self.node.create_client(
            PlanReconfiguration, names.absolute(names.PLAN_RECONFIGURATION, namespace), qos_profile=SERVICE
        )
        self.estimated = []  # (stamp [ns], position, monotonic receipt time)
        self.node.create_subscription(PoseStamped, names.absolute(names.ESTIMATED_POSE, namespace), self._on_pose, 1000)

    def _on_pose(self, msg):
        p = msg.pose.position
        stamp_ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        self.estimated.append((stamp_ns, (p.x, p.y, p.z), time.monotonic()))

    def call(self, service_caller, request, timeout=30.0):
        return service_caller(self.executor, self.client, request, call_timeout_sec=timeout, attempts=2)

    def until(self, service_caller, request, code, words="", timeout=30.0):
        """Call until the answer has ``code`` and ``words`` (the states in flight and the graph
        settle); the last answer."""
        deadline = time.monotonic() + timeout
        while True:
            reply = self.call(service_caller, request)
            if (reply.error_code == code and words in reply.message) or time.monotonic() > deadline:
                return reply
            self.executor.spin_once(timeout_sec=0.1)


@pytest.fixture(scope="module")
def planner():
    from conftest import running

    args = PLANNER + ["--ros-args", "-p", f"state_timeout:={STATE_TIMEOUT}", "-p", f"queue_depth:={QUEUE_DEPTH}"]
    with running(args, "planner_node ready", 30) as proc:
        yield proc


HERE = goal_request(C_INIT)  # the current set at the current pose: a cheap good request


def bad_cases(robot):
    good = readings(robot)
    zero = {**good, "lengths": [0.0] * len(good["lengths"])}
    huge = {**good, "lengths": [1e6 if a else 0.0 for a in good["attached"]]}
    return [
        ("nan tension", changed(good, "tensions", 2, math.nan), "winches[2].tension: must be finite"),
        ("inf length", changed(good, "lengths", 3, math.inf), "winches[3].cable_length: must be finite"),
        ("unknown frame anchor", changed(good, "connections", 1, (99, 2)), "winches[1].connection: unknown frame"),
        ("unknown platform anchor", changed(good, "connections", 1, (3, 9)), "winches[1].connection: unknown platform"),
        ("0:0 attached", changed(good, "connections", 4, (0, 0)), "winches[4].connection: an attached winch needs"),
        ("duplicate ids", changed(good, "ids", 6, 2), "winches[6].winch_id: 2 is listed twice"),
        ("all lengths zero", zero, "winches[0].cable_length: 0 m is impossible"),
        ("huge lengths", huge, "winches[0].cable_length: 1e+06 m is impossible"),
        ("lengths no pose fits", changed(good, "lengths", 0, good["lengths"][0] + 0.1), "no pose fits"),
    ]


def test_every_bad_state_is_rejected_naming_the_field_and_the_node_keeps_serving(planner, ros_node, service_caller):
    robot = reference_robot()
    good = readings(robot)
    cell = Cell(ros_node, "adversarial_cell", good)
    op = Client(ros_node, "adversarial_operator")
    try:
        first = op.until(service_caller, HERE, ErrorCode.NONE)
        t0, logged0 = time.monotonic(), len(rejection_lines(planner))
        assert first.success and first.plan.plan_id and first.plan.header.stamp.sec > 0, first.message
        for label, bad, words in bad_cases(robot):
            cell.readings = bad
            reply = op.until(service_caller, HERE, ErrorCode.INVALID_STATE, words)
            assert reply.error_code == ErrorCode.INVALID_STATE and not reply.success, (label, reply.message)
            assert words in reply.message and reply.plan.plan_id == "", (label, reply.message)
            assert planner.popen.poll() is None, (label, planner.output())
            cell.readings = good
            back = op.until(service_caller, HERE, ErrorCode.NONE)
            assert back.success, (label, back.message)
        jammed = changed(good, "faults", 4, int(Fault.WINCH_JAM))
        cell.readings = jammed
        reply = op.until(service_caller, goal_request(C_FIN, R_FIN), ErrorCode.WINCH_FAULT, "winch 5")
        assert reply.error_code == ErrorCode.WINCH_FAULT and "winch 5 (9:5) is jammed" in reply.message, reply.message
        cell.readings = good
        assert op.until(service_caller, goal_request(C_FIN, R_FIN), ErrorCode.NONE).success
    finally:
        cell.stop()
    lo, hi = robot.bounds_min - 0.1, robot.bounds_max + 0.1
    assert op.estimated
    for _, p, _ in op.estimated:
        assert np.all(np.isfinite(p)) and np.all(p >= lo) and np.all(p <= hi), p
    assert "Traceback" not in planner.output()
    kinds = 5  # winches[].tension, .cable_length, .connection, .winch_id, and the pose fit's winches[].cable_length
    lines = len(rejection_lines(planner)) - logged0
    assert 0 < lines <= (kinds + 1) * ((time.monotonic() - t0) / 5.0 + 1), "one line per kind every 5 s"


def rejection_lines(planner):
    return [line for line in planner.lines if "winch state rejected" in line]


def test_a_replay_or_a_second_publisher_is_refused(planner, ros_node, service_caller):
    robot = reference_robot()
    op = Client(ros_node, "replay_operator")
    for publishers, words in (
        ([names.REPLAY_NODE], f"/cdpr/winch_states: a replay ({names.REPLAY_NODE}) publishes it"),
        (["cell_a", "cell_b"], "/cdpr/winch_states: 2 publishers (/cell_a, /cell_b)"),
    ):
        cells = [Cell(ros_node, name, readings(robot)) for name in publishers]
        try:
            reply = op.until(service_caller, HERE, ErrorCode.INVALID_STATE, words)
            assert reply.error_code == ErrorCode.INVALID_STATE and words in reply.message, reply.message
        finally:
            for c in cells:
                c.stop()
    cell = Cell(ros_node, "live_cell", readings(robot))
    try:
        assert op.until(service_caller, HERE, ErrorCode.NONE, timeout=40.0).success
    finally:
        cell.stop()


LOAD_S = 3.0  # s of load at least: waves of 50 calls until then (one wave plans in under a second)


def test_waves_of_fifty_concurrent_calls_from_five_clients_are_all_answered(planner, ros_node, service_caller):
    robot = reference_robot()
    cell = Cell(ros_node, "load_cell", readings(robot))
    clients = [Client(ros_node, f"load_client_{k}") for k in range(5)]
    try:
        for c in clients:  # discovery settled: each client has had one answer
            assert c.until(service_caller, HERE, ErrorCode.NONE).success
        request = goal_request(C_FIN, R_FIN, auto_pose=True)  # 0.05-0.15 s of planning each
        t0 = time.monotonic()
        futures, answered, waves = [], {}, 0
        deadline = t0 + 120.0
        while time.monotonic() < deadline:
            if len(answered) == len(futures):  # the last wave answered: another, until LOAD_S is over
                if waves and time.monotonic() - t0 >= LOAD_S:
                    break
                start = time.monotonic()
                futures += [(c.client.call_async(request), start) for c in clients for _ in range(10)]
                waves += 1
            for c in clients:
                c.executor.spin_once(timeout_sec=0.01)
            for i, (f, start) in enumerate(futures):
                if f.done() and i not in answered:
                    answered[i] = (f.result(), time.monotonic() - start)
        t1 = time.monotonic()
    finally:
        cell.stop()
    got = [r.error_code for r, _ in answered.values()]
    assert waves and len(answered) == len(futures) == 50 * waves, (
        f"{len(answered)} of {len(futures)} calls answered: {got}\n" + "\n".join(planner.lines[-40:])
    )
    codes = [r.error_code for r, _ in answered.values()]
    assert set(codes) <= {ErrorCode.NONE, ErrorCode.BUSY}, codes
    busy = [r for r, _ in answered.values() if r.error_code == ErrorCode.BUSY]
    assert all(f"wait (queue_depth {QUEUE_DEPTH})" in r.message for r in busy)
    assert codes.count(ErrorCode.NONE) >= waves * (QUEUE_DEPTH + 1)  # each wave meets an idle planner
    assert len({r.plan.plan_id for r, _ in answered.values() if r.success}) == codes.count(ErrorCode.NONE)
    window = [s for s, t in cell.published if t0 <= t <= t1]
    seen = {s for s, _, _ in clients[0].estimated}
    kept = sum(s in seen for s in window) / len(window)
    times = sorted(t for _, t in answered.values())
    print(
        f"\nload: {waves} waves of 50 calls answered ({codes.count(ErrorCode.NONE)} plans, {len(busy)} "
        f"ERROR_BUSY) in {t1 - t0:.2f} s, slowest answer {times[-1]:.2f} s after its wave, median "
        f"{times[len(times) // 2]:.2f} s; {kept:.0%} of {len(window)} winch states ({RATE:g} Hz) estimated meanwhile"
    )
    taken = [s for s in window if s in seen]
    period_ns = round(1e9 / RATE)  # the window's edges: one period before its first state, after its last
    edges = [window[0] - period_ns, *taken], [*taken, window[-1] + period_ns]
    gap = max(b - a for a, b in zip(*edges, strict=True)) / 1e9
    assert len(window) >= 0.8 * RATE * LOAD_S and gap <= STATE_TIMEOUT / 2, (
        f"the intake stalled for {gap:.2f} s ({kept:.0%} of the {len(window)} winch states taken during the load)"
    )


def test_a_plan_whose_client_is_gone_is_not_published(planner, ros_node, service_caller):
    robot = reference_robot()
    cell = Cell(ros_node, "gone_cell", readings(robot))
    watcher, watching = ros_node("gone_watcher")
    plans = []
    watcher.create_subscription(ReconfigurationPlan, names.absolute(names.RECONFIGURATION_PLAN), plans.append, LATCHED)
    op = Client(ros_node, "gone_client")
    try:
        last = op.until(service_caller, HERE, ErrorCode.NONE)
        deadline = time.monotonic() + 20
        while not (plans and plans[-1].plan_id == last.plan.plan_id):
            assert time.monotonic() < deadline, "the latched plan"
            watching.spin_once(timeout_sec=0.05)
        asked = len(planner.lines)
        op.client.call_async(goal_request(C_FIN, R_FIN, auto_pose=True))  # planned for 0.15-1 s
        deadline = time.monotonic() + 30
        while not any("auto_pose True" in line for line in planner.lines[asked:]):  # taken by the planner
            assert time.monotonic() < deadline, planner.output()
            op.executor.spin_once(timeout_sec=0.01)
        op.node.destroy_client(op.client)  # gone while its request is planned
        planner.wait_for_line("not published: its client is gone", 30)
        for _ in range(20):
            watching.spin_once(timeout_sec=0.05)
    finally:
        cell.stop()
    assert plans[-1].plan_id == last.plan.plan_id, "a plan nobody waits for was published"


# Two minimal-stable 10-cable sets at the frame centre whose difference is 18 cables on 18 frame
# anchors (bench/bench_budget.py's seeded draw): planning between them takes about 46 s.
LONG_FROM = ((4, 4), (5, 3), (6, 8), (7, 2), (8, 6), (9, 2), (10, 1), (14, 5), (15, 7), (18, 1))
LONG_TO = ((2, 2), (3, 1), (10, 1), (11, 3), (12, 6), (13, 5), (16, 2), (17, 8), (19, 7), (20, 4))
CENTRE = (2.7, 2.0, 1.83)


def test_sigterm_during_a_long_search_exits_0_within_seconds(ros_node, ros_process):
    robot = reference_robot()
    ns = "/long_search"  # beside the module's planner (one planner per namespace)
    args = ["--ros-args", "-r", f"__ns:={ns}", "-p", "planning_budget:=120.0"]
    proc = ros_process(PLANNER + args, ready="planner_node ready")
    r = readings(robot, LONG_FROM, CENTRE)
    for key, pad in (("ids", None), ("attached", False), ("connections", (0, 0)), ("lengths", 0.0), ("tensions", 0.0)):
        r[key] = list(range(1, 21)) if key == "ids" else r[key] + [pad] * 8
    r["faults"] = [0] * 20
    cell = Cell(ros_node, "long_cell", r, ns)
    op = Client(ros_node, "long_operator", ns)
    try:
        deadline = time.monotonic() + 30
        while not op.estimated:
            assert time.monotonic() < deadline, proc.output()
            op.executor.spin_once(timeout_sec=0.1)
        assert op.client.wait_for_service(timeout_sec=30), "the planning service"
        deadline = time.monotonic() + 60
        while "request 1: goal" not in proc.output():  # a call sent while discovery settles can be lost
            assert time.monotonic() < deadline, proc.output()
            op.client.call_async(goal_request(LONG_TO, CENTRE, max_cables=20))
            try:
                proc.wait_for_line(lambda line: "request 1: goal" in line, 10)
            except TimeoutError:
                continue
        for _ in range(20):  # well into the search
            op.executor.spin_once(timeout_sec=0.05)
        assert proc.popen.poll() is None
        t0 = time.monotonic()
        proc.popen.terminate()
        rc = proc.wait(15)
        took = time.monotonic() - t0
    finally:
        cell.stop()
    print(f"\nSIGTERM while planning: exit {rc} after {took:.2f} s")
    assert rc == 0 and took < 5.0, (rc, took, proc.output())
    assert "Traceback" not in proc.output()


def test_a_second_planner_in_the_domain_exits_2_naming_the_first(planner, ros_process):
    """Two planners would answer the same calls and publish two plans: the second refuses to start."""
    second = ros_process(PLANNER + ["--ros-args", "-p", "single_instance_wait:=5.0"])
    assert second.wait(30) == 2, second.output()
    words = f"start refused: another node {names.absolute(names.PLANNER_NODE)} is running"
    assert words in second.output() and "Traceback" not in second.output(), second.output()
    elsewhere = ros_process(PLANNER + ["--ros-args", "-r", "__ns:=/other_cell"], ready="planner_node ready")
    assert elsewhere.popen.poll() is None and planner.popen.poll() is None  # another namespace is another cell
