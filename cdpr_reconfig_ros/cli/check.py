"""``cdpr-reconfig check``: the stability criterion of one configuration at one pose."""

from __future__ import annotations

import argparse

from ..choices import FORCE_METHODS
from ..numfmt import fixed
from .common import add_common, fields, parse_orientation, parse_position, robot_and_cables, vector

JSON_KEYS = (
    "--json keys: cables (as given), position, orientation, rank, rank_extended, solvable, tensions "
    "[N] (order of cables, null when not solvable), tensions_feasible, eigenvalues (ascending, or null), "
    "classification (stable | labile | unstable | infeasible), stable, minimal_stable, reason (why not)."
)


def add_parser(sub) -> None:
    p: argparse.ArgumentParser = sub.add_parser(
        "check", help="stability criterion of one configuration at one pose", epilog=JSON_KEYS
    )
    add_common(p)
    p.add_argument("--cables", required=True, help="configuration a:b,... (frame anchor:platform anchor)")
    p.add_argument("--position", required=True, help="platform position x,y,z [m], inside frame.bounds")
    p.add_argument("--orientation", help="platform orientation qx,qy,qz,qw (default 0,0,0,1)")
    p.add_argument("--force-method", choices=FORCE_METHODS, help="tension distribution (default: the robot file's)")
    p.set_defaults(handler=run)


def format_check(res) -> str:
    from .. import configuration as cfg

    lines = fields(
        [
            ("cables", cfg.format_cables(res.cables)),
            ("position [m]", vector(res.position)),
            ("orientation", f"{vector(res.orientation)} (x, y, z, w)"),
            ("rank A^T", f"{res.rank}   rank [A^T|w] {res.rank_extended}   solvable {res.solvable}"),
            ("classification", f"{res.classification}   minimal-stable {res.minimal_stable}   stable {res.stable}"),
        ]
    )
    if res.eigenvalues is not None:
        lines += fields([("eigenvalues", vector(res.eigenvalues, 4))])
    if res.reason:
        lines += fields([("reason", res.reason)])
    if res.tensions is not None:
        feasible = "in limits" if res.tensions_feasible else "NOT in limits"
        lines.append(f"tensions [N] ({feasible}):")
        lines.append("  cable    tension")
        lines.extend(f"  {a:>2}:{b:<2}   {fixed(f):>10}" for (a, b), f in zip(res.cables, res.tensions, strict=False))
    return "\n".join(lines)


def run(args) -> tuple[dict, str]:
    from ..stability.criterion import check

    robot, cables = robot_and_cables(args)
    position = parse_position(robot, args.position, "--position")
    res = check(robot, cables, position, parse_orientation(args.orientation), args.force_method)
    return res.to_dict(), format_check(res)
