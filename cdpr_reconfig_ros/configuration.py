"""Cable configurations C = {c_1, ..., c_m}, c_i = {frame anchor, platform anchor} (Eqs. 6-8).

A configuration is kept as a tuple of ``(frame_anchor, platform_anchor)`` pairs. The order is the
user's (tensions are reported in it); set semantics (:func:`as_set`) drive the planner.
"""

from __future__ import annotations

import re
from collections.abc import Iterable

import numpy as np

from .errors import InputError
from .robot import RobotModel
from .schema import is_integer, show

Cable = tuple[int, int]
Configuration = tuple[Cable, ...]


#: an anchor id as text: ASCII digits (``int()`` also takes ``1_6``, full-width or Arabic-Indic digits)
_ANCHOR_ID = re.compile(r"[ \t]*[+-]?[0-9]+[ \t]*", re.ASCII)


def parse_cables(text: str, field: str = "--cables") -> Configuration:
    """Parse ``"1:1,3:2,..."`` into ``((1, 1), (3, 2), ...)``, ids in ASCII digits; syntax only,
    see :func:`validate`."""
    if not isinstance(text, str) or not text.strip():
        raise InputError(field, "expected a comma-separated list of frame:platform anchor pairs, e.g. 1:1,3:2")
    cables = []
    for item in text.split(","):
        parts = item.split(":")  # blanks around an id are ASCII ones (the pattern), not any str.strip() removes
        if len(parts) != 2:
            raise InputError(field, f"{item.strip()!r} is not a pair a:b (frame anchor : platform anchor)")
        if not all(_ANCHOR_ID.fullmatch(part) for part in parts):
            raise InputError(field, f"{item.strip()!r}: anchor ids must be integers in ASCII digits 0-9")
        cables.append((int(parts[0]), int(parts[1])))
    return tuple(cables)


def format_cables(cables: Iterable[Cable]) -> str:
    return ",".join(f"{a}:{b}" for a, b in cables)


def validate(robot: RobotModel, cables: Iterable[Cable], field: str = "--cables") -> Configuration:
    """Check each cable is a pair of integer ids (1.5 or true is refused, not truncated), the ids
    exist and no connection repeats; returns the configuration as a tuple of int pairs."""
    cables = tuple(_pair(c, field) for c in cables)
    if not cables:
        raise InputError(field, "a configuration needs at least one cable")
    seen = set()
    for a, b in cables:
        if a not in robot.frame_ids:
            raise InputError(field, f"unknown frame anchor {a} in {a}:{b} (robot has {_id_range(robot.frame_ids)})")
        if b not in robot.platform_ids:
            raise InputError(
                field, f"unknown platform anchor {b} in {a}:{b} (robot has {_id_range(robot.platform_ids)})"
            )
        if (a, b) in seen:
            raise InputError(field, f"duplicate cable {a}:{b}")
        seen.add((a, b))
    return cables


def _pair(cable, field: str) -> Cable:
    try:
        a, b = cable
    except (TypeError, ValueError):
        raise InputError(field, f"expected a [frame anchor, platform anchor] pair, got {show(cable)}") from None
    if not (is_integer(a) and is_integer(b)):
        raise InputError(field, f"anchor ids must be integers, got {show(cable)}")
    return int(a), int(b)


def require_one_cable_per_frame_anchor(robot: RobotModel, cables: Configuration, field: str) -> None:
    """InputError naming ``field`` when ``planner.one_cable_per_frame_anchor`` is on and two
    cables of the set share a frame anchor (one winch per pulley)."""
    if not robot.planner.one_cable_per_frame_anchor:
        return
    seen: dict[int, Cable] = {}
    for a, b in cables:
        if a in seen:
            raise InputError(
                field,
                f"frame anchor {a} is used twice ({format_cables([seen[a], (a, b)])}), "
                "but planner.one_cable_per_frame_anchor is on in the robot file",
            )
        seen[a] = (a, b)


def as_cables(pairs: Iterable) -> Configuration:
    """The pairs (a, b) as cable tuples, order kept (a message's or a file's lists included)."""
    return tuple((a, b) for a, b in pairs)


def as_set(cables: Iterable[Cable]) -> frozenset[Cable]:
    return frozenset(cables)


def canonical(cables: Iterable[Cable]) -> Configuration:
    """Sorted tuple: the one ordering used for sets (planner states, plan output)."""
    return tuple(sorted(cables))


def anchor_arrays(robot: RobotModel, cables: Iterable[Cable] | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Frame anchors a_i (m, 3) in K0 and platform anchors b_i (m, 3) in KP of the cables (pairs, or
    the ids a1, b1, a2, b2, ... as one array)."""
    pairs = np.asarray(cables, dtype=int).reshape(-1, 2)
    return (
        robot.frame_anchors[_positions(robot.frame_ids, pairs[:, 0])],
        robot.platform_anchors[_positions(robot.platform_ids, pairs[:, 1])],
    )


def _positions(ids: tuple[int, ...], wanted: np.ndarray) -> np.ndarray:
    """Indices of the anchor ids ``wanted`` in the ascending ``ids``; ValueError for an unknown id."""
    known = np.asarray(ids)
    i = np.minimum(np.searchsorted(known, wanted), len(known) - 1)
    if not np.array_equal(known[i], wanted):
        raise ValueError(f"unknown anchor ids {sorted(set(wanted.tolist()) - set(ids))}")
    return i


def _id_range(ids: tuple[int, ...]) -> str:
    return f"ids {ids[0]}..{ids[-1]}" if list(ids) == list(range(ids[0], ids[-1] + 1)) else f"ids {list(ids)}"
