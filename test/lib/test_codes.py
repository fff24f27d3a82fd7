"""The library's labels come from the vocabulary enums, and the message edge encodes and decodes
through them: every step of experiment 1 round-trips, the values are the interface constants
(a swapped order would not round-trip into the right constant), unknown codes name the field."""

import pytest

from cdpr_reconfig_ros.cell import execution, winch_sim
from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.planning import plans
from cdpr_reconfig_ros.stability import criterion
from cdpr_reconfig_ros.vocabulary import Action, ExecutionState, Fault

pytest.importorskip("cdpr_reconfig_interfaces")
from cdpr_reconfig_interfaces.msg import ExecutionStatus, ReconfigurationStep, WinchState  # noqa: E402

from cdpr_reconfig_ros.nodes import conversions as conv  # noqa: E402


def test_the_library_labels_are_the_json_vocabulary():
    assert (plans.START, plans.ATTACH, plans.DETACH, plans.MOVE) == ("start", "attach", "detach", "move")
    assert (criterion.STABLE, criterion.LABILE, criterion.UNSTABLE, criterion.INFEASIBLE) == (
        "stable",
        "labile",
        "unstable",
        "infeasible",
    )
    states = (execution.IDLE, execution.EXECUTING, execution.HOLDING, execution.REFUSED, execution.DONE)
    assert states + (execution.FAULT,) == ("idle", "executing", "holding", "refused", "done", "fault")
    assert (winch_sim.NO_FAULT, winch_sim.CABLE_BREAK, winch_sim.WINCH_JAM) == ("none", "cable-break", "winch-jam")
    assert Fault.of("cable-break") is Fault.CABLE_BREAK and Fault(2).label == "winch-jam"


def test_every_step_of_experiment_1_round_trips_into_the_interface_constants(experiment_1):
    constant = {
        "start": ReconfigurationStep.ACTION_START,
        "attach": ReconfigurationStep.ACTION_ATTACH,
        "detach": ReconfigurationStep.ACTION_DETACH,
        "move": ReconfigurationStep.ACTION_MOVE,
    }
    for i, step in enumerate(experiment_1.steps):
        msg = conv.step_msg(step)
        assert msg.action == constant[step.action]
        assert msg.classification == getattr(ReconfigurationStep, f"CLASSIFICATION_{step.classification.upper()}")
        back = conv.step_of(msg, i)
        assert (back.action, back.classification, back.cable) == (step.action, step.classification, step.cable)


@pytest.mark.parametrize(
    ("attribute", "field"), [("action", "steps[3].action"), ("classification", "steps[3].classification")]
)
def test_an_unknown_code_in_a_step_names_the_field(experiment_1, attribute, field):
    msg = conv.step_msg(experiment_1.steps[3])
    setattr(msg, attribute, 9)
    with pytest.raises(InputError, match=r"unknown \w+ 9 \(one of 0 ") as exc:
        conv.step_of(msg, 3)
    assert exc.value.field == field


def test_states_faults_and_display_names_use_the_message_constants():
    msg = conv.status_msg(execution.Status(execution.HOLDING, 2, 5, 2, plans.MOVE, 0.5, "m", (), (), (), 0.0, 0.0))
    assert msg.state == ExecutionStatus.STATE_HOLDING and msg.step_action == ReconfigurationStep.ACTION_MOVE
    reading = winch_sim.WinchReading(3, (9, 5), 1.0, 0.0, 100.0, 0.99, winch_sim.WINCH_JAM)
    assert conv.winch_msg(reading).fault == WinchState.FAULT_WINCH_JAM
    assert conv.name_of(ExecutionState, ExecutionStatus.STATE_REFUSED) == "refused"
    assert conv.name_of(Action, 42) == "unknown (42)"
