"""``cdpr-reconfig``: the command line of ../shared/design.md.

Exit code 0 when the command ran (also for "not stable" or "no plan"), 2 for bad input with a
message on stderr naming the bad argument. ``--json`` prints one JSON object, otherwise a table.
Write negative numbers as ``--position=-1,2,3`` (argparse reads a leading '-' as an option).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable

import numpy as np

from . import configuration as cfg
from .criterion import PoseCheck, check
from .errors import InputError
from .kinematics import quaternion_to_matrix
from .robot import FORCE_METHODS, RobotModel, load_robot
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


def parse_orientation(text: str | None) -> np.ndarray | None:
    if text is None:
        return None
    q = parse_vector(text, 4, "--orientation")
    quaternion_to_matrix(q, "--orientation")  # validates the unit norm
    return q / np.linalg.norm(q)


def robot_and_cables(args) -> tuple[RobotModel, cfg.Configuration]:
    robot = load_robot(args.robot)
    return robot, cfg.validate(robot, cfg.parse_cables(args.cables))


def _fmt(x: float | None, digits: int = 6) -> str:
    return "-" if x is None else f"{x:.{digits}g}"


def format_check(res: PoseCheck) -> str:
    lines = [
        f"cables          {cfg.format_cables(res.cables)}",
        f"position [m]    {', '.join(_fmt(x) for x in res.position)}",
        f"orientation     {', '.join(_fmt(x) for x in res.orientation)} (x, y, z, w)",
        f"rank A^T        {res.rank}   rank [A^T|w] {res.rank_extended}   solvable {res.solvable}",
        f"classification  {res.classification}   minimal-stable {res.minimal_stable}   stable {res.stable}",
    ]
    if res.eigenvalues is not None:
        lines.append(f"eigenvalues     {', '.join(_fmt(x, 4) for x in res.eigenvalues)}")
    if res.reason:
        lines.append(f"reason          {res.reason}")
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
    lines = [
        f"workspace       {ws.kind} (Eq. {16 if ws.kind == 'stable' else 17})",
        f"cables          {cfg.format_cables(ws.cables)}",
        f"orientation     {', '.join(_fmt(x) for x in ws.orientation)} (x, y, z, w)",
        f"start [m]       {', '.join(_fmt(x) for x in ws.start)}",
        f"volume [m^3]    {_fmt(ws.volume)}",
        f"area [m^2]      {_fmt(ws.area)}",
        f"directions      {len(ws.directions)} (depth {ws.depth}), {int(ws.hit_box.sum())} ending on the frame box",
        f"tolerance [m]   {_fmt(ws.tolerance)}",
        f"evaluations     {ws.evaluations} in {ws.time_s:.3f} s",
    ]
    if ws.output:
        lines.append(f"output          {ws.output}")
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
    print(json.dumps(payload, indent=2) if args.json else table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
