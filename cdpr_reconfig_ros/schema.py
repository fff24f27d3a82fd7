"""Typed reading of one YAML mapping: every error names the key path and the value found.

The robot file (:mod:`.robot`) and the scenarios file (:mod:`.scenario`) are read through
:class:`Section`, which knows the allowed and required keys of its mapping and checks each value
for its type (a bool is not a number, a float is not an id), finiteness and range.
"""

from __future__ import annotations

import math
from numbers import Integral, Real

from .errors import InputError

MISSING = object()


def show(value) -> str:
    """A value as a message quotes it: YAML-like (null, true, [1, 2]), at most 60 characters."""
    text = _yamlish(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _yamlish(value) -> str:
    if value is None or isinstance(value, bool):
        return {None: "null", True: "true", False: "false"}[value]
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_yamlish(x) for x in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_yamlish(k)}: {_yamlish(v)}" for k, v in value.items()) + "}"
    return repr(value)


def join(path: str, key) -> str:
    return f"{path}.{key}" if path else str(key)


def is_number(value) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool)


def is_integer(value) -> bool:
    return isinstance(value, Integral) and not isinstance(value, bool)


def number(value, path: str, low: float = -math.inf, high: float = math.inf, open_low: bool = False) -> float:
    """A finite number in [low, high] (``open_low``: in (low, high])."""
    if not is_number(value):
        raise InputError(path, f"expected a number, got {show(value)}")
    x = float(value)
    if not math.isfinite(x):
        raise InputError(path, f"must be a finite number, got {show(value)}")
    if x < low or (open_low and x == low) or x > high:
        left = "(" if open_low else "["
        raise InputError(path, f"must lie in {left}{low:g}, {high:g}], got {show(value)}")
    return x


def integer(value, path: str, low: int, high: int | None = None) -> int:
    """An integer (not a bool, not 1.0) in [low, high]."""
    if not is_integer(value):
        raise InputError(path, f"expected an integer, got {show(value)}")
    if value < low or (high is not None and value > high):
        span = f">= {low}" if high is None else f"in {low}..{high}"
        raise InputError(path, f"must be an integer {span}, got {show(value)}")
    return int(value)


def vector(value, path: str, size: int = 3, bound: float = math.inf) -> tuple[float, ...]:
    """``size`` finite numbers, each of magnitude <= ``bound``."""
    if not isinstance(value, list) or len(value) != size:
        raise InputError(path, f"expected a list of {size} numbers, got {show(value)}")
    out = []
    for i, x in enumerate(value):
        try:
            out.append(number(x, path, -bound, bound))
        except InputError as exc:
            raise InputError(path, f"element {i} of {show(value)}: {exc.message}") from None
    return tuple(out)


class Section:
    """A mapping at ``path`` with its allowed keys; ``optional`` lets null stand for {}."""

    def __init__(self, value, path: str, allowed, required=(), optional: bool = False):
        if value is None and optional:
            value = {}
        if not isinstance(value, dict):
            raise InputError(path or "top level", f"expected a mapping, got {show(value)}")
        unknown = sorted((k for k in value if k not in allowed), key=str)
        if unknown:
            raise InputError(join(path, unknown[0]), f"unknown key (allowed: {', '.join(sorted(allowed))})")
        for key in required:
            if key not in value:
                raise InputError(join(path, key), "missing")
        self.data, self.path = value, path

    def at(self, key) -> str:
        return join(self.path, key)

    def get(self, key, default=MISSING):
        value = self.data.get(key, default)
        if value is MISSING:
            raise InputError(self.at(key), "missing")
        return value

    def number(self, key, default=MISSING, low=-math.inf, high=math.inf, open_low=False) -> float:
        return number(self.get(key, default), self.at(key), low, high, open_low)

    def integer(self, key, default=MISSING, low: int = 0, high: int | None = None) -> int:
        return integer(self.get(key, default), self.at(key), low, high)

    def vector(self, key, default=MISSING, size: int = 3, bound: float = math.inf) -> tuple[float, ...]:
        return vector(self.get(key, default), self.at(key), size, bound)

    def choice(self, key, options, default=MISSING) -> str:
        value = self.get(key, default)
        if not isinstance(value, str) or value not in options:
            raise InputError(self.at(key), f"must be one of {', '.join(options)}, got {show(value)}")
        return value

    def flag(self, key, default=MISSING) -> bool:
        value = self.get(key, default)
        if not isinstance(value, bool):
            raise InputError(self.at(key), f"expected true or false, got {show(value)}")
        return value

    def string(self, key, default=MISSING) -> str:
        value = self.get(key, default)
        if not isinstance(value, str):
            raise InputError(self.at(key), f"expected a string, got {show(value)}")
        return value

    def section(self, key, allowed, required=(), optional: bool = False) -> Section:
        value = self.data.get(key) if optional else self.get(key)
        return Section(value, self.at(key), allowed, required, optional)
