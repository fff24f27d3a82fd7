"""Record ROS 2 topics into a rosbag2 MCAP bag (the ROS side of ``cdpr-reconfig record``).

Like ``ros2 bag record -s mcap``: topics are discovered by polling the graph (every
``DISCOVERY_PERIOD`` s, so topics that appear later are recorded from then on), each is
subscribed with raw (serialized) messages and a QoS that matches all its publishers (transient
local when they all offer it, so the latched plan and status are recorded), and its publishers'
offered profiles and type hash go into the bag. The open chunk is flushed to the file every
``FLUSH_PERIOD`` s (checked on every message and every ``FLUSH_CHECK_PERIOD`` s), so a recorder
killed with SIGKILL loses at most the last second.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from functools import partial

from ..bag.writer import BagWriter
from .message_types import message_class
from .qos import profile_dict, subscription_profile

DISCOVERY_PERIOD = 0.2  # s between graph polls (rosbag2's --polling-interval is 0.1 s)
FLUSH_CHECK_PERIOD = 0.25  # s between checks whether the open chunk is due to be flushed
# bag.writer.FLUSH_PERIOD (0.75 s) between flushes of the open chunk: with the check period, a SIGKILL loses <= 1 s.
DEFAULT_PREFIX = "/cdpr/"


def type_hash_string(infos) -> str:
    """The REP-2011 hash ``RIHS01_<hex>`` all publishers agree on, "" when unknown or in conflict
    (rosbag2's ``type_description_hash_for_topic``)."""
    hashes = {(i.topic_type_hash.version, i.topic_type_hash.value) for i in infos if i.topic_type_hash.version > 0}
    if len(hashes) != 1:
        return ""
    version, value = hashes.pop()
    return f"RIHS{version:02d}_{value.hex()}"


def default_topic(name: str) -> bool:
    """Recorded without ``--topics``: under /cdpr/ and not hidden (no name part starting with "_",
    such as an action's /_action/ topics; ``ros2 bag record`` skips those too)."""
    return name.startswith(DEFAULT_PREFIX) and not any(part.startswith("_") for part in name.split("/"))


class Recorder:
    """Subscribes the wanted topics of ``node``'s graph and writes every message to ``writer``.
    ``topics`` None records the :func:`default_topic` ones; ``echo`` gets one line per topic recorded."""

    def __init__(self, node, writer: BagWriter, topics: list[str] | None, echo: Callable[[str], None]):
        self.node, self.writer, self.echo = node, writer, echo
        self.wanted = (lambda name: name in topics) if topics else default_topic
        self.subscriptions: dict[str, object] = {}
        self.skipped: set[str] = set()
        self.discover()
        node.create_timer(DISCOVERY_PERIOD, self.discover)
        node.create_timer(FLUSH_CHECK_PERIOD, writer.flush_if_due)

    def discover(self) -> None:
        for name, types in self.node.get_topic_names_and_types():
            if name in self.subscriptions or name in self.skipped or not self.wanted(name):
                continue
            infos = self.node.get_publishers_info_by_topic(name)
            if not infos:
                continue  # only subscribers so far
            try:
                msg_type = message_class(types[0])
            except LookupError as exc:
                self.skipped.add(name)
                self.echo(f"not recording {name}: {exc}")
                continue
            self.writer.add_topic(name, types[0], [profile_dict(i.qos_profile) for i in infos], type_hash_string(infos))
            qos = subscription_profile([i.qos_profile for i in infos])
            self.subscriptions[name] = self.node.create_subscription(
                msg_type, name, partial(self._write, name), qos, raw=True
            )
            self.echo(f"recording {name} ({types[0]}, {qos.reliability.name.lower()}, {qos.durability.name.lower()})")

    def _write(self, topic: str, data: bytes, info) -> None:
        """rosbag2's times: log time = when received [ns], publish time = the source timestamp."""
        self.writer.write(topic, data, time.time_ns(), info.get("source_timestamp") or None)
