"""Read a rosbag2 MCAP bag: its topics (type, offered QoS, schema) and its messages as raw CDR in
log-time order. Reads bags of any rosbag2 MCAP writer (ros2 bag, the ``rosbags`` package, ours):
the storage files are the ``relative_file_paths`` of metadata.yaml, else the directory's
``*.mcap``; a topic's QoS comes from metadata.yaml, else from its channel metadata.
"""

from __future__ import annotations

import heapq
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader

from . import metadata as meta
from .qos import parse_profiles

REINDEX_HINT = "if its recorder was killed, `cdpr-reconfig reindex DIR` recovers it"


class BagError(ValueError):
    """The directory is no readable rosbag2 MCAP bag; the message says why."""


@dataclass(frozen=True)
class BagMessage:
    """One message: topic, log (receive) and publish time [ns since the epoch], serialized CDR bytes."""

    topic: str
    log_time: int
    publish_time: int
    data: bytes


def storage_files(directory: Path) -> list[Path]:
    """The bag's .mcap files; raises BagError when there are none."""
    directory = Path(directory)
    if not directory.is_dir():
        raise BagError(f"no bag directory {str(directory)!r}")
    try:
        info = meta.read(directory)
    except ValueError as exc:
        raise BagError(str(exc)) from None
    if info is not None and info.get("relative_file_paths"):
        files = [directory / p for p in info["relative_file_paths"]]
    else:
        files = sorted(directory.glob("*.mcap"))
    if not files:
        raise BagError(f"no .mcap file in {str(directory)!r}")
    missing = [str(f) for f in files if not f.is_file()]
    if missing:
        raise BagError(f"missing storage file {missing[0]!r} (listed in metadata.yaml)")
    return files


class Bag:
    """An open bag: ``topics`` (name -> TopicInfo), ``start_ns`` and ``end_ns`` (first and last
    log time [ns]), ``message_count``."""

    def __init__(self, directory: str | Path):
        self.directory = Path(directory)
        self.files = storage_files(self.directory)
        info = meta.read(self.directory)
        recorded = meta.topics_of(info) if info else {}
        self.topics: dict[str, meta.TopicInfo] = {}
        self.message_count, self.start_ns, self.end_ns = 0, meta.NO_START, 0
        for path in self.files:
            summary = self._summary(path)
            stats = summary.statistics
            for channel in summary.channels.values():
                schema = summary.schemas.get(channel.schema_id)
                type_name = schema.name if schema else ""
                count = stats.channel_message_counts.get(channel.id, 0) if stats else 0
                if channel.topic in self.topics:
                    self.topics[channel.topic].message_count += count
                    continue
                known = recorded.get(channel.topic)
                try:
                    profiles = (
                        known.offered_qos_profiles
                        if known
                        else parse_profiles(channel.metadata.get("offered_qos_profiles", ""))
                    )
                except (ValueError, KeyError, TypeError) as exc:
                    raise BagError(f"{path}: topic {channel.topic}: bad offered_qos_profiles ({exc})") from None
                self.topics[channel.topic] = meta.TopicInfo(
                    channel.topic,
                    type_name,
                    profiles,
                    channel.metadata.get("topic_type_hash", known.type_description_hash if known else ""),
                    channel.message_encoding,
                    count,
                )
            if stats and stats.message_count:
                self.message_count += stats.message_count
                self.start_ns = min(self.start_ns, stats.message_start_time)
                self.end_ns = max(self.end_ns, stats.message_end_time)

    @staticmethod
    def _summary(path: Path):
        try:
            with open(path, "rb") as f:
                summary = make_reader(f).get_summary()
        except (McapError, OSError, ValueError) as exc:
            raise BagError(f"{path} is not a complete MCAP file ({exc}); {REINDEX_HINT}") from None
        if summary is None:
            raise BagError(f"{path} has no summary; {REINDEX_HINT}")
        return summary

    def messages(self, topics: list[str] | None = None, start_ns: int | None = None) -> Iterator[BagMessage]:
        """Messages of ``topics`` (default all) with log time >= ``start_ns``, in log-time order."""

        def one_file(path):
            with open(path, "rb") as f:
                for _, channel, message in make_reader(f).iter_messages(
                    topics=topics, starting_at=start_ns, log_time_order=True
                ):
                    yield BagMessage(channel.topic, message.log_time, message.publish_time, message.data)

        yield from heapq.merge(*(one_file(p) for p in self.files), key=lambda m: m.log_time)
