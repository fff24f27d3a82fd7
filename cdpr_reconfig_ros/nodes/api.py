"""A node's API as data: its endpoints, in a table its ``__init__`` creates them from, and its
parameters as rows of text. The node, its ``--help`` (:func:`.spin.run`) and the reference page
docs/nodes.md (:mod:`.reference`) read the same table and specs, so they cannot disagree."""

from __future__ import annotations

import textwrap
from dataclasses import dataclass
from typing import Any

from rclpy.action import ActionServer
from rclpy.qos import HistoryPolicy, QoSProfile, qos_profile_services_default

from .parameters import ParamSpec

TOPIC, SERVICE, ACTION = "topic", "service", "action"
PUBLISHES, SUBSCRIBES, SERVES, CALLS = "publishes", "subscribes", "serves", "calls"


@dataclass(frozen=True)
class Endpoint:
    """One endpoint: ``name`` relative to the node's namespace (a constant of :mod:`..names`), its
    interface class, its QoS (an action's: its feedback's) and what the node does with it."""

    kind: str  # TOPIC, SERVICE or ACTION
    direction: str  # PUBLISHES or SUBSCRIBES a topic, SERVES or CALLS a service, SERVES an action
    name: str
    interface: type
    qos: QoSProfile

    def create(self, node, callback=None, **options) -> Any:
        """The rclpy publisher, subscription, service, client or action server on ``node``;
        ``options`` are rclpy's keyword arguments (``callback_group``, an action's callbacks)."""
        if self.kind == TOPIC and self.direction == PUBLISHES:
            return node.create_publisher(self.interface, self.name, self.qos, **options)
        if self.kind == TOPIC:
            return node.create_subscription(self.interface, self.name, callback, self.qos, **options)
        if self.kind == SERVICE and self.direction == SERVES:
            return node.create_service(self.interface, self.name, callback, qos_profile=self.qos, **options)
        if self.kind == SERVICE:
            return node.create_client(self.interface, self.name, qos_profile=self.qos, **options)
        return ActionServer(node, self.interface, self.name, callback, feedback_pub_qos_profile=self.qos, **options)

    @property
    def type_name(self) -> str:
        """The interface as ROS names it: ``geometry_msgs/msg/PoseStamped``."""
        package, kind = self.interface.__module__.split(".")[:2]
        return f"{package}/{kind}/{self.interface.__name__}"


def publisher(name: str, interface: type, qos: QoSProfile) -> Endpoint:
    return Endpoint(TOPIC, PUBLISHES, name, interface, qos)


def subscription(name: str, interface: type, qos: QoSProfile) -> Endpoint:
    return Endpoint(TOPIC, SUBSCRIBES, name, interface, qos)


def service(name: str, interface: type, qos: QoSProfile = qos_profile_services_default) -> Endpoint:
    return Endpoint(SERVICE, SERVES, name, interface, qos)


def client(name: str, interface: type, qos: QoSProfile = qos_profile_services_default) -> Endpoint:
    return Endpoint(SERVICE, CALLS, name, interface, qos)


def action_server(name: str, interface: type, feedback_qos: QoSProfile) -> Endpoint:
    return Endpoint(ACTION, SERVES, name, interface, feedback_qos)


class Table:
    """A node's endpoints as class attributes of a subclass: ``Endpoints.plan.create(node, ...)``."""

    @classmethod
    def all(cls) -> tuple[Endpoint, ...]:
        """The endpoints in the order they are defined."""
        return tuple(value for value in vars(cls).values() if isinstance(value, Endpoint))


def qos_words(qos: QoSProfile) -> str:
    """``reliable, transient local, depth 1``: reliability, durability and history depth."""

    def word(policy) -> str:
        return policy.name.lower().replace("_", " ")

    depth = "keep all" if qos.history == HistoryPolicy.KEEP_ALL else f"depth {qos.depth}"
    return f"{word(qos.reliability)}, {word(qos.durability)}, {depth}"


@dataclass(frozen=True)
class ParameterRow:
    """One parameter as text: what docs/nodes.md tabulates and ``--help`` prints."""

    name: str
    type: str  # bool, integer, double, string, double array, ...
    default: str  # as a ROS parameter value: true, 0.5, 'world', [1.35, 2.0, 1.83]
    range: str  # inclusive, '' when there is none
    read_only: bool
    meaning: str  # the spec's description


def type_word(value) -> str:
    if isinstance(value, list):
        return f"{type_word(value[0]) if value else 'string'} array"
    return {bool: "bool", int: "integer", float: "double", str: "string"}[type(value)]


def value_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list):
        return "[" + ", ".join(value_text(v) for v in value) + "]"
    return repr(value)


def range_text(spec: ParamSpec) -> str:
    if spec.low is None or spec.high is None:
        return ""
    number = int if type_word(spec.default) == "integer" else float
    return f"[{value_text(number(spec.low))}, {value_text(number(spec.high))}]"


def parameter_rows(specs: list[ParamSpec]) -> list[ParameterRow]:
    return [
        ParameterRow(s.name, type_word(s.default), value_text(s.default), range_text(s), s.read_only, s.description)
        for s in specs
    ]


HELP_WIDTH = 100  # columns of --help


def help_text(program: str, rows: list[ParameterRow]) -> str:
    """``--help`` of a node: usage, then each parameter with its default and meaning."""
    lines = [
        f"usage: {program} [-h] [--ros-args [-p NAME:=VALUE]... [-r __ns:=/NS] [--params-file FILE]]",
        "",
        "parameters (NAME = DEFAULT (type), then its meaning; read-only ones are set at start only):",
    ]
    for row in rows:
        kind = f"{row.type} in {row.range}" if row.range else row.type
        lines.append(f"  {row.name} = {row.default}  ({kind}{', read-only' if row.read_only else ''})")
        lines += textwrap.wrap(row.meaning, HELP_WIDTH, initial_indent=" " * 6, subsequent_indent=" " * 6)
    lines += ["", "Topics, services and actions: docs/nodes.md of the cdpr_reconfig_ros repository."]
    return "\n".join(lines)
