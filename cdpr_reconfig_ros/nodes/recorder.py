"""Record ROS 2 topics into a rosbag2 MCAP bag (the ROS side of ``cdpr-reconfig record``).

Like ``ros2 bag record -s mcap``: topics are discovered by polling the graph (every
``DISCOVERY_PERIOD`` s, so topics that appear later are recorded from then on), each is
subscribed with raw (serialized) messages and a QoS that matches all its publishers (transient
local when they all offer it, so the latched plan and status are recorded), and its publishers'
offered profiles and type hash go into the bag. The open chunk is flushed to the file every
``FLUSH_PERIOD`` s (checked on every message and every ``FLUSH_CHECK_PERIOD`` s), so a recorder
killed with SIGKILL loses at most the last second. A bag that cannot be written (a full disk, its
directory removed) stops the recording: ``Recorder.failure`` says why, the caller finishes the bag.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from functools import partial

from .. import names
from ..bag.writer import BagWriteError, BagWriter
from .message_types import message_class
from .qos import profile_dict, subscription_profile

DISCOVERY_PERIOD = 0.2  # s between graph polls (rosbag2's --polling-interval is 0.1 s)
FLUSH_CHECK_PERIOD = 0.25  # s between checks whether the open chunk is due to be flushed
# bag.writer.FLUSH_PERIOD (0.75 s) between flushes of the open chunk: with the check period, a SIGKILL loses <= 1 s.
DEFAULT_PREFIX = names.NAMESPACE + "/"


def type_hash_string(infos) -> str:
    """The REP-2011 hash ``RIHS01_<hex>`` all publishers agree on, "" when unknown or in conflict
    (rosbag2's ``type_description_hash_for_topic``)."""
    hashes = {(i.topic_type_hash.version, i.topic_type_hash.value) for i in infos if i.topic_type_hash.version > 0}
    if len(hashes) != 1:
        return ""
    version, value = hashes.pop()
    return f"RIHS{version:02d}_{value.hex()}"


def hidden(name: str) -> bool:
    """A name part starts with "_", such as an action's /_action/ topics (``ros2 bag record`` skips those)."""
    return any(part.startswith("_") for part in name.split("/"))


def default_topic(name: str) -> bool:
    """Recorded without ``--topics``: under /cdpr/ and not :func:`hidden`."""
    return name.startswith(DEFAULT_PREFIX) and not hidden(name)


class TopicFollower:
    """Polls ``node``'s graph (every ``DISCOVERY_PERIOD`` s) and calls :meth:`follow` once for each
    ``wanted`` topic that has publishers; a topic whose type is not installed (LookupError) is
    skipped with one ``echo`` line. Subclasses say what following a topic means (record it, relay it)."""

    VERB = "following"

    def __init__(self, node, wanted: Callable[[str], bool], echo: Callable[[str], None]):
        self.node, self.wanted, self.echo = node, wanted, echo
        self.subscriptions: dict[str, object] = {}
        self.skipped: set[str] = set()
        self.discover()
        node.create_timer(DISCOVERY_PERIOD, self.discover)

    def discover(self) -> None:
        for name, types in self.node.get_topic_names_and_types():
            if name in self.subscriptions or name in self.skipped or not self.wanted(name):
                continue
            infos = self.node.get_publishers_info_by_topic(name)
            if not infos:
                continue  # only subscribers so far
            try:
                self.subscriptions[name] = self.follow(name, types[0], message_class(types[0]), infos)
            except LookupError as exc:
                self.skipped.add(name)
                self.echo(f"not {self.VERB} {name}: {exc}")

    def follow(self, name: str, type_name: str, msg_type, infos):
        """Subscribe ``name`` (raw) and return the subscription; ``infos`` are its publishers'.
        Raises LookupError when the topic cannot be followed (then it is skipped)."""
        raise NotImplementedError


class Recorder(TopicFollower):
    """Subscribes the wanted topics of ``node``'s graph and writes every message to ``writer``.
    ``topics`` None records the :func:`default_topic` ones; ``echo`` gets one line per topic recorded.
    ``failure`` is the first BagWriteError of the writer (the spin loop stops on it)."""

    VERB = "recording"

    def __init__(self, node, writer: BagWriter, topics: list[str] | None, echo: Callable[[str], None]):
        self.writer = writer
        self.failure: BagWriteError | None = None
        super().__init__(node, (lambda name: name in topics) if topics else default_topic, echo)
        node.create_timer(FLUSH_CHECK_PERIOD, partial(self._guarded, writer.flush_if_due))

    def _guarded(self, call, *args) -> None:
        """A write to the bag; its BagWriteError becomes ``failure`` instead of leaving the callback."""
        try:
            call(*args)
        except BagWriteError as exc:
            self.failure = self.failure or exc

    def follow(self, name: str, type_name: str, msg_type, infos):
        offers = [profile_dict(i.qos_profile) for i in infos]
        self._guarded(self.writer.add_topic, name, type_name, offers, type_hash_string(infos))
        qos = subscription_profile([i.qos_profile for i in infos])
        self.echo(f"recording {name} ({type_name}, {qos.reliability.name.lower()}, {qos.durability.name.lower()})")
        return self.node.create_subscription(msg_type, name, partial(self._write, name), qos, raw=True)

    def _write(self, topic: str, data: bytes, info) -> None:
        """rosbag2's times: log time = when received [ns], publish time = the source timestamp."""
        self._guarded(self.writer.write, topic, data, time.time_ns(), info.get("source_timestamp") or None)
