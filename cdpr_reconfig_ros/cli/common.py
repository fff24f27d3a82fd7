"""Parsing and formatting shared by the command groups; no heavy imports at module level."""

from __future__ import annotations

import argparse
import json
import math
import re
import signal
from collections.abc import Iterator
from contextlib import contextmanager
from typing import NoReturn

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


#: numbers on the command line: ASCII digits with an optional sign, point and exponent around
#: ASCII blanks (``int()``/``float()`` also take ``1_6``, full-width or Arabic-Indic digits);
#: ``nan``/``inf`` are read as floats and left to each option's range check
_INTEGER = re.compile(r"[ \t]*[+-]?[0-9]+[ \t]*", re.ASCII)
_REAL = re.compile(
    r"[ \t]*[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:e[+-]?[0-9]+)?|inf|infinity|nan)[ \t]*", re.ASCII | re.IGNORECASE
)


def decimal_int(text: str) -> int:
    """``int(text)`` for ASCII decimal notation only; ValueError otherwise (argparse: "invalid int value")."""
    if not _INTEGER.fullmatch(text):
        raise ValueError(f"not an integer in ASCII decimal notation: {text!r}")
    return int(text)


def decimal_float(text: str) -> float:
    """``float(text)`` for ASCII decimal notation (and nan, inf) only; ValueError otherwise."""
    if not _REAL.fullmatch(text):
        raise ValueError(f"not a number in ASCII decimal notation: {text!r}")
    return float(text)


class Parser(argparse.ArgumentParser):
    """The parser of ``cdpr-reconfig`` and of its commands (``add_subparsers`` passes the class on):
    ``type=int`` and ``type=float`` read ASCII decimal notation only, and an error is one line
    ``PROG: error: FIELD: message`` on stderr, exit 2 (argparse prints the usage too)."""

    commands: argparse._SubParsersAction | None = None  # the sub-command action, when added

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.register("type", int, decimal_int)
        self.register("type", float, decimal_float)

    def add_subparsers(self, **kwargs):
        self.commands = super().add_subparsers(**kwargs)
        return self.commands

    def parse_args(self, args=None, namespace=None):
        """As argparse's, but an unrecognized argument is the error of the command it was given to."""
        parsed, extras = self.parse_known_args(args, namespace)
        if extras:
            command = self if self.commands is None else self.commands.choices.get(getattr(parsed, self.commands.dest))
            rest = f"; also {' '.join(extras[1:])}" if extras[1:] else ""
            (command or self).error(f"{extras[0]}: unrecognized argument{rest}")
        return parsed

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {one_line_error(message)}\n")


_REQUIRED = "the following arguments are required: "
_AMBIGUOUS = re.compile(r"ambiguous option: (\S+) could match (.*)")


def one_line_error(message: str) -> str:
    """argparse's error message as ``FIELD: message`` on one line (``argument --x: ...`` -> ``--x: ...``)."""
    message = " ".join(message.splitlines())
    ambiguous = _AMBIGUOUS.fullmatch(message)
    if ambiguous:
        return f"{ambiguous[1]}: ambiguous option, could match {ambiguous[2]}"
    if message.startswith(_REQUIRED):
        return f"{message[len(_REQUIRED) :]}: required"
    if message.startswith("argument "):
        return message[len("argument ") :]
    return message


def parse_vector(text: str, size: int, field: str):
    """``"x,y,z"`` -> numpy array of ``size`` finite numbers (ASCII decimal notation); raises
    InputError naming ``field``."""
    import numpy as np

    try:
        values = [decimal_float(v) for v in text.split(",")]
    except (AttributeError, ValueError):
        raise InputError(field, f"expected {size} comma-separated numbers (ASCII decimal), got {text!r}") from None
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
