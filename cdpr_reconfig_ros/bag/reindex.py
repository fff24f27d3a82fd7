"""Rebuild a bag whose recorder was killed (like ``ros2 bag reindex``): each .mcap file is read
record by record up to its last complete record (a truncated tail, a missing summary and footer
are expected), its schemas, channels and messages are written again as a complete file in its
place, and metadata.yaml is written from what was recovered (a damaged metadata.yaml is ignored:
the files are the directory's ``*.mcap``). The chunks written are closed every
:data:`~.writer.FLUSH_PERIOD` s of log time, as the recorder closes its own, so a reindexed bag cut
short again loses about as little as a recording.
"""

from __future__ import annotations

import struct
from contextlib import suppress
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path

from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import MAGIC_SIZE, StreamReader, breakup_chunk

from . import metadata as meta
from .qos import parse_profiles
from .reader import BAD_MCAP, BagError, storage_files
from .writer import FLUSH_PERIOD, RESERVE_MARGIN, RESERVE_NAME, BagWriteError, McapBagFile, bag_information, reason

MAGIC = b"\x89MCAP0\r\n"
RECORD_HEAD = struct.Struct("<BQ")  # opcode, record length (MCAP spec)
FOOTER_OPCODE, DATA_END_OPCODE = 0x02, 0x0F
FLUSH_PERIOD_NS = int(FLUSH_PERIOD * 1e9)


@dataclass
class Recovered:
    """What one file held: schemas and channels by id, messages, and the bytes that were dropped."""

    schemas: dict
    channels: dict
    messages: list
    dropped_bytes: int


def complete_prefix(data: bytes) -> int:
    """Length of the part of ``data`` made of whole records (up to the data section's end)."""
    pos = MAGIC_SIZE
    while pos + RECORD_HEAD.size <= len(data):
        opcode, length = RECORD_HEAD.unpack_from(data, pos)
        end = pos + RECORD_HEAD.size + length
        if end > len(data) or opcode in (FOOTER_OPCODE, DATA_END_OPCODE):
            break
        pos = end
    return pos


def recover(path: Path) -> Recovered:
    """The readable content of one (possibly truncated) MCAP file."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise BagError(f"cannot read {path}: {exc.strerror}") from None
    if data[:MAGIC_SIZE] != MAGIC:
        raise BagError(f"{path} is not an MCAP file (it does not start with the MCAP magic bytes)")
    end = complete_prefix(data)
    out = Recovered({}, {}, [], 0 if _summary_follows(data, end) else len(data) - end)
    stream = BytesIO(data[:end])
    good = MAGIC_SIZE  # where the last whole record ended
    try:
        for record in StreamReader(stream, emit_chunks=True).records:
            for item in _unchunked(record, out):
                if isinstance(item, Schema):
                    out.schemas[item.id] = item
                elif isinstance(item, Channel):
                    out.channels[item.id] = item
                elif isinstance(item, Message) and item.channel_id in out.channels:
                    out.messages.append(item)
            good = stream.tell()
    except BAD_MCAP:  # EndOfFile after the last whole record (no footer), or a damaged record:
        out.dropped_bytes += end - good  # what came before it is kept, the rest dropped
    return out


def _summary_follows(data: bytes, end: int) -> bool:
    """Whether the records after ``end`` are a finished file's summary section (data end, summary,
    footer, closing magic): rebuilt, not dropped."""
    return end < len(data) and data[end] in (DATA_END_OPCODE, FOOTER_OPCODE) and data.endswith(MAGIC)


def _unchunked(record, out: Recovered):
    """The records of a chunk (none when its CRC or content is broken), or the record itself."""
    if not isinstance(record, Chunk):
        return [record]
    try:
        return breakup_chunk(record, validate_crc=True)
    except BAD_MCAP:
        out.dropped_bytes += len(record.data)
        return []


def _require_mcap_storage(directory: Path) -> None:
    """BagError when a readable metadata.yaml names another storage (a damaged one is rewritten)."""
    try:
        info = meta.read(directory)
    except ValueError:
        return
    storage = info.get("storage_identifier", "mcap") if isinstance(info, dict) else "mcap"
    if storage != "mcap":
        raise BagError(
            f"{directory / meta.FILE_NAME}: storage_identifier is {storage!r}; reindex rebuilds MCAP bags ('mcap') only"
        )


def reindex(directory: str | Path) -> dict:
    """Rewrite every .mcap file of the bag and its metadata.yaml; returns
    {"files", "message_count", "topics" (name -> count), "dropped_bytes"}. Each file is rebuilt
    as a copy beside it and metadata.yaml as a temporary file; only when all of them are written
    do they replace the originals, so a BagWriteError (naming the file and the OS's reason) leaves
    the bag as it was."""
    directory = Path(directory)
    _require_mcap_storage(directory)
    sources = storage_files(directory, use_metadata=False)
    with suppress(OSError):  # left by a killed recorder: its room is the copies' now
        (directory / RESERVE_NAME).unlink(missing_ok=True)
    copies = {path: path.with_name(path.name + ".reindex") for path in sources}
    files: list[McapBagFile] = []
    dropped = 0
    try:
        for path, copy in copies.items():
            got = recover(path)
            dropped += got.dropped_bytes
            copy.unlink(missing_ok=True)
            files.append(McapBagFile(copy, flush_period=float("inf")))
            _rewrite(got, files[-1])
            files[-1].stats.path = path.name
        info = bag_information(files)
        for f in files:
            f.finish(meta.dumps(info, wrapped=False))
        staged = meta.stage(directory, info)
    except BaseException as exc:
        for f in files:
            f.abandon()
        for copy in copies.values():
            with suppress(OSError):
                copy.unlink(missing_ok=True)
        if isinstance(exc, (OSError, BagWriteError)):
            raise _unchanged(directory, exc, sources) from None
        raise
    try:
        for path, copy in copies.items():
            copy.replace(path)
        staged.replace(directory / meta.FILE_NAME)
    except OSError as exc:  # a rename: needs no space, fails only on a failing disk
        raise BagWriteError(exc.filename or directory, reason(exc)) from None
    return {
        "files": [str(p) for p in sources],
        "message_count": info["message_count"],
        "topics": {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]},
        "dropped_bytes": dropped,
    }


def _rewrite(got: Recovered, out: McapBagFile) -> None:
    """Write what was recovered of one file, a chunk per FLUSH_PERIOD of log time."""
    for channel in got.channels.values():
        schema = got.schemas.get(channel.schema_id)
        try:
            profiles = parse_profiles(channel.metadata.get("offered_qos_profiles", ""))
        except (ValueError, KeyError, TypeError):
            profiles = []
        out.add_topic(
            meta.TopicInfo(
                channel.topic,
                schema.name if schema else "",
                profiles,
                channel.metadata.get("topic_type_hash", ""),
                channel.message_encoding,
            ),
            (schema.encoding, schema.data.decode("utf-8", "replace")) if schema else ("", ""),
        )
    chunk_start = None
    for message in sorted(got.messages, key=lambda m: m.log_time):
        if chunk_start is None or message.log_time - chunk_start >= FLUSH_PERIOD_NS:
            out.flush()
            chunk_start = message.log_time
        out.write(got.channels[message.channel_id].topic, message.data, message.log_time, message.publish_time)


def _unchanged(directory: Path, exc: OSError | BagWriteError, sources: list[Path]) -> BagWriteError:
    """The error of a reindex that wrote nothing: the file, the OS's reason, and the room it needs."""
    if isinstance(exc, BagWriteError):
        path, why = exc.path, exc.reason
    else:
        path, why = Path(exc.filename or directory), reason(exc)
    if path.name.endswith(".reindex"):
        path = path.with_name(f"{path.name} (the rebuilt copy of {path.name.removesuffix('.reindex')})")
    need = sum(p.stat().st_size for p in sources) + RESERVE_MARGIN
    return BagWriteError(
        path,
        why,
        f"cannot write {path}: {why}; {directory} is unchanged "
        f"(rebuilding it takes about {_size(need)} free beside it: a copy of its .mcap files and metadata.yaml)",
    )


def _size(n: int) -> str:
    return f"{n / 1e6:.1f} MB" if n >= 1e6 else f"{max(1, round(n / 1e3))} kB"
