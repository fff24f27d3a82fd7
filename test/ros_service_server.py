"""Minimal PlanReconfiguration server for the cross-process DDS tests (no planner involved).

Usage: python test/ros_service_server.py [SERVICE_NAME] [MAX_LIFETIME_S]

Answers deterministically from the request, so a client can check that every field crossed
the process boundary: an empty goal configuration -> ERROR_INVALID_REQUEST; otherwise a plan
whose steps are START followed by one ATTACH per goal cable, with tensions 10*frame_anchor +
platform_anchor [N], at goal_pose if use_goal_pose else at the identity pose. Prints
"READY <service> domain=<ROS_DOMAIN_ID>" once the service exists; exits after MAX_LIFETIME_S
(default 120) or on SIGTERM/SIGINT.
"""

import os
import signal
import sys
import time

import rclpy
from cdpr_reconfig_interfaces.msg import CableConnection, ReconfigurationStep
from cdpr_reconfig_interfaces.srv import PlanReconfiguration
from geometry_msgs.msg import Pose
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from cdpr_reconfig_ros import names


def handle(request, response, node, counter):
    counter[0] += 1
    plan = response.plan
    plan.header.stamp = node.get_clock().now().to_msg()
    plan.header.frame_id = "k0"
    plan.robot_name = "test-server"
    plan.max_cables = request.max_cables or 12
    if not request.goal_configuration:
        response.success = False
        response.error_code = PlanReconfiguration.Response.ERROR_INVALID_REQUEST
        response.message = "goal_configuration is empty"
        plan.success = False
        plan.message = response.message
        return response
    pose = request.goal_pose if request.use_goal_pose else Pose()
    steps = [ReconfigurationStep(action=ReconfigurationStep.ACTION_START, pose=pose)]
    config = []
    for cable in request.goal_configuration:
        config = config + [CableConnection(frame_anchor=cable.frame_anchor, platform_anchor=cable.platform_anchor)]
        steps.append(
            ReconfigurationStep(
                action=ReconfigurationStep.ACTION_ATTACH,
                cable=cable,
                pose=pose,
                configuration=config,
                tensions=[10.0 * c.frame_anchor + c.platform_anchor for c in config],
                classification=ReconfigurationStep.CLASSIFICATION_STABLE,
                min_eigenvalue=1.5,
                path_checked=request.auto_pose,
            )
        )
    plan.steps = steps
    plan.success = True
    plan.message = f"request {counter[0]}"
    plan.final_configuration = config
    plan.final_pose = pose
    plan.planning_time = 0.25
    response.success = True
    response.error_code = PlanReconfiguration.Response.ERROR_NONE
    response.message = f"pid={os.getpid()} domain={os.environ.get('ROS_DOMAIN_ID')}"
    return response


def main() -> int:
    service_name = sys.argv[1] if len(sys.argv) > 1 else names.absolute(names.PLAN_RECONFIGURATION)
    lifetime = float(sys.argv[2]) if len(sys.argv) > 2 else 120.0
    rclpy.init()
    try:
        node = rclpy.create_node("test_plan_server")
        counter = [0]
        node.create_service(PlanReconfiguration, service_name, lambda req, resp: handle(req, resp, node, counter))
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        stop = []
        signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
        print(f"READY {service_name} domain={os.environ.get('ROS_DOMAIN_ID')}", flush=True)
        deadline = time.monotonic() + lifetime
        while not stop and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        print(f"EXIT served={counter[0]}", flush=True)
        node.destroy_node()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
