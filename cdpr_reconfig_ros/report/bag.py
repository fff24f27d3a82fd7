"""Opening a recorded rosbag2 bag directory (Jazzy layout, MCAP storage) and decoding its messages.

The messages are decoded from the ``ros2msg`` schemas embedded in the .mcap file (mcap's reader
with mcap-ros2-support's decoder), so a bag is read without ROS and without the project's message
packages: the decoded messages have the fields of the .msg definitions as attributes.
"""

from __future__ import annotations

import struct
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from ..bag.reader import REINDEX_HINT
from ..errors import InputError
from ..yamlfile import parse_yaml

ARGUMENT = "DIR"  # the bag directory argument of ``cdpr-reconfig report``


@dataclass(frozen=True)
class BagMessage:
    """One decoded message of a bag."""

    topic: str
    log_time_ns: int  # ns since the epoch: when the recorder received it
    message: object  # the decoded message (attributes as in its .msg definition)


def bag_files(bag_dir: str | Path) -> list[Path]:
    """The .mcap files of a rosbag2 bag directory, as its metadata.yaml lists them; InputError
    naming ``DIR`` when the directory is missing, has no metadata.yaml or is not an MCAP bag."""
    bag = Path(bag_dir)
    if not bag.exists():
        raise InputError(ARGUMENT, f"{bag} does not exist")
    if not bag.is_dir():
        raise InputError(ARGUMENT, f"{bag} is not a directory (a rosbag2 bag is a directory with metadata.yaml)")
    meta_path = bag / "metadata.yaml"
    try:
        text = meta_path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(ARGUMENT, f"{bag} has no metadata.yaml: not a rosbag2 bag directory; {REINDEX_HINT}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(ARGUMENT, f"cannot read {meta_path}: {exc}") from None
    data = parse_yaml(text, ARGUMENT, str(meta_path))
    info = data.get("rosbag2_bagfile_information") if isinstance(data, dict) else None
    if not isinstance(info, dict):
        raise InputError(ARGUMENT, f"{meta_path} has no rosbag2_bagfile_information: not a rosbag2 bag")
    storage = info.get("storage_identifier")
    if storage != "mcap":
        raise InputError(ARGUMENT, f"{meta_path}: storage_identifier is {storage!r}; only MCAP bags ('mcap') are read")
    names = info.get("relative_file_paths")
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise InputError(ARGUMENT, f"{meta_path}: relative_file_paths must list the bag's .mcap files, got {names!r}")
    files = [bag / name for name in names]
    for path in files:
        if not path.is_file():
            raise InputError(ARGUMENT, f"{path} (listed in metadata.yaml) does not exist")
    return files


def read_messages(bag_dir: str | Path, topics: Iterable[str]) -> list[BagMessage]:
    """Every message on ``topics`` in the bag, decoded, in log-time order; InputError naming
    ``DIR`` and the file (and topic) when a file is not MCAP or a message does not decode."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    topics = list(topics)
    bad = (McapError, struct.error, ValueError, EOFError, IndexError, KeyError, UnicodeDecodeError)
    out: list[BagMessage] = []
    for path in bag_files(bag_dir):
        topic = None
        try:
            with path.open("rb") as stream:
                reader = make_reader(stream, decoder_factories=[DecoderFactory()])
                profile = reader.get_header().profile
                if profile != "ros2":
                    raise InputError(ARGUMENT, f"{path}: MCAP profile {profile!r}, expected 'ros2' (a rosbag2 file)")
                for _schema, channel, message, decoded in reader.iter_decoded_messages(topics=topics):
                    topic = channel.topic
                    out.append(BagMessage(topic, message.log_time, decoded))
        except bad as exc:
            where = f" (topic {topic})" if topic else ""
            raise InputError(
                ARGUMENT,
                f"{path}{where} cannot be read as a ROS 2 MCAP file ({exc or type(exc).__name__}); {REINDEX_HINT}",
            ) from None
    out.sort(key=lambda m: m.log_time_ns)
    return out
