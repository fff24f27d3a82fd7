"""The IntEnums of :mod:`cdpr_reconfig_ros.vocabulary` against the generated interfaces: every
member is the message constant of the same name, and every message constant has a member."""

from __future__ import annotations

import pytest

from cdpr_reconfig_ros import names, vocabulary

pytest.importorskip("cdpr_reconfig_interfaces")
from cdpr_reconfig_interfaces.msg import ExecutionStatus, ReconfigurationStep, WinchState  # noqa: E402
from cdpr_reconfig_interfaces.srv import InjectFault, PlanReconfiguration, VerifyPlan  # noqa: E402

CASES = [
    (vocabulary.Action, ReconfigurationStep, "ACTION_"),
    (vocabulary.Classification, ReconfigurationStep, "CLASSIFICATION_"),
    (vocabulary.ExecutionState, ExecutionStatus, "STATE_"),
    (vocabulary.Fault, WinchState, "FAULT_"),
    (vocabulary.ErrorCode, PlanReconfiguration.Response, "ERROR_"),
    (vocabulary.Verdict, VerifyPlan.Response, "VERDICT_"),
]


def constants(msg_type, prefix: str) -> dict[str, int]:
    return {n[len(prefix) :]: getattr(msg_type, n) for n in dir(msg_type) if n.startswith(prefix) and n.isupper()}


@pytest.mark.parametrize(("enum", "msg_type", "prefix"), CASES, ids=[c[0].__name__ for c in CASES])
def test_every_member_is_the_message_constant(enum, msg_type, prefix):
    assert {m.name: int(m) for m in enum} == constants(msg_type, prefix)


def test_inject_fault_codes_are_the_winch_fault_codes():
    faults = constants(InjectFault.Request, "FAULT_")
    assert faults == {m.name: int(m) for m in vocabulary.Fault if m is not vocabulary.Fault.NONE}


def test_labels_round_trip_and_unknown_labels_are_named():
    for enum, _, _ in CASES:
        for member in enum:
            assert enum.of(member.label) is member and enum(int(member)) is member
    with pytest.raises(ValueError, match="unknown Action 'teleport'.*start, attach, detach, move"):
        vocabulary.Action.of("teleport")


def test_absolute_names():
    assert names.absolute(names.WINCH_STATES) == "/cdpr/winch_states"
    assert names.absolute(names.INJECT_FAULT, "/replay/") == "/replay/sim/inject_fault"
