"""A recorded run as a timeline: the robot model, the plan, the execution statuses, the winch
states and the platform poses of a bag, in seconds since the bag's first message.

Field meanings follow msg_defs/ (see docs/contract.md); codes (actions, classifications,
execution states) are turned into the library's names.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import configuration as cfg
from .. import names
from ..errors import InputError
from ..kinematics import unit_quaternion
from ..robot import RobotModel, robot_from_dict
from ..vocabulary import Action, Classification, Code, ExecutionState
from ..yamlfile import parse_yaml
from .bag import ARGUMENT, BagMessage, read_messages

ROBOT_TOPIC = names.absolute(names.ROBOT_DESCRIPTION)
PLAN_TOPIC = names.absolute(names.RECONFIGURATION_PLAN)
STATUS_TOPIC = names.absolute(names.EXECUTION_STATUS)
WINCH_TOPIC = names.absolute(names.WINCH_STATES)
PLATFORM_TOPIC = names.absolute(names.PLATFORM_POSE)
ESTIMATE_TOPIC = names.absolute(names.ESTIMATED_POSE)
TOPICS = (ROBOT_TOPIC, PLAN_TOPIC, STATUS_TOPIC, WINCH_TOPIC, PLATFORM_TOPIC, ESTIMATE_TOPIC)


@dataclass(frozen=True)
class RecordedStep:
    """One plan step as published: the state after the step."""

    action: str  # start | attach | detach | move
    cable: cfg.Cable | None  # the cable attached or detached (None for start and move)
    position: np.ndarray  # (3,) m, K0
    orientation: np.ndarray  # (4,) unit quaternion x, y, z, w
    configuration: cfg.Configuration
    tensions: tuple[float, ...]  # planned [N], order of ``configuration``
    classification: str  # stable | labile | unstable | infeasible
    min_eigenvalue: float  # smallest stiffness eigenvalue (N/m, N*m/rad)


@dataclass(frozen=True)
class RecordedPlan:
    time: float  # s since the bag's first message
    success: bool
    message: str
    robot_name: str
    max_cables: int
    steps: tuple[RecordedStep, ...]  # steps[0] is start; empty when no plan was found


@dataclass(frozen=True)
class StatusSample:
    """One /cdpr/execution_status message."""

    time: float  # s since the bag's first message
    state: str  # idle | executing | holding | refused | done | fault
    step_index: int
    step_count: int
    steps_completed: int
    action: str
    message: str
    configuration: cfg.Configuration
    tensions: tuple[float, ...]  # measured [N], order of ``configuration``
    planned_tensions: tuple[float, ...]  # set points [N]
    position_error: float  # m, simulated vs planned
    orientation_error: float  # rad, simulated vs planned


@dataclass(frozen=True)
class WinchSeries:
    """/cdpr/winch_states over time: N samples of W winches."""

    times: np.ndarray  # (N,) s
    winch_ids: tuple[int, ...]  # (W,)
    connections: np.ndarray  # (N, W, 2) frame and platform anchor ids, 0 when not attached
    tensions: np.ndarray  # (N, W) N

    def cables(self) -> list[cfg.Cable]:
        """Every connection any winch formed, sorted."""
        pairs = self.connections.reshape(-1, 2)
        return sorted({(int(a), int(b)) for a, b in pairs if a and b})

    def cable_tension(self, cable: cfg.Cable) -> np.ndarray:
        """(N,) tension [N] of ``cable`` over time, NaN while it is not attached."""
        hit = np.all(self.connections == np.asarray(cable), axis=2)  # (N, W)
        return np.where(hit.any(axis=1), np.where(hit, self.tensions, 0.0).sum(axis=1), np.nan)


@dataclass(frozen=True)
class PoseSeries:
    times: np.ndarray  # (N,) s, when recorded (log time)
    stamps: np.ndarray  # (N,) s, the header stamps (the winch-state tick the pose belongs to)
    positions: np.ndarray  # (N, 3) m, K0
    orientations: np.ndarray  # (N, 4) unit quaternions x, y, z, w


@dataclass(frozen=True)
class RecordedRun:
    bag: Path
    topics: tuple[str, ...]  # the report's topics that have messages
    robot: RobotModel | None  # from the last /cdpr/robot_description
    plans: int  # plans recorded
    plan: RecordedPlan | None  # the last one
    statuses: tuple[StatusSample, ...]
    winches: WinchSeries | None
    platform: PoseSeries | None  # simulated truth
    estimated: PoseSeries | None  # forward-kinematics estimate


def _cable(msg) -> cfg.Cable:
    return int(msg.frame_anchor), int(msg.platform_anchor)


def _cables(msgs) -> cfg.Configuration:
    return tuple(_cable(c) for c in msgs)


def _name(code_type: type[Code], code: int, field: str) -> str:
    try:
        return code_type.decode(code, field)
    except InputError as exc:
        raise InputError(ARGUMENT, str(exc)) from None


def _step(msg, field: str) -> RecordedStep:
    action = _name(Action, msg.action, f"{field}.action")
    p, q = msg.pose.position, msg.pose.orientation
    return RecordedStep(
        action,
        _cable(msg.cable) if action in ("attach", "detach") else None,
        np.array([p.x, p.y, p.z]),
        np.array(unit_quaternion((q.x, q.y, q.z, q.w), f"{field}.pose.orientation")),
        _cables(msg.configuration),
        tuple(float(f) for f in msg.tensions),
        _name(Classification, msg.classification, f"{field}.classification"),
        float(msg.min_eigenvalue),
    )


def _plan(m: BagMessage, t0: int) -> RecordedPlan:
    msg = m.message
    steps = tuple(_step(s, f"{PLAN_TOPIC} steps[{i}]") for i, s in enumerate(msg.steps))
    return RecordedPlan(
        (m.log_time_ns - t0) * 1e-9, bool(msg.success), msg.message, msg.robot_name, int(msg.max_cables), steps
    )


def _status(m: BagMessage, t0: int) -> StatusSample:
    s = m.message
    return StatusSample(
        (m.log_time_ns - t0) * 1e-9,
        _name(ExecutionState, s.state, f"{STATUS_TOPIC} state"),
        int(s.step_index),
        int(s.step_count),
        int(s.steps_completed),
        _name(Action, s.step_action, f"{STATUS_TOPIC} step_action"),
        s.message,
        _cables(s.configuration),
        tuple(float(f) for f in s.tensions),
        tuple(float(f) for f in s.planned_tensions),
        float(s.position_error),
        float(s.orientation_error),
    )


def _winches(msgs: list[BagMessage], t0: int) -> WinchSeries | None:
    if not msgs:
        return None
    ids = sorted({int(w.winch_id) for m in msgs for w in m.message.winches})
    col = {w: j for j, w in enumerate(ids)}
    conn = np.zeros((len(msgs), len(ids), 2), dtype=int)
    tension = np.zeros((len(msgs), len(ids)))
    for i, m in enumerate(msgs):
        for w in m.message.winches:
            j = col[int(w.winch_id)]
            if w.attached:
                conn[i, j] = _cable(w.connection)
                tension[i, j] = w.tension
    times = np.array([(m.log_time_ns - t0) * 1e-9 for m in msgs])
    return WinchSeries(times, tuple(ids), conn, tension)


def _poses(msgs: list[BagMessage], t0: int) -> PoseSeries | None:
    if not msgs:
        return None
    poses = [m.message.pose for m in msgs]
    stamps = [m.message.header.stamp.sec * 10**9 + m.message.header.stamp.nanosec for m in msgs]
    return PoseSeries(
        np.array([(m.log_time_ns - t0) * 1e-9 for m in msgs]),
        np.array([(s - t0) * 1e-9 for s in stamps]),
        np.array([[p.position.x, p.position.y, p.position.z] for p in poses]),
        np.array([[p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w] for p in poses]),
    )


def _robot(text: str) -> RobotModel:
    data = parse_yaml(text, ARGUMENT, f"the robot model on {ROBOT_TOPIC}")
    try:
        return robot_from_dict(data)
    except InputError as exc:
        raise InputError(ARGUMENT, f"the robot model on {ROBOT_TOPIC}: {exc}") from None


def read_run(bag_dir: str | Path) -> RecordedRun:
    """The run recorded in a bag directory; InputError naming ``DIR`` for a bag that cannot be
    read or a message with a bad value."""
    messages = read_messages(bag_dir, TOPICS)
    by_topic: dict[str, list[BagMessage]] = {t: [] for t in TOPICS}
    for m in messages:
        by_topic[m.topic].append(m)
    t0 = messages[0].log_time_ns if messages else 0
    robots, plans = by_topic[ROBOT_TOPIC], by_topic[PLAN_TOPIC]
    try:
        return _run(bag_dir, by_topic, t0, robots, plans)
    except InputError as exc:  # a message with a bad value: say in which bag
        raise InputError(ARGUMENT, f"{bag_dir}: {exc.message}") from None


def _run(bag_dir, by_topic: dict, t0: int, robots: list, plans: list) -> RecordedRun:
    return RecordedRun(
        bag=Path(bag_dir),
        topics=tuple(t for t in TOPICS if by_topic[t]),
        robot=_robot(robots[-1].message.data) if robots else None,
        plans=len(plans),
        plan=_plan(plans[-1], t0) if plans else None,
        statuses=tuple(_status(m, t0) for m in by_topic[STATUS_TOPIC]),
        winches=_winches(by_topic[WINCH_TOPIC], t0),
        platform=_poses(by_topic[PLATFORM_TOPIC], t0),
        estimated=_poses(by_topic[ESTIMATE_TOPIC], t0),
    )
