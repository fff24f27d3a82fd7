"""The generated cdpr_reconfig_interfaces are real: importable from the venv prefix, with the
designed fields and constants, and every type round-trips through rclpy.serialization (CDR via
the generated C type support) with non-default values."""

import os
from pathlib import Path

import pytest
from builtin_interfaces.msg import Time
from cdpr_reconfig_interfaces.action import ExecuteReconfiguration
from cdpr_reconfig_interfaces.msg import (
    CableConnection,
    ExecutionStatus,
    ReconfigurationPlan,
    ReconfigurationStep,
    WinchState,
    WinchStates,
)
from cdpr_reconfig_interfaces.srv import InjectFault, PlanReconfiguration, VerifyPlan
from geometry_msgs.msg import Point, Pose, Quaternion
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Header


def pose(x, y, z, qx=0.0, qy=0.0, qz=0.0, qw=1.0):
    return Pose(position=Point(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))


def cc(a, b):
    return CableConnection(frame_anchor=a, platform_anchor=b)


def config(pairs):
    return [cc(a, b) for a, b in pairs]


C_INIT = [(1, 1), (3, 2), (4, 3), (8, 4), (9, 5), (11, 6), (12, 7), (16, 8)]
C_FIN = [(8, 1), (4, 2), (5, 3), (7, 4), (16, 5), (12, 6), (13, 7), (15, 8)]


def make_step(action=ReconfigurationStep.ACTION_ATTACH):
    return ReconfigurationStep(
        action=action,
        cable=cc(5, 3),
        pose=pose(1.35, 2.0, 1.83, 0.0, 0.0, 0.38268343236, 0.92387953251),
        configuration=config(C_INIT[:3] + [(5, 3)]),
        tensions=[101.5, 202.25, 5.0, 1600.0],
        classification=ReconfigurationStep.CLASSIFICATION_LABILE,
        min_eigenvalue=-1.25e-9,
        path_checked=True,
    )


def make_plan():
    return ReconfigurationPlan(
        header=Header(stamp=Time(sec=1700000000, nanosec=123456789), frame_id="k0"),
        success=True,
        message="found a plan with 17 steps",
        robot_name="copacabana",
        max_cables=12,
        initial_configuration=config(C_INIT),
        initial_pose=pose(1.35, 2.0, 1.83),
        final_configuration=config(C_FIN),
        final_pose=pose(4.05, 2.0, 1.83),
        steps=[
            make_step(ReconfigurationStep.ACTION_START),
            make_step(),
            make_step(ReconfigurationStep.ACTION_DETACH),
            make_step(ReconfigurationStep.ACTION_MOVE),
        ],
        planning_time=3.75,
    )


def make_winch(i):
    return WinchState(
        winch_id=i,
        attached=bool(i % 2),
        connection=cc(i, (i % 8) + 1),
        cable_length=2.5 + i,
        cable_velocity=-0.05 * i,
        tension=100.0 * i,
        unstretched_length=2.499 + i,
        fault=WinchState.FAULT_WINCH_JAM,
    )


def make_status():
    return ExecutionStatus(
        header=Header(stamp=Time(sec=3, nanosec=9), frame_id="world"),
        state=ExecutionStatus.STATE_HOLDING,
        step_index=4,
        step_count=18,
        steps_completed=4,
        step_action=ReconfigurationStep.ACTION_DETACH,
        step_progress=0.25,
        message="holding",
        configuration=config(C_FIN),
        tensions=[float(10 * i) for i in range(8)],
        planned_tensions=[float(11 * i) for i in range(8)],
        position_error=0.0015,
        orientation_error=2.5e-4,
    )


def make_request():
    return PlanReconfiguration.Request(
        goal_configuration=config(C_FIN),
        goal_pose=pose(4.05, 2.0, 1.83),
        use_goal_pose=True,
        max_cables=12,
        auto_pose=True,
    )


def make_response():
    return PlanReconfiguration.Response(
        success=False,
        error_code=PlanReconfiguration.Response.ERROR_NO_PLAN,
        message="no sequence of minimal-stable configurations",
        plan=make_plan(),
    )


SAMPLES = {
    "CableConnection": (CableConnection, lambda: cc(16, 8)),
    "ReconfigurationStep": (ReconfigurationStep, make_step),
    "ReconfigurationPlan": (ReconfigurationPlan, make_plan),
    "WinchState": (WinchState, lambda: make_winch(3)),
    "WinchStates": (
        WinchStates,
        lambda: WinchStates(
            header=Header(stamp=Time(sec=42, nanosec=7), frame_id="k0"), winches=[make_winch(i) for i in range(1, 13)]
        ),
    ),
    "PlanReconfiguration.Request": (PlanReconfiguration.Request, make_request),
    "ExecutionStatus": (ExecutionStatus, make_status),
    "InjectFault.Request": (
        InjectFault.Request,
        lambda: InjectFault.Request(winch_id=7, fault=InjectFault.Request.FAULT_CABLE_BREAK),
    ),
    "InjectFault.Response": (InjectFault.Response, lambda: InjectFault.Response(success=True, message="broke")),
    "ExecuteReconfiguration.Goal": (ExecuteReconfiguration.Goal, lambda: ExecuteReconfiguration.Goal(plan=make_plan())),
    "VerifyPlan.Request": (VerifyPlan.Request, lambda: VerifyPlan.Request(plan=make_plan())),
    "VerifyPlan.Response": (
        VerifyPlan.Response,
        lambda: VerifyPlan.Response(verdict=VerifyPlan.Response.VERDICT_ISSUED, age=2.5, message="issued 2.5 s ago"),
    ),
    "ExecuteReconfiguration.Result": (
        ExecuteReconfiguration.Result,
        lambda: ExecuteReconfiguration.Result(
            success=True,
            final_configuration=config(C_FIN),
            final_pose=pose(4.05, 2.0, 1.83),
            final_state=ExecutionStatus.STATE_DONE,
            failed_step=-1,
            message="done",
        ),
    ),
    "ExecuteReconfiguration.Feedback": (
        ExecuteReconfiguration.Feedback,
        lambda: ExecuteReconfiguration.Feedback(
            step_index=3,
            step_count=18,
            action=ReconfigurationStep.ACTION_ATTACH,
            step_complete=True,
            step_progress=1.0,
            configuration=config(C_INIT),
            tensions=[801.5] * 8,
            planned_tensions=[801.25] * 8,
            position_error=1e-9,
            orientation_error=2e-9,
        ),
    ),
    "PlanReconfiguration.Response": (PlanReconfiguration.Response, make_response),
}


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_round_trip_through_rclpy_serialization(name):
    msg_type, factory = SAMPLES[name]
    msg = factory()
    assert msg != msg_type(), "sample must differ from the default"
    data = serialize_message(msg)
    assert isinstance(data, bytes) and len(data) > 4
    back = deserialize_message(data, msg_type)
    assert back == msg
    # a second trip decodes equal (bytes may differ: CDR alignment padding is left unset)
    assert deserialize_message(serialize_message(back), msg_type) == msg


def test_round_trip_field_values_survive():
    back = deserialize_message(serialize_message(make_plan()), ReconfigurationPlan)
    assert back.header.stamp.nanosec == 123456789 and back.header.frame_id == "k0"
    assert [(c.frame_anchor, c.platform_anchor) for c in back.final_configuration] == C_FIN
    assert [s.action for s in back.steps] == [
        ReconfigurationStep.ACTION_START,
        ReconfigurationStep.ACTION_ATTACH,
        ReconfigurationStep.ACTION_DETACH,
        ReconfigurationStep.ACTION_MOVE,
    ]
    step = back.steps[1]
    assert list(step.tensions) == [101.5, 202.25, 5.0, 1600.0]
    assert step.min_eigenvalue == -1.25e-9 and step.path_checked is True
    assert step.pose.orientation.w == pytest.approx(0.92387953251)
    assert back.planning_time == 3.75 and back.max_cables == 12
    states = deserialize_message(serialize_message(SAMPLES["WinchStates"][1]()), WinchStates)
    assert [w.winch_id for w in states.winches] == list(range(1, 13))
    assert states.winches[2].tension == 300.0 and states.winches[2].attached is True
    assert states.winches[2].unstretched_length == 2.499 + 3
    status = deserialize_message(serialize_message(make_status()), ExecutionStatus)
    assert status.position_error == 0.0015 and list(status.planned_tensions)[-1] == 77.0
    assert status.state == ExecutionStatus.STATE_HOLDING and status.step_progress == 0.25


def test_step_constants():
    S = ReconfigurationStep
    actions = [S.ACTION_START, S.ACTION_ATTACH, S.ACTION_DETACH, S.ACTION_MOVE]
    assert actions == [0, 1, 2, 3]
    classes = [S.CLASSIFICATION_STABLE, S.CLASSIFICATION_LABILE, S.CLASSIFICATION_UNSTABLE, S.CLASSIFICATION_INFEASIBLE]
    assert classes == [0, 1, 2, 3]
    assert CableConnection.ANCHOR_NONE == 0


def test_service_error_constants():
    R = PlanReconfiguration.Response
    codes = {name: getattr(R, name) for name in dir(R) if name.startswith("ERROR_")}
    assert codes["ERROR_NONE"] == 0
    for required in (
        "ERROR_INVALID_REQUEST",
        "ERROR_NO_PLAN",
        "ERROR_NOT_READY",
        "ERROR_GOAL_NOT_STABLE",
        "ERROR_BUSY",
        "ERROR_INTERNAL",
    ):
        assert required in codes
    assert len(set(codes.values())) == len(codes), "error codes must be distinct"


def test_fields_follow_design():
    assert CableConnection.get_fields_and_field_types() == {"frame_anchor": "uint16", "platform_anchor": "uint16"}
    step = ReconfigurationStep.get_fields_and_field_types()
    assert step["action"] == "uint8" and step["classification"] == "uint8"
    assert step["cable"] == "cdpr_reconfig_interfaces/CableConnection"
    assert step["pose"] == "geometry_msgs/Pose"
    assert step["configuration"] == "sequence<cdpr_reconfig_interfaces/CableConnection>"
    assert step["tensions"] == "sequence<double>"
    assert step["min_eigenvalue"] == "double" and step["path_checked"] == "boolean"
    plan = ReconfigurationPlan.get_fields_and_field_types()
    assert plan["header"] == "std_msgs/Header"
    assert plan["steps"] == "sequence<cdpr_reconfig_interfaces/ReconfigurationStep>"
    for f in ("success", "message", "max_cables", "initial_configuration", "final_configuration", "planning_time"):
        assert f in plan
    winches = WinchStates.get_fields_and_field_types()
    assert winches == {"header": "std_msgs/Header", "winches": "sequence<cdpr_reconfig_interfaces/WinchState>"}
    ws = WinchState.get_fields_and_field_types()
    for f in ("winch_id", "attached", "connection", "cable_length", "tension"):
        assert f in ws
    req = PlanReconfiguration.Request.get_fields_and_field_types()
    assert req == {
        "goal_configuration": "sequence<cdpr_reconfig_interfaces/CableConnection>",
        "goal_pose": "geometry_msgs/Pose",
        "use_goal_pose": "boolean",
        "max_cables": "uint16",
        "auto_pose": "boolean",
        "recover": "boolean",
    }
    resp = PlanReconfiguration.Response.get_fields_and_field_types()
    assert resp == {
        "success": "boolean",
        "error_code": "uint8",
        "message": "string",
        "plan": "cdpr_reconfig_interfaces/ReconfigurationPlan",
    }


def test_interface_package_is_installed_in_the_prefix():
    """Found through the ament index of the prefix the tests run with (no sourcing)."""
    import cdpr_reconfig_interfaces
    from ament_index_python.packages import get_package_prefix, get_package_share_directory

    share = Path(get_package_share_directory("cdpr_reconfig_interfaces"))
    for rel in (
        "msg/CableConnection.msg",
        "msg/ReconfigurationStep.msg",
        "msg/ReconfigurationPlan.msg",
        "msg/WinchState.msg",
        "msg/WinchStates.msg",
        "srv/PlanReconfiguration.srv",
        "msg/ExecutionStatus.msg",
        "srv/InjectFault.srv",
        "action/ExecuteReconfiguration.action",
        "package.xml",
    ):
        assert (share / rel).is_file(), rel
    prefix = Path(get_package_prefix("cdpr_reconfig_interfaces"))
    assert Path(cdpr_reconfig_interfaces.__file__).resolve().is_relative_to(prefix.resolve())
    assert any(prefix.glob("lib/libcdpr_reconfig_interfaces__rosidl_typesupport_fastrtps_c.so"))
    venv = os.environ.get("VIRTUAL_ENV")
    if venv:
        assert prefix.resolve() == Path(venv).resolve()


def test_msg_definitions_document_units():
    from ament_index_python.packages import get_package_share_directory

    share = Path(get_package_share_directory("cdpr_reconfig_interfaces"))
    step = (share / "msg/ReconfigurationStep.msg").read_text()
    assert "[N]" in step and "[m]" in step
    winch = (share / "msg/WinchState.msg").read_text()
    assert "[m]" in winch and "[N]" in winch and "[m/s]" in winch
    assert "[s]" in (share / "msg/ReconfigurationPlan.msg").read_text()
