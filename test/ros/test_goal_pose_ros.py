"""Goal given as a pose over real DDS: planner_node and winch_sim_node in their own processes. A
service request with an empty goal_configuration and use_goal_pose is planned (the planner picks
the final set), re-checked by the independent checker and executed by the simulation to the
goal within 1 mm; bad goal poses get their codes; ``cdpr-reconfig request --goal-position``."""

import json
import subprocess

import numpy as np
import pytest
from physics_cases import C_INIT, reference_robot
from plan_checks import verify

rclpy = pytest.importorskip("rclpy")
from cdpr_reconfig_interfaces.msg import ExecutionStatus  # noqa: E402
from ros_cells import BIN, Operator, R, goal_request, plan_dict  # noqa: E402

from cdpr_reconfig_ros.nodes import conversions as conv  # noqa: E402

ACROSS = (4.5, 1.0, 1.0)  # m: across the frame from r_init, low
NOWHERE = (5.3, 0.1, 3.6)  # m: no generated configuration of <= 12 cables holds it
CLI = str(BIN / "cdpr-reconfig")


def _runs(steps) -> int:
    """Reconfigurations: runs of attach/detach steps between moves."""
    kinds = "".join("c" if s["action"] in ("attach", "detach") else "-" for s in steps)
    return len([run for run in kinds.split("-") if run])


def test_goal_by_pose_across_the_frame_executed_to_the_goal(cell, ros_node, service_caller):
    robot = reference_robot()
    op = Operator(ros_node, "goal_by_pose")
    op.spin_until(lambda: op.estimated, 20, "a state estimate")
    since = len(op.statuses)
    reply = op.call(service_caller, goal_request([], ACROSS), timeout=30.0)
    assert reply.success and reply.error_code == R.ERROR_NONE, reply.message
    assert reply.message.startswith("goal by pose: ")
    planned = plan_dict(reply.plan)
    start, last = planned["steps"][0], planned["steps"][-1]
    final = [tuple(c) for c in last["configuration"]]
    assert set(map(tuple, start["configuration"])) == set(C_INIT) and set(final) != set(C_INIT)
    verify(robot, planned, C_INIT, final, tuple(start["position"]), ACROSS, 12)
    assert _runs(planned["steps"]) >= 2
    done = op.wait_done(since)
    assert done.state == ExecutionStatus.STATE_DONE, done.message
    assert set(conv.cables_of(done.configuration)) == set(final)
    op.spin_until(lambda: op.truth and max(op.truth) >= (done.header.stamp.sec, 0), 10, "the pose after the run")
    p = op.truth[max(op.truth)].pose.position
    assert np.linalg.norm(np.subtract((p.x, p.y, p.z), ACROSS)) < 1e-3


BAD_GOAL_POSES = [
    ("outside the frame", goal_request([], (6.0, 2.0, 1.0)), R.ERROR_INVALID_REQUEST, "goal_pose.position"),
    ("nan", goal_request([], (float("nan"), 2.0, 1.0)), R.ERROR_INVALID_REQUEST, "goal_pose.position"),
    (
        "non-unit",
        goal_request([], (2.0, 2.0, 1.0), (0.0, 0.0, 0.5, 0.5)),
        R.ERROR_INVALID_REQUEST,
        "goal_pose.orientation",
    ),
    ("held by none", goal_request([], NOWHERE), R.ERROR_NO_PLAN, "no configuration of <= 12 cables holds"),
]


def test_bad_goal_poses_get_their_codes_and_the_node_keeps_serving(cell, ros_node, service_caller):
    op = Operator(ros_node, "bad_goal_poses")
    for what, request, code, text in BAD_GOAL_POSES:
        reply = op.call(service_caller, request, timeout=30.0)
        assert not reply.success and reply.error_code == code, (what, reply.message)
        assert reply.message.startswith(text) if code == R.ERROR_INVALID_REQUEST else text in reply.message, what
        assert reply.plan.steps == [] and reply.plan.plan_id == ""
    assert "best tension margin" in reply.message  # the honest answer names the best candidate


def _cli(ros_env, *args, timeout=60):
    return subprocess.run(
        [CLI, *args], env=ros_env, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL
    )


def test_cli_request_with_a_goal_position_only(cell, ros_env):
    goal = (3.6, 2.5, 2.2)
    got = _cli(ros_env, "request", "--goal-position", ",".join(map(str, goal)), "--json")
    assert got.returncode == 0, got.stderr
    payload = json.loads(got.stdout)
    assert payload["success"] and payload["error"] == "ERROR_NONE" and payload["message"].startswith("goal by pose")
    assert np.allclose(payload["steps"][-1]["position"], goal)
    bad = _cli(ros_env, "request", "--json")
    assert bad.returncode == 2 and bad.stderr.startswith("cdpr-reconfig request: error: --goal: ")
    assert "Traceback" not in bad.stderr
