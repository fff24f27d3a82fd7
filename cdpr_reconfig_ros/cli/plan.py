"""``cdpr-reconfig plan``: a reconfiguration plan from an initial to a final configuration, or,
with ``--final`` omitted, to a final configuration the planner chooses for ``--final-position``
(goal given as a pose, :mod:`..goal_pose`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..choices import OBJECTIVES
from ..errors import InputError
from ..numfmt import fixed
from .common import add_common, fields, parse_orientation, parse_position

JSON_KEYS = (
    "--json keys: success, message, max_cables, initial, final, initial_position, final_position, "
    "objective, auto_pose, transitions, bottleneck, states_explored, planning_time_s, steps; each step: "
    "action (start | attach | detach | move), cable, position, orientation, configuration (after the step), "
    "tensions (order of configuration), classification, min_eigenvalue, tension_margin, path_checked, "
    "path_samples. A plan that runs out of its budget has success false and says which setting to raise. "
    "Without --final the goal is the pose --final-position/--final-orientation: the planner chooses the final "
    "configuration (the key final) and may chain several reconfigurations."
)


def add_parser(sub) -> None:
    p: argparse.ArgumentParser = sub.add_parser(
        "plan", help="reconfiguration plan from an initial to a final configuration (Sec. 4)", epilog=JSON_KEYS
    )
    add_common(p)
    p.add_argument("--scenario", help="scenario name (e.g. experiment_1)")
    p.add_argument("--scenarios", help="scenarios YAML (default: scenarios.yaml beside the robot file)")
    p.add_argument("--initial", help="initial configuration a:b,...")
    p.add_argument("--final", help="final configuration a:b,... (omitted: the planner chooses one for the goal pose)")
    p.add_argument("--initial-position", help="reconfiguration pose y_init: position x,y,z [m]")
    p.add_argument("--final-position", help="reconfiguration pose y_fin (without --final: the goal): x,y,z [m]")
    p.add_argument("--initial-orientation", help="orientation at y_init qx,qy,qz,qw (default 0,0,0,1)")
    p.add_argument("--final-orientation", help="orientation at y_fin qx,qy,qz,qw (default 0,0,0,1)")
    p.add_argument("--max-cables", type=int, help="m_max, winches available (default: scenario's, else robot's)")
    p.add_argument("--auto-pose", action="store_true", help="choose the reconfiguration poses automatically")
    p.add_argument(
        "--objective", choices=OBJECTIVES, help="any | tension-margin | eigenvalue-margin (default: robot's)"
    )
    p.add_argument(
        "--budget-s", type=float, help="wall-time limit of the search [s] (default: the robot file's planner.budget_s)"
    )
    p.add_argument(
        "--budget-evaluations",
        type=int,
        help="limit of criterion evaluations (default: the robot file's planner.budget_evaluations)",
    )
    p.set_defaults(handler=run)


def format_plan(result) -> str:
    from .. import configuration as cfg

    lines = fields(
        [
            ("success", result.success),
            ("message", result.message),
            ("max cables", f"{result.max_cables}   objective {result.objective}   auto-pose {result.auto_pose}"),
            ("final", cfg.format_cables(result.final)),
            ("transitions", "; ".join(cfg.format_cables(t) for t in result.transitions) or "-"),
            ("planning time", f"{result.planning_time_s:.3f} s, {result.states_explored} states evaluated"),
        ]
    )
    if result.steps:
        lines.append("  #  action  cable   position [m]             m  class     margin [N]  min eig")
        for i, st in enumerate(result.steps):
            cable = "-" if st.cable is None else f"{st.cable[0]}:{st.cable[1]}"
            pos = ", ".join(fixed(x) for x in st.pose.position)
            lines.append(
                f"{i:3d}  {st.action:<7} {cable:<7} ({pos})  {len(st.configuration):2d}  {st.classification:<8} "
                f"{fixed(st.tension_margin, 1):>10}  {st.min_eigenvalue + 0.0:.4g}"
            )
    return "\n".join(lines)


def _pose_args(robot, args, which: str):
    from ..kinematics import Pose

    position = getattr(args, f"{which}_position")
    if position is None:
        raise InputError(f"--{which}-position", "required with --initial")
    orientation = parse_orientation(getattr(args, f"{which}_orientation"), f"--{which}-orientation")
    return Pose.of(parse_position(robot, position, f"--{which}-position"), orientation)


def _request(robot, args):
    """(initial, final, y_init, y_fin, m_max) from --scenario or the explicit options; final None:
    the goal is the pose y_fin."""
    from .. import configuration as cfg
    from ..scenario import load_scenario

    explicit = [args.initial, args.final, args.initial_position, args.final_position]
    if args.scenario is not None:
        if any(x is not None for x in explicit):
            raise InputError("--scenario", "give either --scenario or --initial/--final with their positions")
        path = args.scenarios or Path(args.robot).with_name("scenarios.yaml")
        sc = load_scenario(robot, path, args.scenario)
        return sc.initial, sc.final, sc.initial_pose, sc.final_pose, sc.max_cables
    if args.initial is None:
        raise InputError("--initial", "required (or give --scenario)")
    initial = cfg.validate(robot, cfg.parse_cables(args.initial, "--initial"), "--initial")
    final = None if args.final is None else cfg.validate(robot, cfg.parse_cables(args.final, "--final"), "--final")
    return initial, final, _pose_args(robot, args, "initial"), _pose_args(robot, args, "final"), None


def run(args) -> tuple[dict, str]:
    from ..budget import Budget
    from ..planning.goal_pose import plan_to_pose
    from ..planning.planner import plan
    from ..robot import load_robot

    robot = load_robot(args.robot)
    initial, final, y0, y1, m_max = _request(robot, args)
    if args.max_cables is not None:
        if args.max_cables < 1:
            raise InputError("--max-cables", f"must be >= 1, got {args.max_cables}")
        m_max = args.max_cables
    budget = Budget.of(robot.planner, args.budget_s, args.budget_evaluations, "--budget-s", "--budget-evaluations")
    if final is None:
        if args.auto_pose:
            raise InputError("--auto-pose", "needs --final (a goal by pose chooses its reconfiguration poses anyway)")
        result = plan_to_pose(robot, initial, y0, y1, m_max, args.objective, budget)
    else:
        result = plan(robot, initial, final, y0, y1, m_max, args.auto_pose, args.objective, budget)
    return result.to_dict(), format_plan(result)
