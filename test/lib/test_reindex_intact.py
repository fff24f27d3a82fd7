"""``reindex`` of an intact bag keeps every message and drops nothing: its summary section is
rebuilt, not counted as unreadable bytes; a bag cut short still counts what it loses."""

from __future__ import annotations

from bag_cases import COUNT, write_bag
from conftest import run_cli

from cdpr_reconfig_ros.bag.reindex import reindex


def test_an_intact_bag_loses_nothing_and_says_so(tmp_path):
    bag = write_bag(tmp_path / "bag")
    result = reindex(bag)
    assert result["message_count"] == COUNT and result["dropped_bytes"] == 0
    again = reindex(bag)  # the rebuilt file is intact too
    assert again["message_count"] == COUNT and again["dropped_bytes"] == 0


def test_the_command_names_no_dropped_bytes_for_an_intact_bag(tmp_path):
    import os

    bag = write_bag(tmp_path / "bag")
    done = run_cli(dict(os.environ), "reindex", str(bag))
    assert done.returncode == 0, done.stderr
    assert f"{COUNT} messages recovered" in done.stdout and "unreadable" not in done.stdout


def test_a_bag_cut_short_counts_the_bytes_it_loses(tmp_path):
    bag = write_bag(tmp_path / "bag")
    reindex(bag)  # rewritten with a chunk per FLUSH_PERIOD of log time
    mcap = bag / "bag_0.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    result = reindex(bag)
    assert 0 < result["message_count"] < COUNT and result["dropped_bytes"] > 0
