"""The bag library without ROS: rosbag2's ros2msg schema text, the QoS and metadata.yaml forms,
a bag written here read by the independent reader ``rosbags``, and a truncated file recovered."""

import re

import pytest
import yaml

from cdpr_reconfig_ros import names
from cdpr_reconfig_ros.bag import definitions, metadata, qos
from cdpr_reconfig_ros.bag.reader import Bag, BagError
from cdpr_reconfig_ros.bag.reindex import RECORD_HEAD, complete_prefix, reindex
from cdpr_reconfig_ros.bag.writer import BagWriter

LATCHED_OFFER = {
    "history": "unknown",
    "depth": 0,
    "reliability": "reliable",
    "durability": "transient_local",
    "deadline": qos.INFINITE,
    "lifespan": qos.INFINITE,
    "liveliness": "automatic",
    "liveliness_lease_duration": qos.INFINITE,
    "avoid_ros_namespace_conventions": False,
}


def test_schema_text_embeds_every_dependency_once_depth_first_in_sorted_order():
    text = definitions.full_text("geometry_msgs/msg/PoseStamped")
    blocks = text.split("\n" + "=" * 80 + "\n")
    assert blocks[0] == definitions.msg_file("geometry_msgs/msg/PoseStamped").read_text()
    names = [b.split("\n", 1)[0] for b in blocks[1:]]
    # PoseStamped: std_msgs/Header header, Pose pose -> sorted:
    # geometry_msgs/Pose (Point, Quaternion), std_msgs/Header (Time)
    assert names == [
        "MSG: geometry_msgs/Pose",
        "MSG: geometry_msgs/Point",
        "MSG: geometry_msgs/Quaternion",
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
    ]
    for block in blocks[1:]:
        name, body = block.split("\n", 1)
        assert body == definitions.msg_file(name[5:]).read_text()  # comments kept, as rosbag2


def test_schema_text_of_the_plan_has_its_custom_and_standard_types():
    text = definitions.full_text("cdpr_reconfig_interfaces/msg/ReconfigurationPlan")
    names = re.findall(r"^MSG: (\S+)$", text, re.M)
    assert len(names) == len(set(names))
    assert {
        "cdpr_reconfig_interfaces/CableConnection",
        "cdpr_reconfig_interfaces/ReconfigurationStep",
        "std_msgs/Header",
        "geometry_msgs/Pose",
        "builtin_interfaces/Time",
    } <= set(names)
    with pytest.raises(definitions.DefinitionNotFound):
        definitions.full_text("no_such_pkg/msg/Thing")


def test_qos_profiles_of_old_bags_read_as_version_9():
    v8 = (
        "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 1\n  deadline:\n    sec: 2147483647\n"
        "    nsec: 4294967295\n  lifespan:\n    sec: 0\n    nsec: 0\n  liveliness: 1\n"
        "  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n  avoid_ros_namespace_conventions: false"
    )
    [p] = qos.parse_profiles(v8)
    assert p["history"] == "unknown" and p["reliability"] == "reliable" and p["durability"] == "transient_local"
    assert p["deadline"] == qos.INFINITE  # Fast DDS's Foxy "infinity"
    assert qos.parse_profiles(qos.dump_profiles([p])) == [p]
    play = qos.playback_profile([p, dict(p, depth=5)])
    assert (play["history"], play["depth"], play["durability"]) == ("keep_last", 10, "transient_local")
    assert qos.playback_profile([p, dict(p, durability="volatile")]) == qos.DEFAULT  # mixed offers


def _write_bag(path, n=30):
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    w = BagWriter(path, flush_period=0.0)  # a chunk per message
    w.add_topic(names.absolute(names.ROBOT_DESCRIPTION), "std_msgs/msg/String", [LATCHED_OFFER])
    for i in range(n):
        w.write(
            names.absolute(names.ROBOT_DESCRIPTION),
            serialize_message(String(data=f"m{i}")),
            1_000_000_000 + i * 1000,
            7 + i,
        )
    return w


def test_written_bag_is_rosbag2_layout_and_rosbags_reads_it(tmp_path):
    from rosbags.highlevel import AnyReader

    bag_dir = tmp_path / "run"
    _write_bag(bag_dir).close()
    assert sorted(p.name for p in bag_dir.iterdir()) == ["metadata.yaml", "run_0.mcap"]
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap" and info["message_count"] == 30
    assert info["relative_file_paths"] == ["run_0.mcap"] and info["duration"] == {"nanoseconds": 29000}
    [topic] = info["topics_with_message_count"]
    assert topic["topic_metadata"]["offered_qos_profiles"] == [LATCHED_OFFER] and topic["message_count"] == 30
    with AnyReader([bag_dir]) as reader:
        [conn] = reader.connections
        assert conn.ext.offered_qos_profiles[0].durability.name == "TRANSIENT_LOCAL"
        got = [(t, reader.deserialize(raw, conn.msgtype).data) for _, t, raw in reader.messages()]
    assert got == [(1_000_000_000 + i * 1000, f"m{i}") for i in range(30)]
    bag = Bag(bag_dir)
    assert [m.publish_time for m in bag.messages()] == [7 + i for i in range(30)]
    assert [m.log_time for m in bag.messages(start_ns=1_000_010_000)][0] == 1_000_010_000
    with pytest.raises(FileExistsError):
        BagWriter(bag_dir)


def _last_chunk_offset(data: bytes) -> int:
    pos, last = 8, None
    while pos < len(data) - 8:
        opcode, length = RECORD_HEAD.unpack_from(data, pos)
        last = pos if opcode == 0x06 else last
        pos += RECORD_HEAD.size + length
    return last


def test_a_truncated_file_is_recovered_up_to_its_last_whole_chunk(tmp_path):
    from rosbags.highlevel import AnyReader

    bag_dir = tmp_path / "killed"
    w = _write_bag(bag_dir)
    w.file._stream.flush()
    mcap = bag_dir / "killed_0.mcap"
    data = mcap.read_bytes()
    cut = _last_chunk_offset(data) + 20
    mcap.write_bytes(data[:cut])  # as a killed recorder leaves it: no summary, no footer, half a chunk
    assert not (bag_dir / "metadata.yaml").exists()
    with pytest.raises(BagError, match="reindex DIR"):
        Bag(bag_dir)
    assert complete_prefix(mcap.read_bytes()) == cut - 20
    result = reindex(bag_dir)
    assert result["message_count"] == 29 and result["topics"] == {names.absolute(names.ROBOT_DESCRIPTION): 29}
    with AnyReader([bag_dir]) as reader:
        assert [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages()] == [
            f"m{i}" for i in range(29)
        ]
    assert metadata.topics_of(metadata.read(bag_dir))[names.absolute(names.ROBOT_DESCRIPTION)].offered_qos_profiles == [
        LATCHED_OFFER
    ]


def test_a_bag_writer_block_closes_the_bag_also_on_an_exception(tmp_path):
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    bag_dir = tmp_path / "interrupted"
    with pytest.raises(RuntimeError, match="stopped mid-run"):
        with BagWriter(bag_dir) as w:
            w.add_topic(names.absolute(names.ROBOT_DESCRIPTION), "std_msgs/msg/String", [LATCHED_OFFER])
            w.write(names.absolute(names.ROBOT_DESCRIPTION), serialize_message(String(data="kept")), 5_000)
            raise RuntimeError("stopped mid-run")
    info = metadata.read(bag_dir)
    assert info["message_count"] == 1 and [m.log_time for m in Bag(bag_dir).messages()] == [5_000]
    assert w.close() is w.info and metadata.read(bag_dir) == info  # closed once: a second close changes nothing
