"""``cdpr-reconfig workspace``: the stable or minimal-stable workspace hull of one configuration."""

from __future__ import annotations

import argparse

from ..choices import KINDS
from ..errors import InputError
from ..numfmt import general
from .common import add_common, fields, parse_orientation, parse_vector, robot_and_cables, vector

JSON_KEYS = (
    "--json keys: kind, cables, orientation, volume [m^3], area [m^2], start_point, depth, directions, "
    "tolerance, rays_on_frame_box, evaluations, time_s, output, hull_check {inside_samples, "
    "inside_failing, worst_depth [m], face_samples, face_failing, rays_not_star_shaped, measure_zero, "
    "warning}."
)


def add_parser(sub) -> None:
    p: argparse.ArgumentParser = sub.add_parser(
        "workspace", help="stable or minimal-stable workspace hull of one configuration (Eqs. 16-17)", epilog=JSON_KEYS
    )
    add_common(p)
    p.add_argument("--cables", required=True, help="configuration a:b,... (frame anchor:platform anchor)")
    p.add_argument("--orientation", help="constant platform orientation qx,qy,qz,qw (default 0,0,0,1)")
    p.add_argument("--kind", choices=KINDS, default="minimal-stable", help="criterion (default minimal-stable)")
    p.add_argument("--depth", type=int, default=3, help="icosphere subdivisions 0..6 (default 3: 642 directions)")
    p.add_argument("--tolerance", type=float, default=1e-3, help="boundary tolerance [m] (default 0.001)")
    p.add_argument("--start", help="start point x,y,z [m] (default: found automatically)")
    p.add_argument("--output", help="write the hull mesh (.stl, .ply or .glb)")
    p.set_defaults(handler=run)


def format_workspace(ws) -> str:
    from .. import configuration as cfg

    lines = fields(
        [
            ("workspace", f"{ws.kind} (Eq. {16 if ws.kind == 'stable' else 17})"),
            ("cables", cfg.format_cables(ws.cables)),
            ("orientation", f"{vector(ws.orientation)} (x, y, z, w)"),
            ("start [m]", vector(ws.start)),
            ("volume [m^3]", general(ws.volume)),
            ("area [m^2]", general(ws.area)),
            ("directions", f"{len(ws.directions)} (depth {ws.depth}), {int(ws.hit_box.sum())} ending on the frame box"),
            ("tolerance [m]", general(ws.tolerance)),
            ("evaluations", f"{ws.evaluations} in {ws.time_s:.3f} s"),
        ]
    )
    if ws.output:
        lines += fields([("output", ws.output)])
    return "\n".join(lines)


def format_hull_check(hc) -> str:
    lines = fields(
        [
            (
                "hull check",
                f"{hc.inside_failing} of {hc.inside_samples} inside samples fail (worst "
                f"{general(hc.worst_depth, 3)} m deep), {hc.face_failing} of {hc.face_samples} on faces, "
                f"{hc.rays_not_star_shaped} rays not star-shaped",
            ),
        ]
    )
    if hc.warning:
        lines += fields([("warning", hc.warning)])
    return "\n".join(lines)


def run(args) -> tuple[dict, str]:
    from ..stability.hull_check import check_hull
    from ..stability.workspace import compute_workspace, export_path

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
    hc = check_hull(robot, ws)
    return {**ws.to_dict(), "hull_check": hc.to_dict()}, format_workspace(ws) + "\n" + format_hull_check(hc)
