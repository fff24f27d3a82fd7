"""A PlanReconfiguration server in one process answers clients in other processes over DDS.

No mocks: the generated cdpr_reconfig_interfaces type support, rmw_fastrtps_cpp and Fast DDS
discovery on localhost (domain reserved per test process by conftest.py).
"""

import json
import os
import uuid
from pathlib import Path

import pytest
from cdpr_reconfig_interfaces.msg import CableConnection, ReconfigurationStep
from cdpr_reconfig_interfaces.srv import PlanReconfiguration

from cdpr_reconfig_ros import names

TEST_DIR = Path(__file__).resolve().parents[1]  # test/, where the helper scripts are
SERVER = TEST_DIR / "ros_service_server.py"
CLIENT = TEST_DIR / "ros_service_client.py"


@pytest.fixture
def service_name():
    # Unique per test as a second guard against cross-talk (the domain is already unique).
    return names.absolute(f"{names.PLAN_RECONFIGURATION}_test_{uuid.uuid4().hex[:8]}")


@pytest.fixture
def server(ros_process, service_name):
    proc = ros_process([SERVER, service_name, "120"], ready="READY", timeout_sec=30)
    assert f"domain={os.environ['ROS_DOMAIN_ID']}" in proc.output()
    return proc


def make_request(cables, position=(1.35, 2.0, 1.83), use_goal_pose=True, max_cables=8):
    req = PlanReconfiguration.Request(
        goal_configuration=[CableConnection(frame_anchor=a, platform_anchor=b) for a, b in cables],
        use_goal_pose=use_goal_pose,
        max_cables=max_cables,
        auto_pose=True,
    )
    req.goal_pose.position.x, req.goal_pose.position.y, req.goal_pose.position.z = position
    return req


def test_server_subprocess_answers_pytest_client(server, service_name, ros_node, service_caller):
    node, executor = ros_node("pytest_plan_client")
    client = node.create_client(PlanReconfiguration, service_name)
    cables = [(1, 1), (3, 2), (4, 3), (8, 4)]
    resp = service_caller(
        executor, client, make_request(cables), wait_timeout_sec=20.0, call_timeout_sec=5.0, attempts=4
    )

    assert resp.success is True
    assert resp.error_code == PlanReconfiguration.Response.ERROR_NONE
    assert f"domain={os.environ['ROS_DOMAIN_ID']}" in resp.message
    assert str(server.popen.pid) in resp.message  # answered by the other process
    plan = resp.plan
    assert plan.success and plan.header.frame_id == "k0" and plan.max_cables == 8
    assert plan.header.stamp.sec > 0
    assert [s.action for s in plan.steps] == (
        [ReconfigurationStep.ACTION_START] + [ReconfigurationStep.ACTION_ATTACH] * len(cables)
    )
    last = plan.steps[-1]
    assert [(c.frame_anchor, c.platform_anchor) for c in last.configuration] == cables
    assert list(last.tensions) == [10.0 * a + b for a, b in cables]
    assert last.classification == ReconfigurationStep.CLASSIFICATION_STABLE
    assert last.path_checked is True and last.min_eigenvalue == 1.5
    assert last.pose.position.z == pytest.approx(1.83)
    assert plan.planning_time == pytest.approx(0.25)


def test_server_reports_error_code(server, service_name, ros_node, service_caller):
    node, executor = ros_node("pytest_plan_client_err")
    client = node.create_client(PlanReconfiguration, service_name)
    resp = service_caller(executor, client, make_request([]))
    assert resp.success is False
    assert resp.error_code == PlanReconfiguration.Response.ERROR_INVALID_REQUEST
    assert resp.message == "goal_configuration is empty"
    assert not resp.plan.success and len(resp.plan.steps) == 0


def test_server_and_client_in_two_subprocesses(server, service_name, ros_process):
    client = ros_process([CLIENT, service_name])
    rc = client.wait(timeout_sec=60)
    out = client.output()
    assert rc == 0, out
    line = next(ln for ln in client.lines if ln.startswith("RESULT "))
    result = json.loads(line[len("RESULT ") :])
    assert result["success"] is True
    assert result["error_code"] == PlanReconfiguration.Response.ERROR_NONE
    assert result["max_cables"] == 8
    assert result["actions"] == [
        ReconfigurationStep.ACTION_START,
        ReconfigurationStep.ACTION_ATTACH,
        ReconfigurationStep.ACTION_ATTACH,
    ]
    assert result["final"] == [[1, 1], [3, 2]]
    assert result["tensions"] == [11.0, 32.0]
    assert result["z"] == pytest.approx(1.83)
    server.stop()
    assert any(ln.startswith("EXIT served=") and int(ln.split("=")[1]) >= 1 for ln in server.lines)


def test_other_domain_does_not_see_the_service(server, service_name, ros_process, ros_env):
    """The isolation is real: a client on another domain id gets no answer."""
    other = (int(os.environ["ROS_DOMAIN_ID"]) % 100) + 101  # 101..200, never a reserved id
    env = dict(ros_env, ROS_DOMAIN_ID=str(other))
    code = (
        "import rclpy, sys\n"
        "from cdpr_reconfig_interfaces.srv import PlanReconfiguration\n"
        "rclpy.init()\n"
        "try:\n"
        "    node = rclpy.create_node('other_domain_probe')\n"
        f"    c = node.create_client(PlanReconfiguration, {service_name!r})\n"
        "    print('AVAILABLE' if c.wait_for_service(timeout_sec=3.0) else 'UNAVAILABLE', flush=True)\n"
        "finally:\n"
        "    rclpy.try_shutdown()\n"
    )
    import sys

    probe = ros_process([sys.executable, "-c", code], env=env)
    assert probe.wait(timeout_sec=60) == 0, probe.output()
    assert "UNAVAILABLE" in probe.lines, probe.output()
