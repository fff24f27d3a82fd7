"""Test bags that look like real recordings, written with an independent rosbag2 writer (rosbags,
MCAP storage, rosbag2 version 9 as on Jazzy), from a real library run of the simulated cell: the
robot description, the plan, the execution statuses (published as winch_sim_node does: on every
change), the winch states, the simulated and the estimated platform pose at every tick."""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from physics_cases import ROBOT_FILE
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros import names
from cdpr_reconfig_ros.cell.execution import Cell
from cdpr_reconfig_ros.cell.winch_sim import CABLE_BREAK
from cdpr_reconfig_ros.kinematics import quaternion_to_matrix
from cdpr_reconfig_ros.stability.forward_kinematics import estimate_pose
from cdpr_reconfig_ros.vocabulary import Action, Classification, ExecutionState, Fault

MSG_DIR = Path(sys.prefix) / "share" / "cdpr_reconfig_interfaces" / "msg"
PKG = "cdpr_reconfig_interfaces/msg/"
RECORDED_PLAN_ID = "recorded-experiment-1"  # the id a planner would have given the plan
T0_NS = 1_700_000_000 * 10**9  # the recording's first message


def typestore():
    """Jazzy's standard types plus the project's, parsed from the installed .msg files."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(MSG_DIR.glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), PKG + path.stem))
    store.register(types)
    return store


@dataclass
class BagWriter:
    """Messages of a run, built with the typestore's classes, timestamped by the control tick."""

    store: object
    dt: float  # s
    messages: list = field(default_factory=list)  # (time ns, topic, type name, message)

    def t(self, name):
        return self.store.types[name]

    def add(self, tick: int, topic: str, typename: str, msg) -> None:
        self.messages.append((T0_NS + int(round(tick * self.dt * 1e9)), topic, typename, msg))

    def header(self, tick: int):
        ns = T0_NS + int(round(tick * self.dt * 1e9))
        Time, Header = self.t("builtin_interfaces/msg/Time"), self.t("std_msgs/msg/Header")
        return Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="world")

    def cable(self, c):
        return self.t(PKG + "CableConnection")(
            frame_anchor=0 if c is None else c[0], platform_anchor=0 if c is None else c[1]
        )

    def cables(self, cs):
        return [self.cable(c) for c in cs]

    def pose(self, position, orientation):
        Pose, Point, Quaternion = (self.t(f"geometry_msgs/msg/{n}") for n in ("Pose", "Point", "Quaternion"))
        x, y, z = (float(v) for v in position)
        qx, qy, qz, qw = (float(v) for v in orientation)
        return Pose(position=Point(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))

    def robot_description(self, tick: int, text: str) -> None:
        self.add(
            tick,
            names.absolute(names.ROBOT_DESCRIPTION),
            "std_msgs/msg/String",
            self.t("std_msgs/msg/String")(data=text),
        )

    def plan(self, tick: int, plan, steps) -> None:
        Step = self.t(PKG + "ReconfigurationStep")
        msg = self.t(PKG + "ReconfigurationPlan")(
            header=self.header(tick),
            plan_id=RECORDED_PLAN_ID,
            success=plan.success,
            message=plan.message,
            robot_name="copacabana",
            max_cables=plan.max_cables,
            initial_configuration=self.cables(plan.initial),
            initial_pose=self.pose(plan.initial_pose.position, plan.initial_pose.orientation),
            final_configuration=self.cables(plan.final),
            final_pose=self.pose(plan.final_pose.position, plan.final_pose.orientation),
            steps=[
                Step(
                    action=Action.of(s.action),
                    cable=self.cable(s.cable),
                    pose=self.pose(s.pose.position, s.pose.orientation),
                    configuration=self.cables(s.configuration),
                    tensions=np.array(s.tensions, dtype=float),
                    classification=Classification.of(s.classification),
                    min_eigenvalue=float(s.min_eigenvalue),
                    path_checked=s.action == "move",
                )
                for s in steps
            ],
            planning_time=float(plan.planning_time_s),
        )
        self.add(tick, names.absolute(names.RECONFIGURATION_PLAN), PKG + "ReconfigurationPlan", msg)

    def status(self, tick: int, s) -> None:
        msg = self.t(PKG + "ExecutionStatus")(
            header=self.header(tick),
            state=ExecutionState.of(s.state),
            step_index=s.step_index,
            step_count=s.step_count,
            plan_id=RECORDED_PLAN_ID,
            steps_completed=s.steps_completed,
            step_action=Action.of(s.action),
            step_progress=float(s.progress),
            message=s.message,
            configuration=self.cables(s.configuration),
            tensions=np.array(s.tensions, dtype=float),
            planned_tensions=np.array(s.planned_tensions, dtype=float),
            position_error=float(s.position_error),
            orientation_error=float(s.orientation_error),
        )
        self.add(tick, names.absolute(names.EXECUTION_STATUS), PKG + "ExecutionStatus", msg)

    def winches(self, tick: int, readings) -> None:
        State = self.t(PKG + "WinchState")
        msg = self.t(PKG + "WinchStates")(
            header=self.header(tick),
            winches=[
                State(
                    winch_id=r.winch_id,
                    attached=r.connection is not None,
                    connection=self.cable(r.connection),
                    cable_length=float(r.length),
                    cable_velocity=float(r.velocity),
                    tension=float(r.tension),
                    unstretched_length=float(r.unstretched),
                    fault=Fault.of(r.fault),
                )
                for r in readings
            ],
        )
        self.add(tick, names.absolute(names.WINCH_STATES), PKG + "WinchStates", msg)

    def pose_stamped(self, tick: int, topic: str, position, orientation) -> None:
        msg = self.t("geometry_msgs/msg/PoseStamped")(header=self.header(tick), pose=self.pose(position, orientation))
        self.add(tick, topic, "geometry_msgs/msg/PoseStamped", msg)

    def write(self, path: Path) -> Path:
        """The rosbag2 bag directory ``path`` (must not exist), messages in time order."""
        with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            conns = {}
            for ns, topic, typename, msg in sorted(self.messages, key=lambda m: m[0]):
                if topic not in conns:
                    conns[topic] = writer.add_connection(topic, typename, typestore=self.store)
                writer.write(conns[topic], ns, self.store.serialize_cdr(msg, typename))
        return path


def _estimate(robot, readings, warm):
    """Forward kinematics from the measured cable lengths, as the planner node estimates."""
    attached = [r for r in readings if r.connection is not None]
    cables = tuple(r.connection for r in attached)
    a, b = cfg.anchor_arrays(robot, cables)
    est = estimate_pose(a, b, np.array([r.length for r in attached]), *warm)
    return est.position, est.rotation


def record_run(
    path: Path,
    robot,
    cell: Cell,
    plan,
    steps=None,
    published=None,
    ticks_after: int = 10,
    with_plan: bool = True,
    cable_break: tuple[int, int] | None = None,
) -> Path:
    """Execute ``steps`` (default: the plan's) on ``cell`` tick by tick and write what the nodes
    publish into the bag ``path``; the plan message carries ``published`` (default: the executed
    steps); ``with_plan`` False records an idle cell and no plan; ``cable_break`` (tick, winch id)
    breaks that winch's cable before that tick."""
    from scipy.spatial.transform import Rotation

    steps = plan.steps if steps is None else steps
    bag = BagWriter(typestore(), cell.dt)
    bag.robot_description(0, ROBOT_FILE.read_text())
    if with_plan:
        bag.plan(0, plan, steps if published is None else published)
        cell.execute(steps)
    warm = (np.array(cell.sim.pose.position), quaternion_to_matrix(cell.sim.pose.orientation))
    last_key, tick, after = None, 0, 0
    while after < ticks_after:
        tick += 1
        if cable_break is not None and tick == cable_break[0]:
            cell.inject(cable_break[1], CABLE_BREAK)
        cell.tick()
        after += 0 if cell.busy else 1
        readings = cell.sim.readings(cell.dt)
        status = cell.status()
        bag.winches(tick, readings)
        pose = cell.sim.pose
        bag.pose_stamped(tick, names.absolute(names.PLATFORM_POSE), pose.position, pose.orientation)
        warm = _estimate(robot, readings, warm)
        bag.pose_stamped(tick, names.absolute(names.ESTIMATED_POSE), warm[0], Rotation.from_matrix(warm[1]).as_quat())
        key = (status.state, status.step_index, status.steps_completed, status.message)
        if key != last_key or tick % 25 == 0:
            bag.status(tick, status)
            last_key = key
    return bag.write(path)
