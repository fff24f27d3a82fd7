"""The winch-state message rules at their boundaries and in their exact wording: the length bound
computed from the frame's corners in the test, lengths at 0, below 1 m and at the bound, a
connection with one id 0, ids of a robot that are not a range, the fault codes listed, the
readings of attached winches in message order with the detached ones between them, the faulted
winches with the connection they have or had; and ``assess_checked``'s refusals (the residual at
its tolerance, a failed or non-finite estimate, a position on or beyond the widened bounds, the
force tolerance passed through)."""

import dataclasses
import itertools

import numpy as np
import pytest
from physics_cases import C_INIT, R_INIT, point_platform_robot, reference_dict, variant
from state_readings import LEVEL, changed, read, readings

from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.operation import state_input
from cdpr_reconfig_ros.operation.current_state import FORCE_TOLERANCE, WinchFault
from cdpr_reconfig_ros.operation.state_input import POSE_MARGIN, assess_checked, length_bound, measured_state
from cdpr_reconfig_ros.vocabulary import Fault


def refusal(robot, r, known=None) -> InputError:
    with pytest.raises(InputError) as err:
        read(robot, r, known)
    return err.value


def test_the_length_bound_is_the_farthest_corner_of_the_widened_bounds_plus_the_platform_radius(robot):
    def bound(model):
        lo, hi = model.bounds_min - POSE_MARGIN, model.bounds_max + POSE_MARGIN
        corners = [np.array(c) for c in itertools.product(*zip(lo, hi, strict=True))]
        reach = max(np.linalg.norm(a - c) for a in model.frame_anchors for c in corners)
        return reach + max(np.linalg.norm(p) for p in model.platform_anchors)

    assert length_bound(robot) == pytest.approx(bound(robot), rel=1e-12)
    # one frame anchor far off one corner: the farthest corner is a mixed one (low x, high y, low z)
    anchors = dict(reference_dict()["frame"]["anchors"])
    anchors[20] = [7.0, -1.5, 4.5]
    lopsided = variant(frame={"anchors": anchors})
    expected = bound(lopsided)
    lo, hi = lopsided.bounds_min - POSE_MARGIN, lopsided.bounds_max + POSE_MARGIN
    far = np.array([lo[0], hi[1], lo[2]])
    radius = max(np.linalg.norm(p) for p in lopsided.platform_anchors)
    assert expected == pytest.approx(np.linalg.norm(np.array([7.0, -1.5, 4.5]) - far) + radius, rel=1e-12)
    assert length_bound(lopsided) == pytest.approx(expected, rel=1e-12)


def test_lengths_at_the_bound_and_below_one_metre_pass_and_zero_is_refused_in_words(robot):
    bound = length_bound(robot)
    state = read(robot, changed(changed(readings(robot), "lengths", 0, bound), "lengths", 1, 0.25))
    assert state.lengths[0] == bound and state.lengths[1] == 0.25  # the value rule only: > 0 and <= bound
    err = refusal(robot, changed(readings(robot), "lengths", 3, 0.0))
    assert err.field == "winches[3].cable_length"
    assert err.message == (
        f"0 m is impossible for the attached cable 8:4 (must be > 0 and <= {bound:.3g} m, "
        "the longest cable the frame allows)"
    )
    err = refusal(robot, changed(readings(robot), "lengths", 2, 1.5 * bound))
    assert err.message.startswith(f"{1.5 * bound:g} m is impossible for the attached cable 4:3 (")


@pytest.mark.parametrize("connection", [(0, 3), (3, 0)])
def test_a_connection_with_one_id_zero_is_no_connection(robot, connection):
    err = refusal(robot, changed(readings(robot), "connections", 2, connection))
    assert err.field == "winches[2].connection"
    assert err.message == f"an attached winch needs a connection, got {connection[0]}:{connection[1]}"


def test_unknown_anchors_are_refused_listing_the_robots_ids(robot):
    err = refusal(robot, changed(readings(robot), "connections", 1, (99, 2)))
    assert err.message == "unknown frame anchor 99 in 99:2 (robot has 1..20)"
    err = refusal(robot, changed(readings(robot), "connections", 1, (3, 42)))
    assert err.message == "unknown platform anchor 42 in 3:42 (robot has 1..8)"
    # ids that are not a range are listed one by one
    frame = dict(reference_dict()["frame"]["anchors"])
    del frame[17], frame[18]
    gaps = variant(frame={"anchors": frame})
    err = refusal(gaps, changed(readings(gaps), "connections", 1, (17, 2)))
    assert err.message == f"unknown frame anchor 17 in 17:2 (robot has {', '.join(map(str, gaps.frame_ids))})"
    assert gaps.frame_ids == (*range(1, 17), 19, 20)
    points = point_platform_robot()  # platform anchors 1..11: a range again
    err = refusal(points, changed(readings(points), "connections", 1, (3, 12)))
    assert err.message == "unknown platform anchor 12 in 3:12 (robot has 1..11)"


def test_an_unknown_fault_code_lists_the_known_ones(robot):
    err = refusal(robot, changed(readings(robot), "faults", 9, 7))
    assert err.field == "winches[9].fault"
    assert err.message == "unknown fault code 7 (known: 0 none, 1 cable-break, 2 winch-jam)"


def test_an_empty_message_is_refused_in_words(robot):
    err = refusal(robot, {key: [] for key in readings(robot)})
    assert (err.field, err.message) == ("winches", "the message lists no winch")


def test_a_duplicate_id_and_an_id_beyond_the_count_are_refused_in_words(robot):
    err = refusal(robot, changed(readings(robot), "ids", 6, 2))
    assert (err.field, err.message) == ("winches[6].winch_id", "2 is listed twice (also winches[1])")
    err = refusal(robot, changed(readings(robot), "ids", 0, 13))
    assert (err.field, err.message) == ("winches[0].winch_id", "13 is outside 1..12 (the message lists 12 winches)")
    err = refusal(robot, changed(readings(robot), "ids", 5, 0))
    assert err.message == "0 is outside 1..12 (the message lists 12 winches)"


def test_the_readings_of_attached_winches_are_kept_in_message_order(robot):
    """Winches listed out of id order, detached ones between the attached, one reading a short
    cable: the state's cables, lengths and tensions are the attached rows in message order."""
    base = readings(robot)
    order = [11, 0, 8, 1, 2, 9, 3, 4, 10, 5, 6, 7]  # message row k is base row order[k]
    r = {key: [values[i] for i in order] for key, values in base.items()}
    r["ids"] = [12, 1, 9, 2, 3, 10, 4, 5, 11, 6, 7, 8]
    state = read(robot, r)
    attached = [k for k in range(12) if r["attached"][k]]
    assert state.cables == tuple(r["connections"][k] for k in attached) == C_INIT
    np.testing.assert_array_equal(state.lengths, [r["lengths"][k] for k in attached])
    np.testing.assert_array_equal(state.tensions, [r["tensions"][k] for k in attached])
    assert state.lengths.dtype == float and state.tensions.dtype == float and state.faults == ()
    one = measured_state(robot, [1], [True], [(1, 1)], [2.0], [100.0], [0])  # a message of one winch
    assert one.cables == ((1, 1),) and one.lengths.tolist() == [2.0] and one.tensions.tolist() == [100.0]


def test_faulted_winches_name_the_connection_they_have_or_had(robot):
    r = readings(robot)
    r = changed(r, "faults", 2, int(Fault.WINCH_JAM))  # attached, jammed: its own connection
    r = changed(
        changed(changed(r, "faults", 4, int(Fault.CABLE_BREAK)), "attached", 4, False), "connections", 4, (0, 0)
    )
    r = changed(r, "faults", 9, int(Fault.WINCH_JAM))  # detached winch 10: known has no entry for it
    r = changed(changed(r, "faults", 10, int(Fault.CABLE_BREAK)), "attached", 10, False)  # winch 11, known
    state = read(robot, r, known={5: (9, 5), 11: (16, 8), 3: (20, 1)})
    assert state.faults == (
        WinchFault(3, Fault.WINCH_JAM, (4, 3), True),
        WinchFault(5, Fault.CABLE_BREAK, (9, 5), False),
        WinchFault(10, Fault.WINCH_JAM, None, False),
        WinchFault(11, Fault.CABLE_BREAK, (16, 8), False),
    )
    assert all(type(f.winch_id) is int and type(f.attached) is bool for f in state.faults)
    assert read(robot, r).faults[1] == WinchFault(5, Fault.CABLE_BREAK, None, False)  # nothing known


# -- assess_checked ---------------------------------------------------------------------------------


def good_state(robot):
    return read(robot, readings(robot))


def test_a_residual_exactly_at_the_tolerance_passes(robot):
    r = readings(robot)
    r["lengths"][0] += 0.004  # a misfit of a few mm rms
    state = read(robot, r)
    rms = state_input.assess(robot, state, np.asarray(R_INIT), LEVEL).estimate.rms_residual
    assert 1e-4 < rms < 0.005
    assert assess_checked(robot, state, np.asarray(R_INIT), LEVEL, residual_tolerance=rms).cables == C_INIT
    with pytest.raises(InputError) as err:
        assess_checked(robot, state, np.asarray(R_INIT), LEVEL, residual_tolerance=0.5 * rms)
    assert err.value.field == "winches[].cable_length"
    assert err.value.message == (
        f"no pose fits the measured lengths: the best fit misses them by {rms:.4g} m rms "
        f"(length_residual_tolerance {0.5 * rms:g} m)"
    )


def test_the_force_tolerance_is_the_one_given(robot):
    r = readings(robot)
    r["tensions"][0] += 10.0  # 10 N that nothing balances
    state = read(robot, r)
    strict = assess_checked(robot, state, np.asarray(R_INIT), LEVEL)
    assert not strict.minimal_stable and f"(tolerance {FORCE_TOLERANCE:g})" in strict.reason
    loose = assess_checked(robot, state, np.asarray(R_INIT), LEVEL, force_tolerance=50.0)
    assert loose.minimal_stable and loose.reason is None


@pytest.mark.parametrize(
    "error", [np.linalg.LinAlgError("SVD did not converge"), ValueError("bad"), FloatingPointError("x")]
)
def test_an_estimate_that_fails_is_refused_naming_the_lengths(robot, monkeypatch, error):
    def failing(*args):
        raise error

    monkeypatch.setattr(state_input, "assess", failing)
    with pytest.raises(InputError) as err:
        assess_checked(robot, good_state(robot), np.asarray(R_INIT), LEVEL)
    assert err.value.field == "winches[].cable_length"
    assert err.value.message == f"the pose cannot be estimated from the lengths: {error}"


def with_estimate(robot, monkeypatch, **fields):
    """assess_checked with assess answering the good state's result, its estimate's fields replaced."""
    real = state_input.assess(robot, good_state(robot), np.asarray(R_INIT), LEVEL)
    fake = dataclasses.replace(real, estimate=dataclasses.replace(real.estimate, **fields))
    monkeypatch.setattr(state_input, "assess", lambda *args: fake)
    return lambda: assess_checked(robot, good_state(robot), np.asarray(R_INIT), LEVEL)


@pytest.mark.parametrize("which", ["position", "rotation"])
def test_an_estimate_that_is_not_finite_is_refused(robot, monkeypatch, which):
    value = np.array([np.nan, 2.0, 1.8]) if which == "position" else np.diag([1.0, np.inf, 1.0])
    call = with_estimate(robot, monkeypatch, **{which: value})
    with pytest.raises(InputError) as err:
        call()
    assert (err.value.field, err.value.message) == ("winches[].cable_length", "the estimated pose is not finite")


def test_positions_on_the_widened_bounds_pass_and_beyond_one_face_are_refused(robot, monkeypatch):
    lo, hi = robot.bounds_min - POSE_MARGIN, robot.bounds_max + POSE_MARGIN
    inside = [lo, hi, robot.bounds_min - 0.5 * POSE_MARGIN, robot.bounds_max + 0.5 * POSE_MARGIN]
    for p in inside:
        assert with_estimate(robot, monkeypatch, position=np.array(p, dtype=float))().cables == C_INIT
    for axis in range(3):
        for side in (-1, 1):
            p = np.array(R_INIT, dtype=float)
            p[axis] = (lo if side < 0 else hi)[axis] + side * 0.0123456
            with pytest.raises(InputError) as err:
                with_estimate(robot, monkeypatch, position=p)()
            assert err.value.field == "winches[].cable_length"
            assert err.value.message == (
                f"the estimated position {[round(float(x), 4) for x in p]} m lies outside frame.bounds (+- 0.1 m)"
            )
