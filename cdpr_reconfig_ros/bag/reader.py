"""Read a rosbag2 MCAP bag: its topics (type, offered QoS, schema) and its messages as raw CDR in
log-time order. Reads bags of any rosbag2 MCAP writer (ros2 bag, the ``rosbags`` package, ours):
the storage files are the ``relative_file_paths`` of metadata.yaml, else the directory's
``*.mcap``; a topic's QoS comes from metadata.yaml, else from its channel metadata.
"""

from __future__ import annotations

import heapq
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from mcap.exceptions import EndOfFile, McapError
from mcap.reader import make_reader

from ..errors import BagError
from . import metadata as meta
from .qos import parse_profiles

REINDEX_HINT = "if its recorder was killed, `cdpr-reconfig reindex DIR` recovers it"
#: what mcap's readers raise on a damaged file
BAD_MCAP = (
    McapError,
    struct.error,
    ValueError,
    EOFError,
    IndexError,
    KeyError,
    UnicodeDecodeError,
    OverflowError,
    MemoryError,
)  # a bogus record length: OverflowError or MemoryError


def damage(exc: BaseException) -> str:
    """What is wrong with an MCAP file, in words, from the exception its reader raised."""
    if isinstance(exc, KeyError):
        return f"a record refers to id {exc.args[0] if exc.args else '?'}, which the file never defines"
    if isinstance(exc, (EndOfFile, EOFError, struct.error)):
        return "the file ends inside a record"
    if isinstance(exc, (OverflowError, MemoryError)):
        return "a record gives an impossible length"
    text = str(exc)
    return f"{type(exc).__name__}: {text}" if text else f"damaged content ({type(exc).__name__})"


@dataclass(frozen=True)
class BagMessage:
    """One message: topic, log (receive) and publish time [ns since the epoch], serialized CDR bytes."""

    topic: str
    log_time: int
    publish_time: int
    data: bytes


def storage_files(directory: Path, use_metadata: bool = True) -> list[Path]:
    """The bag's .mcap files: metadata.yaml's ``relative_file_paths`` (unless ``use_metadata`` is
    false), else the directory's ``*.mcap``; raises BagError naming the directory or file."""
    directory = Path(directory)
    if not directory.exists():
        raise BagError(f"{directory} does not exist")
    if not directory.is_dir():
        raise BagError(f"{directory} is not a directory (a rosbag2 bag is a directory with metadata.yaml)")
    info = read_metadata(directory) if use_metadata else None
    names = (info or {}).get("relative_file_paths")
    if names:
        if not isinstance(names, list) or not all(isinstance(n, str) and n for n in names):
            raise BagError(f"{directory / meta.FILE_NAME}: relative_file_paths must list file names, got {names!r}")
        files = [directory / n for n in names]
    else:
        files = sorted(directory.glob("*.mcap"))
    if not files:
        raise BagError(f"{directory} holds no .mcap file: not a rosbag2 MCAP bag")
    missing = [str(f) for f in files if not f.is_file()]
    if missing:
        raise BagError(f"{missing[0]} (listed in {directory / meta.FILE_NAME}) does not exist")
    return files


def read_metadata(directory: Path) -> dict | None:
    """metadata.yaml of a bag (None when there is none); BagError when it is unreadable or names
    another storage than MCAP."""
    path = Path(directory) / meta.FILE_NAME
    try:
        info = meta.read(directory)
    except (ValueError, OSError) as exc:
        raise BagError(str(exc) if isinstance(exc, ValueError) else f"cannot read {path}: {exc.strerror}") from None
    if info is None:
        return None
    if not isinstance(info, dict):
        raise BagError(f"{path} is not a rosbag2 metadata file (rosbag2_bagfile_information is not a mapping)")
    storage = info.get("storage_identifier", "mcap")
    if storage != "mcap":
        raise BagError(f"{path}: storage_identifier is {storage!r}; only MCAP bags ('mcap') are read")
    return info


class Bag:
    """An open bag: ``topics`` (name -> TopicInfo), ``start_ns`` and ``end_ns`` (first and last
    log time [ns]), ``message_count``."""

    def __init__(self, directory: str | Path):
        self.directory = Path(directory)
        self.files = storage_files(self.directory)
        info = read_metadata(self.directory)
        try:
            recorded = meta.topics_of(info) if info else {}
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            path = self.directory / meta.FILE_NAME
            raise BagError(f"{path}: topics_with_message_count is malformed ({damage(exc)})") from None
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
        except OSError as exc:
            raise BagError(f"cannot read {path}: {exc.strerror}") from None
        except BAD_MCAP as exc:
            raise BagError(f"{path} is not a complete MCAP file ({damage(exc)}); {REINDEX_HINT}") from None
        if summary is None:
            raise BagError(f"{path} has no summary; {REINDEX_HINT}")
        return summary

    def messages(self, topics: list[str] | None = None, start_ns: int | None = None) -> Iterator[BagMessage]:
        """Messages of ``topics`` (default all) with log time >= ``start_ns``, in log-time order."""

        def one_file(path):
            try:
                with open(path, "rb") as f:
                    for _, channel, message in make_reader(f).iter_messages(
                        topics=topics, starting_at=start_ns, log_time_order=True
                    ):
                        yield BagMessage(channel.topic, message.log_time, message.publish_time, message.data)
            except OSError as exc:
                raise BagError(f"cannot read {path}: {exc.strerror}") from None
            except BAD_MCAP as exc:
                raise BagError(f"{path}: a message cannot be read ({damage(exc)}); {REINDEX_HINT}") from None

        yield from heapq.merge(*(one_file(p) for p in self.files), key=lambda m: m.log_time)
