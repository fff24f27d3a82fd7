"""Benchmark of the idle cell: the CPU share [% of one core] that planner_node and winch_sim_node
(started by ``bringup``, as child processes) take while nothing executes, the simulation ticking
at 50 Hz and the planner estimating every winch state. Median of 5 windows of 4 s each, after the
nodes settled; from /proc/PID/stat (user + system time of each process and its threads).

Run: make bench (or python bench/bench_idle.py)
"""

import os
import random
import statistics
import time

from common import ROOT, cpu_seconds

WINDOWS, WINDOW_S, SETTLE_S = 5, 4.0, 3.0


def main() -> None:
    os.environ.update(
        ROS_DOMAIN_ID=str(random.randint(100, 200)),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        FASTDDS_BUILTIN_TRANSPORTS="UDPv4",
    )
    from cdpr_reconfig_ros.nodes.bringup import Bringup

    cell = Bringup(str(ROOT / "config" / "nodes.yaml"), echo=lambda line: None)
    shares: dict[str, list[float]] = {name: [] for name in cell.procs}
    try:
        cell.wait_ready(30)
        time.sleep(SETTLE_S)
        for _ in range(WINDOWS):
            before = {name: cpu_seconds(p.pid) for name, p in cell.procs.items()}
            t0 = time.monotonic()
            time.sleep(WINDOW_S)
            elapsed = time.monotonic() - t0
            for name, p in cell.procs.items():
                shares[name].append(100.0 * (cpu_seconds(p.pid) - before[name]) / elapsed)
    finally:
        cell.stop()
    medians = {name: statistics.median(values) for name, values in shares.items()}
    per_node = ", ".join(f"{name} {share:.1f} %" for name, share in medians.items())
    print(f"idle cell: {sum(medians.values()):.1f} % of one core ({per_node}; median of {WINDOWS} x {WINDOW_S:g} s)")


if __name__ == "__main__":
    main()
