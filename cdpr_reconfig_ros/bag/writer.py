"""Write a bag as ``ros2 bag record -s mcap`` does on Jazzy (rosbag2_storage_mcap ``mcap_storage.cpp``).

``DIR/DIR_0.mcap``: profile ``ros2``; per type a schema named ``pkg/msg/Type`` with encoding
``ros2msg`` (:mod:`.definitions`; ``unknown`` and empty when a ``.msg`` is missing, as rosbag2);
per topic a channel with message encoding ``cdr`` and metadata ``offered_qos_profiles`` (the YAML
string of :mod:`.qos`) and ``topic_type_hash``; messages with log time = receive time and publish
time [ns]; uncompressed chunks of at most 768 KiB (mcap's C++ default), and a chunk closed and
flushed to the file at least every ``flush_period`` s so that a killed recorder loses at most
that much; at the end a metadata record ``rosbag2`` (``serialized_metadata``) and the summary.
``DIR/metadata.yaml``: :mod:`.metadata`.
"""

from __future__ import annotations

import os
import time
from importlib.metadata import version
from pathlib import Path

from mcap.writer import CompressionType, Writer

from . import metadata as meta
from .definitions import DefinitionNotFound, full_text
from .qos import dump_profiles

CHUNK_SIZE = 768 * 1024  # bytes, mcap C++ McapWriterOptions::chunkSize default
#: s between chunk flushes of a recording (nodes.recorder); reindex closes chunks at this log-time spacing
FLUSH_PERIOD = 0.75
LIBRARY = f"cdpr_reconfig_ros bag writer (mcap-python {version('mcap')})"


class McapBagFile:
    """One rosbag2 MCAP storage file being written."""

    def __init__(self, path: Path, flush_period: float = 1.0):
        self.path = Path(path)
        self.flush_period = float(flush_period)
        self._stream = open(self.path, "xb")
        self._mcap = Writer(self._stream, chunk_size=CHUNK_SIZE, compression=CompressionType.NONE)
        self._mcap.start(profile="ros2", library=LIBRARY)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.topics: dict[str, meta.TopicInfo] = {}
        self.stats = meta.FileStats(self.path.name)
        self._flushed_at = time.monotonic()

    def add_topic(self, topic: meta.TopicInfo, definition: tuple[str, str] | None = None) -> None:
        """Register a topic (once; later calls for the same name are ignored). ``definition``
        (encoding, text) defaults to the installed ``ros2msg`` definition of its type."""
        if topic.name in self._channels:
            return
        if topic.type not in self._schemas:
            if definition is None:
                try:
                    definition = ("ros2msg", full_text(topic.type))
                except DefinitionNotFound:
                    definition = ("unknown", "")
            self._schemas[topic.type] = self._mcap.register_schema(
                topic.type, definition[0], definition[1].encode("utf-8")
            )
        self._channels[topic.name] = self._mcap.register_channel(
            topic.name,
            topic.serialization_format,
            self._schemas[topic.type],
            {
                "offered_qos_profiles": dump_profiles(topic.offered_qos_profiles),
                "topic_type_hash": topic.type_description_hash,
            },
        )
        self.topics[topic.name] = topic

    def write(self, topic: str, data: bytes, log_time: int, publish_time: int | None = None) -> None:
        """One serialized message; times in ns since the epoch (publish time defaults to log time)."""
        self._mcap.add_message(
            self._channels[topic], int(log_time), bytes(data), int(log_time if publish_time is None else publish_time)
        )
        self.topics[topic].message_count += 1
        self.stats.add(int(log_time))
        self.flush_if_due()

    def flush_if_due(self) -> None:
        """Close the open chunk and flush it to the file if the last flush is ``flush_period`` s old."""
        if time.monotonic() - self._flushed_at >= self.flush_period:
            self.flush()

    def flush(self) -> None:
        self._mcap.flush()
        self._flushed_at = time.monotonic()

    def finish(self, serialized_metadata: str) -> None:
        """Write the ``rosbag2`` metadata record, the summary and the footer; close the file."""
        self._mcap.add_metadata("rosbag2", {"serialized_metadata": serialized_metadata})
        self._mcap.finish()
        self._stream.close()


def ros_distro() -> str:
    """The ROS distribution named in a bag: $ROS_DISTRO, else the one this package targets."""
    return os.environ.get("ROS_DISTRO") or "jazzy"


def finalise(directory: Path, files: list[McapBagFile], custom_data: dict | None = None) -> dict:
    """Finish ``files`` (in the bag directory) and write metadata.yaml; returns the bag information."""
    topics: dict[str, meta.TopicInfo] = {}
    for f in files:
        for name, topic in f.topics.items():
            known = topics.setdefault(
                name,
                meta.TopicInfo(
                    topic.name,
                    topic.type,
                    topic.offered_qos_profiles,
                    topic.type_description_hash,
                    topic.serialization_format,
                ),
            )
            known.message_count += topic.message_count
    info = meta.bag_information([f.stats for f in files], list(topics.values()), ros_distro(), custom_data)
    for f in files:
        f.finish(meta.dumps(info, wrapped=False))
    meta.write(directory, info)
    return info


class BagWriter:
    """A new bag directory ``DIR`` with ``DIR/DIR_0.mcap``; refuses a directory that exists.

    As a context manager (``with BagWriter(d) as w:``) the bag is closed at the end of the block,
    also when it ends with an exception: what was written until then is a complete bag.
    """

    def __init__(self, directory: str | Path, flush_period: float = 1.0):
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=False)
        self.file = McapBagFile(self.directory / f"{self.directory.name}_0.mcap", flush_period)
        self.info: dict | None = None

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def add_topic(self, name: str, type_name: str, offered_qos_profiles: list, type_description_hash: str = "") -> None:
        self.file.add_topic(meta.TopicInfo(name, type_name, list(offered_qos_profiles), type_description_hash))

    def write(self, topic: str, data: bytes, log_time: int, publish_time: int | None = None) -> None:
        self.file.write(topic, data, log_time, publish_time)

    def flush_if_due(self) -> None:
        self.file.flush_if_due()

    def close(self) -> dict:
        """Finish the .mcap and write metadata.yaml (once; later calls change nothing); returns
        the bag information."""
        if self.info is None:
            self.info = finalise(self.directory, [self.file])
        return self.info
