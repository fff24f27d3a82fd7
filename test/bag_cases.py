"""A bag written by the package's own writer (no DDS), shared by the bag error tests and the
closed-pipe tests of the bag commands: COUNT 1 kB messages on one topic."""

from rclpy.serialization import serialize_message
from std_msgs.msg import String

from cdpr_reconfig_ros.bag.writer import BagWriter

TOPIC = "/cdpr/notes"
OFFER = {"history": "keep_last", "depth": 1, "reliability": "reliable", "durability": "transient_local"}
COUNT = 600  # 12 s at 50 Hz, about 0.6 MB: one chunk of 768 KiB would hold all of it


def write_bag(path, flush_period=float("inf")):
    """A finished bag of COUNT 1 kB messages 20 ms apart (a single chunk unless ``flush_period``)."""
    w = BagWriter(path, flush_period=flush_period)
    w.add_topic(TOPIC, "std_msgs/msg/String", [OFFER])
    for i in range(COUNT):
        w.write(TOPIC, serialize_message(String(data=f"{i:04d}" + "x" * 1000)), 1_000_000_000 + i * 20_000_000)
    w.close()
    return path
