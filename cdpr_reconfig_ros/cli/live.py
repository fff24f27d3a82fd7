"""``cdpr-reconfig live``: relay the /cdpr topics to a Foxglove WebSocket server (what
``foxglove_bridge`` does, which has no wheel), for watching a run live in the Foxglove app.

Stops on Ctrl-C or SIGTERM (exit 0, with the counts of messages relayed and dropped); exit 2 bad
input (``--port`` outside 0..65535 or taken, ``--host`` not an IP address, a bad ``--topics``).
"""

from __future__ import annotations

import ipaddress
import re
import subprocess

from .. import names
from ..errors import InputError

DEFAULT_PATTERN = names.absolute("*")
LOOPBACK = "127.0.0.1"
DEFAULT_PORT = 8765
#: a topic glob: ROS name characters and the glob characters * ? [ ] !
TOPIC_PATTERN = re.compile(r"/[A-Za-z0-9_/*?\[\]!~]*")
DRAIN_TIMEOUT = 1.0  # s to send what is queued before the server stops


def add_parser(sub) -> None:
    p = sub.add_parser("live", help="serve the /cdpr topics to the Foxglove app over WebSocket (Ctrl-C stops)")
    p.add_argument(
        "--port", type=int, default=DEFAULT_PORT, help=f"TCP port (default {DEFAULT_PORT}; 0: any free port)"
    )
    p.add_argument(
        "--host",
        default=LOOPBACK,
        help=f"IP address to listen on (default {LOOPBACK}, this machine only; 0.0.0.0 exposes the cell's "
        "topics, unauthenticated, to every network the machine is on)",
    )
    p.add_argument(
        "--topics",
        default=None,
        metavar="PATTERN",
        help=f"glob of the topics to relay, * spans '/' (default {DEFAULT_PATTERN}; hidden /_action/ topics never)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object (what was relayed) at the end")
    p.set_defaults(handler=run)


def check_port(port: int, field: str = "--port") -> int:
    if not 0 <= port <= 65535:
        raise InputError(field, f"must be in 0..65535, got {port}")
    return port


def check_args(port: int, host: str, topics: str | None) -> str:
    """The validated topic pattern; InputError names the bad option."""
    check_port(port)
    if host != "localhost":
        try:
            ipaddress.ip_address(host)
        except ValueError:
            raise InputError("--host", f"must be an IP address (or localhost), got {host!r}") from None
    pattern = DEFAULT_PATTERN if topics is None else topics
    if not TOPIC_PATTERN.fullmatch(pattern) or pattern.count("[") != pattern.count("]"):
        raise InputError(
            "--topics",
            f"must be a topic glob starting with '/' (letters, digits, _ / ~ and * ? [ ] !), got {pattern!r}",
        )
    return pattern


def start_server(host: str, port: int):
    from ..live_server import LiveServer

    try:
        return LiveServer(host, port)
    except RuntimeError as exc:  # the SDK's bind error (address in use, not an address of this machine)
        raise InputError("--port", f"cannot listen on {host}:{port}: {exc}") from None


def run(args):
    from ..nodes.live import LiveRelay
    from ..nodes.operator import client_node
    from .bag import _counts_table
    from .common import stop_requested

    pattern = check_args(args.port, args.host, args.topics)
    server = start_server(args.host, args.port)
    url = f"ws://{args.host}:{server.port}"
    try:
        with stop_requested() as stop, client_node(names.LIVE_NODE) as (node, executor):
            LiveRelay(node, server, pattern, echo=lambda line: print(line, flush=True))
            if args.host != "localhost" and not ipaddress.ip_address(args.host).is_loopback:
                print(f"live: warning: listening on {args.host}, reachable from other machines", flush=True)
            print(
                f"live: serving {url} (topics {pattern}); in Foxglove open a connection to it and import "
                "the layout config/foxglove_layout.json; Ctrl-C stops",
                flush=True,
            )
            while not stop:
                executor.spin_once(timeout_sec=0.1)
        server.drain(DRAIN_TIMEOUT)
    finally:
        server.stop()
    stats = server.stats()
    payload = {"url": url, "topics": stats.relayed, "dropped": stats.dropped, "clients": stats.clients}
    title = (
        f"live: relayed {sum(stats.relayed.values())} messages on {len(stats.relayed)} topics to {url}; "
        f"{stats.dropped} dropped (relay queue full), {stats.clients} clients"
    )
    return payload, _counts_table(title, stats.relayed)


def start_process(port: int = DEFAULT_PORT) -> subprocess.Popen:
    """``cdpr-reconfig live --port PORT`` as a child process (for ``bringup --live``)."""
    from ..nodes.bringup import executable

    return subprocess.Popen(
        [executable("cdpr-reconfig"), "live", "--port", str(port)], stdin=subprocess.DEVNULL, start_new_session=True
    )


def stop_process(proc: subprocess.Popen, timeout: float = 5.0) -> int:
    """SIGTERM, then SIGKILL after ``timeout`` [s]; the exit code."""
    proc.terminate()
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait()
