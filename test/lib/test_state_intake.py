"""The planner's state intake without ROS (cdpr_reconfig_ros/state_intake.py): each plausibility
bound (stamp lead and age, stamp 0, frame, backwards stamps, cable motion) accepts a state just
inside it and rejects one just outside naming the field; a rejected state changes nothing, the
rejections are counted per kind, the readiness answers; the defaults take the simulated cell at
the tests' fastest pace, also when two ticks are stamped almost together."""

import dataclasses

import numpy as np
import pytest
from execution_cases import DT
from physics_cases import C_FIN, C_INIT, R_FIN, R_INIT
from state_readings import readings

from cdpr_reconfig_ros.cell.execution import Cell
from cdpr_reconfig_ros.cell.setpoints import ExecutionSettings
from cdpr_reconfig_ros.cell.winch_sim import WinchSimulation
from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.operation.request import Answer
from cdpr_reconfig_ros.operation.state_intake import Good, Limits, StateIntake, StateMessage
from cdpr_reconfig_ros.planning.planner import plan
from cdpr_reconfig_ros.vocabulary import ErrorCode

T0 = 1_800_000_000 * 10**9  # ns: the planner's clock at the first state
MS = 10**6  # ns
TOPIC = "/cdpr/winch_states"
KEYS = ("ids", "attached", "connections", "lengths", "tensions", "faults")


def message(r, stamp_ns=T0, frame_id="world") -> StateMessage:
    return StateMessage(stamp_ns, frame_id, *(r[k] for k in KEYS))


@pytest.fixture
def intake(robot):
    return StateIntake(robot, Limits(), TOPIC)


def rejected(intake, msg, clock_ns=T0, received=0.0) -> InputError:
    before = intake.latest
    with pytest.raises(InputError) as err:
        intake.take(msg, clock_ns, received)
    assert intake.latest is before and intake.rejection.reason == str(err.value)  # nothing else changed
    return err.value


def test_a_good_state_is_taken_with_its_stamp_and_estimate(robot, intake):
    good = intake.take(message(readings(robot)), T0, 3.0)
    assert isinstance(good, Good) and intake.latest is good and intake.rejection is None
    assert good.stamp_ns == T0 and good.time == 3.0 and good.n_winches == 12
    assert np.allclose(good.assessment.estimate.position, R_INIT, atol=1e-6)
    assert good.cables[1] == ((1, 1), readings(robot)["lengths"][0]) and 9 not in good.cables  # 9..12 detached
    assert intake.rejections == {}


@pytest.mark.parametrize(
    ("limits", "lead_s", "ok"),
    [
        (Limits(), 0.499, True),
        (Limits(), 0.501, False),
        (Limits(max_stamp_lead=2.0), 1.999, True),
        (Limits(max_stamp_lead=2.0), 2.001, False),
        (Limits(), 3600.0, False),
    ],
)
def test_a_stamp_too_far_ahead_of_the_planners_clock_is_rejected(robot, limits, lead_s, ok):
    intake = StateIntake(robot, limits, TOPIC)
    msg = message(readings(robot), T0 + round(lead_s * 1e9))
    if ok:
        assert intake.take(msg, T0, 0.0).stamp_ns == msg.stamp_ns
        return
    err = rejected(intake, msg)
    assert err.field == "header.stamp" and intake.latest is None
    assert err.message == (
        f"{lead_s:.3f} s ahead of the planner's clock (max_stamp_lead {limits.max_stamp_lead:g} s): "
        "a clock out of step, or not a live state"
    )


@pytest.mark.parametrize(
    ("limits", "age_s", "ok"),
    [
        (Limits(), 0.999, True),  # max_stamp_age 0: state_timeout (1 s)
        (Limits(), 1.001, False),
        (Limits(state_timeout=0.5), 0.499, True),
        (Limits(state_timeout=0.5), 0.501, False),
        (Limits(max_stamp_age=2.5), 2.499, True),
        (Limits(max_stamp_age=2.5), 2.501, False),
    ],
)
def test_a_stamp_too_far_behind_the_planners_clock_is_rejected(robot, limits, age_s, ok):
    intake = StateIntake(robot, limits, TOPIC)
    msg = message(readings(robot), T0 - round(age_s * 1e9))
    if ok:
        assert intake.take(msg, T0, 0.0).stamp_ns == msg.stamp_ns
        return
    err = rejected(intake, msg)
    assert err.field == "header.stamp" and err.message.startswith(
        f"{age_s:.3f} s behind the planner's clock (max_stamp_age {limits.stamp_age:g} s)"
    )


def test_stamp_zero_is_rejected_whatever_the_clock(robot):
    for clock_ns in (T0, 0, 10**9):  # also a planner whose clock is near 0 (simulated time)
        err = rejected(StateIntake(robot, Limits(), TOPIC), message(readings(robot), 0), clock_ns)
        assert err.field == "header.stamp" and err.message.startswith("is 0 (unset)")


@pytest.mark.parametrize(
    ("robot_frame", "frame_id", "ok"),
    [
        ("world", "world", True),
        ("world", "map", False),
        ("world", "", False),
        ("k0", "k0", True),
        ("k0", "world", False),
    ],
)
def test_a_frame_other_than_the_robots_is_rejected(robot, robot_frame, frame_id, ok):
    intake = StateIntake(robot, Limits(frame_id=robot_frame), TOPIC)
    msg = message(readings(robot), frame_id=frame_id)
    if ok:
        assert intake.take(msg, T0, 0.0)
        return
    err = rejected(intake, msg)
    assert err.field == "header.frame_id"
    assert err.message == f"{frame_id!r} is not the robot's frame {robot_frame!r}"


def test_stamps_going_backwards_are_rejected_an_equal_one_is_not(robot, intake):
    r = readings(robot)
    intake.take(message(r, T0), T0, 0.0)
    err = rejected(intake, message(r, T0 - 1 * MS), T0, 0.02)
    assert err.field == "header.stamp"
    assert err.message == "0.001 s before the last accepted state's: the stamps go backwards (two sources?)"
    assert intake.take(message(r, T0), T0, 0.04).stamp_ns == T0  # the same stamp again: not backwards
    assert intake.take(message(r, T0 + 1 * MS), T0, 0.06).stamp_ns == T0 + MS


def moved(robot, offset, cables=C_INIT):
    """A consistent state of ``cables`` at r_init + offset, and each winch's length change [m]
    from the same cables at r_init."""
    here, there = readings(robot, cables), readings(robot, cables, np.add(R_INIT, offset))
    return there, np.abs(np.subtract(there["lengths"], here["lengths"]))


def first_beyond(changes, limits, dt_s):
    """The index of the first winch whose change exceeds the motion bound over ``dt_s``."""
    return next(i for i, c in enumerate(changes) if c > limits.max_cable_speed * dt_s + limits.cable_length_slack)


@pytest.mark.parametrize("offset", [(0.0, 0.0, 0.1), (0.0, 0.25, 0.0), (-0.2, 0.0, 0.0)])
def test_a_cable_that_moves_faster_than_max_cable_speed_allows_is_rejected(robot, intake, offset):
    """|dl| <= max_cable_speed * dt + cable_length_slack: the stamps put just inside and just
    outside the bound of the largest change; the first winch beyond it is named."""
    there, changes = moved(robot, offset)
    lim = intake.limits
    at_bound = (changes.max() - lim.cable_length_slack) / lim.max_cable_speed * 1e9  # ns
    assert at_bound > 10 * MS  # the bound is inside the stamp range, not at dt 0
    inside, outside = int(np.ceil(at_bound)) + 1000, int(np.floor(at_bound)) - 1000  # +- 1 us
    for dt_ns, ok in ((outside, False), (inside, True)):
        fresh = StateIntake(robot, lim, TOPIC)
        fresh.take(message(readings(robot), T0), T0, 0.0)
        if ok:
            good = fresh.take(message(there, T0 + dt_ns), T0 + dt_ns, 0.02)
            assert np.allclose(good.assessment.estimate.position, np.add(R_INIT, offset), atol=1e-6)
            continue
        err = rejected(fresh, message(there, T0 + dt_ns), T0 + dt_ns, 0.02)
        i = first_beyond(changes, lim, dt_ns / 1e9)
        a, b = C_INIT[i]
        assert err.field == f"winches[{i}].cable_length"
        assert err.message.startswith(
            f"winch {i + 1} ({a}:{b}) changed by {changes[i]:.4g} m in {dt_ns / 1e9:.3f} s since the last accepted"
        )
        assert f"max_cable_speed {lim.max_cable_speed:g} m/s allows (+ {lim.cable_length_slack:g} m)" in err.message


def test_the_motion_bound_follows_the_limits(robot):
    """0.0729 m in 20 ms, inside the defaults' 0.09 m: speed and slack set to either side of it."""
    there, changes = moved(robot, (0.0, 0.0, 0.1))
    assert 0.0729 < changes.max() < 0.073  # the speed at the bound with 0.04 m slack: 1.647 m/s
    for limits, ok in (
        (Limits(), True),
        (Limits(max_cable_speed=1.65), True),
        (Limits(max_cable_speed=1.64), False),
        (Limits(max_cable_speed=1.64, cable_length_slack=0.05), True),
        (Limits(cable_length_slack=0.022), False),
        (Limits(cable_length_slack=0.023), True),
    ):
        intake = StateIntake(robot, limits, TOPIC)
        intake.take(message(readings(robot), T0), T0, 0.0)
        if ok:
            intake.take(message(there, T0 + 20 * MS), T0, 0.02)
        else:
            assert rejected(intake, message(there, T0 + 20 * MS), T0, 0.02).field.endswith(".cable_length")


def test_a_winch_whose_attachment_changed_is_not_a_motion(robot, intake):
    """Winch 9 attaching 2:6 takes its length from 0 to 1.96 m in 20 ms, detaching it and
    attaching 2:7 instead too: no jump. Once it stays attached its motion is checked again."""
    r, on_6, on_7 = readings(robot), readings(robot, (*C_INIT, (2, 6))), readings(robot, (*C_INIT, (2, 7)))
    assert on_6["lengths"][8] > 1.9
    intake.take(message(r, T0), T0, 0.0)
    assert intake.take(message(on_6, T0 + 20 * MS), T0, 0.02).cables[9][0] == (2, 6)
    assert 9 not in intake.take(message(r, T0 + 40 * MS), T0, 0.04).cables  # detached again
    intake.take(message(on_6, T0 + 60 * MS), T0, 0.06)
    assert intake.take(message(on_7, T0 + 80 * MS), T0, 0.08).cables[9][0] == (2, 7)  # another cable: no motion
    there, changes = moved(robot, (0.0, 0.0, 0.25), (*C_INIT, (2, 7)))
    err = rejected(intake, message(there, T0 + 100 * MS), T0, 0.1)
    assert err.field == f"winches[{first_beyond(changes, intake.limits, 0.02)}].cable_length"


def test_two_sources_taking_turns_at_50_hz_only_the_first_is_taken(robot, intake):
    """States 0.25 m apart along x (the smallest largest-cable change of any direction, 0.096 m)
    alternating every 20 ms: every second one is rejected, the estimate stays at the first."""
    other, changes = moved(robot, (0.25, 0.0, 0.0))
    assert 0.09 < changes.max() < 0.1
    first = readings(robot)
    stamps = []
    for k in range(20):
        stamp = T0 + k * 20 * MS
        if k % 2 == 0:
            stamps.append(intake.take(message(first, stamp), stamp, k * 0.02).stamp_ns)
        else:
            err = rejected(intake, message(other, stamp), stamp, k * 0.02)
            assert err.field == f"winches[{first_beyond(changes, intake.limits, 0.02)}].cable_length"
    assert stamps == [T0 + k * 20 * MS for k in range(0, 20, 2)] and intake.latest.stamp_ns == stamps[-1]
    assert np.allclose(intake.latest.assessment.estimate.position, R_INIT, atol=1e-6)
    assert intake.rejections == {"winches[].cable_length": 10}


def test_a_rejected_state_is_not_kept_as_the_assessment_of_a_later_equal_one(robot, intake):
    """A jump rejected once is taken when it comes again late enough, with its own estimate
    (not the last accepted state's, which an equal message would reuse)."""
    there, _ = moved(robot, (0.0, 0.0, 0.25))
    intake.take(message(readings(robot), T0), T0, 0.0)
    rejected(intake, message(there, T0 + 20 * MS), T0, 0.02)
    good = intake.take(message(there, T0 + 500 * MS), T0 + 500 * MS, 0.5)
    assert np.allclose(good.assessment.estimate.position, np.add(R_INIT, (0.0, 0.0, 0.25)), atol=1e-6)


def test_rejections_are_counted_per_kind_and_cleared_by_a_good_state(robot, intake):
    r = readings(robot)
    intake.take(message(r, T0), T0, 0.0)
    for msg in (message(r, 0), message(r, T0 + 3600 * 10**9), message(r, T0 + MS, "map")):
        rejected(intake, msg, T0, 1.0)
    with pytest.raises(InputError):
        intake.take(
            message(r, T0 + MS), T0, 1.0, "2 publishers (/a, /b); the planner takes the states of one cell only"
        )
    nan = {k: list(v) for k, v in r.items()}
    nan["tensions"][2] = float("nan")
    rejected(intake, message(nan, T0 + MS), T0, 1.0)
    intake.reject(1.1, "internal", "internal error on a winch state: RuntimeError()")
    assert intake.rejections == {
        "header.stamp": 2,
        "header.frame_id": 1,
        TOPIC: 1,
        "winches[].tension": 1,
        "internal": 1,
    }
    assert intake.rejection.count == 6 and intake.rejection.field == "internal" and intake.latest.stamp_ns == T0
    intake.take(message(r, T0 + 2 * MS), T0, 1.2)
    assert intake.rejection is None and sum(intake.rejections.values()) == 6


def test_the_readiness_answers(robot):
    intake = StateIntake(robot, Limits(state_timeout=0.5), TOPIC)
    assert intake.current(0.0) == Answer(ErrorCode.NOT_READY, f"no winch state received on {TOPIC} yet")
    good = intake.take(message(readings(robot)), T0, 10.0)
    assert intake.current(10.5) is good
    stale = intake.current(10.5 + 1e-6)
    assert stale.code == ErrorCode.STALE_STATE
    assert stale.message == "the last winch state is 0.50 s old (state_timeout 0.5 s); is the cell publishing?"
    rejected(intake, message(readings(robot), T0, "map"), T0, 10.2)
    rejected(intake, message(readings(robot), T0, "map"), T0, 10.3)
    answer = intake.current(10.35)
    assert answer == Answer(
        ErrorCode.INVALID_STATE,
        "the last winch-state message (0.05 s ago, 2 rejected in a row) was rejected: "
        "header.frame_id: 'map' is not the robot's frame 'world'",
    )
    intake.limits = dataclasses.replace(intake.limits, frame_id="map")  # a parameter set at run time
    assert intake.take(message(readings(robot), T0, "map"), T0, 10.4) is intake.current(10.4)


FAST_CELL = ExecutionSettings(ramp_time=0.2, move_speed=2.0)  # the DDS tests' winch_sim_node


def test_the_defaults_take_every_state_of_the_simulated_cell_at_the_tests_pace(robot):
    """Experiment 1 there and back at move_speed 2 m/s, 50 Hz: taken with the stamps 20 ms
    apart, and with every second tick stamped 1 us after the one before (a late tick followed by
    one on time: the slack covers a tick of motion)."""
    results = {}
    for label, spacing in (("even", lambda k: k * 20 * MS), ("pairs", lambda k: (k // 2) * 40 * MS + (k % 2) * 1000)):
        sim = WinchSimulation.start(robot, 12, C_INIT, Pose.of(R_INIT))
        cell = Cell(sim, FAST_CELL, DT)
        intake = StateIntake(robot, Limits(), TOPIC)
        k = 0
        for goal in ((C_INIT, R_INIT, C_FIN, R_FIN), (C_FIN, R_FIN, C_INIT, R_INIT)):
            a, p, b, q = goal
            cell.execute(plan(robot, a, b, Pose.of(p), Pose.of(q), 12).steps)
            while cell.busy:
                cell.tick()
                r = [(w.winch_id, w.connection, w.length, w.tension, w.fault) for w in cell.sim.readings(DT)]
                msg = StateMessage(
                    T0 + spacing(k),
                    "world",
                    [x[0] for x in r],
                    [x[1] is not None for x in r],
                    [x[1] or (0, 0) for x in r],
                    [x[2] for x in r],
                    [x[3] for x in r],
                    [0 for _ in r],
                )
                intake.take(msg, T0 + k * 20 * MS, k * DT)  # raises on a rejection
                k += 1
        results[label] = k
        assert intake.rejections == {} and set(intake.latest.assessment.cables) == set(C_INIT)
    assert results["even"] == results["pairs"] > 300
