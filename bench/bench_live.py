"""Benchmark of ``cdpr-reconfig live`` during a run: both nodes (50 Hz winch states and poses,
10 Hz markers) and the relay as child processes, experiment 1 requested and executed while three
Foxglove clients are connected: one that reads everything, one that never reads (slow), one
whose socket vanished. Figures: the relay latency, ROS receive (the message's log time, stamped
by the relay's callback) -> arrival at the reading client, median and 95th percentile (targets:
median < 5 ms; this includes the WebSocket transport and the client, so it bounds receive ->
send from above), the winch-state rate the reading client gets (50 Hz), the relay's CPU share
of one core over the run (target < 10 %) and its drop count.

Run: make bench (or python bench/bench_live.py)
"""

import os
import random
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

from common import ROOT, cpu_seconds

sys.path.insert(0, str(ROOT / "test"))

GOAL = "8:1,4:2,5:3,7:4,16:5,12:6,13:7,15:8"
CLI = str(Path(sys.executable).with_name("cdpr-reconfig"))


def start_relay() -> tuple[subprocess.Popen, str]:
    relay = subprocess.Popen(
        [CLI, "live", "--port", "0"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1
    )
    for line in relay.stdout:
        if match := re.search(r"live: serving (ws://[\d.]+:\d+)", line):
            return relay, match[1]
    raise RuntimeError(f"cdpr-reconfig live exited with {relay.wait()} before serving")


def watch(url: str, topics: list[str]):
    """(reading client, slow client); a third client subscribes and vanishes."""
    from foxglove_client import FoxgloveClient

    clients = []
    for _ in range(3):
        client = FoxgloveClient(url)
        client.wait_for(lambda c=client: set(topics) <= set(c.topics()), 30, "channels")
        client.subscribe(*topics)
        client.pump(0.2)
        clients.append(client)
    clients[2].ws.socket.close()
    return clients[0], clients[1]


def pump_while(reader, args: list[str]) -> int:
    """Run ``cdpr-reconfig ARGS`` while ``reader`` keeps reading; its exit code."""
    proc = subprocess.Popen([CLI, *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    while proc.poll() is None:
        reader.pump(0.1)
    return proc.returncode


def run(url: str, relay_pid: int, topics: list[str]) -> dict:
    reader, slow = watch(url, topics)
    assert pump_while(reader, ["request", "--goal", GOAL, "--goal-position", "4.05,2,1.83", "--max-cables", "12"]) == 0
    reader.messages.clear()
    cpu0, t0 = cpu_seconds(relay_pid), time.monotonic()
    executed = pump_while(reader, ["execute"])
    cpu, wall = cpu_seconds(relay_pid) - cpu0, time.monotonic() - t0
    reader.close()
    slow.close()
    return {"messages": list(reader.messages), "cpu": cpu, "wall": wall, "execute": executed}


def main() -> None:
    os.environ.update(
        ROS_DOMAIN_ID=str(random.randint(100, 200)),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        FASTDDS_BUILTIN_TRANSPORTS="UDPv4",
    )
    from cdpr_reconfig_ros import names
    from cdpr_reconfig_ros.nodes.bringup import Bringup

    states, markers = names.absolute(names.WINCH_STATES), names.absolute(names.MARKERS)
    cell = Bringup(str(ROOT / "config" / "demo_nodes.yaml"), echo=lambda line: None)  # auto_execute false
    relay = None
    try:
        cell.wait_ready(60)
        relay, url = start_relay()
        result = run(url, relay.pid, [states, markers, names.absolute(names.EXECUTION_STATUS)])
    finally:
        if relay is not None:
            relay.terminate()
            summary = relay.communicate(timeout=20)[0]
        cell.stop()
    assert result["execute"] == 0, "the execution failed"
    for topic in (states, markers):
        got = [m for m in result["messages"] if m.topic == topic]
        ms = sorted((m.received_ns - m.log_time_ns) / 1e6 for m in got)
        rate = (len(got) - 1) / ((got[-1].log_time_ns - got[0].log_time_ns) / 1e9)
        print(
            f"relay latency {topic}: median {statistics.median(ms):.2f} ms, p95 {ms[int(0.95 * len(ms))]:.2f} ms "
            f"over {len(got)} messages at {rate:.1f} Hz (target median < 5 ms)"
        )
    print(
        f"relay CPU over the {result['wall']:.1f} s run: {100 * result['cpu'] / result['wall']:.1f} % of one core "
        "(target < 10 %), 3 clients (1 reading, 1 slow, 1 vanished)"
    )
    print("relay summary: " + next(line for line in summary.splitlines() if line.startswith("live: relayed")))


if __name__ == "__main__":
    main()
