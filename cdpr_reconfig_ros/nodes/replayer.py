"""Republish a recorded bag (the ROS side of ``cdpr-reconfig replay``), like ``ros2 bag play``.

Each topic is published with its recorded QoS (rosbag2's ``adapt_offer_to_recorded_offers``:
the recorded reliability and durability, keep last 10), so a transient-local topic such as the
plan reaches subscribers that join later. Messages keep their recorded spacing (log times),
scaled by ``rate``; with ``clock`` the bag time is published on /clock (rosgraph_msgs/Clock,
best effort, at ``CLOCK_HZ`` and before each message) for nodes with ``use_sim_time``. With a
``namespace`` every topic (and /clock) is published under it instead: /cdpr/x as NS/x, any other
/y as NS/y, so a replay can be reviewed next to a live cell without reaching it.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass

from .. import names
from ..bag.qos import playback_profile
from ..bag.reader import Bag
from .message_types import message_class
from .qos import profile_of

CLOCK_HZ = 40.0  # ros2 bag play --clock default frequency
ACK_TIMEOUT = 2.0  # s to wait at the end until reliable subscribers acknowledged everything


@dataclass
class ReplayOptions:
    """rate: playback speed factor (> 0); start_s: offset from the bag's first message [s];
    topics: None for all; loop: play again until stopped; clock: publish /clock; delay_s: wait
    after creating the publishers, so that running subscribers discover them [s]; namespace: publish
    under this namespace instead of the recorded names (None: as recorded)."""

    rate: float = 1.0
    start_s: float = 0.0
    topics: list[str] | None = None
    loop: bool = False
    clock: bool = False
    delay_s: float = 1.0
    namespace: str | None = None


def published_name(topic: str, namespace: str | None) -> str:
    """The name a recorded topic is replayed on: itself, or under ``namespace`` (/cdpr/x as NS/x, /y as NS/y)."""
    if namespace is None:
        return topic
    prefix = names.NAMESPACE + "/"
    return names.absolute(topic[len(prefix) :] if topic.startswith(prefix) else topic.lstrip("/"), namespace)


def replay(node, bag: Bag, options: ReplayOptions, stopped: Callable[[], bool], echo: Callable[[str], None]) -> Counter:
    """Publish the bag's messages on ``node`` until done (or ``stopped()``); returns messages per topic."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    names = options.topics or list(bag.topics)
    publishers = {}
    for name in names:
        topic = bag.topics[name]
        qos = profile_of(playback_profile(topic.offered_qos_profiles))
        target = published_name(name, options.namespace)
        publishers[name] = node.create_publisher(message_class(topic.type), target, qos)
        renamed = f" as {target}" if target != name else ""
        echo(
            f"publishing {name}{renamed} ({topic.type}, {qos.reliability.name.lower()}, {qos.durability.name.lower()})"
        )
    clock_topic = published_name("/clock", options.namespace)
    clock = (
        node.create_publisher(Clock, clock_topic, QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        if options.clock
        else None
    )

    def publish_clock(bag_ns: int) -> None:
        if clock is not None:
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = bag_ns // 10**9, bag_ns % 10**9
            clock.publish(msg)

    def wait_until(deadline: float, bag_ns_at: Callable[[float], int]) -> None:
        while not stopped() and (remaining := deadline - time.monotonic()) > 0:
            publish_clock(bag_ns_at(time.monotonic()))
            time.sleep(min(remaining, 1.0 / CLOCK_HZ))

    start_ns = bag.start_ns + int(options.start_s * 1e9)
    counts: Counter = Counter()
    wait_until(time.monotonic() + options.delay_s, lambda _: start_ns)
    echo(f"replay: playing from {options.start_s:g} s at rate {options.rate:g}{', looping' if options.loop else ''}")
    while not stopped():
        t0 = time.monotonic()

        def bag_now(wall: float, t0: float = t0) -> int:
            return start_ns + int((wall - t0) * options.rate * 1e9)

        for m in _with_latched_state(bag, names, start_ns):
            wait_until(t0 + max(0, m.log_time - start_ns) / 1e9 / options.rate, bag_now)
            if stopped():
                break
            publish_clock(max(m.log_time, start_ns))
            publishers[m.topic].publish(m.data)
            counts[m.topic] += 1
        if not options.loop:
            break
    for publisher in publishers.values():
        publisher.wait_for_all_acked(_duration(ACK_TIMEOUT))
    return counts


def _with_latched_state(bag: Bag, names: list[str], start_ns: int):
    """The messages from ``start_ns`` on, preceded by the last message before it of each
    transient-local topic (the plan and status a late joiner of the recorded run would have got)."""
    latched = {
        n for n in names if playback_profile(bag.topics[n].offered_qos_profiles)["durability"] == "transient_local"
    }
    last = {}
    if start_ns > bag.start_ns and latched:
        for m in bag.messages(sorted(latched)):
            if m.log_time >= start_ns:
                break
            last[m.topic] = m
    yield from sorted(last.values(), key=lambda m: m.log_time)
    yield from bag.messages(names, start_ns)


def _duration(seconds: float):
    from rclpy.duration import Duration

    return Duration(nanoseconds=int(seconds * 1e9))
