"""Benchmark of planner_node over DDS (with winch_sim_node, both as child processes): the service
round trip of experiment 1 (C_fin at r_fin from the simulated C_init at r_init; target < 0.5 s),
median of 5, and the winch-state rate the planner takes while it plans (its log line per result).

Run: make bench (or python bench/bench_planner_node.py)
"""

import os
import random
import re
import statistics
import time

from common import ROOT

R_FIN = (4.05, 2.0, 1.83)
C_FIN = ((8, 1), (4, 2), (5, 3), (7, 4), (16, 5), (12, 6), (13, 7), (15, 8))
RUNS = 5


def round_trips(runs: int) -> list[float]:
    """Wall time of ``runs`` service calls from one client node, discovery settled first."""
    from cdpr_reconfig_interfaces.srv import PlanReconfiguration

    from cdpr_reconfig_ros import names
    from cdpr_reconfig_ros.kinematics import Pose
    from cdpr_reconfig_ros.nodes.conversions import cables_msg, pose_msg
    from cdpr_reconfig_ros.nodes.operator import client_node, spin_until

    request = PlanReconfiguration.Request(
        goal_configuration=cables_msg(C_FIN), goal_pose=pose_msg(Pose.of(R_FIN)), use_goal_pose=True, max_cables=12
    )
    times = []
    with client_node("bench_planner_node") as (node, executor):
        client = node.create_client(PlanReconfiguration, names.absolute(names.PLAN_RECONFIGURATION))
        spin_until(executor, client.service_is_ready, time.monotonic() + 30, "service")
        for i in range(runs + 1):
            t0 = time.perf_counter()
            future = client.call_async(request)
            spin_until(executor, future.done, time.monotonic() + 30, "answer")
            assert future.result().success, future.result().message
            if i:  # the first call settles discovery
                times.append(time.perf_counter() - t0)
    return times


def main() -> None:
    os.environ.update(
        ROS_DOMAIN_ID=str(random.randint(100, 200)),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        FASTDDS_BUILTIN_TRANSPORTS="UDPv4",
    )
    from cdpr_reconfig_ros.nodes.bringup import Bringup

    lines = []
    cell = Bringup(str(ROOT / "config" / "demo_nodes.yaml"), echo=lines.append)  # auto_execute false
    try:
        cell.wait_ready(30)
        times = round_trips(RUNS)
    finally:
        cell.stop()
    rates = [float(m.group(1)) for m in (re.search(r"taken meanwhile, (\d+) Hz", line) for line in lines) if m]
    print(
        f"service round trip, experiment 1, one client: median {statistics.median(times):.3f} s, best "
        f"{min(times):.3f} s of {RUNS} (target < 0.5 s)"
    )
    print(
        f"winch states taken by planner_node while planning: median {statistics.median(rates):.0f} Hz "
        f"of the simulation's 50 Hz ({len(rates)} requests)"
    )


if __name__ == "__main__":
    main()
