"""Write a bag as ``ros2 bag record -s mcap`` does on Jazzy (rosbag2_storage_mcap ``mcap_storage.cpp``).

``DIR/DIR_0.mcap``: profile ``ros2``; per type a schema named ``pkg/msg/Type`` with encoding
``ros2msg`` (:mod:`.definitions`; ``unknown`` and empty when a ``.msg`` is missing, as rosbag2);
per topic a channel with message encoding ``cdr`` and metadata ``offered_qos_profiles`` (the YAML
string of :mod:`.qos`) and ``topic_type_hash``; messages with log time = receive time and publish
time [ns]; uncompressed chunks of at most 768 KiB (mcap's C++ default), and a chunk closed and
flushed to the file at least every ``flush_period`` s so that a killed recorder loses at most
that much; at the end a metadata record ``rosbag2`` (``serialized_metadata``) and the summary.
``DIR/metadata.yaml``: :mod:`.metadata`.

Write errors (a full disk, a removed directory, an I/O error) never leave half a record behind:
the mcap writer writes into memory and each flush moves whole records to the file, so the file
always ends on a whole record (what ``reindex`` recovers) and bytes that could not be written are
kept for another attempt. While a bag is written, ``DIR/.reserve`` holds enough of the disk to
finish it (the next chunk, the summary, metadata.yaml; grown as the bag grows); it is removed
before the end is written, so a recording that filled the disk is still finished.
"""

from __future__ import annotations

import os
import shutil
import sys
import time
from contextlib import suppress
from importlib.metadata import version
from pathlib import Path
from typing import IO, cast

from mcap.writer import CompressionType, Writer

from . import metadata as meta
from .definitions import DefinitionNotFound, full_text
from .qos import dump_profiles

CHUNK_SIZE = 768 * 1024  # bytes, mcap C++ McapWriterOptions::chunkSize default
#: s between chunk flushes of a recording (nodes.recorder); reindex closes chunks at this log-time spacing
FLUSH_PERIOD = 0.75
LIBRARY = f"cdpr_reconfig_ros bag writer (mcap-python {version('mcap')})"
RESERVE_NAME = ".reserve"  # the space reserve of a bag being written (removed when it is finished)
MESSAGE_RECORD = 31  # bytes of a Message record besides its data: opcode, length, channel, sequence, 2 times
CHUNK_INDEX = 96  # bytes of a chunk's ChunkIndex record in the summary (at most, empty compression) ...
CHUNK_INDEX_PER_CHANNEL = 12  # ... and per channel in the chunk (its message index offset)
RESERVE_MARGIN = 16 * 1024  # bytes: the fixed part of the summary and of metadata.yaml, with room to spare
RESERVE_BLOCK = os.urandom(64 * 1024)  # incompressible, so that a compressing filesystem reserves it too
OPEN_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC


class BagWriteError(Exception):
    """A bag file that cannot be written: ``path`` and the OS's ``reason`` (e.g. "No space left on device")."""

    def __init__(self, path: str | Path, reason: str, text: str = ""):
        super().__init__(text or f"cannot write {path}: {reason}")
        self.path, self.reason = Path(path), reason


class BagRemoved(BagWriteError):
    """The bag's file (or its whole directory) was deleted while it was written: nothing is left to finish."""

    def __init__(self, path: Path):
        gone = path if path.parent.exists() else path.parent
        super().__init__(gone, "removed", f"{gone} was removed while it was being written")


def reason(exc: OSError) -> str:
    """The OS's words for an error ("No space left on device"), never a bare number."""
    return exc.strerror or str(exc) or type(exc).__name__


class _Spool:
    """The stream the mcap writer writes to (it calls write, tell and flush only): bytes kept in
    memory until :meth:`McapBagFile.drain` writes them at ``offset``, where the file's last whole
    record ends; ``tell`` is a file offset."""

    def __init__(self) -> None:
        self.offset = 0
        self.data = bytearray()

    def write(self, data) -> int:
        self.data += data
        return len(data)

    def tell(self) -> int:
        return self.offset + len(self.data)

    def flush(self) -> None:
        """Nothing to do: :meth:`McapBagFile.drain` moves the bytes to the file."""


class SpaceReserve:
    """Bytes of a filesystem held by a file, given back (the file removed) before the end of a
    bag is written, so that a disk that filled up still has room for it."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.size = 0
        self._fd = os.open(self.path, OPEN_FLAGS, 0o600)

    def ensure(self, size: int) -> None:
        """Hold at least ``size`` bytes (rounded up to whole blocks); OSError when the disk has no more."""
        size = -(-size // len(RESERVE_BLOCK)) * len(RESERVE_BLOCK)
        while self.size < size:
            self.size += os.pwrite(self._fd, RESERVE_BLOCK[: size - self.size], self.size)

    def release(self) -> None:
        """Remove the file; on a disk that refuses even that, the bag's end fails to be written instead."""
        with suppress(OSError):
            os.close(self._fd)
        with suppress(OSError):
            self.path.unlink(missing_ok=True)


class McapBagFile:
    """One rosbag2 MCAP storage file being written; ``reserve`` (a path) keeps room to finish it.

    Every method that writes raises :class:`BagWriteError` (naming the file and the OS's reason)
    when the file cannot be written; the file then ends on its last whole record and what was not
    written is kept, so that :meth:`finish`, which first gives back the reserve, may still write
    everything. ``written_messages``: how many messages the file holds so far.
    """

    def __init__(self, path: Path, flush_period: float = 1.0, reserve: Path | None = None):
        self.path = Path(path)
        self.flush_period = float(flush_period)
        self._fd: int | None = os.open(self.path, OPEN_FLAGS, 0o644)
        self._stream = _Spool()
        # chunks are closed here (CHUNK_SIZE, flush_period), never by the mcap writer on its own
        self._mcap = Writer(cast(IO[bytes], self._stream), chunk_size=sys.maxsize, compression=CompressionType.NONE)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.topics: dict[str, meta.TopicInfo] = {}
        self.stats = meta.FileStats(self.path.name)
        self.written_messages = 0
        self._chunk_bytes = 0  # of the messages in the open chunk
        self._chunks = 0
        self._largest_write = 0  # bytes of the largest flush so far
        self._definition_bytes = 0  # of the schemas and channels
        self._flushed_at = time.monotonic()
        self._reserve: SpaceReserve | None = None
        try:
            self._reserve = SpaceReserve(reserve) if reserve else None
            self._mcap.start(profile="ros2", library=LIBRARY)
            self.drain()
            self._keep_reserve()
        except BaseException:
            self.abandon()
            raise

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
            data = definition[1].encode("utf-8")
            self._schemas[topic.type] = self._mcap.register_schema(topic.type, definition[0], data)
            self._definition_bytes += 32 + len(topic.type) + len(definition[0]) + len(data)
        channel_metadata = {
            "offered_qos_profiles": dump_profiles(topic.offered_qos_profiles),
            "topic_type_hash": topic.type_description_hash,
        }
        self._channels[topic.name] = self._mcap.register_channel(
            topic.name, topic.serialization_format, self._schemas[topic.type], channel_metadata
        )
        self._definition_bytes += 64 + len(topic.name) + sum(len(k) + len(v) for k, v in channel_metadata.items())
        self.topics[topic.name] = topic
        self._keep_reserve()

    def write(self, topic: str, data: bytes, log_time: int, publish_time: int | None = None) -> None:
        """One serialized message; times in ns since the epoch (publish time defaults to log time)."""
        self._mcap.add_message(
            self._channels[topic], int(log_time), bytes(data), int(log_time if publish_time is None else publish_time)
        )
        self.topics[topic].message_count += 1
        self.stats.add(int(log_time))
        self._chunk_bytes += len(data) + MESSAGE_RECORD
        if self._chunk_bytes > CHUNK_SIZE:
            self.flush()
        else:
            self.flush_if_due()

    def flush_if_due(self) -> None:
        """Close the open chunk and flush it to the file if the last flush is ``flush_period`` s old."""
        if time.monotonic() - self._flushed_at >= self.flush_period:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk and write it to the file; :class:`BagRemoved` when the file was deleted."""
        self._flushed_at = time.monotonic()
        if self._fd is not None and os.fstat(self._fd).st_nlink == 0:
            raise BagRemoved(self.path)
        if self._chunk_bytes:
            self._mcap.flush()
            self._chunks += 1
            self._chunk_bytes = 0
        self.drain()
        self._keep_reserve()

    def drain(self) -> None:
        """Write what the mcap writer wrote (whole records) where the file's last whole record ends."""
        if self._fd is None:
            raise BagWriteError(self.path, "the file is closed")
        pending = len(self._stream.data)
        done = 0
        try:
            with memoryview(self._stream.data) as view:
                while done < pending:
                    done += os.pwrite(self._fd, view[done:], self._stream.offset + done)
        except OSError as exc:
            raise BagWriteError(self.path, reason(exc)) from None
        self._stream.offset += pending
        self._stream.data = bytearray()
        self._largest_write = max(self._largest_write, pending)
        self.written_messages = self.stats.message_count

    def tail_bytes(self) -> int:
        """Bytes (an upper bound) that finishing the file and writing its bag's metadata.yaml takes:
        the next chunk (twice the largest written so far), the summary (schemas, channels, a chunk
        index per chunk) and the rosbag2 metadata, in the file and in metadata.yaml."""
        per_chunk = CHUNK_INDEX + CHUNK_INDEX_PER_CHANNEL * len(self._channels)
        return 2 * self._largest_write + 3 * self._definition_bytes + self._chunks * per_chunk + RESERVE_MARGIN

    def _keep_reserve(self) -> None:
        if self._reserve is None:
            return
        try:
            self._reserve.ensure(self.tail_bytes())
        except OSError as exc:  # the disk is full: what the reserve holds finishes the bag
            raise BagWriteError(self.path, reason(exc)) from None

    def _release_reserve(self) -> None:
        if self._reserve is not None:
            reserve, self._reserve = self._reserve, None
            reserve.release()

    def finish(self, serialized_metadata: str) -> None:
        """Write the ``rosbag2`` metadata record, the summary and the footer; close the file. On a
        BagWriteError the file is closed ending on its last whole record (``reindex`` recovers it)."""
        self._release_reserve()
        try:
            self._mcap.add_metadata("rosbag2", {"serialized_metadata": serialized_metadata})
            self._mcap.finish()
            self.drain()
            fd, self._fd = self._fd, None
            if fd is not None:  # drain() raised if it was not
                os.close(fd)
        except OSError as exc:  # from close: a network filesystem may report a write error only there
            self.abandon()
            raise BagWriteError(self.path, reason(exc)) from None
        except BaseException:
            self.abandon()
            raise

    def abandon(self) -> None:
        """Close the file unfinished, cut back to its last whole record where the disk allows (a
        failing disk leaves a partial record after it, which ``reindex`` drops)."""
        self._release_reserve()
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        with suppress(OSError):
            os.ftruncate(fd, self._stream.offset)
        with suppress(OSError):
            os.close(fd)


def ros_distro() -> str:
    """The ROS distribution named in a bag: $ROS_DISTRO, else the one this package targets."""
    return os.environ.get("ROS_DISTRO") or "jazzy"


def bag_information(files: list[McapBagFile], custom_data: dict | None = None) -> dict:
    """The ``rosbag2_bagfile_information`` of ``files`` (the storage files of one bag)."""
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
    return meta.bag_information([f.stats for f in files], list(topics.values()), ros_distro(), custom_data)


def finalise(directory: Path, files: list[McapBagFile], custom_data: dict | None = None) -> dict:
    """Finish ``files`` (in the bag directory) and write metadata.yaml; returns the bag information.
    BagWriteError naming the file that could not be written."""
    info = bag_information(files, custom_data)
    for f in files:
        f.finish(meta.dumps(info, wrapped=False))
    try:
        meta.write(directory, info)
    except OSError as exc:
        raise BagWriteError(exc.filename or Path(directory) / meta.FILE_NAME, reason(exc)) from None
    return info


class BagWriter:
    """A new bag directory ``DIR`` with ``DIR/DIR_0.mcap``; refuses a directory that exists.

    As a context manager (``with BagWriter(d) as w:``) the bag is closed at the end of the block,
    also when it ends with an exception: what was written until then is a complete bag. After a
    :class:`BagWriteError` (``failure``) the bag takes no more messages; :meth:`close` still
    finishes it with every message written before.
    """

    def __init__(self, directory: str | Path, flush_period: float = 1.0):
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=False)
        try:
            self.file = McapBagFile(
                self.directory / f"{self.directory.name}_0.mcap", flush_period, self.directory / RESERVE_NAME
            )
        except BaseException:
            shutil.rmtree(self.directory, ignore_errors=True)  # made here, empty but for the start of a file
            raise
        self.failure: BagWriteError | None = None
        self._closed: dict | BagWriteError | None = None

    @property
    def info(self) -> dict | None:
        """The finished bag's information (None until :meth:`close` finished it)."""
        return self._closed if isinstance(self._closed, dict) else None

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type, *_) -> None:
        try:
            self.close()
        except BagWriteError:
            if exc_type is None:
                raise  # else the block's own exception goes on

    def add_topic(self, name: str, type_name: str, offered_qos_profiles: list, type_description_hash: str = "") -> None:
        topic = meta.TopicInfo(name, type_name, list(offered_qos_profiles), type_description_hash)
        self._guarded(self.file.add_topic, topic)

    def write(self, topic: str, data: bytes, log_time: int, publish_time: int | None = None) -> None:
        self._guarded(self.file.write, topic, data, log_time, publish_time)

    def flush_if_due(self) -> None:
        self._guarded(self.file.flush_if_due)

    def _guarded(self, call, *args) -> None:
        """Run a write of the file; the first BagWriteError is kept as ``failure`` (and raised again
        by every later write)."""
        if self.failure is not None:
            raise self.failure
        try:
            call(*args)
        except BagWriteError as exc:
            self.failure = exc
            raise

    def close(self) -> dict:
        """Finish the .mcap and write metadata.yaml (once; later calls change nothing); returns
        the bag information. BagWriteError when that cannot be written: the .mcap then ends on its
        last whole record (``reindex`` recovers it); after :class:`BagRemoved` nothing is written."""
        if self._closed is None:
            try:
                if isinstance(self.failure, BagRemoved):
                    self.file.abandon()
                    raise self.failure
                self._closed = finalise(self.directory, [self.file])
            except BagWriteError as exc:
                self._closed = exc
        if isinstance(self._closed, BagWriteError):
            raise self._closed
        return self._closed
