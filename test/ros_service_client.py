"""PlanReconfiguration client for the cross-process DDS tests.

Usage: python test/ros_service_client.py [SERVICE_NAME]
Sends goal 1:1,3:2 at position (1.35, 2, 1.83) and prints one JSON line "RESULT {...}" with the
response; exit 0 on a reply, 1 on timeout. Uses the same wait/timeout/retry logic as the tests.
"""

import json
import sys
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor

sys.path.insert(0, str(Path(__file__).resolve().parent))
from cdpr_reconfig_interfaces.msg import CableConnection  # noqa: E402
from cdpr_reconfig_interfaces.srv import PlanReconfiguration  # noqa: E402
from conftest import call_service  # noqa: E402

from cdpr_reconfig_ros import names  # noqa: E402


def main() -> int:
    service_name = sys.argv[1] if len(sys.argv) > 1 else names.absolute(names.PLAN_RECONFIGURATION)
    rclpy.init()
    try:
        node = rclpy.create_node("test_plan_client")
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        client = node.create_client(PlanReconfiguration, service_name)
        request = PlanReconfiguration.Request(
            goal_configuration=[
                CableConnection(frame_anchor=1, platform_anchor=1),
                CableConnection(frame_anchor=3, platform_anchor=2),
            ],
            use_goal_pose=True,
            max_cables=8,
            auto_pose=False,
        )
        request.goal_pose.position.x, request.goal_pose.position.y = 1.35, 2.0
        request.goal_pose.position.z = 1.83
        try:
            response = call_service(executor, client, request, wait_timeout_sec=20.0, call_timeout_sec=5.0, attempts=4)
        except TimeoutError as exc:
            print(f"TIMEOUT {exc}", flush=True)
            return 1
        result = {
            "success": response.success,
            "error_code": response.error_code,
            "message": response.message,
            "max_cables": response.plan.max_cables,
            "actions": [s.action for s in response.plan.steps],
            "final": [[c.frame_anchor, c.platform_anchor] for c in response.plan.final_configuration],
            "tensions": list(response.plan.steps[-1].tensions),
            "z": response.plan.final_pose.position.z,
        }
        print("RESULT " + json.dumps(result), flush=True)
        executor.shutdown(timeout_sec=2.0)
        node.destroy_node()
        return 0
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
