"""A client of the Foxglove WebSocket protocol (the one ``@foxglove/ws-protocol`` and the Foxglove
app speak), written from its spec with ``websockets``: it offers both subprotocols
(``foxglove.sdk.v1`` of the SDK's server, ``foxglove.websocket.v1`` of the older one), keeps the
advertised channels, subscribes by topic and decodes message data (binary opcode 1: subscription
id u32, log time u64 [ns], payload) with the channel's advertised ``ros2msg`` schema (mcap_ros2)."""

from __future__ import annotations

import json
import struct
import time
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path

from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect
from websockets.typing import Subprotocol

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
MESSAGE_DATA = 1
HEADER = struct.Struct("<BIQ")  # opcode, subscription id, log time [ns]
#: The Foxglove app's layout for the cell that the package ships.
LAYOUT = Path(__file__).resolve().parents[1] / "config" / "foxglove_layout.json"


@dataclass
class Message:
    topic: str
    log_time_ns: int
    received_ns: int  # time.time_ns() when the client read it
    payload: bytes


class FoxgloveClient:
    """One connection to ``url``; :meth:`pump` reads what the server sent for up to ``seconds``."""

    def __init__(self, url: str, timeout: float = 10.0, subprotocols: list[str] = SUBPROTOCOLS):
        self._stack = ExitStack()
        self.ws = self._stack.enter_context(
            connect(url, subprotocols=[Subprotocol(p) for p in subprotocols], open_timeout=timeout, max_size=None)
        )
        self.server_info: dict | None = None
        self.channels: dict[int, dict] = {}  # channel id -> the advertised channel
        self.subscriptions: dict[int, int] = {}  # subscription id -> channel id
        self.messages: list[Message] = []
        self._decoders: dict[int, object] = {}

    @property
    def subprotocol(self) -> str:
        return self.ws.subprotocol

    def topics(self) -> dict[str, dict]:
        return {c["topic"]: c for c in self.channels.values()}

    def pump(self, seconds: float) -> None:
        """Handle what arrives within ``seconds`` (server info, (un)advertise, message data)."""
        deadline = time.monotonic() + seconds
        while (left := deadline - time.monotonic()) > 0:
            try:
                frame = self.ws.recv(timeout=left)
            except TimeoutError:
                return
            if isinstance(frame, str):
                self._control(json.loads(frame))
            elif frame[0] == MESSAGE_DATA:
                _, sub_id, log_time = HEADER.unpack_from(frame)
                channel = self.channels.get(self.subscriptions.get(sub_id))
                if channel is not None:
                    self.messages.append(Message(channel["topic"], log_time, time.time_ns(), frame[HEADER.size :]))

    def _control(self, msg: dict) -> None:
        if msg["op"] == "serverInfo":
            self.server_info = msg
        elif msg["op"] == "advertise":
            self.channels.update({c["id"]: c for c in msg["channels"]})
        elif msg["op"] == "unadvertise":
            for channel_id in msg["channelIds"]:
                self.channels.pop(channel_id, None)

    def wait_for(self, condition, timeout: float, what: str) -> None:
        """Pump until ``condition()`` holds; AssertionError naming ``what`` after ``timeout`` [s]."""
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                raise AssertionError(f"no {what} within {timeout:g} s (channels: {sorted(self.topics())})")
            self.pump(0.1)

    def subscribe(self, *topics: str) -> None:
        by_topic = self.topics()
        subs = []
        for topic in topics:
            sub_id = len(self.subscriptions) + 1
            self.subscriptions[sub_id] = by_topic[topic]["id"]
            subs.append({"id": sub_id, "channelId": by_topic[topic]["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def received(self, topic: str) -> list[Message]:
        return [m for m in self.messages if m.topic == topic]

    def decode(self, message: Message):
        """The message decoded with its channel's advertised schema (an object with attributes)."""
        channel = self.topics()[message.topic]
        if channel["id"] not in self._decoders:
            assert channel["encoding"] == "cdr" and channel["schemaEncoding"] == "ros2msg", channel
            schema = Schema(id=1, name=channel["schemaName"], encoding="ros2msg", data=channel["schema"].encode())
            self._decoders[channel["id"]] = DecoderFactory().decoder_for("cdr", schema)
        return self._decoders[channel["id"]](message.payload)

    def close(self) -> None:
        try:
            self._stack.close()
        except ConnectionClosed:
            pass
