"""Benchmark of the winch simulation: equilibrium solve per control tick (target < 2 ms), and over
DDS the achieved /cdpr/winch_states rate while executing (target 50 Hz +- 5 %) and the wall time
of the experiment-1 execution at the default pace (target < 30 s).

Run: make bench (or python bench/bench_winch_sim.py [--no-ros])
"""

import os
import random
import statistics
import subprocess
import sys
import time
from pathlib import Path

from common import ROBOT_FILE, SCENARIOS_FILE, pin_one_core

from cdpr_reconfig_ros import names
from cdpr_reconfig_ros.cell.execution import Cell
from cdpr_reconfig_ros.cell.setpoints import ExecutionSettings
from cdpr_reconfig_ros.cell.winch_sim import WinchSimulation
from cdpr_reconfig_ros.planning.planner import plan
from cdpr_reconfig_ros.robot import load_robot
from cdpr_reconfig_ros.scenario import load_scenario


def experiment_1():
    robot = load_robot(ROBOT_FILE)
    sc = load_scenario(robot, SCENARIOS_FILE, "experiment_1")
    return robot, sc, plan(robot, sc.initial, sc.final, sc.initial_pose, sc.final_pose, sc.max_cables)


def tick_times(robot, sc, result) -> list[float]:
    cell = Cell(WinchSimulation.start(robot, 12, sc.initial, sc.initial_pose), ExecutionSettings(), 0.02)
    cell.execute(result.steps)
    times = []
    while cell.busy:
        t0 = time.perf_counter()
        cell.tick()
        times.append(time.perf_counter() - t0)
    return times


def over_dds(result) -> None:
    import rclpy
    from cdpr_reconfig_interfaces.msg import ExecutionStatus, ReconfigurationPlan, WinchStates
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from cdpr_reconfig_ros.nodes.conversions import plan_msg

    env = dict(
        os.environ,
        ROS_DOMAIN_ID=str(random.randint(100, 200)),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        FASTDDS_BUILTIN_TRANSPORTS="UDPv4",
    )
    os.environ.update(env)
    sim = subprocess.Popen(
        [str(Path(sys.executable).with_name("winch_sim_node"))],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    rclpy.init()
    try:
        node = rclpy.create_node("bench_winch_sim")
        latched = QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
        )
        stamps, status = [], {}
        node.create_subscription(
            WinchStates, names.absolute(names.WINCH_STATES), lambda m: stamps.append(time.monotonic()), 100
        )
        node.create_subscription(
            ExecutionStatus,
            names.absolute(names.EXECUTION_STATUS),
            lambda m: status.setdefault(m.state, time.monotonic()),
            latched,
        )
        deadline = time.monotonic() + 30  # the simulation runs: a plan stamped now is newer than its start
        while not stamps and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        # auto-executed once: a plan_id and a stamp after the node started (older plans are refused)
        plan = plan_msg(result, "copacabana", "world", node.get_clock().now().to_msg(), f"bench-{random.random()}")
        node.create_publisher(ReconfigurationPlan, names.absolute(names.RECONFIGURATION_PLAN), latched).publish(plan)
        deadline = time.monotonic() + 90
        while ExecutionStatus.STATE_DONE not in status and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        start, end = status.get(ExecutionStatus.STATE_EXECUTING), status.get(ExecutionStatus.STATE_DONE)
        if start is None or end is None:
            print("DDS: the execution did not finish within 90 s")
            return
        during = [t for t in stamps if start <= t <= end]
        rate = (len(during) - 1) / (during[-1] - during[0])
        print(
            f"DDS: /cdpr/winch_states while executing {rate:.1f} Hz over {len(during)} messages (target 50 Hz +- 5 %)"
        )
        print(f"DDS: experiment-1 execution wall time {end - start:.1f} s at the default pace (target < 30 s)")
    finally:
        rclpy.try_shutdown()
        sim.terminate()
        sim.wait(timeout=10)


def main() -> None:
    robot, sc, result = experiment_1()
    pin_one_core()
    times = tick_times(robot, sc, result)
    ms = sorted(t * 1e3 for t in times)
    print(
        f"control tick (equilibrium solve + set-points), experiment 1, {len(ms)} ticks: median "
        f"{statistics.median(ms):.3f} ms, 99th percentile {ms[int(0.99 * len(ms))]:.3f} ms, max {ms[-1]:.3f} ms "
        f"(target < 2 ms)"
    )
    if "--no-ros" not in sys.argv:
        os.sched_setaffinity(0, os.sched_getaffinity(0) | set(range(os.cpu_count() or 1)))
        over_dds(result)


if __name__ == "__main__":
    main()
