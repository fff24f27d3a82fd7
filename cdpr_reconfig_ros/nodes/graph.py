"""Who else is on the ROS graph: one instance per node name, and the live nodes a replay must not drive.

Reads rmw's graph cache (DDS discovery fills it in the background, no spinning needed). A node
that is already up was discovered within 0.2-3.0 s on this loaded machine (Fast DDS re-announces
a participant every 3 s); a node killed with SIGKILL stays on the graph until its DDS lease ends
(Fast DDS: 20 s). ``node`` is any rclpy node.
"""

from __future__ import annotations

import time

from .. import names
from ..errors import InputError
from .parameters import ParamSpec

POLL_PERIOD = 0.1  # s between graph queries while waiting
#: the nodes of this package that move the cell or take its state as live
CELL_NODES = (names.PLANNER_NODE, names.WINCH_SIM_NODE)
#: services whose server is such a node (an action server offers ``<action>/_action/send_goal``)
CELL_SERVICES = (names.PLAN_RECONFIGURATION, f"{names.EXECUTE_RECONFIGURATION}/_action/send_goal")


def fully_qualified(namespace: str, name: str) -> str:
    """``/ns/name`` (``/name`` in the root namespace)."""
    return f"{namespace.rstrip('/')}/{name}"


def _deadline_poll(wait_s: float, probe, stopped=lambda: False):
    """``probe()`` until it returns something truthy, ``wait_s`` [s] passed or ``stopped()``; its last value."""
    deadline = time.monotonic() + wait_s
    while True:
        found = probe()
        if found or time.monotonic() >= deadline or stopped():
            return found
        time.sleep(POLL_PERIOD)


def count_named(node, name: str) -> int:
    """How many nodes on the graph (``node`` itself included) have the fully qualified ``name``."""
    return sum(fully_qualified(ns, n) == name for n, ns in node.get_node_names_and_namespaces())


def duplicate_of(node, name: str) -> str | None:
    """A one-line description of another node named ``name`` on the graph now, else None."""
    own = int(fully_qualified(node.get_namespace(), node.get_name()) == name)
    if count_named(node, name) <= own:
        return None
    return f"another node {name} is running in ROS_DOMAIN_ID {node.context.get_domain_id()}"


def running_elsewhere(node, name: str, wait_s: float) -> str | None:
    """Poll the graph for up to ``wait_s`` [s] for another node of the fully qualified ``name``
    (namespace aware; ``node`` itself does not count); a one-line description of it, else None."""
    return _deadline_poll(wait_s, lambda: duplicate_of(node, name))


#: the start-up parameter of a node that must be alone in its domain under its name
SINGLE_INSTANCE_WAIT = ParamSpec(
    "single_instance_wait",
    1.5,
    "at start, wait this long for another node of this name in the domain and exit 2 if there is one [s] (0: off)",
    0.0,
    60.0,
    read_only=True,
)


def require_single(node, wait_s: float) -> str:
    """The fully qualified name of ``node``; raises InputError (the node exits 2 with one line) when
    another node of that name shows up on the graph within ``wait_s`` [s] (0: not checked)."""
    name = fully_qualified(node.get_namespace(), node.get_name())
    other = running_elsewhere(node, name, wait_s) if wait_s > 0 else None
    if other:
        raise InputError(
            "start refused",
            f"{other}; stop it first, or start this one in another namespace (--ros-args -r __ns:=/other)",
        )
    return name


def in_scope(namespace: str, scope: str | None) -> bool:
    """True when ``namespace`` is ``scope`` or below it; every namespace when ``scope`` is None."""
    return scope is None or namespace == scope or namespace.startswith(scope.rstrip("/") + "/")


def cell_nodes(node, scope: str | None) -> list[str]:
    """The fully qualified names of live nodes of this package in ``scope`` (None: anywhere):
    planner_node, winch_sim_node, or any node serving the plan service or the execute action."""
    own = fully_qualified(node.get_namespace(), node.get_name())
    found = []
    for name, ns in node.get_node_names_and_namespaces():
        fq = fully_qualified(ns, name)
        if fq == own or not in_scope(ns, scope) or fq in found:
            continue
        if name in CELL_NODES or _serves_cell(node, name, ns):
            found.append(fq)
    return found


def _serves_cell(node, name: str, namespace: str) -> bool:
    try:
        services = node.get_service_names_and_types_by_node(name, namespace)
    except Exception:  # noqa: BLE001 - the node left the graph between the two queries
        return False
    return any(service.endswith("/" + s) for service, _ in services for s in CELL_SERVICES)


def live_cell_nodes(node, scope: str | None, wait_s: float, stopped=lambda: False) -> list[str]:
    """Poll up to ``wait_s`` [s] (or until ``stopped()``) for :func:`cell_nodes`; an empty list when none appeared."""
    return _deadline_poll(wait_s, lambda: cell_nodes(node, scope), stopped)


def state_publishers_problem(node, topic: str) -> str | None:
    """Why the winch states on ``topic`` cannot be the live cell's (a replay, several publishers), or None."""
    nodes = sorted({fully_qualified(p.node_namespace, p.node_name) for p in node.get_publishers_info_by_topic(topic)})
    if any(n.rsplit("/", 1)[1] == names.REPLAY_NODE for n in nodes):
        return f"a replay ({names.REPLAY_NODE}) publishes it; the planner refuses replayed states"
    if len(nodes) > 1:
        return f"{len(nodes)} publishers ({', '.join(nodes)}); the planner takes the states of one cell only"
    return None


def subscriber_endpoints(node, topic: str) -> set[bytes]:
    """The endpoint ids of the subscriptions to ``topic`` now."""
    return {bytes(info.endpoint_gid) for info in node.get_subscriptions_info_by_topic(topic)}
