"""``cdpr-reconfig bringup``: start planner_node and winch_sim_node with one ROS 2 parameter file.

The launch file's job where ``launch`` has no wheel: both nodes as child processes with
``--params-file``, a line when both are ready, Ctrl-C or SIGTERM stops both cleanly. Exit codes:
0 stopped on request, 2 bad input, 4 a node was not ready in time, 5 a node exited on its own
(also before it was ready, e.g. because the same node already runs in the domain: a second
bring-up).
"""

from __future__ import annotations

import signal
import time

from ..errors import InputError
from . import live

NOT_READY, NODE_EXITED = 4, 5


def add_parser(sub) -> None:
    p = sub.add_parser("bringup", help="start planner_node and winch_sim_node (like the launch file); Ctrl-C stops")
    p.add_argument("--params", help="ROS 2 parameter file of both nodes (default: the installed config/nodes.yaml)")
    p.add_argument("--ready-timeout", type=float, default=30.0, help="seconds to wait for both nodes (default 30)")
    p.add_argument("--json", action="store_true", help="print one JSON object (the nodes' exit codes) at the end")
    p.add_argument(
        "--live",
        nargs="?",
        type=int,
        const=live.DEFAULT_PORT,
        metavar="PORT",
        help=f"also start `cdpr-reconfig live --port PORT` (Foxglove; PORT default {live.DEFAULT_PORT})",
    )
    p.set_defaults(handler=run)


def _interrupt(signum, frame):
    raise KeyboardInterrupt  # SIGTERM and SIGINT stop the same way


def run(args):
    from ..nodes.bringup import Bringup, default_params_file

    params = args.params or default_params_file()
    live_port = None if args.live is None else live.check_port(args.live, "--live")
    cell = Bringup(params, echo=lambda line: print(line, flush=True))
    relay = None if live_port is None else live.start_process(live_port)
    previous = {sig: signal.signal(sig, _interrupt) for sig in (signal.SIGTERM, signal.SIGINT)}
    code, why = 0, "stopped on request"
    try:
        try:
            cell.wait_ready(args.ready_timeout)
        except InputError as exc:
            code, why = NODE_EXITED if cell.failed() else NOT_READY, str(exc)
        else:
            print(f"bringup: planner_node and winch_sim_node ready ({params}); Ctrl-C stops both", flush=True)
            while (name := cell.failed()) is None:
                time.sleep(0.2)
            code, why = NODE_EXITED, f"{name} exited with code {cell.procs[name].returncode}"
    except KeyboardInterrupt:
        pass
    finally:
        codes = cell.stop()
        if relay is not None:
            live.stop_process(relay)
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    table = f"bringup: {why}; exit codes " + ", ".join(f"{n} {c}" for n, c in codes.items())
    return {"stopped": why, "exit_codes": codes}, table, code
