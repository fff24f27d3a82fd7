"""``metadata.yaml`` of a rosbag2 bag as Jazzy writes it (rosbag2_storage ``yaml.hpp``, version 9).

``rosbag2_bagfile_information``: version, storage_identifier, duration {nanoseconds},
starting_time {nanoseconds_since_epoch}, message_count, topics_with_message_count (each
``topic_metadata`` {name, type, serialization_format, offered_qos_profiles (a list, see
:mod:`.qos`), type_description_hash} and message_count), compression_format, compression_mode,
relative_file_paths, files (path, starting_time, duration, message_count), custom_data,
ros_distro. Times in ns since the epoch; a bag without messages starts at 2^63 - 1, as rosbag2's.
"""

from __future__ import annotations

from contextlib import suppress
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .qos import normalise, parse_profiles

VERSION = 9
FILE_NAME = "metadata.yaml"
NO_START = 2**63 - 1  # rosbag2's starting_time of an empty bag (nanoseconds::max())


@dataclass
class TopicInfo:
    """One topic of a bag; ``offered_qos_profiles`` as in :mod:`.qos`."""

    name: str
    type: str
    offered_qos_profiles: list = field(default_factory=list)
    type_description_hash: str = ""
    serialization_format: str = "cdr"
    message_count: int = 0


@dataclass
class FileStats:
    """One storage file: its path relative to the bag directory, message count, first and last log time [ns]."""

    path: str
    message_count: int = 0
    start_ns: int = NO_START
    end_ns: int = 0

    def add(self, log_time: int) -> None:
        self.message_count += 1
        self.start_ns = min(self.start_ns, log_time)
        self.end_ns = max(self.end_ns, log_time)

    @property
    def duration_ns(self) -> int:
        return self.end_ns - self.start_ns if self.message_count else 0


def bag_information(
    files: list[FileStats], topics: list[TopicInfo], ros_distro: str, custom_data: dict | None = None
) -> dict:
    """The ``rosbag2_bagfile_information`` mapping."""
    count = sum(f.message_count for f in files)
    start = min((f.start_ns for f in files if f.message_count), default=NO_START)
    end = max((f.end_ns for f in files if f.message_count), default=start)
    return {
        "version": VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": end - start if count else 0},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type,
                    "serialization_format": t.serialization_format,
                    "offered_qos_profiles": [normalise(p) for p in t.offered_qos_profiles],
                    "type_description_hash": t.type_description_hash,
                },
                "message_count": t.message_count,
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.path for f in files],
        "files": [
            {
                "path": f.path,
                "starting_time": {"nanoseconds_since_epoch": f.start_ns},
                "duration": {"nanoseconds": f.duration_ns},
                "message_count": f.message_count,
            }
            for f in files
        ],
        "custom_data": custom_data or None,
        "ros_distro": ros_distro,
    }


class _Dumper(yaml.SafeDumper):
    """yaml-cpp's block style: sequences indented under their key, null as ``~``."""

    def increase_indent(self, flow=False, indentless=False):
        return super().increase_indent(flow, False)


_Dumper.add_representer(type(None), lambda dumper, _: dumper.represent_scalar("tag:yaml.org,2002:null", "~"))


def dumps(information: dict, wrapped: bool = True) -> str:
    """YAML text; ``wrapped`` puts it under ``rosbag2_bagfile_information`` (the file) or not (the
    ``serialized_metadata`` of the MCAP metadata record ``rosbag2``)."""
    data = {"rosbag2_bagfile_information": information} if wrapped else information
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, default_flow_style=False, allow_unicode=True)


def stage(directory: Path, information: dict) -> Path:
    """Write the text of ``DIR/metadata.yaml`` to ``DIR/metadata.yaml.tmp`` and return that path
    (replacing metadata.yaml with it commits it). OSError naming metadata.yaml when it cannot be
    written; no .tmp file is left behind then."""
    path = Path(directory) / FILE_NAME
    tmp = path.with_suffix(".yaml.tmp")
    try:
        tmp.write_text(dumps(information), encoding="utf-8")
    except OSError as exc:
        with suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    return tmp


def write(directory: Path, information: dict) -> Path:
    """Write ``DIR/metadata.yaml`` (via a temporary file, so a reader never sees half of it)."""
    path = Path(directory) / FILE_NAME
    stage(directory, information).replace(path)
    return path


def read(directory: Path) -> dict | None:
    """The ``rosbag2_bagfile_information`` of ``DIR/metadata.yaml``, None when there is none;
    raises ValueError naming the file and the problem when it is not a rosbag2 metadata file."""
    path = Path(directory) / FILE_NAME
    if not path.is_file():
        return None
    try:
        info = yaml.safe_load(path.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or "unreadable"
        raise ValueError(f"{path} is not valid YAML ({problem}{where}): cut short or damaged") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path} is not text (not UTF-8): not a rosbag2 bag's metadata file") from None
    except (TypeError, KeyError):
        raise ValueError(f"{path} has no rosbag2_bagfile_information: not a rosbag2 bag's metadata file") from None
    return info


def topics_of(information: dict) -> dict[str, TopicInfo]:
    """The topics of a metadata mapping (any version from 4 on) by name."""
    out = {}
    for entry in information.get("topics_with_message_count") or []:
        meta = entry["topic_metadata"]
        out[meta["name"]] = TopicInfo(
            meta["name"],
            meta["type"],
            parse_profiles(meta.get("offered_qos_profiles", [])),
            meta.get("type_description_hash", ""),
            meta.get("serialization_format", "cdr"),
            int(entry.get("message_count", 0)),
        )
    return out
