"""``cdpr-reconfig request | status | execute``: the operator's one-line calls to the running nodes.

Exit codes: 0 answered (a plan, the status of a cell that is up, an executed plan), 3 refused
(the service answered with an error code, or the execution was refused, stopped or cancelled),
2 bad input (also an anchor id outside 1..65535, before anything is sent), 4 no
service/action/topic answered within ``--timeout``, ``status`` found a node missing, or the
action server vanished during ``execute``; 130 interrupted (Ctrl-C or SIGTERM cancels an
execution at the end of its current step).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ..errors import InputError
from .common import UINT16_MAX, fields, parse_cable_ids, parse_orientation, parse_vector, stop_requested, vector

ANSWERED, REFUSED, NO_ANSWER = 0, 3, 4


def add_parser(sub) -> None:
    p = sub.add_parser("request", help="ask planner_node for a plan to a goal configuration or pose (ROS service)")
    p.add_argument(
        "--goal", help="goal configuration a:b,... (omitted: the planner chooses one for --goal-position, or --recover)"
    )
    p.add_argument(
        "--recover",
        action="store_true",
        help="a recovery plan from the measured state (after a fault) to a set holding the current pose",
    )
    p.add_argument("--goal-position", help="goal pose position x,y,z [m] (default: reconfigure at the current pose)")
    p.add_argument("--goal-orientation", help="goal orientation qx,qy,qz,qw (default 0,0,0,1; needs --goal-position)")
    p.add_argument("--max-cables", type=int, default=0, help="m_max (default 0: the planner's)")
    p.add_argument("--auto-pose", action="store_true", help="let the planner choose reconfiguration poses")
    _common(p, 30.0, "the answer, once the service is found and the request sent (once)")
    p.set_defaults(handler=run_request)

    p = sub.add_parser("status", help="winch states, estimated pose and execution status of the running cell")
    _common(p, 10.0, "a message on each topic")
    p.set_defaults(handler=run_status)

    p = sub.add_parser("execute", help="execute the last published plan on the cell (ROS action), with progress")
    _common(p, 600.0, "the result, once the action server is found")
    p.set_defaults(handler=run_execute)


def _common(p: argparse.ArgumentParser, timeout: float, what: str) -> None:
    p.add_argument("--timeout", type=float, default=timeout, help=f"seconds to wait for {what} (default {timeout:g})")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")


def _timeout(args) -> float:
    if not args.timeout > 0:
        raise InputError("--timeout", f"must be > 0, got {args.timeout!r}")
    return float(args.timeout)


def run_request(args):
    from ..kinematics import Pose
    from ..nodes import operator
    from ..nodes.conversions import cables_of
    from ..vocabulary import Action

    if args.recover:
        given = [o for o, v in (("--goal", args.goal), ("--goal-position", args.goal_position)) if v]
        given += ["--auto-pose"] if args.auto_pose else []
        if given:
            raise InputError(
                given[0], "cannot be combined with --recover (the recovery chooses the set at the current pose)"
            )
    elif args.goal is None and args.goal_position is None:
        raise InputError("--goal", "required, or give --goal-position alone for a goal by pose, or --recover")
    goal = () if args.recover or args.goal is None else parse_cable_ids(args.goal, "--goal")
    if args.goal_orientation and not args.goal_position:
        raise InputError("--goal-orientation", "needs --goal-position")
    if not 0 <= args.max_cables <= UINT16_MAX:
        raise InputError("--max-cables", f"must be in 0..{UINT16_MAX}, got {args.max_cables}")
    pose = None
    if args.goal_position:
        q = parse_orientation(args.goal_orientation, "--goal-orientation")
        pose = Pose.of(parse_vector(args.goal_position, 3, "--goal-position"), q)
    with stop_requested() as stop:
        reply = operator.request_plan(goal, pose, args.max_cables, args.auto_pose, _timeout(args), args.recover, stop)
    code = _code_name(reply.error_code)
    steps: list[dict[str, Any]] = [
        {
            "action": Action.decode(s.action, f"plan.steps[{i}].action"),
            "cable": [s.cable.frame_anchor, s.cable.platform_anchor] if s.cable.frame_anchor else None,
            "position": [s.pose.position.x, s.pose.position.y, s.pose.position.z],
            "configuration": [list(c) for c in cables_of(s.configuration)],
            "tensions": list(s.tensions),
        }
        for i, s in enumerate(reply.plan.steps)
    ]
    payload = {
        "success": reply.success,
        "error_code": reply.error_code,
        "error": code,
        "message": reply.message,
        "planning_time_s": reply.plan.planning_time,
        "steps": steps,
    }
    lines = fields([("answer", f"{code} ({reply.error_code})"), ("message", reply.message)])
    if steps:
        lines.append(f"  #  action  cable   {'position [m]':<23}  m  min tension [N]")
        for i, s in enumerate(steps):
            cable = "-" if s["cable"] is None else f"{s['cable'][0]}:{s['cable'][1]}"
            pos = ", ".join(f"{x:.3f}" for x in s["position"])
            lines.append(
                f"{i:3d}  {s['action']:<7} {cable:<7} ({pos})  {len(s['configuration']):2d}  {min(s['tensions']):.1f}"
            )
    return payload, "\n".join(lines), ANSWERED if reply.success else REFUSED


def _code_name(code: int) -> str:
    from cdpr_reconfig_interfaces.srv import PlanReconfiguration

    names = {
        getattr(PlanReconfiguration.Response, n): n for n in dir(PlanReconfiguration.Response) if n.startswith("ERROR_")
    }
    return names.get(code, f"ERROR_{code}")


def run_status(args):
    from ..nodes import operator
    from ..nodes.conversions import name_of
    from ..vocabulary import ExecutionState

    with stop_requested() as stop:
        snap = operator.snapshot(_timeout(args), stop)
    winches = (
        []
        if snap.winch_states is None
        else [
            {
                "winch_id": w.winch_id,
                "attached": w.attached,
                "connection": [w.connection.frame_anchor, w.connection.platform_anchor] if w.attached else None,
                "cable_length": w.cable_length,
                "cable_velocity": w.cable_velocity,
                "tension": w.tension,
                "fault": w.fault,
            }
            for w in snap.winch_states.winches
        ]
    )

    def pose(msg):
        return None if msg is None else [msg.pose.position.x, msg.pose.position.y, msg.pose.position.z]

    status = (
        None
        if snap.status is None
        else {
            "state": name_of(ExecutionState, snap.status.state),
            "step_index": snap.status.step_index,
            "step_count": snap.status.step_count,
            "message": snap.status.message,
        }
    )
    payload = {
        "winches": winches,
        "estimated_position": pose(snap.estimated_pose),
        "platform_position": pose(snap.platform_pose),
        "execution": status,
        "missing": snap.missing,
    }
    lines = fields(
        [
            (
                "execution",
                "-"
                if status is None
                else f"{status['state']}, step {status['step_index']} of "
                f"{max(status['step_count'] - 1, 0)}: {status['message']}",
            ),
            ("estimated [m]", "-" if snap.estimated_pose is None else vector(pose(snap.estimated_pose), 5)),
            ("simulated [m]", "-" if snap.platform_pose is None else vector(pose(snap.platform_pose), 5)),
        ]
        + [("missing", line) for line in snap.missing]
    )
    if winches:
        lines.append(" winch  cable   length [m]  velocity [m/s]  tension [N]  fault")
        for w in winches:
            cable = f"{w['connection'][0]}:{w['connection'][1]}" if w["attached"] else "free"
            lines.append(
                f"  {w['winch_id']:>3}   {cable:<7} {w['cable_length']:>10.4f}  {w['cable_velocity']:>14.4f}  "
                f"{w['tension']:>11.2f}  {w['fault']}"
            )
    return payload, "\n".join(lines), NO_ANSWER if snap.missing else ANSWERED


def run_execute(args):
    from ..nodes import operator

    timeout = _timeout(args)
    with stop_requested() as stop:
        return _execute(operator.latest_plan(min(timeout, operator.DISCOVERY_TIMEOUT), stop), timeout, stop)


def _execute(plan, timeout: float, stop: list):
    """Send ``plan`` and follow it to its result (a line per step on stderr)."""
    from .. import configuration as cfg
    from ..nodes import operator
    from ..nodes.conversions import cables_of, name_of
    from ..vocabulary import Action

    print(f"executing {len(plan.steps)} steps: {plan.message}", file=sys.stderr, flush=True)

    worst_pose, worst_tension = [0.0], [0.0]

    def progress(fb):
        if fb.step_complete:
            worst = max((abs(m - p) for m, p in zip(fb.tensions, fb.planned_tensions, strict=False)), default=0.0)
            worst_pose[0], worst_tension[0] = max(worst_pose[0], fb.position_error), max(worst_tension[0], worst)
            print(
                f"  step {fb.step_index:>2}/{fb.step_count - 1} {name_of(Action, fb.action):<7} done: "
                f"{len(fb.configuration)} cables, tensions within {worst:.2g} N of plan, pose error "
                f"{fb.position_error * 1000:.2g} mm",
                file=sys.stderr,
                flush=True,
            )

    result = operator.execute(plan, timeout, progress, lambda line: print(line, file=sys.stderr, flush=True), stop)
    final = cfg.format_cables(cfg.canonical(cables_of(result.final_configuration)))
    payload = {
        "success": result.success,
        "message": result.message,
        "final_configuration": [list(c) for c in cables_of(result.final_configuration)],
        "failed_step": result.failed_step,
        "max_position_error": worst_pose[0],
        "max_tension_error": worst_tension[0],
    }
    table = "\n".join(
        fields(
            [
                ("success", result.success),
                ("message", result.message),
                ("attached", final),
                (
                    "largest errors",
                    f"pose {worst_pose[0] * 1000:.2g} mm, tension {worst_tension[0]:.2g} N "
                    "(simulated vs planned, at the end of each step)",
                ),
            ]
        )
    )
    return payload, table, ANSWERED if result.success else REFUSED
