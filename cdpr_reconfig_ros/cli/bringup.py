"""``cdpr-reconfig bringup``: start planner_node and winch_sim_node with one ROS 2 parameter file.

The launch file's job where ``launch`` has no wheel: both nodes as child processes with
``--params-file``, a line when both are ready, a node that exits on its own restarted (at most
``--respawn-limit`` times per node, ``--respawn-delay`` doubling up to 30 s; exit code 2, bad
parameters or a refused start, never), Ctrl-C or SIGTERM stops both cleanly: the simulation first,
the planner once the simulation has exited. Exit codes: 0 stopped on request, 2 bad input, 4 a node
was not ready in time (after its start or a restart), 5 a node exited and was not restarted (also
before it was ready, e.g. because the same node already runs in the domain: a second bring-up).
"""

from __future__ import annotations

import signal
import threading
from dataclasses import asdict

from . import live

NOT_READY, NODE_EXITED = 4, 5


def add_parser(sub) -> None:
    p = sub.add_parser("bringup", help="start planner_node and winch_sim_node (like the launch file); Ctrl-C stops")
    p.add_argument("--params", help="ROS 2 parameter file of both nodes (default: the installed config/nodes.yaml)")
    p.add_argument(
        "--ready-timeout", type=float, default=30.0, help="seconds a node has to be ready after each start (default 30)"
    )
    p.add_argument(
        "--respawn-limit",
        type=int,
        default=5,
        metavar="N",
        help="restart a node that exits on its own at most N times (per node, default 5; exit code 2 never)",
    )
    p.add_argument(
        "--respawn-delay",
        type=float,
        default=1.0,
        metavar="S",
        help="seconds before a node's first restart, doubled for each next one up to 30 (default 1)",
    )
    p.add_argument("--no-respawn", action="store_true", help="never restart a node (any exit stops the cell)")
    p.add_argument(
        "--json", action="store_true", help="print one JSON object (the nodes' exit codes and restarts) at the end"
    )
    p.add_argument(
        "--live",
        nargs="?",
        type=int,
        const=live.DEFAULT_PORT,
        metavar="PORT",
        help=f"also start `cdpr-reconfig live --port PORT` (Foxglove; PORT default {live.DEFAULT_PORT})",
    )
    p.set_defaults(handler=run)


def run(args):
    from ..nodes.bringup import Respawn, default_params_file

    respawn = Respawn(limit=0 if args.no_respawn else args.respawn_limit, delay=args.respawn_delay)
    params = args.params or default_params_file()
    live_port = None if args.live is None else live.check_port(args.live, "--live")
    stop = threading.Event()  # SIGTERM and SIGINT stop the same way, also while a node is (re)started
    previous = {sig: signal.signal(sig, lambda signum, frame: stop.set()) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        return _run_cell(args, params, respawn, live_port, stop)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _run_cell(args, params: str, respawn, live_port: int | None, stop: threading.Event):
    from ..nodes.bringup import Bringup, NodeLost, NotReady

    cell = Bringup(params, echo=lambda line: print(line, flush=True), respawn=respawn, stop_requested=stop)
    relay, code, why = None, 0, "stopped on request"
    try:
        relay = None if live_port is None else live.start_process(live_port)
        if cell.wait_ready(args.ready_timeout):
            print(f"bringup: planner_node and winch_sim_node ready ({params}); Ctrl-C stops both", flush=True)
            cell.watch()
    except NotReady as exc:
        code, why = NOT_READY, str(exc)
    except NodeLost as exc:
        code, why = NODE_EXITED, str(exc)
    finally:
        codes = cell.stop()
        if relay is not None:
            live.stop_process(relay)
    restarts = cell.restarts()
    table = f"bringup: {why}; exit codes " + ", ".join(f"{n} {c}" for n, c in codes.items())
    if any(restarts.values()):
        table += "; restarts " + ", ".join(f"{n} {len(r)}" for n, r in restarts.items())
    payload = {
        "stopped": why,
        "exit_codes": codes,
        "restarts": {name: [asdict(r) for r in done] for name, done in restarts.items()},
    }
    return payload, table, code
