"""Bags that cannot be read: ``report``, ``replay`` and ``reindex`` each exit 2 with one line that
names the file and the problem in words (no traceback, no bare number, no empty parentheses), and
a reindexed bag is chunked as finely as a recording, so that cut in half again it still recovers
most of its messages."""

import re

import pytest
import yaml
from bag_cases import COUNT, write_bag

from cdpr_reconfig_ros.bag.reader import Bag
from cdpr_reconfig_ros.bag.reindex import reindex
from cdpr_reconfig_ros.bag.writer import FLUSH_PERIOD
from cdpr_reconfig_ros.cli.main import main


def cut(path, fraction=0.5):
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * fraction)])


def test_a_reindexed_bag_cut_in_half_still_recovers_most_of_its_messages(tmp_path):
    bag = write_bag(tmp_path / "run")
    mcap = bag / "run_0.mcap"
    cut(mcap)
    assert reindex(bag)["message_count"] == 0  # the writer's single 768 KiB chunk was never finished
    bag = write_bag(tmp_path / "again")
    mcap = bag / "again_0.mcap"
    reindex(bag)  # a complete bag: rewritten with a chunk per FLUSH_PERIOD of log time
    assert Bag(bag).message_count == COUNT
    cut(mcap)
    recovered = reindex(bag)["message_count"]
    assert recovered >= 0.4 * COUNT, recovered
    messages = list(Bag(bag).messages())
    assert len(messages) == recovered and messages[-1].log_time - messages[0].log_time > 4e9
    # what is lost is the chunk the cut fell into: at most one FLUSH_PERIOD of messages past half
    assert recovered >= COUNT / 2 - FLUSH_PERIOD / 0.02 - 5


def _bag(tmp_path):
    return write_bag(tmp_path / "bag", flush_period=FLUSH_PERIOD)


def _empty_dir(tmp_path):
    (tmp_path / "empty").mkdir()
    return tmp_path / "empty", "empty"


def _not_a_bag(tmp_path):
    path = tmp_path / "notes.txt"
    path.write_text("not a bag\n")
    return path, "notes.txt"


def _truncated_metadata(tmp_path):
    bag = _bag(tmp_path)
    meta = bag / "metadata.yaml"
    text = meta.read_text()
    meta.write_text(text[: len(text) // 3] + "\n  - [unclosed")
    return bag, "metadata.yaml"


def _wrong_storage(tmp_path):
    bag = _bag(tmp_path)
    meta = bag / "metadata.yaml"
    info = yaml.safe_load(meta.read_text())
    info["rosbag2_bagfile_information"]["storage_identifier"] = "sqlite3"
    meta.write_text(yaml.safe_dump(info))
    (bag / "bag_0.mcap").rename(bag / "bag_0.db3")
    return bag, "sqlite3"


def _file_missing(tmp_path):
    bag = _bag(tmp_path)
    (bag / "bag_0.mcap").unlink()
    return bag, {"report": "bag_0.mcap", "replay": "bag_0.mcap", "reindex": "no .mcap file"}  # reindex: on disk


def _garbage_mcap(tmp_path):
    bag = _bag(tmp_path)
    (bag / "bag_0.mcap").write_bytes(bytes(range(256)) * 64)
    return bag, "bag_0.mcap"


def _garbage_after_the_magic(tmp_path):
    bag = _bag(tmp_path)
    mcap = bag / "bag_0.mcap"
    mcap.write_bytes(mcap.read_bytes()[:8] + b"\x01\xff\xff\xff\xff\xff\xff\x00\x00" + bytes(range(256)) * 64)
    return bag, "bag_0.mcap"


def _damaged_chunk(tmp_path):
    bag = _bag(tmp_path)  # its summary intact: the damage shows only while the messages are read
    mcap = bag / "bag_0.mcap"
    data = bytearray(mcap.read_bytes())
    third = len(data) // 3
    data[third : third + 2000] = bytes(b ^ 0xFF for b in data[third : third + 2000])
    mcap.write_bytes(bytes(data))
    return bag, "a message cannot be read"


CASES = {
    "empty dir": (_empty_dir, ("report", "replay", "reindex")),
    "not a bag": (_not_a_bag, ("report", "replay", "reindex")),
    "truncated metadata.yaml": (_truncated_metadata, ("report", "replay")),
    "wrong storage": (_wrong_storage, ("report", "replay", "reindex")),
    "a file missing": (_file_missing, ("report", "replay", "reindex")),
    "garbage MCAP": (_garbage_mcap, ("report", "replay", "reindex")),
    "garbage after the magic": (_garbage_after_the_magic, ("report", "replay")),
    "damaged chunk": (_damaged_chunk, ("replay",)),
}


def run(command: str, bag, tmp_path) -> list[str]:
    if command == "report":
        return ["report", str(bag), "--output", str(tmp_path / "out")]
    return [command, str(bag)]


@pytest.mark.parametrize("case", CASES)
def test_every_bad_bag_is_named_with_its_problem_in_words(case, tmp_path, capsys):
    make, commands = CASES[case]
    bag, named = make(tmp_path)
    for command in commands:
        needle = named[command] if isinstance(named, dict) else named
        code = main(run(command, bag, tmp_path))
        err = capsys.readouterr().err
        assert code == 2, (command, err)
        [line] = err.strip().splitlines()
        assert line.startswith(f"cdpr-reconfig {command}: error: DIR: ") and needle in line, line
        assert str(tmp_path) in line, line  # the file or directory, by its path
        assert "()" not in line and not re.search(r"DIR: \d+$", line) and "Traceback" not in line, line
        words = re.sub(r"\S*/\S*", "", line.split("DIR: ", 1)[1])
        assert len(re.findall(r"[a-z]{3,}", words)) >= 3, line  # the problem, in words


def test_reindex_rebuilds_a_truncated_metadata_file(tmp_path, capsys):
    bag, _ = _truncated_metadata(tmp_path)
    assert main(["reindex", str(bag)]) == 0
    assert f"{COUNT} messages recovered" in capsys.readouterr().out
    assert Bag(bag).message_count == COUNT


def test_reindex_of_garbage_after_the_magic_recovers_nothing_and_says_what_it_dropped(tmp_path, capsys):
    bag, _ = _garbage_after_the_magic(tmp_path)
    assert main(["reindex", str(bag)]) == 0
    out = capsys.readouterr().out
    assert "0 messages recovered" in out and "unreadable bytes" in out
