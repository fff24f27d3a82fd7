"""What ``cdpr-reconfig check`` reports of one pose (:class:`criterion.PoseCheck`): every field and
its type, the JSON object of docs/contract.md, and the reason of each class worded from numbers the
test computes itself (the cable farthest outside the tension limits, the ranks, the smallest
eigenvalue, the count of zero eigenvalues within the zero tolerance)."""

import dataclasses
import json

import numpy as np
import pytest
from cli_contract import CHECK_KEYS
from physics_cases import C_INIT, R_FIN, R_INIT, point_platform_robot

from cdpr_reconfig_ros.configuration import anchor_arrays
from cdpr_reconfig_ros.numfmt import fixed
from cdpr_reconfig_ros.stability.criterion import (
    check,
    evaluate_configurations,
    evaluate_poses,
    pose_check,
    zero_tolerance,
)

TOP_FOUR = ((9, 1), (11, 2), (13, 3), (15, 4))
YAW = (0.0, 0.0, float(np.sin(0.05)), float(np.cos(0.05)))
CONTRACT_KEYS = {*CHECK_KEYS, "position", "orientation"}  # check's keys in the JSON of a pose


def expected_dict(res):
    """The JSON object written out from the fields (lists, not tuples)."""
    return {
        "cables": [[a, b] for a, b in res.cables],
        "position": [float(x) for x in res.position],
        "orientation": [float(x) for x in res.orientation],
        "rank": res.rank,
        "rank_extended": res.rank_extended,
        "solvable": res.solvable,
        "tensions": None if res.tensions is None else [float(x) for x in res.tensions],
        "tensions_feasible": res.tensions_feasible,
        "eigenvalues": None if res.eigenvalues is None else [float(x) for x in res.eigenvalues],
        "classification": res.classification,
        "stable": res.classification == "stable",
        "minimal_stable": res.classification in ("stable", "labile"),
        "reason": res.reason,
    }


def closed_form(robot, **changes):
    """The robot with the closed-form tensions reported (no search within the limits) and changes."""
    crit = dataclasses.replace(robot.criterion, force_method="closed-form")
    return dataclasses.replace(robot, criterion=crit, **changes)


@pytest.mark.parametrize(
    "case",
    ["stable", "labile", "not solvable", "beyond a limit"],
)
def test_the_json_object_has_every_field_as_a_list_or_a_value(robot, case):
    if case == "stable":
        res = check(robot, C_INIT, R_INIT, YAW)
    elif case == "labile":
        res = check(point_platform_robot(), ((10, 9),), (0.0, 2.0, 1.83))
    elif case == "not solvable":
        res = check(robot, TOP_FOUR, (2.0, 1.5, 1.83))
    else:
        res = check(robot, C_INIT, R_FIN)
    got = res.to_dict()
    assert set(got) == CONTRACT_KEYS
    assert got == expected_dict(res)  # a tuple is not equal to a list: the lists are checked too
    assert json.loads(json.dumps(got)) == got
    assert got["stable"] is (case == "stable") and got["minimal_stable"] is (case in ("stable", "labile"))
    assert (got["tensions"] is None) is (case == "not solvable")
    assert (got["eigenvalues"] is None) is (case in ("not solvable", "beyond a limit"))
    if case == "stable":
        assert got["reason"] is None and got["cables"] == [list(c) for c in C_INIT]
        assert got["orientation"] == list(YAW) and got["position"] == list(R_INIT)


def test_the_fields_of_a_check_are_plain_python_values_of_the_batch(robot):
    res = check(robot, C_INIT, R_INIT)
    batch = evaluate_poses(robot, C_INIT, [R_INIT])
    assert res.orientation == (0.0, 0.0, 0.0, 1.0)  # no orientation: the identity
    assert res.cables == C_INIT and res.position == R_INIT
    assert all(type(x) is float for x in res.position + res.orientation + res.tensions + res.eigenvalues)
    assert type(res.rank) is int and type(res.rank_extended) is int and res.rank == res.rank_extended == 6
    assert res.solvable is True and res.tensions_feasible is True and res.classification == "stable"
    np.testing.assert_array_equal(res.tensions, batch.tensions[0])
    np.testing.assert_allclose(res.eigenvalues, np.linalg.eigvalsh(batch.stiffness[0]), rtol=1e-12)
    turned = check(robot, C_INIT, R_INIT, YAW)
    assert turned.orientation == YAW and not np.allclose(turned.tensions, res.tensions)
    np.testing.assert_array_equal(turned.tensions, evaluate_poses(robot, C_INIT, [R_INIT], YAW).tensions[0])
    with pytest.raises(Exception, match="duplicate cable 1:1"):
        check(robot, C_INIT + ((1, 1),), R_INIT)  # the cables are validated


def test_entry_i_of_a_padded_batch_is_the_check_of_its_own_configuration(robot):
    configs = [C_INIT, TOP_FOUR, C_INIT[:6]]
    pos = (2.7, 2.0, 1.83)
    batch = evaluate_configurations(robot, configs, pos, YAW)
    for i, cables in enumerate(configs):
        got = pose_check(batch, i, cables, pos, YAW, robot)
        one = check(robot, cables, pos, YAW)
        assert len(got.tensions) == len(cables)
        assert got.to_dict().keys() == one.to_dict().keys()
        for key, value in one.to_dict().items():
            if key in ("tensions", "eigenvalues") and value is not None:
                np.testing.assert_allclose(got.to_dict()[key], value, rtol=1e-9, atol=1e-6)
            else:
                assert got.to_dict()[key] == value, key


def test_a_cable_of_zero_length_is_named_as_the_reason(robot):
    a, b = anchor_arrays(robot, C_INIT)
    res = check(robot, C_INIT, a[2] - b[2])
    assert res.classification == "infeasible" and res.eigenvalues is None
    assert res.reason == "a cable has zero length (platform anchor on its frame anchor)"


def test_an_unsolvable_pose_names_both_ranks(robot):
    res = check(robot, TOP_FOUR, (2.0, 1.5, 1.83))
    assert res.reason == (
        "not solvable: rank [A^T|w] = 5 > rank A^T = 4; "
        "the cables cannot balance the platform's weight at this pose (Eq. 10)"
    )


def farthest_outside(robot, tensions):
    """(index, limit text) of the tension farthest outside [f_min, f_max] (ties: f_min)."""
    t = np.asarray(tensions)
    below, above = robot.force_min - t, t - robot.force_max
    if below.max() >= above.max():
        return int(np.argmax(below)), f"< f_min = {robot.force_min:g} N"
    return int(np.argmax(above)), f"> f_max = {robot.force_max:g} N"


@pytest.mark.parametrize(
    "force_max, position, side, cables",
    [
        (None, R_FIN, "f_min", C_INIT),  # only f_min violated (cable 1:1 at -148 N)
        (None, R_FIN, "f_min", C_INIT[::-1]),  # the same, the lowest tension not the first cable
        ("below the largest", R_INIT, "f_max", C_INIT),  # only f_max violated
        (80.0, R_FIN, "f_min", C_INIT),  # both: 153.4 N below f_min, 145.5 N above f_max
        (70.0, R_FIN, "f_max", C_INIT),  # both: 153.4 N below f_min, 155.5 N above f_max
    ],
)
def test_an_infeasible_pose_names_the_cable_farthest_outside_the_limits(robot, force_max, position, side, cables):
    model = closed_form(robot)
    if force_max == "below the largest":
        force_max = max(check(model, cables, position).tensions) - 25.0
    if force_max is not None:
        model = closed_form(robot, force_max=force_max)
    res = check(model, cables, position)
    assert res.classification == "infeasible" and res.solvable and not res.tensions_feasible
    j, limit = farthest_outside(model, res.tensions)
    assert limit.startswith(f"{'<' if side == 'f_min' else '>'} {side}") and (j > 0) == (
        cables != C_INIT or side == "f_max"
    )
    a, b = cables[j]
    assert res.reason == (
        f"no tensions in [{model.force_min:g}, {model.force_max:g}] N balance the wrench; "
        f"the equilibrium nearest to f_ref = {model.reference_tension:g} N needs cable {a}:{b} "
        f"at {fixed(res.tensions[j])} N {limit}"
    )


def test_an_unstable_pose_names_its_smallest_eigenvalue():
    """Two cables to the anchor 0.15 m below a point platform's centre of mass: two different
    negative eigenvalues (the message names the smaller)."""
    robot = point_platform_robot()
    cables = ((9, 11), (10, 11))
    top = np.array([robot.frame_anchor(a) for a, _ in cables]).mean(axis=0)
    res = check(robot, cables, top - [0.0, 0.0, 1.5] - robot.platform_anchors[10])
    lam = np.sort(res.eigenvalues)
    assert res.classification == "unstable" and lam[0] < lam[1] < 0 and f"{lam[0]:.6g}" != f"{lam[1]:.6g}"
    assert res.reason == f"unstable: eigenvalue {lam[0]:.6g} < 0 of the stiffness matrix (Eq. 15)"


def test_a_labile_pose_counts_its_zero_eigenvalues():
    robot = point_platform_robot()
    res = check(robot, ((10, 9),), (0.0, 2.0, 1.83))
    lam = np.array(res.eigenvalues)
    tol = robot.criterion.eigenvalue_tolerance * np.abs(lam).max()
    assert np.count_nonzero(np.abs(lam) <= tol) == 3 and tol > 1e-4
    assert res.reason == f"labile: 3 eigenvalue(s) zero within {tol:.3g} (Eq. 14); minimal-stable but not stable"


def test_the_zero_tolerance_is_relative_to_the_largest_magnitude_of_each_row():
    lam = np.array(
        [
            [-3.0, 0.0, 1.0, 2.0, 2.5, 2.9],  # largest magnitude negative
            [np.nan] * 6,  # infeasible: no eigenvalues, tolerance 0
            [0.01, 0.02, 0.03, 0.04, 0.05, 0.5],  # all below 1
            [0.0] * 6,
        ]
    )
    np.testing.assert_array_equal(zero_tolerance(lam, 1e-3), [3e-3, 0.0, 5e-4, 0.0])
    np.testing.assert_array_equal(zero_tolerance(lam[:1], 2.0), [6.0])


def test_the_force_method_of_a_check_is_the_one_asked_for(robot):
    """f_min 1 N above the closed form's smallest tension: the closed form is infeasible, the
    nearest feasible tensions (the robot's default method) lift that cable to f_min."""
    closed = check(closed_form(robot), C_INIT, R_INIT).tensions
    model = dataclasses.replace(robot, force_min=min(closed) + 1.0)
    assert model.criterion.force_method == "nearest-feasible"
    by_default = check(model, C_INIT, R_INIT)
    asked = check(model, C_INIT, R_INIT, method="closed-form")
    assert by_default.tensions_feasible and min(by_default.tensions) == pytest.approx(model.force_min, abs=1e-6)
    assert not asked.tensions_feasible and asked.classification == "infeasible"
    np.testing.assert_allclose(asked.tensions, closed, rtol=1e-12)
