"""``cdpr-reconfig record | reindex | replay``: rosbag2 MCAP bags of a run (``ros2 bag record -s
mcap``, ``ros2 bag reindex``, ``ros2 bag play`` without a ROS 2 installation).

``record`` and ``replay`` stop on Ctrl-C or SIGTERM (exit 0, the bag finalised); exit 2 bad
input (an existing output directory, a missing or unreadable bag, a bad rate, offset or topic)
or a bag that cannot be written: ``record`` stops on a full disk, a removed output directory or
any write error with one line saying what it kept (the bag finished with every message written,
or that ``reindex`` recovers them), ``reindex`` names the file and leaves the bag as it was.
``replay`` never drives a live cell unasked: it exits 3 when nodes of this package (planner_node,
winch_sim_node, a plan service or execute action server) are on the graph where it would publish,
unless ``--force``; ``--namespace NS`` publishes everything under NS instead.
"""

from __future__ import annotations

import math
import re
import time
from pathlib import Path

from .. import names
from ..errors import InputError
from .common import stop_requested
from .operate import REFUSED

#: s that replay looks for live nodes on the graph before it publishes: discovering a running node took
#: 0.2-3.0 s on this (loaded) machine; Fast DDS re-announces a participant every 3 s
LIVE_NODES_WAIT = 4.0
NAMESPACE = re.compile(r"(/[A-Za-z][A-Za-z0-9_]*)+")


def add_parser(sub) -> None:
    p = sub.add_parser("record", help="record /cdpr/* topics into a rosbag2 MCAP bag (Ctrl-C stops)")
    p.add_argument("--output", required=True, help="bag directory to create (DIR/metadata.yaml, DIR/DIR_0.mcap)")
    p.add_argument("--topics", nargs="+", metavar="TOPIC", help="topics to record (default: every /cdpr/* topic)")
    p.add_argument("--json", action="store_true", help="print one JSON object (what was recorded) at the end")
    p.set_defaults(handler=run_record)

    p = sub.add_parser("reindex", help="rebuild a bag whose recorder was killed (like ros2 bag reindex)")
    p.add_argument("bag", metavar="DIR", help="bag directory")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.set_defaults(handler=run_reindex)

    p = sub.add_parser(
        "replay",
        help="republish a bag with its recorded timing and QoS (Ctrl-C stops); exit 3 while live nodes run",
    )
    p.add_argument("bag", metavar="DIR", help="bag directory")
    p.add_argument("--rate", type=float, default=1.0, help="playback speed factor (default 1)")
    p.add_argument(
        "--start",
        type=float,
        default=0.0,
        metavar="S",
        help="start S seconds after the bag's first message (default 0)",
    )
    p.add_argument("--topics", nargs="+", metavar="TOPIC", help="topics to replay (default: all)")
    p.add_argument("--loop", action="store_true", help="play again from the start until stopped")
    p.add_argument("--clock", action="store_true", help="publish the bag time on /clock (for use_sim_time)")
    p.add_argument(
        "--delay",
        type=float,
        default=1.0,
        metavar="S",
        help="seconds between creating the publishers and the first message (default 1)",
    )
    p.add_argument(
        "--namespace",
        metavar="NS",
        help="publish under namespace NS (/cdpr/x as NS/x, /clock as NS/clock), e.g. to review next to a live cell",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replay even when live planner_node / winch_sim_node are on the graph where it publishes",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object (what was published) at the end")
    p.set_defaults(handler=run_replay)


def _open_bag(path: str, field: str):
    from ..bag.reader import Bag, BagError

    try:
        return Bag(path)
    except BagError as exc:
        raise InputError(field, str(exc)) from None


def run_record(args):
    out = Path(args.output)
    if out.exists():
        raise InputError("--output", f"{str(out)!r} exists already; a bag is never overwritten")
    for topic in args.topics or []:
        if not topic.startswith("/"):
            raise InputError("--topics", f"a topic name starts with '/', got {topic!r}")
    from .. import names
    from ..bag.writer import FLUSH_PERIOD, BagWriteError, BagWriter
    from ..nodes.operator import client_node
    from ..nodes.recorder import Recorder

    try:
        writer = BagWriter(out, flush_period=FLUSH_PERIOD)
    except (OSError, BagWriteError) as exc:
        why = exc.reason if isinstance(exc, BagWriteError) else exc.strerror
        raise InputError("--output", f"cannot create {str(out)!r}: {why}") from None
    started = time.monotonic()
    recorder = None
    try:
        with stop_requested() as stop, client_node(names.RECORDER_NODE) as (node, executor):
            recorder = Recorder(node, writer, args.topics, echo=lambda line: print(line, flush=True))
            what = "topics " + " ".join(args.topics) if args.topics else "every /cdpr/* topic"
            print(f"record: recording to {out} ({what}); Ctrl-C stops", flush=True)
            while not stop and recorder.failure is None:
                executor.spin_once(timeout_sec=0.1)
    finally:
        closed = _close(writer)
    failure = recorder.failure if recorder else None
    if failure or isinstance(closed, BagWriteError):
        raise InputError("--output", _record_failure(out, writer, failure, closed))
    info = closed
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    payload = {
        "bag": str(out),
        "message_count": info["message_count"],
        "topics": counts,
        "duration_s": info["duration"]["nanoseconds"] / 1e9,
        "wall_time_s": time.monotonic() - started,
        "not_recorded": sorted(recorder.skipped) if recorder else [],
    }
    return payload, _counts_table(
        f"recorded {info['message_count']} messages on {len(counts)} topics over "
        f"{payload['duration_s']:.1f} s to {out}",
        counts,
    )


def _close(writer):
    """The finished bag's information, or the BagWriteError that kept it from being finished."""
    from ..bag.writer import BagWriteError

    try:
        return writer.close()
    except BagWriteError as exc:
        return exc


def _record_failure(out: Path, writer, failure, closed) -> str:
    """One line: why the recording stopped (``failure``, a BagWriteError, or None when it was
    stopped) and what became of the bag (``closed``: its information, or why it is unfinished)."""
    from ..bag.writer import BagRemoved, BagWriteError

    unfinished = closed if isinstance(closed, BagWriteError) else None
    received = writer.file.stats.message_count
    head = f"{failure}; recording stopped after {received} messages" if failure else "recording stopped"
    if isinstance(failure, BagRemoved):
        return f"{head}, nothing is left to finish"
    if unfinished:
        unfinished_why = "" if str(unfinished) == str(failure) else f" ({unfinished})"
        return (
            f"{head}; the bag could not be finished{unfinished_why}: `cdpr-reconfig reindex {out}` "
            f"recovers the {writer.file.written_messages} messages written (given room for a copy of the file)"
        )
    return f"{head}, all of them in the finished bag ({out / 'metadata.yaml'} written)"


def _counts_table(title: str, counts: dict) -> str:
    width = max(map(len, counts), default=0)
    return "\n".join([title] + [f"  {name:<{width}}  {n:>7}" for name, n in sorted(counts.items())])


def run_reindex(args):
    from ..bag.reader import BagError
    from ..bag.reindex import reindex
    from ..bag.writer import BagWriteError

    try:
        result = reindex(args.bag)
    except (BagError, BagWriteError) as exc:  # unreadable, or a file that cannot be written (nothing changed)
        raise InputError("DIR", str(exc)) from None
    result["bag"] = args.bag
    title = f"reindexed {args.bag}: {result['message_count']} messages recovered"
    if result["dropped_bytes"]:
        title += f", {result['dropped_bytes']} unreadable bytes (an unfinished tail, damaged chunks) dropped"
    return result, _counts_table(title, result["topics"])


def run_replay(args):
    if not (math.isfinite(args.rate) and args.rate > 0):
        raise InputError("--rate", f"must be a finite number > 0, got {args.rate!r}")
    if not (math.isfinite(args.delay) and args.delay >= 0):
        raise InputError("--delay", f"must be a finite number >= 0, got {args.delay!r}")
    if args.namespace is not None and not NAMESPACE.fullmatch(args.namespace):
        raise InputError("--namespace", f"must be an absolute ROS namespace such as /review, got {args.namespace!r}")
    bag = _open_bag(args.bag, "DIR")
    length_s = max(bag.end_ns - bag.start_ns, 0) / 1e9
    if not (math.isfinite(args.start) and 0 <= args.start <= length_s):
        raise InputError("--start", f"must be in [0, {length_s:.3f}] s (the bag's length), got {args.start!r}")
    unknown = [t for t in args.topics or [] if t not in bag.topics]
    if unknown:
        raise InputError("--topics", f"{unknown[0]!r} is not in the bag (it has {', '.join(sorted(bag.topics))})")
    from ..nodes.graph import live_cell_nodes
    from ..nodes.operator import client_node
    from ..nodes.replayer import ReplayOptions, replay

    options = ReplayOptions(args.rate, args.start, args.topics, args.loop, args.clock, args.delay, args.namespace)
    payload = {"bag": args.bag, "message_count": 0, "topics": {}, "stopped": False}
    with stop_requested() as stop, client_node(names.REPLAY_NODE) as (node, _):
        payload["live_nodes"] = live = live_cell_nodes(node, args.namespace, LIVE_NODES_WAIT, lambda: bool(stop))
        where = f"in {args.namespace}" if args.namespace else "on the graph"
        if live and not args.force:
            return (
                payload,
                (
                    f"replay: refused: live nodes of this package {where} would take the replay as live: "
                    f"{', '.join(live)} (--namespace NS publishes elsewhere, --force replays anyway)"
                ),
                REFUSED,
            )
        if live:
            print(f"replay: --force: publishing although {', '.join(live)} run {where}", flush=True)
        try:
            counts = replay(node, bag, options, lambda: bool(stop), echo=lambda line: print(line, flush=True))
        except LookupError as exc:  # a message type of the bag that is not installed here
            raise InputError("DIR", str(exc)) from None
    payload.update(message_count=sum(counts.values()), topics=dict(counts), stopped=bool(stop))
    return payload, _counts_table(
        f"replayed {payload['message_count']} messages from {args.bag}{' (stopped)' if stop else ''}", counts
    )
