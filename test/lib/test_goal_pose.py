"""Goal given as a pose (library and ``cdpr-reconfig plan`` without ``--final``): every plan is
re-checked by the independent checker of ``test_planner`` (bookkeeping, equilibrium, limits,
stability at every step, moves sampled densely), failures are honest, the budget holds."""

import json

import numpy as np
import pytest
from physics_cases import C_INIT, R_FIN, R_INIT, ROBOT_FILE
from plan_checks import verify
from scipy.spatial.transform import Rotation

from cdpr_reconfig_ros import cli
from cdpr_reconfig_ros.budget import Budget
from cdpr_reconfig_ros.configuration import parse_cables
from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.planning import goal_pose
from cdpr_reconfig_ros.planning.goal_pose import candidates, plan_to_pose, reconfigurations, template_sets
from cdpr_reconfig_ros.planning.search import Planner
from cdpr_reconfig_ros.stability.criterion import check

ACROSS = (4.5, 1.0, 1.0)  # m: far side of the frame, low
NOWHERE = (5.3, 0.1, 3.6)  # m: a top corner no generated configuration holds (best margin about -47 N)


def unhurried(robot) -> Budget:
    """The robot file's evaluation limit with room in wall time: a plan that must succeed does not
    depend on the machine's speed (under mutation testing's trampolines and load, 8 s ran out)."""
    return Budget(60.0, robot.planner.budget_evaluations)


def _checked(robot, result, goal: Pose, m_max=12):
    """The plan passes the independent checker and ends at the goal pose in a set that holds it."""
    assert result.success, result.message
    verify(robot, json.loads(json.dumps(result.to_dict())), C_INIT, result.final, R_INIT, goal.position, m_max)
    assert np.allclose(result.steps[-1].pose.orientation, goal.orientation)
    assert len(result.final) <= m_max
    assert check(robot, result.final, goal.position, goal.orientation).minimal_stable


def test_goal_at_experiment_1_r_fin(robot):
    goal = Pose.of(R_FIN)
    result = plan_to_pose(robot, C_INIT, Pose.of(R_INIT), goal, 12, budget=unhurried(robot))
    _checked(robot, result, goal)
    assert set(result.final) != set(C_INIT)  # C_init does not hold r_fin: another set was chosen
    assert not check(robot, C_INIT, R_FIN).minimal_stable
    assert reconfigurations(result.steps) >= 1


def test_goal_across_the_frame_reconfigures_twice(robot):
    """Neither end set holds the other end's pose: the plan reconfigures at two poses, moving between."""
    goal = Pose.of(ACROSS)
    result = plan_to_pose(robot, C_INIT, Pose.of(R_INIT), goal, 12, budget=unhurried(robot))
    _checked(robot, result, goal)
    assert not check(robot, C_INIT, ACROSS).minimal_stable
    assert not check(robot, result.final, R_INIT).minimal_stable
    assert reconfigurations(result.steps) >= 2
    assert sum(s.action == "move" for s in result.steps) >= 1


def test_chained_through_a_station_when_one_route_cannot_span_the_frame(robot, monkeypatch):
    """With routes refused beyond 1.8 m (a robot whose reconfigurations reach less far), the goal
    3.4 m away is reached through an intermediate station; the chained plan passes the checker."""
    route = goal_pose._route

    def short(planner, a, b):
        if np.linalg.norm(np.subtract(a.pose.position, b.pose.position)) > 1.8:
            return None, False, "refused by the test: farther than 1.8 m"
        return route(planner, a, b)

    monkeypatch.setattr(goal_pose, "_route", short)
    goal = Pose.of(ACROSS)
    result = plan_to_pose(robot, C_INIT, Pose.of(R_INIT), goal, 12, budget=unhurried(robot))
    _checked(robot, result, goal)
    assert "1 intermediate station(s)" in result.message
    station = [s for s in result.steps if s.action == "move"]
    assert any(np.allclose(s.pose.position, (2.925, 1.5, 1.415)) for s in station)  # the waypoint halfway
    assert reconfigurations(result.steps) >= 2


def test_rotated_goal(robot):
    goal = Pose.of((2.0, 2.3, 1.7), Rotation.from_euler("z", 10, degrees=True).as_quat())
    result = plan_to_pose(robot, C_INIT, Pose.of(R_INIT), goal, 12, budget=unhurried(robot))
    _checked(robot, result, goal)


def test_goal_held_by_the_current_set_is_a_move(robot):
    goal = Pose.of((1.5, 2.1, 1.9))
    assert check(robot, C_INIT, goal.position).minimal_stable
    result = plan_to_pose(robot, C_INIT, Pose.of(R_INIT), goal, 12, budget=unhurried(robot))
    _checked(robot, result, goal)
    assert set(result.final) == set(C_INIT) and [s.action for s in result.steps] == ["start", "move"]


def test_pose_no_configuration_holds_is_an_honest_fast_answer(robot):
    result = plan_to_pose(robot, C_INIT, Pose.of(R_INIT), Pose.of(NOWHERE), 12)
    assert not result.success and result.steps == ()
    assert "no configuration of <= 12 cables holds (5.300, 0.100, 3.600) m" in result.message
    assert "best tension margin -" in result.message and "N with " in result.message
    named = parse_cables(result.message.split(" N with ")[1].split(": ")[0])
    assert len(named) == 8 and not check(robot, named, NOWHERE).minimal_stable
    assert result.states_explored < 3000  # the candidates only: no search was started


def test_candidates_follow_the_rules_and_hold_where_they_say(robot):
    planner = Planner(robot, 12, "tension-margin", Budget.of(robot.planner))
    goal = Pose.of(ACROSS)
    found = candidates(planner, goal, [C_INIT])
    assert len(template_sets(robot, goal)) >= 8
    assert len({c.cables for c in found}) == len(found) > 100
    for c in found:
        assert len(c.cables) == 8 and len({a for a, _ in c.cables}) == 8 and len({b for _, b in c.cables}) == 8
    holding = [c for c in found if c.holds]
    margins = [c.info.margin for c in holding]
    assert margins == sorted(margins, reverse=True)
    for c in holding[:3] + [c for c in found if not c.holds][:3]:
        assert check(robot, c.cables, goal.position).minimal_stable == c.holds


def test_small_max_cables_gives_subsets(robot):
    planner = Planner(robot, 7, "tension-margin", Budget.of(robot.planner))
    found = candidates(planner, Pose.of(R_INIT), [C_INIT])
    assert found and all(len(c.cables) == 7 for c in found)


def test_budget_bounds_the_call(robot):
    budget = Budget(30.0, 400)
    result = plan_to_pose(robot, C_INIT, Pose.of(R_INIT), Pose.of(ACROSS), 12, budget=budget)
    assert not result.success and "planning budget exhausted: the limit of 400 evaluations" in result.message
    assert budget.used <= 400


@pytest.mark.parametrize(
    ("position", "field"),
    [((6.0, 2.0, 1.0), "final_pose"), ((np.nan, 2.0, 1.0), "final_pose"), ((1.0, 2.0, -0.1), "final_pose")],
)
def test_bad_goal_pose_is_an_input_error(robot, position, field):
    with pytest.raises(InputError) as err:
        plan_to_pose(robot, C_INIT, Pose.of(R_INIT), Pose(position), 12)
    assert err.value.field == field


def test_more_initial_cables_than_max_cables(robot):
    result = plan_to_pose(robot, C_INIT, Pose.of(R_INIT), Pose.of(R_FIN), 6)
    assert not result.success and "more than max_cables=6" in result.message


def _cli(capsys, *args):
    code = cli.main(["plan", "--robot", str(ROBOT_FILE), *args])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_plan_without_final(robot, capsys):
    init = ",".join(f"{a}:{b}" for a, b in C_INIT)
    code, out, _ = _cli(
        capsys, "--initial", init, "--initial-position", "1.35,2,1.83", "--final-position", "4.05,2,1.83", "--json"
    )
    assert code == 0
    got = json.loads(out)
    keys = set(plan_to_pose(robot, C_INIT, Pose.of(R_INIT), Pose.of(R_INIT), 12).to_dict())
    assert set(got) == keys and "final" in keys
    verify(robot, got, C_INIT, got["final"], R_INIT, R_FIN, 12)
    code, out, _ = _cli(
        capsys, "--initial", init, "--initial-position", "1.35,2,1.83", "--final-position", "4.05,2,1.83"
    )
    assert code == 0 and "final" in out and "goal by pose" in out


@pytest.mark.parametrize(
    ("extra", "field"),
    [
        (["--final-position", "6,2,1"], "--final-position"),
        (["--final-position", "nan,2,1"], "--final-position"),
        (["--final-position", "2,2,1", "--final-orientation", "0,0,0,2"], "--final-orientation"),
        (["--final-position", "2,2,1", "--auto-pose"], "--auto-pose"),
    ],
)
def test_cli_bad_goal_pose_exits_2(capsys, extra, field):
    init = ",".join(f"{a}:{b}" for a, b in C_INIT)
    code, out, err = _cli(capsys, "--initial", init, "--initial-position", "1.35,2,1.83", *extra, "--json")
    assert code == 2 and out == ""
    assert err.startswith(f"cdpr-reconfig plan: error: {field}:") and "Traceback" not in err


def test_cli_budget_applies_to_a_goal_by_pose(capsys):
    init = ",".join(f"{a}:{b}" for a, b in C_INIT)
    code, out, _ = _cli(
        capsys, "--initial", init, "--initial-position", "1.35,2,1.83", "--final-position", "4.5,1,1",
        "--budget-evaluations", "400", "--json",
    )  # fmt: skip
    got = json.loads(out)
    assert code == 0 and not got["success"] and got["steps"] == []
    assert got["message"].startswith("planning budget exhausted: the limit of 400 evaluations")
    assert "--budget-evaluations" in got["message"]
