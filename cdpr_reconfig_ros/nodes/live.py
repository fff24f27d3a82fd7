"""Relay ROS 2 topics to a Foxglove WebSocket server (the ROS side of ``cdpr-reconfig live``).

Topics are found like the recorder finds them (:class:`.recorder.TopicFollower`: topics that
appear later are relayed from then on), subscribed raw with a QoS matching all their publishers
(transient local when they all offer it), and advertised with the ``ros2msg`` definition a bag
embeds (:func:`..bag.definitions.full_text`). The callbacks only hand the CDR bytes to
:class:`..live_server.LiveServer`, which never blocks them.
"""

from __future__ import annotations

import fnmatch
import time
from collections.abc import Callable
from functools import partial

from rclpy.qos import DurabilityPolicy

from ..bag.definitions import full_text
from ..live_server import LiveServer
from .qos import subscription_profile
from .recorder import TopicFollower, hidden


def matcher(pattern: str) -> Callable[[str], bool]:
    """Topics matching the glob ``pattern`` (``*`` spans "/"), hidden ones (``/_action/``) excepted."""
    return lambda name: fnmatch.fnmatchcase(name, pattern) and not hidden(name)


class LiveRelay(TopicFollower):
    """Relays every topic of ``node``'s graph matching ``pattern`` to ``server``."""

    VERB = "relaying"

    def __init__(self, node, server: LiveServer, pattern: str, echo: Callable[[str], None]):
        self.server = server
        super().__init__(node, matcher(pattern), echo)

    def follow(self, name: str, type_name: str, msg_type, infos):
        definition = full_text(type_name)  # DefinitionNotFound (a LookupError): skipped
        qos = subscription_profile([i.qos_profile for i in infos])
        latched = qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
        depth = max(1, *(i.qos_profile.depth for i in infos)) if latched else 0
        self.server.advertise(name, type_name, definition, depth)
        self.echo(f"relaying {name} ({type_name}{f', latched, last {depth}' if latched else ''})")
        return self.node.create_subscription(msg_type, name, partial(self._relay, name), qos, raw=True)

    def _relay(self, topic: str, data: bytes) -> None:
        self.server.relay(topic, data, time.time_ns())
