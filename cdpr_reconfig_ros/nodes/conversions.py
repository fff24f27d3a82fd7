"""Library values <-> cdpr_reconfig_interfaces messages. Every float field is assigned a Python
float (the rclpy wheels serialise an int in a float64 field as garbage)."""

from __future__ import annotations

import math
import numbers

from cdpr_reconfig_interfaces.action import ExecuteReconfiguration
from cdpr_reconfig_interfaces.msg import (
    CableConnection,
    ExecutionStatus,
    ReconfigurationPlan,
    ReconfigurationStep,
    WinchState,
    WinchStates,
)
from geometry_msgs.msg import Point, Quaternion
from geometry_msgs.msg import Pose as PoseMsg

from .. import configuration as cfg
from ..cell.execution import Status, StepReport
from ..cell.winch_sim import WinchReading
from ..errors import InputError
from ..kinematics import Pose, unit_quaternion
from ..operation.request import Request
from ..operation.state_intake import StateMessage
from ..planning.plans import ATTACH, DETACH, MOVE, Plan, PlanStep
from ..vocabulary import Action, Classification, Code, ExecutionState, Fault


def name_of(code_type: type[Code], code: int) -> str:
    """The label of a message constant for display, ``unknown (code)`` when ``code_type`` has none."""
    try:
        return code_type(code).label
    except ValueError:
        return f"unknown ({code})"


def cable_msg(cable: cfg.Cable | None) -> CableConnection:
    if cable is None:
        return CableConnection()
    return CableConnection(frame_anchor=int(cable[0]), platform_anchor=int(cable[1]))


def cables_msg(cables) -> list[CableConnection]:
    return [cable_msg(c) for c in cables]


def cables_of(msgs) -> cfg.Configuration:
    return tuple((int(c.frame_anchor), int(c.platform_anchor)) for c in msgs)


def pose_msg(pose: Pose) -> PoseMsg:
    x, y, z = (float(v) for v in pose.position)
    qx, qy, qz, qw = (float(v) for v in pose.orientation)
    return PoseMsg(position=Point(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))


def pose_of(msg: PoseMsg, field: str = "pose") -> Pose:
    """A validated library pose (finite position, unit quaternion) from a geometry_msgs/Pose."""
    p, q = msg.position, msg.orientation
    position = (p.x, p.y, p.z)
    if not all(math.isfinite(v) for v in position):
        raise InputError(f"{field}.position", f"must be finite, got {list(position)}")
    return Pose(tuple(float(v) for v in position), unit_quaternion((q.x, q.y, q.z, q.w), f"{field}.orientation"))


def step_msg(step: PlanStep) -> ReconfigurationStep:
    return ReconfigurationStep(
        action=Action.of(step.action),
        cable=cable_msg(step.cable),
        pose=pose_msg(step.pose),
        configuration=cables_msg(step.configuration),
        tensions=[float(f) for f in step.tensions],
        classification=Classification.of(step.classification),
        min_eigenvalue=float(step.min_eigenvalue),
        path_checked=step.action == MOVE,
    )


def step_of(msg: ReconfigurationStep, index: int) -> PlanStep:
    """A library plan step from a message; raises InputError naming ``steps[index]``."""
    field = f"steps[{index}]"
    action = Action.decode(msg.action, f"{field}.action")
    classification = Classification.decode(msg.classification, f"{field}.classification")
    cable = (int(msg.cable.frame_anchor), int(msg.cable.platform_anchor))
    if action in (ATTACH, DETACH) and 0 in cable:
        raise InputError(f"{field}.cable", f"an {action} step needs a cable, got {cable[0]}:{cable[1]}")
    tensions = tuple(float(f) for f in msg.tensions)
    if not all(math.isfinite(f) for f in tensions):
        raise InputError(f"{field}.tensions", "must be finite")
    return PlanStep(
        action,
        cable if action in (ATTACH, DETACH) else None,
        pose_of(msg.pose, f"{field}.pose"),
        cables_of(msg.configuration),
        tensions,
        classification,
        float(msg.min_eigenvalue),
        float("nan"),
    )


def steps_of(plan_msg) -> list[PlanStep]:
    return [step_of(s, i) for i, s in enumerate(plan_msg.steps)]


def plan_msg(plan: Plan, robot_name: str, frame_id: str, stamp=None, plan_id: str = "") -> ReconfigurationPlan:
    """A library plan as a message (steps[0] is START; empty steps when the plan failed)."""
    msg = ReconfigurationPlan(
        plan_id=plan_id,
        success=bool(plan.success),
        message=plan.message,
        robot_name=robot_name,
        max_cables=int(plan.max_cables),
        initial_configuration=cables_msg(plan.initial),
        initial_pose=pose_msg(plan.initial_pose),
        final_configuration=cables_msg(plan.final),
        final_pose=pose_msg(plan.final_pose),
        steps=[step_msg(s) for s in plan.steps],
        planning_time=float(plan.planning_time_s),
    )
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


def winch_msg(reading: WinchReading) -> WinchState:
    return WinchState(
        winch_id=int(reading.winch_id),
        attached=reading.connection is not None,
        connection=cable_msg(reading.connection),
        cable_length=float(reading.length),
        cable_velocity=float(reading.velocity),
        tension=float(reading.tension),
        unstretched_length=float(reading.unstretched),
        fault=Fault.of(reading.fault),
    )


def status_msg(status: Status) -> ExecutionStatus:
    return ExecutionStatus(
        state=ExecutionState.of(status.state),
        step_index=int(status.step_index),
        step_count=int(status.step_count),
        steps_completed=int(status.steps_completed),
        step_action=Action.of(status.action),
        step_progress=float(status.progress),
        message=status.message,
        configuration=cables_msg(status.configuration),
        tensions=[float(f) for f in status.tensions],
        planned_tensions=[float(f) for f in status.planned_tensions],
        position_error=float(status.position_error),
        orientation_error=float(status.orientation_error),
    )


def status_feedback(status: Status) -> ExecuteReconfiguration.Feedback:
    """Progress feedback of the running step."""
    return ExecuteReconfiguration.Feedback(
        step_index=max(int(status.step_index), 0),
        step_count=int(status.step_count),
        action=Action.of(status.action),
        step_complete=False,
        step_progress=float(status.progress),
        configuration=cables_msg(status.configuration),
        tensions=[float(f) for f in status.tensions],
        planned_tensions=[float(f) for f in status.planned_tensions],
        position_error=float(status.position_error),
        orientation_error=float(status.orientation_error),
    )


def report_feedback(report: StepReport, step_count: int) -> ExecuteReconfiguration.Feedback:
    """Feedback of a finished step, as measured at its end."""
    return ExecuteReconfiguration.Feedback(
        step_index=int(report.index),
        step_count=int(step_count),
        action=Action.of(report.action),
        step_complete=True,
        step_progress=1.0,
        configuration=cables_msg(report.configuration),
        tensions=[float(f) for f in report.tensions],
        planned_tensions=[float(f) for f in report.planned_tensions],
        position_error=float(report.position_error),
        orientation_error=float(report.orientation_error),
    )


def content(msg) -> bytes:
    """A canonical text of a message's fields (floats exact, in hex), for content digests: the CDR
    bytes of equal messages can differ (alignment padding is not cleared)."""
    return repr(_fields(msg)).encode()


def _fields(value):
    if hasattr(value, "get_fields_and_field_types"):
        return tuple((name, _fields(getattr(value, name))) for name in value.get_fields_and_field_types())
    if isinstance(value, float):
        return value.hex()
    if isinstance(value, (str, bytes)):
        return value
    if isinstance(value, numbers.Integral):  # int, bool, numpy's integers (fixed-size arrays)
        return int(value)
    return tuple(_fields(x) for x in value)  # sequences, arrays


def stamp_ns(stamp) -> int:
    """A builtin_interfaces/Time in ns."""
    return int(stamp.sec) * 10**9 + int(stamp.nanosec)


def state_message(msg: WinchStates) -> StateMessage:
    """The plain values of a winch-state message (stamp in ns)."""
    w = msg.winches
    return StateMessage(
        stamp_ns(msg.header.stamp),
        msg.header.frame_id,
        [x.winch_id for x in w],
        [x.attached for x in w],
        list(cables_of(x.connection for x in w)),
        [x.cable_length for x in w],
        [x.tension for x in w],
        [x.fault for x in w],
    )


def request_of(msg, default_max_cables: int) -> Request:
    """The library request of a service request (validated later, by :func:`..operation.request.answer`);
    ``max_cables`` 0 becomes ``default_max_cables`` (0 again: the robot's)."""
    pose = msg.goal_pose
    p, q = pose.position, pose.orientation
    position, orientation = ((p.x, p.y, p.z), (q.x, q.y, q.z, q.w)) if msg.use_goal_pose else (None, None)
    return Request(
        cables_of(msg.goal_configuration),
        position,
        orientation,
        int(msg.max_cables) or default_max_cables,
        bool(msg.auto_pose),
        bool(msg.recover),
    )
