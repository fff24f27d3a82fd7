"""``cdpr-reconfig``: the command line of ../shared/design.md.

Exit code 0 when the command ran (also for "not stable" or "no plan"), 2 for bad input with a
message on stderr naming the bad argument. ``--json`` prints one JSON object, otherwise a table.
Write negative numbers as ``--position=-1,2,3`` (argparse reads a leading '-' as an option).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from . import configuration as cfg
from .criterion import PoseCheck, check
from .errors import InputError
from .kinematics import Pose, unit_quaternion
from .planner import Plan, plan
from .robot import FORCE_METHODS, OBJECTIVES, RobotModel, load_robot
from .scenario import load_scenario
from .workspace import KINDS, Workspace, compute_workspace, export_path


def parse_vector(text: str, size: int, field: str) -> np.ndarray:
    """``"x,y,z"`` -> array; raises InputError naming ``field``."""
    try:
        values = [float(v) for v in text.split(",")]
    except (AttributeError, ValueError):
        raise InputError(field, f"expected {size} comma-separated numbers, got {text!r}") from None
    if len(values) != size or not all(np.isfinite(values)):
        raise InputError(field, f"expected {size} comma-separated finite numbers, got {text!r}")
    return np.array(values)


def parse_orientation(text: str | None, field: str = "--orientation") -> np.ndarray | None:
    if text is None:
        return None
    return np.array(unit_quaternion(parse_vector(text, 4, field), field))


def robot_and_cables(args) -> tuple[RobotModel, cfg.Configuration]:
    robot = load_robot(args.robot)
    return robot, cfg.validate(robot, cfg.parse_cables(args.cables))


def _fmt(x: float | None, digits: int = 6) -> str:
    return "-" if x is None else f"{x:.{digits}g}"


def _fields(pairs) -> list[str]:
    """Table rows "label           value"."""
    return [f"{label:<16}{value}" for label, value in pairs]


def format_check(res: PoseCheck) -> str:
    lines = _fields([
        ("cables", cfg.format_cables(res.cables)),
        ("position [m]", ', '.join(_fmt(x) for x in res.position)),
        ("orientation", f"{', '.join(_fmt(x) for x in res.orientation)} (x, y, z, w)"),
        ("rank A^T", f"{res.rank}   rank [A^T|w] {res.rank_extended}   solvable {res.solvable}"),
        ("classification", f"{res.classification}   minimal-stable {res.minimal_stable}   stable {res.stable}"),
    ])
    if res.eigenvalues is not None:
        lines += _fields([("eigenvalues", ", ".join(_fmt(x, 4) for x in res.eigenvalues))])
    if res.reason:
        lines += _fields([("reason", res.reason)])
    if res.tensions is not None:
        feasible = "in limits" if res.tensions_feasible else "NOT in limits"
        lines.append(f"tensions [N] ({feasible}):")
        lines.append("  cable    tension")
        lines.extend(f"  {a:>2}:{b:<2}   {f:10.3f}" for (a, b), f in zip(res.cables, res.tensions))
    return "\n".join(lines)


def cmd_check(args) -> tuple[dict, str]:
    robot, cables = robot_and_cables(args)
    position = parse_vector(args.position, 3, "--position")
    res = check(robot, cables, position, parse_orientation(args.orientation), args.force_method)
    return res.to_dict(), format_check(res)


def format_workspace(ws: Workspace) -> str:
    lines = _fields([
        ("workspace", f"{ws.kind} (Eq. {16 if ws.kind == 'stable' else 17})"),
        ("cables", cfg.format_cables(ws.cables)),
        ("orientation", f"{', '.join(_fmt(x) for x in ws.orientation)} (x, y, z, w)"),
        ("start [m]", ', '.join(_fmt(x) for x in ws.start)),
        ("volume [m^3]", _fmt(ws.volume)),
        ("area [m^2]", _fmt(ws.area)),
        ("directions", f"{len(ws.directions)} (depth {ws.depth}), {int(ws.hit_box.sum())} ending on the frame box"),
        ("tolerance [m]", _fmt(ws.tolerance)),
        ("evaluations", f"{ws.evaluations} in {ws.time_s:.3f} s"),
    ])
    if ws.output:
        lines += _fields([("output", ws.output)])
    return "\n".join(lines)


def cmd_workspace(args) -> tuple[dict, str]:
    robot, cables = robot_and_cables(args)
    orientation = parse_orientation(args.orientation)
    start = None if args.start is None else parse_vector(args.start, 3, "--start")
    try:
        output = None if args.output is None else export_path(args.output)
        ws = compute_workspace(robot, cables, orientation, args.kind, args.depth, args.tolerance, start)
        if output is not None:
            ws.export(output)
    except InputError as exc:  # the library names its parameters; name the options
        if exc.field in ("start", "depth", "tolerance", "kind", "output"):
            raise InputError(f"--{exc.field}", exc.message) from None
        raise
    return ws.to_dict(), format_workspace(ws)


def format_plan(result: Plan) -> str:
    lines = _fields([
        ("success", result.success),
        ("message", result.message),
        ("max cables", f"{result.max_cables}   objective {result.objective}   auto-pose {result.auto_pose}"),
        ("transitions", '; '.join(cfg.format_cables(t) for t in result.transitions) or '-'),
        ("planning time", f"{result.planning_time_s:.3f} s, {result.states_explored} states evaluated"),
    ])
    if result.steps:
        lines.append("  #  action  cable   position [m]             m  class     margin [N]  min eig")
        for i, st in enumerate(result.steps):
            cable = "-" if st.cable is None else f"{st.cable[0]}:{st.cable[1]}"
            pos = ", ".join(f"{x:.3f}" for x in st.pose.position)
            lines.append(
                f"{i:3d}  {st.action:<7} {cable:<7} ({pos})  {len(st.configuration):2d}  {st.classification:<8} "
                f"{st.tension_margin:10.1f}  {st.min_eigenvalue:.4g}"
            )
    return "\n".join(lines)


def _pose_args(args, which: str) -> Pose:
    position = getattr(args, f"{which}_position")
    if position is None:
        raise InputError(f"--{which}-position", "required with --initial/--final")
    orientation = parse_orientation(getattr(args, f"{which}_orientation"), f"--{which}-orientation")
    return Pose.of(parse_vector(position, 3, f"--{which}-position"), orientation)


def cmd_plan(args) -> tuple[dict, str]:
    robot = load_robot(args.robot)
    explicit = [args.initial, args.final, args.initial_position, args.final_position]
    if args.scenario is not None:
        if any(x is not None for x in explicit):
            raise InputError("--scenario", "give either --scenario or --initial/--final with their positions")
        path = args.scenarios or Path(args.robot).with_name("scenarios.yaml")
        sc = load_scenario(robot, path, args.scenario)
        initial, final, y0, y1, m_max = sc.initial, sc.final, sc.initial_pose, sc.final_pose, sc.max_cables
    else:
        for name, value in (("--initial", args.initial), ("--final", args.final)):
            if value is None:
                raise InputError(name, "required (or give --scenario)")
        initial = cfg.validate(robot, cfg.parse_cables(args.initial, "--initial"), "--initial")
        final = cfg.validate(robot, cfg.parse_cables(args.final, "--final"), "--final")
        y0, y1, m_max = _pose_args(args, "initial"), _pose_args(args, "final"), None
    if args.max_cables is not None:
        if args.max_cables < 1:
            raise InputError("--max-cables", f"must be >= 1, got {args.max_cables}")
        m_max = args.max_cables
    result = plan(robot, initial, final, y0, y1, m_max, args.auto_pose, args.objective)
    return result.to_dict(), format_plan(result)


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", required=True, help="robot YAML file (e.g. config/copacabana.yaml)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")


def _add_force_method(p: argparse.ArgumentParser) -> None:
    p.add_argument("--force-method", choices=FORCE_METHODS, help="tension distribution (default: the robot file's)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cdpr-reconfig", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("check", help="stability criterion of one configuration at one pose")
    _add_common(p)
    p.add_argument("--cables", required=True, help="configuration a:b,... (frame anchor:platform anchor)")
    p.add_argument("--position", required=True, help="platform position x,y,z [m]")
    p.add_argument("--orientation", help="platform orientation qx,qy,qz,qw (default 0,0,0,1)")
    _add_force_method(p)
    p.set_defaults(handler=cmd_check)
    p = sub.add_parser("workspace", help="stable or minimal-stable workspace hull of one configuration (Eqs. 16-17)")
    _add_common(p)
    p.add_argument("--cables", required=True, help="configuration a:b,... (frame anchor:platform anchor)")
    p.add_argument("--orientation", help="constant platform orientation qx,qy,qz,qw (default 0,0,0,1)")
    p.add_argument("--kind", choices=KINDS, default="minimal-stable", help="criterion (default minimal-stable)")
    p.add_argument("--depth", type=int, default=3, help="icosphere subdivisions 0..6 (default 3: 642 directions)")
    p.add_argument("--tolerance", type=float, default=1e-3, help="boundary tolerance [m] (default 0.001)")
    p.add_argument("--start", help="start point x,y,z [m] (default: found automatically)")
    p.add_argument("--output", help="write the hull mesh (.stl, .ply or .glb)")
    p.set_defaults(handler=cmd_workspace)
    p = sub.add_parser("plan", help="reconfiguration plan from an initial to a final configuration (Sec. 4)")
    _add_common(p)
    p.add_argument("--scenario", help="scenario name (e.g. experiment_1)")
    p.add_argument("--scenarios", help="scenarios YAML (default: scenarios.yaml beside the robot file)")
    p.add_argument("--initial", help="initial configuration a:b,...")
    p.add_argument("--final", help="final configuration a:b,...")
    p.add_argument("--initial-position", help="reconfiguration pose y_init: position x,y,z [m]")
    p.add_argument("--final-position", help="reconfiguration pose y_fin: position x,y,z [m]")
    p.add_argument("--initial-orientation", help="orientation at y_init qx,qy,qz,qw (default 0,0,0,1)")
    p.add_argument("--final-orientation", help="orientation at y_fin qx,qy,qz,qw (default 0,0,0,1)")
    p.add_argument("--max-cables", type=int, help="m_max, winches available (default: scenario's, else robot's)")
    p.add_argument("--auto-pose", action="store_true", help="choose the reconfiguration poses automatically")
    p.add_argument("--objective", choices=OBJECTIVES, help="any | tension-margin | eigenvalue-margin (default: robot's)")
    p.set_defaults(handler=cmd_plan)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    handler: Callable = args.handler
    try:
        payload, table = handler(args)
    except InputError as exc:
        print(f"cdpr-reconfig {args.command}: error: {exc}", file=sys.stderr)
        return 2
    print(dumps(payload) if args.json else table)
    return 0


def dumps(payload: dict) -> str:
    """JSON with two-space indentation and innermost arrays ([x, y, z], [a, b]) on one line."""
    text = json.dumps(payload, indent=2)
    return re.sub(r"\[\s+([^\[\]{}]*?)\s+\]", lambda m: "[" + re.sub(r"\s+", " ", m.group(1)) + "]", text)


if __name__ == "__main__":
    sys.exit(main())
