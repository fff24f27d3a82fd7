"""Recording, replay and reindex over real DDS: ``cdpr-reconfig record`` of messages published
here (read back by the independent reader ``rosbags`` and by mcap's ROS 2 decoder), ``replay``
into subscribers of this process (in order; a late subscriber still gets the transient-local
plan), a bag written by ``rosbags``' writer replayed, a SIGKILLed recording recovered by
``reindex``, and the bad-input cases."""

import signal
import sys
import time
from functools import partial
from pathlib import Path

import yaml
from conftest import run_cli

from cdpr_reconfig_ros import names

CLI = str(Path(sys.executable).parent / "cdpr-reconfig")
PLAN_TOPIC, POSE_TOPIC, ROBOT_TOPIC = (
    names.absolute(names.RECONFIGURATION_PLAN),
    names.absolute(names.PLATFORM_POSE),
    names.absolute(names.ROBOT_DESCRIPTION),
)


cli = partial(run_cli, timeout=30)


def _plan():
    from cdpr_reconfig_interfaces.msg import CableConnection, ReconfigurationPlan, ReconfigurationStep

    step = ReconfigurationStep(
        action=1,
        cable=CableConnection(frame_anchor=8, platform_anchor=1),
        tensions=[float(t) for t in (10.5, 20.25, 30.0)],
        min_eigenvalue=2.5,
    )
    return ReconfigurationPlan(
        success=True,
        message="plan for the test",
        robot_name="copacabana",
        max_cables=12,
        steps=[step],
        planning_time=0.75,
    )


def _pose(x: float):
    from geometry_msgs.msg import PoseStamped

    msg = PoseStamped()
    msg.header.frame_id = "world"
    msg.pose.position.x = float(x)
    msg.pose.orientation.w = 1.0
    return msg


def _spin_for(executor, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)


def _spin_until(executor, done, timeout):
    """Spin until ``done()`` or ``timeout`` s passed (the assertions after it tell what is missing)."""
    end = time.monotonic() + timeout
    while not done() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)


def _recorded(bag_dir) -> int:
    """Messages the recorder has flushed to its (unfinished) .mcap file so far."""
    from cdpr_reconfig_ros.bag.reindex import recover

    return len(recover(bag_dir / f"{bag_dir.name}_0.mcap").messages)


def _record(ros_process, bag_dir, *topics_wanted):
    rec = ros_process([CLI, "record", "--output", str(bag_dir)], ready="record: recording to", timeout_sec=60)
    for topic in topics_wanted:
        _wait_output(rec, f"recording {topic} ", 60)
    return rec


def _wait_output(proc, text, timeout):
    """Wait until some line of ``proc`` (read so far or later) contains ``text``."""
    end = time.monotonic() + timeout
    while not any(text in line for line in proc.lines):
        assert time.monotonic() < end, f"no {text!r} within {timeout} s:\n{proc.output()}"
        time.sleep(0.05)


def _publishers(node):
    from cdpr_reconfig_interfaces.msg import ReconfigurationPlan
    from geometry_msgs.msg import PoseStamped

    from cdpr_reconfig_ros.nodes.qos import LATCHED, STATE

    return node.create_publisher(ReconfigurationPlan, PLAN_TOPIC, LATCHED), node.create_publisher(
        PoseStamped, POSE_TOPIC, STATE
    )


def test_a_recorded_run_reads_back_with_rosbags_and_the_mcap_ros2_decoder(ros_process, ros_node, tmp_path):
    from rosbags.highlevel import AnyReader
    from std_msgs.msg import String

    from cdpr_reconfig_ros.nodes.qos import LATCHED

    node, executor = ros_node("bag_test_publisher")
    plan_pub, pose_pub = _publishers(node)
    plan_pub.publish(_plan())  # before the recorder starts: it must ask for transient local to get it
    bag_dir = tmp_path / "run"
    rec = _record(ros_process, bag_dir, PLAN_TOPIC, POSE_TOPIC)
    _spin_until(executor, lambda: pose_pub.get_subscription_count() == 1, 60)  # the recorder matched
    for i in range(20):
        pose_pub.publish(_pose(i * 0.1))
        _spin_for(executor, 0.02)
    robot_pub = node.create_publisher(String, ROBOT_TOPIC, LATCHED)  # a topic that appears later
    robot_pub.publish(String(data="name: copacabana\n"))
    _wait_output(rec, f"recording {ROBOT_TOPIC} ", 60)
    _spin_until(executor, lambda: _recorded(bag_dir) == 22, 60)  # flushed every 0.75 s
    rec.popen.send_signal(signal.SIGINT)
    assert rec.wait(15) == 0, rec.output()
    assert "recorded 22 messages on 3 topics" in rec.output()

    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    [plan_qos] = topics[PLAN_TOPIC]["topic_metadata"]["offered_qos_profiles"]
    assert plan_qos["durability"] == "transient_local" and plan_qos["reliability"] == "reliable"
    assert topics[POSE_TOPIC]["topic_metadata"]["offered_qos_profiles"][0]["durability"] == "volatile"

    with AnyReader([bag_dir]) as reader:  # types registered from the bag's embedded ros2msg schemas
        by_topic = {}
        for conn, _, raw in reader.messages():
            by_topic.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
        plan_conn = next(c for c in reader.connections if c.topic == PLAN_TOPIC)
        assert plan_conn.ext.offered_qos_profiles[0].durability.name == "TRANSIENT_LOCAL"
    [plan] = by_topic[PLAN_TOPIC]
    assert (plan.message, plan.max_cables, plan.planning_time) == ("plan for the test", 12, 0.75)
    assert plan.steps[0].cable.frame_anchor == 8 and list(plan.steps[0].tensions) == [10.5, 20.25, 30.0]
    assert [round(p.pose.position.x, 9) for p in by_topic[POSE_TOPIC]] == [round(i * 0.1, 9) for i in range(20)]
    assert [s.data for s in by_topic[ROBOT_TOPIC]] == ["name: copacabana\n"]

    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(bag_dir / "run_0.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        decoded = [(ch.topic, msg) for _, ch, _, msg in reader.iter_decoded_messages(topics=[PLAN_TOPIC])]
    assert decoded[0][1].message == "plan for the test" and decoded[0][1].steps[0].min_eigenvalue == 2.5


def _write_bag(bag_dir, plan_at_s=0.0, poses=20, period_s=0.1):
    """A bag with the plan (transient local) and ``poses`` poses ``period_s`` apart (volatile)."""
    from rclpy.serialization import serialize_message

    from cdpr_reconfig_ros.bag.writer import BagWriter
    from cdpr_reconfig_ros.nodes.qos import LATCHED, STATE, profile_dict

    t0 = 1_700_000_000 * 10**9
    w = BagWriter(bag_dir)
    w.add_topic(PLAN_TOPIC, "cdpr_reconfig_interfaces/msg/ReconfigurationPlan", [profile_dict(LATCHED)])
    w.add_topic(POSE_TOPIC, "geometry_msgs/msg/PoseStamped", [profile_dict(STATE)])
    w.write(PLAN_TOPIC, serialize_message(_plan()), t0 + int(plan_at_s * 1e9))
    for i in range(poses):
        w.write(POSE_TOPIC, serialize_message(_pose(i)), t0 + int(i * period_s * 1e9))
    w.close()


def _subscribe(node, got, topics=(PLAN_TOPIC, POSE_TOPIC)):
    from cdpr_reconfig_interfaces.msg import ReconfigurationPlan
    from geometry_msgs.msg import PoseStamped

    from cdpr_reconfig_ros.nodes.qos import LATCHED, STATE

    if PLAN_TOPIC in topics:
        node.create_subscription(ReconfigurationPlan, PLAN_TOPIC, lambda m: got.append(("plan", m.message)), LATCHED)
    if POSE_TOPIC in topics:
        node.create_subscription(PoseStamped, POSE_TOPIC, lambda m: got.append(m.pose.position.x), STATE)


REPLAY_DELAY = "5"  # s: longer than a DDS participant announcement period (~3 s) under LOCALHOST discovery


def _replay(ros_process, node, topic, bag_dir, *args):
    """Start ``replay`` and return once it plays; the test's subscriber must have discovered the
    replayer during its --delay, else the first volatile messages would be lost."""
    play = ros_process(
        [CLI, "replay", str(bag_dir), "--delay", REPLAY_DELAY, *args], ready="replay: playing", timeout_sec=60
    )
    assert node.count_publishers(topic) == 1, f"{topic}: the replayer was not discovered within --delay"
    return play


def test_replay_keeps_order_timing_and_the_latched_plan(ros_process, ros_node, tmp_path):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    bag_dir = tmp_path / "run"
    _write_bag(bag_dir, poses=25, period_s=0.1)
    node, executor = ros_node("bag_test_subscriber")
    early, clock = [], []
    _subscribe(node, early)
    node.create_subscription(
        Clock,
        "/clock",
        lambda m: clock.append(m.clock.sec + m.clock.nanosec * 1e-9),
        QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT),
    )  # as use_sim_time
    play = _replay(ros_process, node, POSE_TOPIC, bag_dir, "--clock")
    started = time.monotonic()
    _spin_until(executor, lambda: early, 5)  # the plan (at bag time 0) was played
    late = []  # a subscription made after the plan was published (same participant: no new discovery)
    _subscribe(node, late, topics=(PLAN_TOPIC,))
    end = time.monotonic() + 60
    while play.popen.poll() is None and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)
    elapsed = time.monotonic() - started
    _spin_until(executor, lambda: len(early) == 26 and late, 5)
    assert play.wait(5) == 0, play.output()
    assert early == [("plan", "plan for the test")] + [float(i) for i in range(25)]
    assert late == [("plan", "plan for the test")]
    assert 2.3 < elapsed < 6.0  # 2.4 s of recorded spacing at rate 1
    assert (
        clock
        and all(b >= a for a, b in zip(clock, clock[1:], strict=False))
        and 1_700_000_000 <= clock[-1] <= 1_700_000_003
    )


def test_replay_of_a_bag_written_by_rosbags(ros_process, ros_node, tmp_path):
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    String = store.types["std_msgs/msg/String"]
    forever = QosTime(9223372036, 854775807)
    latched = Qos(
        QosHistory.UNKNOWN,
        0,
        QosReliability.RELIABLE,
        QosDurability.TRANSIENT_LOCAL,
        forever,
        forever,
        QosLiveliness.AUTOMATIC,
        forever,
        False,
    )
    bag_dir = tmp_path / "by_rosbags"
    with Writer(bag_dir, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection(
            ROBOT_TOPIC, "std_msgs/msg/String", typestore=store, offered_qos_profiles=[latched]
        )
        for i in range(5):
            writer.write(
                conn, 2_000_000_000 + i * 100_000_000, store.serialize_cdr(String(data=f"robot {i}"), conn.msgtype)
            )
    assert (bag_dir / "by_rosbags.mcap").is_file()  # rosbags' naming, read from metadata.yaml

    from std_msgs.msg import String as RosString

    from cdpr_reconfig_ros.nodes.qos import LATCHED

    node, executor = ros_node("bag_test_rosbags_subscriber")
    got = []
    node.create_subscription(RosString, ROBOT_TOPIC, lambda m: got.append(m.data), LATCHED)
    play = _replay(ros_process, node, ROBOT_TOPIC, bag_dir, "--rate", "2")
    end = time.monotonic() + 60
    while play.popen.poll() is None and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)
    _spin_until(executor, lambda: len(got) == 5, 5)
    assert play.wait(5) == 0, play.output()
    assert "transient_local" in play.output()
    assert got == [f"robot {i}" for i in range(5)]


def test_a_sigkilled_recording_is_recovered_by_reindex(ros_process, ros_node, ros_env, tmp_path):
    from rosbags.highlevel import AnyReader

    node, executor = ros_node("bag_test_killed_publisher")
    _, pose_pub = _publishers(node)
    bag_dir = tmp_path / "killed"
    rec = _record(ros_process, bag_dir, POSE_TOPIC)
    _spin_until(executor, lambda: pose_pub.get_subscription_count() == 1, 60)
    sent = []
    end = time.monotonic() + 2.5
    while time.monotonic() < end:
        pose_pub.publish(_pose(len(sent)))
        sent.append(time.monotonic())
        _spin_for(executor, 0.05)
    rec.popen.send_signal(signal.SIGKILL)
    killed_at = time.monotonic()
    rec.wait(10)
    assert not (bag_dir / "metadata.yaml").exists()
    unreadable = cli(ros_env, "replay", str(bag_dir))
    assert unreadable.returncode == 2 and "reindex" in unreadable.stderr

    res = cli(ros_env, "reindex", str(bag_dir), "--json")
    assert res.returncode == 0, res.stderr
    with AnyReader([bag_dir]) as reader:
        xs = [reader.deserialize(raw, c.msgtype).pose.position.x for c, _, raw in reader.messages()]
    older = sum(1 for t in sent if t < killed_at - 1.0)  # what was published more than 1 s before the kill
    assert len(xs) >= older > 20
    assert xs == [float(i) for i in range(len(xs))]


def test_bad_input_is_named(ros_env, tmp_path):
    existing = tmp_path / "exists"
    existing.mkdir()
    res = cli(ros_env, "record", "--output", str(existing))
    assert res.returncode == 2 and "--output" in res.stderr and "exists" in res.stderr
    res = cli(ros_env, "replay", str(tmp_path / "nope"))
    assert res.returncode == 2 and "DIR" in res.stderr and "nope" in res.stderr
    res = cli(ros_env, "reindex", str(existing))
    assert res.returncode == 2 and "no .mcap file" in res.stderr
    bag_dir = tmp_path / "run"
    _write_bag(bag_dir, poses=3)
    for args, field in (
        (["--rate", "0"], "--rate"),
        (["--rate", "nan"], "--rate"),
        (["--start", "5"], "--start"),
        (["--topics", names.absolute("nope")], "--topics"),
        (["--delay", "-1"], "--delay"),
    ):
        res = cli(ros_env, "replay", str(bag_dir), *args)
        assert res.returncode == 2 and f"error: {field}:" in res.stderr, (args, res.stderr)
        assert "Traceback" not in res.stderr
