"""Node parameters declared from one table of specs, with descriptors, validated at start and on set.

A bad value at start is an InputError (the node exits with a clear message); a bad value set at
run time is refused with the reason and the old value kept (rclpy's SetParametersResult).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import ParameterException

from ..errors import InputError
from ..share import NotInstalled, package_file


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: default (its type is the parameter's), description with units, an optional
    inclusive numeric range, read-only (only at start), and an extra check returning a reason."""

    name: str
    default: object
    description: str
    low: float | None = None
    high: float | None = None
    read_only: bool = False
    check: Callable[[Any], str | None] | None = None

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(description=self.description, read_only=self.read_only)
        if self.low is None or self.high is None:
            return d
        if isinstance(self.default, float):
            d.floating_point_range = [FloatingPointRange(from_value=float(self.low), to_value=float(self.high))]
        elif isinstance(self.default, int) and not isinstance(self.default, bool):
            d.integer_range = [IntegerRange(from_value=int(self.low), to_value=int(self.high), step=1)]
        return d

    def problem(self, value) -> str | None:
        """Why ``value`` is not acceptable, or None."""
        if self.low is not None and not (self.low <= value <= self.high):
            return f"must be in [{self.low:g}, {self.high:g}], got {value!r}"
        return self.check(value) if self.check else None


def declare(node, specs: list[ParamSpec], on_change: Callable[[dict], None] | None = None) -> dict:
    """Declare every spec on ``node`` and return the validated values; raises InputError.

    Values set later are validated first; ``on_change({name: value})`` runs only for accepted sets.
    """
    values = {}
    for spec in specs:
        try:
            value = node.declare_parameter(spec.name, spec.default, spec.descriptor()).value
        except ParameterException as exc:
            raise InputError(f"parameter {spec.name}", str(exc)) from None
        why = spec.problem(value)
        if why:
            raise InputError(f"parameter {spec.name}", why)
        values[spec.name] = value
    by_name = {s.name: s for s in specs}

    def on_set(params) -> SetParametersResult:
        for p in params:
            spec = by_name.get(p.name)
            why = spec.problem(p.value) if spec else None
            if why:
                return SetParametersResult(successful=False, reason=f"{p.name}: {why}")
        changed = {p.name: p.value for p in params if p.name in by_name}
        if on_change is not None and changed:
            on_change(changed)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return values


def default_robot_file() -> str:
    """The installed ``config/copacabana.yaml`` (:func:`..share.package_file`); raises InputError."""
    try:
        return str(package_file("config", "copacabana.yaml"))
    except NotInstalled as exc:
        raise InputError("parameter robot_file", f"no default robot file: {exc}; set robot_file") from None
