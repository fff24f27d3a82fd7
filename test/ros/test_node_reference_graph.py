"""The node reference docs/nodes.md against started nodes: the topics, services and actions the
page lists for planner_node and winch_sim_node are those the nodes have on the graph, no more, no
fewer, with the reliability and durability the page gives (history depth is not discovered)."""

import sys
import time
from pathlib import Path

from node_pages import PAGE, endpoints, tables
from rclpy.action import get_action_server_names_and_types_by_node
from rclpy.node import NodeNameNonExistentError

from cdpr_reconfig_ros import names

BIN = Path(sys.executable).parent
DISCOVERY = 30.0  # s for a started node's endpoints to be on the probe's graph
#: rclpy's own endpoints of every node, not in the page (its intro says so)
RCLPY_TOPICS = ("/rosout", "/parameter_events")


def own(name: str, node: str) -> bool:
    """rclpy's endpoints of ``node`` (parameter services under its name) or an action's parts."""
    return name in RCLPY_TOPICS or name.startswith(names.absolute(node) + "/") or "/_action/" in name


def on_graph(probe, node: str) -> dict[str, set[tuple[str, str]]]:
    """{direction or 'actions': {(name, type)}} of ``node`` (in /cdpr) as the probe's graph has them."""
    ns = names.NAMESPACE
    queries = {
        "publishes": probe.get_publisher_names_and_types_by_node,
        "subscribes": probe.get_subscriber_names_and_types_by_node,
        "serves": probe.get_service_names_and_types_by_node,
        "calls": probe.get_client_names_and_types_by_node,
    }
    found = {key: {(n, t[0]) for n, t in query(node, ns) if not own(n, node)} for key, query in queries.items()}
    found["actions"] = {(n, t[0]) for n, t in get_action_server_names_and_types_by_node(probe, node, ns)}
    return found


def discovered(probe, node: str, expected: dict) -> dict:
    """``on_graph`` once it equals ``expected``, or its last value after DISCOVERY s."""
    deadline, found = time.monotonic() + DISCOVERY, {}
    while time.monotonic() < deadline:
        try:
            found = on_graph(probe, node)
        except NodeNameNonExistentError:  # not discovered yet
            found = {}
        if found == expected:
            break
        time.sleep(0.2)
    return found


def offered(probe, node: str, topic: str, direction: str) -> tuple[str, str]:
    """(reliability, durability) in words of ``node``'s endpoint on ``topic``."""
    infos = probe.get_publishers_info_by_topic if direction == "publishes" else probe.get_subscriptions_info_by_topic
    (qos,) = [i.qos_profile for i in infos(topic) if (i.node_namespace, i.node_name) == (names.NAMESPACE, node)]
    return tuple(p.name.lower().replace("_", " ") for p in (qos.reliability, qos.durability))


def test_the_page_lists_the_endpoints_started_nodes_have(ros_process, ros_node):
    page = tables(PAGE.read_text(encoding="utf-8"))
    ros_process([BIN / "planner_node"], ready="planner_node ready", timeout_sec=60)
    ros_process([BIN / "winch_sim_node"], ready="winch_sim_node ready", timeout_sec=60)
    probe, _ = ros_node("node_reference_probe")
    for node in (names.PLANNER_NODE, names.WINCH_SIM_NODE):
        expected = endpoints(page, node)
        assert discovered(probe, node, expected) == expected, node
        for row in page[f"{node} topics"]:
            reliability, durability = row["QoS"].split(", ")[:2]
            assert offered(probe, node, row["topic"], row["direction"]) == (reliability, durability), (node, row)
