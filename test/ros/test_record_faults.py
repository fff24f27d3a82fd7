"""``cdpr-reconfig record`` and ``reindex`` when the bag cannot be written, as real processes with
the simulated cell (``winch_sim_node``) publishing the /cdpr topics: a disk that fills up (a small
tmpfs in a private mount namespace), a file that cannot grow (RLIMIT_FSIZE: the end of the file
cannot be written, reindex recovers it), the output directory removed while recording, and
reindex on a full disk. Each ends with exit 2 and one line on stderr naming the bag and the
reason, never a traceback, and loses nothing that was written."""

from __future__ import annotations

import errno
import os
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
from conftest import CLI, run_cli, running

from cdpr_reconfig_ros import names
from cdpr_reconfig_ros.bag import metadata
from cdpr_reconfig_ros.bag.reader import Bag
from cdpr_reconfig_ros.bag.reindex import complete_prefix, reindex
from cdpr_reconfig_ros.bag.writer import BagWriter

SIM = [str(Path(sys.executable).parent / "winch_sim_node")]
WINCH_STATES = names.absolute(names.WINCH_STATES)
#: bytes; the simulated cell's /cdpr topics (about 75 kB/s) fill it in about 5 s, the recorder's
#: space reserve for the end of the bag (about 250 kB here, more when flushes come late) included
DISK = 640 * 1024
FILE_LIMIT = 200_000  # bytes (RLIMIT_FSIZE): about 3 s of the cell's topics
PAGE = 4096  # bytes, tmpfs's allocation unit


@pytest.fixture(scope="module")
def sim():
    """winch_sim_node for the module: the publisher of /cdpr/winch_states (50 Hz) and the rest."""
    with running(SIM, "winch_sim_node ready", 60) as proc:
        yield proc


@pytest.fixture
def small_disk(tmp_path):
    """Factory: ``small_disk(size)`` -> a directory on a tmpfs of ``size`` bytes, mounted in a
    private mount namespace (``unshare``; needs root) whose holder process sleeps until teardown;
    the path goes through ``/proc/PID/root``, so this process and its children write to it."""
    if shutil.which("unshare") is None:
        pytest.skip("unshare (util-linux) is not installed: no private tmpfs to fill")
    holders = []

    def make(size: int) -> Path:
        mount_point = tmp_path / f"disk{len(holders)}"
        mount_point.mkdir()
        script = 'mount -t tmpfs -o size="$1" cdpr-test-disk "$2" && echo mounted && exec sleep 3600'
        holder = subprocess.Popen(
            ["unshare", "--mount", "--propagation", "private", "sh", "-c", script, "sh", str(size), str(mount_point)],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        holders.append(holder)
        if holder.stdout.readline().strip() != "mounted":
            reason = holder.stderr.read().strip()
            pytest.skip(f"no private tmpfs here (unshare --mount and mount need CAP_SYS_ADMIN): {reason}")
        disk = Path(f"/proc/{holder.pid}/root") / mount_point.relative_to("/")
        fs = os.statvfs(disk)
        assert fs.f_blocks * fs.f_frsize == size, "not the tmpfs just mounted"
        return disk

    yield make
    for holder in holders:
        holder.kill()
        holder.wait(10)


@dataclass
class Run:
    """A ``cdpr-reconfig`` process with its stdout and stderr in files."""

    popen: subprocess.Popen
    out: Path
    err: Path

    def output(self) -> str:
        return self.out.read_text() + self.err.read_text()

    def wait_for(self, text: str, timeout: float) -> None:
        end = time.monotonic() + timeout
        while text not in self.out.read_text():
            assert self.popen.poll() is None, f"exited ({self.popen.returncode}) before {text!r}:\n{self.output()}"
            assert time.monotonic() < end, f"no {text!r} within {timeout} s:\n{self.output()}"
            time.sleep(0.05)

    def result(self, timeout: float) -> tuple[int, str, str]:
        try:
            code = self.popen.wait(timeout)
        except subprocess.TimeoutExpired:
            pytest.fail(f"still running after {timeout} s:\n{self.output()}")
        return code, self.out.read_text(), self.err.read_text()


@pytest.fixture
def start(ros_env, tmp_path):
    """Factory: ``start(args, prefix=())`` runs ``prefix + [cdpr-reconfig, *args]``; killed at teardown."""
    runs = []

    def run(args, prefix=()) -> Run:
        out, err = tmp_path / f"run{len(runs)}.out", tmp_path / f"run{len(runs)}.err"
        with open(out, "w") as stdout, open(err, "w") as stderr:
            popen = subprocess.Popen(
                [*prefix, CLI, *args], env=ros_env, stdin=subprocess.DEVNULL, stdout=stdout, stderr=stderr
            )
        runs.append(Run(popen, out, err))
        return runs[-1]

    yield run
    for r in runs:
        if r.popen.poll() is None:
            r.popen.kill()
            r.popen.wait(10)


def one_error_line(err: str, command: str, bag: Path) -> str:
    """The single stderr line of a failed command, which names the bag."""
    assert "Traceback" not in err, err
    [line] = err.strip().splitlines()
    assert line.startswith(f"cdpr-reconfig {command}: error: ") and str(bag) in line, line
    return line


def messages_read_by_rosbags(bag: Path) -> list[tuple[str, int]]:
    """(topic, log time) of every message, read and decoded by the independent reader ``rosbags``."""
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        got = []
        for conn, log_time, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            got.append((conn.topic, log_time))
    return got


def test_a_recording_that_fills_the_disk_ends_in_one_line_and_a_finished_bag(sim, small_disk, start):
    bag = small_disk(DISK) / "run"
    code, out, err = start(["record", "--output", str(bag)]).result(120)
    assert code == 2, out + err
    line = one_error_line(err, "record", bag)
    assert "No space left on device" in line and "the finished bag" in line, line
    received = int(re.search(r"stopped after (\d+) messages", line)[1])
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "run_0.mcap"]  # the space reserve is gone
    assert metadata.read(bag)["message_count"] == received
    got = messages_read_by_rosbags(bag)
    assert len(got) == received  # every message received is in the bag, the one of the failed write too
    assert [t for _, t in got] == sorted(t for _, t in got)
    states = sum(1 for topic, _ in got if topic == WINCH_STATES)
    assert states > 100, states  # 2 s of the cell at 50 Hz at least
    assert (bag / "run_0.mcap").stat().st_size > DISK / 3  # it recorded until the disk was full


def test_a_bag_whose_end_cannot_be_written_names_reindex_which_recovers_it(sim, start, ros_env, tmp_path):
    bag = tmp_path / "run"
    limit = f"resource.setrlimit(resource.RLIMIT_FSIZE, ({FILE_LIMIT}, {FILE_LIMIT}))"
    prefix = [sys.executable, "-c", f"import os, resource, sys; {limit}; os.execv(sys.argv[1], sys.argv[1:])"]
    code, out, err = start(["record", "--output", str(bag)], prefix).result(120)
    assert code == 2, out + err
    line = one_error_line(err, "record", bag)
    received = int(re.search(r"stopped after (\d+) messages", line)[1])
    if "all of them in the finished bag" in line:  # the limit left room for the end (a slow, loaded run)
        assert "File too large" in line and sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "run_0.mcap"]
        assert metadata.read(bag)["message_count"] == received == len(messages_read_by_rosbags(bag))
        return
    assert "File too large" in line and f"`cdpr-reconfig reindex {bag}` recovers the" in line, line
    written = int(re.search(r"recovers the (\d+) messages written", line)[1])
    assert 0 < written <= received
    mcap = bag / "run_0.mcap"
    assert sorted(p.name for p in bag.iterdir()) == ["run_0.mcap"]  # no metadata.yaml, no space reserve left
    data = mcap.read_bytes()
    assert len(data) <= FILE_LIMIT and complete_prefix(data) == len(data)  # cut back to its last whole record

    res = run_cli(ros_env, "reindex", str(bag), timeout=60)
    assert res.returncode == 0, res.stderr
    assert f"{written} messages recovered" in res.stdout
    assert len(messages_read_by_rosbags(bag)) == written == Bag(bag).message_count


def test_removing_the_output_directory_while_recording_ends_in_one_line(sim, start, tmp_path):
    bag = tmp_path / "run"
    rec = start(["record", "--output", str(bag)])
    rec.wait_for(f"recording {WINCH_STATES} ", 60)
    end = time.monotonic() + 30
    while (bag / "run_0.mcap").stat().st_size < 20_000:  # a few chunks flushed
        assert time.monotonic() < end, rec.output()
        time.sleep(0.05)
    shutil.rmtree(bag)
    removed_at = time.monotonic()
    code, out, err = rec.result(30)
    assert code == 2, out + err
    assert time.monotonic() - removed_at < 10  # noticed at the next flush (0.75 s), not at Ctrl-C
    line = one_error_line(err, "record", bag)
    assert f"{bag} was removed while it was being written" in line and "nothing is left to finish" in line, line
    assert not bag.exists()  # not made again


def unfinished_bag(path: Path, count: int = 600) -> Path:
    """A bag as a killed recorder leaves it: 1 kB messages 20 ms apart, the file cut in half, no metadata.yaml."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    offer = {"history": "keep_last", "depth": 1, "reliability": "reliable", "durability": "transient_local"}
    with BagWriter(path, flush_period=0.0) as w:
        w.add_topic(WINCH_STATES, "std_msgs/msg/String", [offer])
        for i in range(count):
            w.write(WINCH_STATES, serialize_message(String(data=f"{i:04d}" + "x" * 1000)), 10**9 + i * 20_000_000)
    mcap = path / f"{path.name}_0.mcap"
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    (path / "metadata.yaml").unlink()
    return path


def fill(disk: Path, leave: int = 0) -> Path:
    """Fill the tmpfs ``disk`` up to ``leave`` bytes (whole pages) with a file; returns that file."""
    filler = disk / "filler"
    fs = os.statvfs(disk)
    size = fs.f_bavail * fs.f_frsize - leave
    with open(filler, "wb") as f:
        try:
            f.write(b"\xa5" * size)
        except OSError as exc:
            assert exc.errno == errno.ENOSPC
    fs = os.statvfs(disk)
    assert fs.f_bavail * fs.f_frsize == leave
    return filler


def contents(bag: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(bag.iterdir())}


def test_reindex_on_a_full_disk_names_the_file_and_the_reason_and_leaves_the_bag_as_it_was(
    small_disk, ros_env, tmp_path
):
    source = unfinished_bag(tmp_path / "run")
    rebuilt = tmp_path / "elsewhere" / "run"
    shutil.copytree(source, rebuilt)
    recovered = reindex(rebuilt)["message_count"]  # on a disk with room: what reindex makes of it
    copy_size = (rebuilt / "run_0.mcap").stat().st_size
    disk = small_disk(1024 * 1024)
    bag = disk / "run"
    shutil.copytree(source, bag)
    before = contents(bag)

    for leave, failing in (
        (0, "run_0.mcap.reindex (the rebuilt copy of run_0.mcap)"),
        (-(-copy_size // PAGE) * PAGE, "metadata.yaml"),  # room for the copy of the .mcap, not for metadata.yaml
    ):
        filler = fill(disk, leave)
        res = run_cli(ros_env, "reindex", str(bag), timeout=60)
        assert res.returncode == 2, res.stdout + res.stderr
        line = one_error_line(res.stderr, "reindex", bag)
        assert f"cannot write {bag / failing}: No space left on device; {bag} is unchanged" in line, line
        assert contents(bag) == before  # nothing lost, no copy left behind
        filler.unlink()

    res = run_cli(ros_env, "reindex", str(bag), timeout=60)  # the disk has room again
    assert res.returncode == 0, res.stderr
    assert f"{recovered} messages recovered" in res.stdout and recovered > 250
    assert len(messages_read_by_rosbags(bag)) == recovered
