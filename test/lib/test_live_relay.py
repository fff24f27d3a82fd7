"""``cdpr-reconfig live`` without ROS: the Foxglove WebSocket relay's drop-oldest queue, bytes
relayed as given, latched messages sent to a late subscriber only (seen from a client of the
Foxglove protocol, ``foxglove_client.py``), and the Foxglove layout's panels (over DDS:
``test_live.py``)."""

import json
import time

import pytest
from foxglove_client import LAYOUT, FoxgloveClient
from websockets.exceptions import InvalidStatus

from cdpr_reconfig_ros import names
from cdpr_reconfig_ros.live_server import DropOldest, LiveServer

WINCH_STATES, MARKERS = names.absolute(names.WINCH_STATES), names.absolute(names.MARKERS)
PLAN = names.absolute(names.RECONFIGURATION_PLAN)


def test_the_queue_drops_the_oldest_and_counts_it():
    q = DropOldest(3)
    for i in range(5):
        q.put(i)
    assert q.dropped == 2 and len(q) == 3
    assert [q.get(0.1) for _ in range(3)] == [2, 3, 4]
    started = time.monotonic()
    assert q.get(0.05) is None and time.monotonic() - started >= 0.04


def test_the_server_relays_the_bytes_as_given_and_latched_ones_to_a_late_client_only():
    server = LiveServer("127.0.0.1", 0)
    try:
        url = f"ws://127.0.0.1:{server.port}"
        server.advertise("/t/plain", "std_msgs/msg/String", "string data\n")
        server.advertise("/t/latched", "std_msgs/msg/String", "string data\n", latched_depth=2)
        early = FoxgloveClient(url)
        early.wait_for(lambda: {"/t/plain", "/t/latched"} <= set(early.topics()), 10, "channels")
        channel = early.topics()["/t/latched"]
        assert (channel["encoding"], channel["schemaEncoding"], channel["schemaName"]) == (
            "cdr",
            "ros2msg",
            "std_msgs/msg/String",
        )
        early.subscribe("/t/plain", "/t/latched")
        early.pump(0.3)  # the subscription settles
        for i in range(3):
            server.relay("/t/latched", b"latched %d" % i, 1000 + i)
        server.relay("/t/plain", b"\x00\x01 not re-encoded", 2000)
        early.wait_for(lambda: len(early.messages) == 4, 10, "4 messages")
        assert [(m.payload, m.log_time_ns) for m in early.received("/t/plain")] == [(b"\x00\x01 not re-encoded", 2000)]

        late = FoxgloveClient(url)
        late.wait_for(lambda: "/t/latched" in late.topics(), 10, "the latched channel")
        late.subscribe("/t/latched", "/t/plain")
        late.wait_for(lambda: len(late.messages) >= 2, 10, "the latched messages")
        late.pump(0.5)
        early.pump(0.5)
        assert [m.payload for m in late.messages] == [b"latched 1", b"latched 2"]  # the last 2, nothing plain
        assert len(early.messages) == 4  # the replay went to the late client only
        stats = server.stats()
        assert stats.relayed == {"/t/plain": 1, "/t/latched": 3} and stats.dropped == 0 and stats.clients == 2
        early.close()
        late.close()
        # the SDK's server speaks foxglove.sdk.v1 only (see docs/recording_and_review.md)
        with pytest.raises(InvalidStatus):
            FoxgloveClient(url, subprotocols=["foxglove.websocket.v1"])
    finally:
        server.stop()


def _mosaic_leaves(node) -> list[str]:
    return [node] if isinstance(node, str) else _mosaic_leaves(node["first"]) + _mosaic_leaves(node["second"])


def test_the_layout_places_every_panel_once_and_has_the_four_views():
    layout = json.loads(LAYOUT.read_text())
    leaves = _mosaic_leaves(layout["layout"])
    assert sorted(leaves) == sorted(layout["configById"])  # each panel placed exactly once
    panels = layout["configById"]
    kinds = {panel_id.split("!")[0] for panel_id in panels}
    assert {"3D", "Plot", "RawMessages", "Table"} <= kinds
    assert panels["3D!cdpr_cell"]["topics"][MARKERS]["visible"] and panels["3D!cdpr_cell"]["followTf"] == "world"
    plotted = [p["value"] for p in panels["Plot!cable_tensions"]["paths"]]
    assert plotted == [f"{WINCH_STATES}.winches[{i}].tension" for i in range(12)]
    assert panels["Table!plan_steps"]["topicPath"] == f"{PLAN}.steps"
