"""The Foxglove WebSocket side of ``cdpr-reconfig live`` (no ROS imports).

Serialized messages are handed to :meth:`LiveServer.relay`, which never blocks: they go into one
bounded :class:`DropOldest` queue (full: the oldest is dropped and counted), and a sender thread
logs them on the topic's Foxglove channel (``ros2msg`` schema, ``cdr`` encoding, the bytes as
received). The Foxglove SDK keeps one bounded backlog per client (``BACKLOG`` messages, the oldest
data message dropped when a client reads too slowly), so a slow or vanished client holds up
neither the sender nor the other clients. Latched topics keep their last messages; a client that
subscribes to one gets them at once (sent to that client only).
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass, field

import foxglove
from foxglove.websocket import ServerListener

QUEUE_SIZE = 1000  # messages between the ROS callbacks and the sender (20 s of winch states at 50 Hz)
BACKLOG = 256  # messages the SDK buffers per client before it drops that client's oldest
GET_TIMEOUT = 0.2  # s the sender waits for a message before it checks whether it is stopped


class DropOldest:
    """A bounded FIFO whose :meth:`put` never blocks: when full, the oldest item is dropped."""

    def __init__(self, size: int):
        self._items: deque = deque(maxlen=size)
        self._ready = threading.Condition()
        self.dropped = 0

    def put(self, item) -> None:
        with self._ready:
            if len(self._items) == self._items.maxlen:
                self.dropped += 1
            self._items.append(item)
            self._ready.notify()

    def get(self, timeout: float):
        """The oldest item, or None when none came within ``timeout`` [s]."""
        with self._ready:
            if not self._items and not self._ready.wait(timeout):
                return None
            return self._items.popleft() if self._items else None

    def __len__(self) -> int:
        return len(self._items)


@dataclass
class Topic:
    """One relayed topic: its Foxglove channel, the messages relayed, the latched ones kept."""

    channel: foxglove.Channel
    latched: deque | None
    relayed: int = 0


@dataclass
class Stats:
    relayed: dict[str, int] = field(default_factory=dict)
    dropped: int = 0
    clients: int = 0  # clients that subscribed to a channel so far


class LiveServer:
    """A Foxglove WebSocket server on ``host``:``port`` (0: any free port, see :attr:`port`)."""

    def __init__(self, host: str, port: int, name: str = "cdpr_reconfig_ros"):
        self.context = foxglove.Context()
        self.topics: dict[str, Topic] = {}
        self.queue = DropOldest(QUEUE_SIZE)
        self._lock = threading.Lock()
        self._clients: set[int] = set()
        self.server = foxglove.start_server(
            name=name,
            host=host,
            port=port,
            context=self.context,
            server_listener=_Listener(self),
            message_backlog_size=BACKLOG,
        )
        self._stop = threading.Event()
        self._sender = threading.Thread(target=self._send, name="live-sender", daemon=True)
        self._sender.start()

    @property
    def port(self) -> int:
        return self.server.port

    def advertise(self, topic: str, type_name: str, definition: str, latched_depth: int = 0) -> None:
        """A channel for ``topic`` of ROS type ``pkg/msg/Type`` with its ``ros2msg`` ``definition``;
        ``latched_depth`` > 0 keeps that many last messages for clients that subscribe later."""
        schema = foxglove.Schema(name=type_name, encoding="ros2msg", data=definition.encode())
        channel = foxglove.Channel(topic, schema=schema, message_encoding="cdr", context=self.context)
        with self._lock:
            self.topics[topic] = Topic(channel, deque(maxlen=latched_depth) if latched_depth > 0 else None)

    def relay(self, topic: str, data: bytes, receive_ns: int) -> None:
        """Queue one serialized message (never blocks); ``receive_ns`` is its log time [ns]."""
        self.queue.put((topic, data, receive_ns))

    def _send(self) -> None:
        while not self._stop.is_set():
            item = self.queue.get(GET_TIMEOUT)
            if item is None:
                continue
            name, data, receive_ns = item
            with self._lock:
                topic = self.topics[name]
                topic.relayed += 1
                if topic.latched is not None:
                    topic.latched.append((data, receive_ns))
            topic.channel.log(data, log_time=receive_ns)

    def _subscribed(self, client_id: int, channel_id: int) -> None:
        """Send a latched topic's kept messages to the client that just subscribed to it."""
        with self._lock:
            self._clients.add(client_id)
            topic = next((t for t in self.topics.values() if t.channel.id() == channel_id), None)
            kept = list(topic.latched) if topic is not None and topic.latched is not None else []
        if topic is None:
            return
        for data, receive_ns in kept:
            topic.channel.log(data, log_time=receive_ns, sink_id=client_id)

    def stats(self) -> Stats:
        with self._lock:
            relayed = {name: t.relayed for name, t in self.topics.items()}
        return Stats(relayed, self.queue.dropped, len(self._clients))

    def drain(self, timeout: float) -> None:
        """Wait up to ``timeout`` [s] until the queue is empty (before :meth:`stop`)."""
        deadline = time.monotonic() + timeout
        while len(self.queue) and time.monotonic() < deadline:
            time.sleep(0.01)

    def stop(self) -> None:
        self._stop.set()
        self._sender.join(timeout=2.0)
        self.server.stop()


class _Listener(ServerListener):
    """Sends a latched topic's kept messages to each client that subscribes to it."""

    def __init__(self, server: LiveServer):
        self.server = server

    def on_subscribe(self, client, channel) -> None:
        self.server._subscribed(client.id, channel.id)
