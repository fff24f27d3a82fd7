"""The codes the messages carry, as IntEnums whose values are the message constants (no ROS imports).

The library speaks in lower-case labels (``"attach"``, ``"stable"``, ``"holding"``: the JSON and
table vocabulary); a message carries the integer. ``Code.of(label)`` encodes, ``Code(value).label``
decodes, ``Code.decode(value, field)`` too for a value read from a message (an unknown one is an
InputError naming the field); ``test_vocabulary.py`` checks every value against the generated interfaces.
"""

from __future__ import annotations

from enum import IntEnum

from .errors import InputError


class Code(IntEnum):
    """An integer message constant with the library's label (its name in lower case)."""

    @property
    def label(self) -> str:
        return self.name.lower()

    @classmethod
    def of(cls, label: str) -> Code:
        """The member labelled ``label``; raises ValueError naming the known labels."""
        member = next((m for m in cls if m.label == label), None)
        if member is None:
            known = ", ".join(m.label for m in cls)
            raise ValueError(f"unknown {cls.__name__} {label!r} (one of {known})")
        return member

    @classmethod
    def decode(cls, value: int, field: str) -> str:
        """The label of the member of value ``value`` read from ``field``; InputError naming the
        field and the known values otherwise."""
        try:
            return cls(value).label
        except ValueError:
            known = ", ".join(f"{int(m)} {m.label}" for m in cls)
            raise InputError(field, f"unknown {cls.__name__} {value!r} (one of {known})") from None

    @classmethod
    def labels(cls) -> tuple[str, ...]:
        return tuple(m.label for m in cls)


class Action(Code):
    """``ReconfigurationStep.ACTION_*``."""

    START = 0
    ATTACH = 1
    DETACH = 2
    MOVE = 3


class Classification(Code):
    """``ReconfigurationStep.CLASSIFICATION_*`` (paper Eqs. 10, 13-17)."""

    STABLE = 0
    LABILE = 1
    UNSTABLE = 2
    INFEASIBLE = 3


class ExecutionState(Code):
    """``ExecutionStatus.STATE_*``."""

    IDLE = 0
    EXECUTING = 1
    HOLDING = 2
    REFUSED = 3
    DONE = 4
    FAULT = 5


class Fault(Code):
    """``WinchState.FAULT_*`` (``InjectFault.Request.FAULT_*`` without NONE); labelled with hyphens
    (``"cable-break"``), the wording of the fault messages."""

    NONE = 0
    CABLE_BREAK = 1
    WINCH_JAM = 2

    @property
    def label(self) -> str:
        return self.name.lower().replace("_", "-")


class ErrorCode(Code):
    """``PlanReconfiguration.Response.ERROR_*``."""

    NONE = 0
    INVALID_REQUEST = 1
    GOAL_NOT_STABLE = 2
    NO_PLAN = 3
    NOT_READY = 4
    BUSY = 5
    INTERNAL = 6
    STALE_STATE = 7
    STATE_NOT_STABLE = 8
    INVALID_STATE = 9
    WINCH_FAULT = 10
    PLATFORM_LOST = 11
    EXECUTING = 12


class Verdict(Code):
    """``VerifyPlan.Response.VERDICT_*``: what the planner says of a plan it is shown."""

    ISSUED = 0
    UNKNOWN = 1
    ALTERED = 2
