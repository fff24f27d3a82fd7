"""Parsing and formatting shared by the command groups; no heavy imports at module level."""

from __future__ import annotations

import argparse
import json
import math
import re
import signal
from collections.abc import Iterator
from contextlib import contextmanager

from ..errors import InputError
from ..numfmt import general


@contextmanager
def stop_requested() -> Iterator[list]:
    """A flag (a list, set when non-empty) that SIGINT and SIGTERM set instead of raising: the spin
    loops look at it between callbacks and stop there, never inside one."""
    flag: list = []
    previous = {sig: signal.signal(sig, lambda *_: flag.append(True)) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield flag
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def parse_vector(text: str, size: int, field: str):
    """``"x,y,z"`` -> numpy array of ``size`` finite numbers; raises InputError naming ``field``."""
    import numpy as np

    try:
        values = [float(v) for v in text.split(",")]
    except (AttributeError, ValueError):
        raise InputError(field, f"expected {size} comma-separated numbers, got {text!r}") from None
    if len(values) != size or not all(math.isfinite(v) for v in values):
        raise InputError(field, f"expected {size} comma-separated finite numbers, got {text!r}")
    return np.array(values)


def parse_orientation(text: str | None, field: str = "--orientation"):
    """``"qx,qy,qz,qw"`` -> unit quaternion array, or None when not given."""
    if text is None:
        return None
    import numpy as np

    from ..kinematics import unit_quaternion

    return np.array(unit_quaternion(parse_vector(text, 4, field), field))


def parse_position(robot, text: str, field: str):
    """A platform position x,y,z [m] inside the robot's frame box."""
    position = parse_vector(text, 3, field)
    robot.require_inside(position, field)
    return position


UINT16_MAX = 65535  # anchor ids and counts travel in uint16 message fields; an id 0 there means "no cable"


def parse_cable_ids(text: str, field: str):
    """``"a:b,..."`` -> cables whose anchor ids fit the messages' uint16 fields (1..65535), checked
    before anything is sent; raises InputError naming ``field`` and the value."""
    from .. import configuration as cfg

    cables = cfg.parse_cables(text, field)
    for a, b in cables:
        for side, value in (("frame", a), ("platform", b)):
            if not 1 <= value <= UINT16_MAX:
                raise InputError(
                    field,
                    f"{side} anchor id {value} in {a}:{b} is out of range 1..{UINT16_MAX} (a uint16 id, 0 is none)",
                )
    return cables


def robot_and_cables(args):
    """The robot of ``--robot`` and the validated configuration of ``--cables``."""
    from .. import configuration as cfg
    from ..robot import load_robot

    robot = load_robot(args.robot)
    cables = cfg.validate(robot, parse_cable_ids(args.cables, "--cables"))
    cfg.require_one_cable_per_frame_anchor(robot, cables, "--cables")
    return robot, cables


def vector(values, digits: int = 6) -> str:
    return ", ".join(general(x, digits) for x in values)


def fields(pairs) -> list[str]:
    """Table rows "label           value"."""
    return [f"{label:<16}{value}" for label, value in pairs]


def add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", required=True, help="robot YAML file (e.g. config/copacabana.yaml)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")


def dumps(payload: dict) -> str:
    """JSON with two-space indentation and innermost arrays ([x, y, z], [a, b]) on one line."""
    text = json.dumps(payload, indent=2)
    return re.sub(r"\[\s+([^\[\]{}]*?)\s+\]", lambda m: "[" + re.sub(r"\s+", " ", m.group(1)) + "]", text)
