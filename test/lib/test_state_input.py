"""The planner's edge without ROS: each rule of a winch-state message rejects with the field named,
a good state passes, the pose fit's residual and bounds are checked, a faulted winch answers
ERROR_WINCH_FAULT naming it, and the request queue answers ERROR_BUSY beyond its depth."""

import math

import numpy as np
import pytest
from physics_cases import C_FIN, C_INIT, R_FIN, R_INIT
from state_readings import LEVEL, N_WINCHES, changed, read, readings

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.kinematics import cables_at
from cdpr_reconfig_ros.operation.request import Admission, Request, answer
from cdpr_reconfig_ros.operation.state_input import assess_checked, length_bound
from cdpr_reconfig_ros.vocabulary import ErrorCode, Fault


def accepted(robot, r, start=R_INIT):
    return assess_checked(robot, read(robot, r), np.add(start, 0.05), LEVEL)


def test_a_good_state_passes_and_estimates_the_pose(robot):
    result = accepted(robot, readings(robot))
    assert result.cables == C_INIT and result.minimal_stable, result.reason
    assert np.allclose(result.estimate.position, R_INIT, atol=1e-6) and not result.faults


BAD = [
    ("tensions", 3, math.nan, "winches[3].tension", "finite"),
    ("tensions", 10, math.inf, "winches[10].tension", "finite"),
    ("lengths", 2, math.inf, "winches[2].cable_length", "finite"),
    ("lengths", 0, -math.inf, "winches[0].cable_length", "finite"),
    ("ids", 4, 3, "winches[4].winch_id", "listed twice (also winches[2])"),
    ("ids", 0, 13, "winches[0].winch_id", "outside 1..12"),
    ("ids", 1, 0, "winches[1].winch_id", "outside 1..12"),
    ("connections", 5, (0, 0), "winches[5].connection", "needs a connection, got 0:0"),
    ("connections", 1, (99, 2), "winches[1].connection", "unknown frame anchor 99"),
    ("connections", 1, (3, 42), "winches[1].connection", "unknown platform anchor 42"),
    ("connections", 7, (1, 1), "winches[7].connection", "1:1 is also the connection of winch 1"),
    ("lengths", 6, 0.0, "winches[6].cable_length", "must be > 0"),
    ("lengths", 6, -1.2, "winches[6].cable_length", "must be > 0"),
    ("lengths", 6, 1e6, "winches[6].cable_length", "the longest cable"),
    ("faults", 9, 7, "winches[9].fault", "unknown fault code 7"),
]


@pytest.mark.parametrize("key, index, value, field, words", BAD, ids=[f"{b[3]}={b[2]}" for b in BAD])
def test_each_bad_value_is_refused_naming_its_field(robot, key, index, value, field, words):
    with pytest.raises(InputError) as err:
        read(robot, changed(readings(robot), key, index, value))
    assert err.value.field == field and words in err.value.message, str(err.value)


def test_an_empty_message_and_a_detached_winch_with_a_nan_length_are_refused(robot):
    with pytest.raises(InputError, match="^winches: "):
        read(robot, {k: [] for k in readings(robot)})
    with pytest.raises(InputError, match=r"^winches\[11\].cable_length: must be finite"):
        read(robot, changed(readings(robot), "lengths", 11, math.nan))


def test_all_lengths_zero_or_negative_are_refused(robot):
    for value in (0.0, -0.5):
        r = readings(robot)
        r["lengths"] = [value] * 8 + r["lengths"][8:]
        with pytest.raises(InputError, match=r"^winches\[0\].cable_length: .* \(must be > 0"):
            read(robot, r)


def test_the_length_bound_is_the_longest_cable_the_frame_allows(robot):
    bound = length_bound(robot)
    diagonal = np.linalg.norm(robot.bounds_max - robot.bounds_min)
    assert diagonal < bound < 2 * diagonal + 1.0
    read(robot, changed(readings(robot), "lengths", 0, 0.999 * bound))  # the value rule passes...


def test_lengths_no_pose_fits_are_refused_with_the_residual(robot):
    r = readings(robot)
    r["lengths"][0] += 0.05  # one cable 5 cm long: the 8 lengths disagree
    with pytest.raises(InputError) as err:
        accepted(robot, r)
    assert err.value.field == "winches[].cable_length" and "m rms" in err.value.message
    assert "length_residual_tolerance 0.005 m" in err.value.message
    state = read(robot, r)  # a looser tolerance accepts it
    assert assess_checked(robot, state, np.asarray(R_INIT), LEVEL, residual_tolerance=0.05).cables == C_INIT


def test_lengths_of_a_pose_outside_the_frame_are_refused(robot):
    outside = (R_INIT[0], R_INIT[1], robot.bounds_max[2] + 0.5)
    r = readings(robot, position=R_INIT)
    a, b = cfg.anchor_arrays(robot, C_INIT)
    r["lengths"][:8] = cables_at(a, b, outside, LEVEL)[0]
    with pytest.raises(InputError, match="outside frame.bounds"):
        assess_checked(robot, read(robot, r), np.asarray(outside), LEVEL)


def request(goal=C_FIN, position=R_FIN):
    return Request(goal, position, (0.0, 0.0, 0.0, 1.0), 12, False)


def test_a_jammed_winch_answers_winch_fault_naming_it(robot):
    r = changed(readings(robot), "faults", 4, int(Fault.WINCH_JAM))
    got = answer(robot, request(), accepted(robot, r), N_WINCHES)
    assert got.code == ErrorCode.WINCH_FAULT and not got.success and got.plan is None
    assert got.message.startswith("winch 5 (9:5) is jammed"), got.message


def test_a_broken_cable_names_the_connection_it_had(robot):
    r = readings(robot)
    r = changed(
        changed(changed(r, "faults", 4, int(Fault.CABLE_BREAK)), "attached", 4, False), "connections", 4, (0, 0)
    )
    state = read(robot, r, known={5: (9, 5)})
    assert state.cables == tuple(c for c in C_INIT if c != (9, 5))
    got = answer(robot, request(), assess_checked(robot, state, np.asarray(R_INIT), LEVEL), N_WINCHES)
    assert got.code == ErrorCode.STATE_NOT_STABLE  # a break alone no longer refuses: the state after it does
    assert "(after winch 5 (9:5, detached) has a broken cable)" in got.message, got.message


def test_a_healthy_state_plans(robot):
    got = answer(robot, request(), accepted(robot, readings(robot)), N_WINCHES)
    assert got.code == ErrorCode.NONE and got.success and got.plan.steps


def test_the_queue_admits_depth_waiting_requests_then_answers_busy():
    queue = Admission(2)
    assert [queue.enter() for _ in range(3)] == [None, None, None]  # one planned, two wait
    busy = queue.enter()
    assert busy.code == ErrorCode.BUSY and "2 wait (queue_depth 2)" in busy.message
    assert queue.pending == 3  # a refused request takes no place
    queue.leave()
    assert queue.enter() is None and queue.enter() is not None
    queue.depth = 0  # a parameter change: nothing may wait
    for _ in range(3):
        queue.leave()
    assert queue.enter() is None and queue.enter().code == ErrorCode.BUSY
