"""Opening a recorded rosbag2 bag directory (Jazzy layout, MCAP storage) and decoding its messages.

The messages are decoded from the ``ros2msg`` schemas embedded in the .mcap file (mcap's reader
with mcap-ros2-support's decoder), so a bag is read without ROS and without the project's message
packages: the decoded messages have the fields of the .msg definitions as attributes.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..bag.metadata import FILE_NAME
from ..bag.reader import BAD_MCAP, REINDEX_HINT, BagError, damage, storage_files
from ..errors import InputError

ARGUMENT = "DIR"  # the bag directory argument of ``cdpr-reconfig report``


@dataclass(frozen=True)
class BagMessage:
    """One decoded message of a bag."""

    topic: str
    log_time_ns: int  # ns since the epoch: when the recorder received it
    message: Any  # the decoded message (attributes as in its .msg definition)


def bag_files(bag_dir: str | Path) -> list[Path]:
    """The .mcap files of a rosbag2 bag directory, as its metadata.yaml lists them; InputError
    naming ``DIR``, the file and the problem when the directory is missing, has no metadata.yaml
    or is not an MCAP bag."""
    bag = Path(bag_dir)
    if bag.is_dir() and not (bag / FILE_NAME).exists():
        raise InputError(ARGUMENT, f"{bag} has no {FILE_NAME}: not a rosbag2 bag directory; {REINDEX_HINT}")
    try:
        return storage_files(bag)
    except BagError as exc:
        raise InputError(ARGUMENT, str(exc)) from None


def read_messages(bag_dir: str | Path, topics: Iterable[str]) -> list[BagMessage]:
    """Every message on ``topics`` in the bag, decoded, in log-time order; InputError naming
    ``DIR`` and the file (and topic) when a file is not MCAP or a message does not decode."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    topics = list(topics)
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
        except OSError as exc:
            raise InputError(ARGUMENT, f"cannot read {path}: {exc.strerror}") from None
        except BAD_MCAP as exc:
            where = f" (topic {topic})" if topic else ""
            raise InputError(
                ARGUMENT, f"{path}{where} cannot be read as a ROS 2 MCAP file ({damage(exc)}); {REINDEX_HINT}"
            ) from None
    out.sort(key=lambda m: m.log_time_ns)
    return out
