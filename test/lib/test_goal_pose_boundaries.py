"""Goal given as a pose: the rules that refuse a goal, each at its boundary (no ROS).

* The final check: the plan must end in a configuration that is minimal-stable at the goal pose
  (``Candidate.holds``: the criterion's margin is finite, i.e. the state is labile or stable with
  tensions in [f_min, f_max]). Its boundary is physical: at (2.7, 2.0, 3.5) m, 0.16 m below the
  top frame anchors, the heaviest platform that a generated configuration holds weighs
  71.77466 kg; there the best set, 1:1,3:2,8:4,11:6,12:7,14:5,15:3,16:8, pulls one cable at
  f_max and two at f_min. A platform 0.1 g lighter is held (the plan ends there, in that set, with
  margin 0 N), one 0.1 g heavier is held by none (the same set no longer balances it).
* The goal pose inside the frame box (``frame.bounds``, checked by the planner for every goal):
  the box's corners are goals, one ulp beyond any face is refused naming ``final_pose``.
"""

import math

import numpy as np
import pytest
from physics_cases import C_INIT, R_INIT, variant

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros.budget import Budget
from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.planning.goal_pose import plan_to_pose
from cdpr_reconfig_ros.stability.criterion import check

HIGH = (2.7, 2.0, 3.5)  # m: a goal 0.16 m below the top frame anchors, where the weight decides
HELD_MASS, DROPPED_MASS = 71.7746, 71.7747  # kg: 0.06 g either side of the heaviest platform held there
BEST = cfg.canonical(((1, 1), (3, 2), (8, 4), (11, 6), (12, 7), (14, 5), (15, 3), (16, 8)))


def unhurried() -> Budget:
    """Room in wall time: a plan that must succeed does not depend on the machine's speed."""
    return Budget(60.0, 300_000)


def weighing(mass: float):
    return variant(platform={"mass": mass})


def test_the_heaviest_platform_held_at_the_goal_is_planned_to_it(robot):
    heavy = weighing(HELD_MASS)
    goal = Pose.of(HIGH)
    result = plan_to_pose(heavy, C_INIT, Pose.of(R_INIT), goal, 12, budget=unhurried())
    assert result.success, result.message
    assert result.message.startswith(f"goal by pose: {cfg.format_cables(BEST)} chosen of 2 holding configurations")
    assert cfg.canonical(result.final) == BEST
    last = result.steps[-1]
    assert last.pose == goal and cfg.canonical(last.configuration) == BEST  # it ends at the goal, in that set
    held = check(heavy, BEST, HIGH)
    assert held.minimal_stable and held.classification == "stable", held.reason
    tensions = np.array(held.tensions)
    assert tensions.max() > heavy.force_max - 0.01  # saturated: the limit of what this set can carry
    assert np.sum(tensions == heavy.force_min) == 2
    assert last.tension_margin == 0.0  # accepted at margin 0 N: a finite margin is what holds


def test_a_platform_just_heavier_is_refused_naming_the_same_best_set(robot):
    heavy = weighing(DROPPED_MASS)
    result = plan_to_pose(heavy, C_INIT, Pose.of(R_INIT), Pose.of(HIGH), 12, budget=unhurried())
    assert not result.success and result.steps == ()
    assert result.message.startswith("no configuration of <= 12 cables holds (2.700, 2.000, 3.500) m (")
    best = cfg.canonical(cfg.parse_cables(result.message.split(" N with ")[1].split(": ")[0]))
    assert best == BEST  # the set that held 0.1 g less is the best-ranked one, and fails now
    assert "no tensions in [5, 1600] N balance the wrench" in result.message
    dropped = check(heavy, BEST, HIGH)
    assert not dropped.minimal_stable and dropped.classification == "infeasible"
    assert result.states_explored < 3000  # refused from the candidates, no search started


@pytest.mark.parametrize("corner", [(0.0, 0.0, 0.0), (5.4, 4.0, 3.66)], ids=["min", "max"])
def test_a_goal_at_a_corner_of_the_frame_box_is_planned_to(robot, corner):
    assert np.array_equal(robot.bounds_min if corner[0] == 0.0 else robot.bounds_max, corner)
    goal = Pose.of(corner)
    result = plan_to_pose(robot, C_INIT, Pose.of(R_INIT), goal, 12, budget=unhurried())
    assert result.success, result.message
    assert result.steps[-1].pose == goal
    assert check(robot, result.final, corner).minimal_stable


@pytest.mark.parametrize("axis", range(3), ids=list("xyz"))
@pytest.mark.parametrize("side", ["min", "max"])
def test_a_goal_one_ulp_outside_a_face_of_the_frame_box_is_refused(robot, axis, side):
    corner = robot.bounds_min if side == "min" else robot.bounds_max
    position = [float(x) for x in corner]
    position[axis] = math.nextafter(position[axis], -math.inf if side == "min" else math.inf)
    with pytest.raises(InputError) as err:
        plan_to_pose(robot, C_INIT, Pose.of(R_INIT), Pose(tuple(position)), 12)
    name = "xyz"[axis]
    words = "is below frame.bounds.min" if side == "min" else "is above frame.bounds.max"
    assert err.value.field == "final_pose"
    assert f"{name} = " in str(err.value) and f"{words} {name} = {corner[axis]:g} m" in str(err.value)
