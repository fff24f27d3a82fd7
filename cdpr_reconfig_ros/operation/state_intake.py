"""The planner's intake of live winch states (no ROS): which message becomes the current state.

A message is plain values (:class:`StateMessage`); :meth:`StateIntake.take` checks it in this
order and rejects it with an InputError naming the first bad field:

* the source: the caller's verdict on who publishes the states (a replay, several publishers),
  named by the topic;
* ``header.stamp``: not 0, at most ``max_stamp_lead`` [s] ahead of the planner's clock and at
  most ``max_stamp_age`` [s] behind it (0: ``state_timeout``), not before the last accepted
  state's stamp;
* ``header.frame_id``: the robot's frame (the planner's ``frame_id``);
* the winches, as :mod:`.state_input` checks them (fields, then the pose fit);
* ``winches[i].cable_length``: an attached winch whose connection is that of the last accepted
  state moved its cable by at most ``max_cable_speed`` * dt + ``cable_length_slack`` (dt [s]
  between the two stamps): a larger change is no motion, e.g. two sources taking turns.

An accepted message becomes :attr:`StateIntake.latest`; a rejected one changes nothing but
:attr:`StateIntake.rejection` (cleared by the next accepted one) and the counts per kind of
rejection (:attr:`StateIntake.rejections`, the field with indices dropped).
:meth:`StateIntake.current` answers whether requests can be planned from the latest state.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .. import configuration as cfg
from ..errors import InputError
from ..robot import RobotModel
from ..vocabulary import ErrorCode, Fault
from .current_state import FORCE_TOLERANCE, StateAssessment
from .request import Answer
from .state_input import LENGTH_RESIDUAL_TOLERANCE, assess_checked, measured_state

MAX_STAMP_LEAD = 0.5  # s: default, a state stamped further ahead of the planner's clock is rejected
MAX_CABLE_SPEED = 2.5  # m/s: default, faster than the simulated cell reels at move_speed 2 m/s
CABLE_LENGTH_SLACK = 0.04  # m: default, one 50 Hz control tick of a cable reeling at 2 m/s (see :class:`Limits`)


@dataclass(frozen=True)
class Limits:
    """What the intake accepts. ``max_cable_speed`` must exceed the cell's fastest cable and
    ``cable_length_slack`` cover one control tick of it: a tick that runs late and the next one on
    time are stamped almost together. The defaults take a 50 Hz cell reeling up to 2 m/s and
    reject two consistent states 0.25 m apart taking turns at 50 Hz (in any direction the
    largest cable change of experiment 1's start and end is >= 0.096 m, allowed 0.09 m)."""

    frame_id: str = "world"
    state_timeout: float = 1.0  # s: the latest state is stale when received longer ago
    max_stamp_lead: float = MAX_STAMP_LEAD  # s
    max_stamp_age: float = 0.0  # s, 0: state_timeout
    max_cable_speed: float = MAX_CABLE_SPEED  # m/s
    cable_length_slack: float = CABLE_LENGTH_SLACK  # m
    equilibrium_tolerance: float = FORCE_TOLERANCE  # N, N m per m
    length_residual_tolerance: float = LENGTH_RESIDUAL_TOLERANCE  # m rms

    @property
    def stamp_age(self) -> float:
        """The largest accepted age of a stamp [s]."""
        return self.max_stamp_age or self.state_timeout


@dataclass(frozen=True)
class StateMessage:
    """One winch-state message: header stamp [ns] and frame, then per winch in message order its
    id, attached flag, connection, free cable length [m], tension [N] and fault code."""

    stamp_ns: int
    frame_id: str
    ids: Sequence[int]
    attached: Sequence[bool]
    connections: Sequence[cfg.Cable]
    lengths: Sequence[float]
    tensions: Sequence[float]
    faults: Sequence[int]

    def winches(self) -> tuple[list, ...]:
        """The per-winch fields as lists, in the order above."""
        return tuple(
            list(x) for x in (self.ids, self.attached, self.connections, self.lengths, self.tensions, self.faults)
        )


@dataclass(frozen=True)
class Good:
    """The last accepted state: receipt time (monotonic, s), stamp [ns], winches listed, the
    assessment, and winch id -> (connection, free length [m]) of each attached winch."""

    time: float
    stamp_ns: int
    n_winches: int
    assessment: StateAssessment
    cables: Mapping[int, tuple[cfg.Cable, float]]


@dataclass(frozen=True)
class Rejection:
    """The newest message was rejected: when (monotonic, s), the field, why (``field: message``),
    how many in a row."""

    time: float
    field: str
    reason: str
    count: int


def kind_of(field_name: str) -> str:
    """The kind of a rejection: its field without indices (``winches[3].tension`` -> ``winches[].tension``)."""
    return re.sub(r"\[\d+\]", "[]", field_name)


class StateIntake:
    """The good/rejected bookkeeping of the winch states arriving on ``topic`` (named in answers)."""

    def __init__(self, robot: RobotModel, limits: Limits, topic: str):
        self.robot, self.limits, self.topic = robot, limits, topic
        self._state: tuple[Good | None, Rejection | None] = (None, None)  # one assignment: read from any thread
        self._key: object = None  # what the latest assessment is a function of (see take)
        self.connections: dict[int, cfg.Cable] = {}  # winch id -> connection in the last accepted state
        self.rejections: dict[str, int] = {}  # kind -> messages rejected

    @property
    def latest(self) -> Good | None:
        return self._state[0]

    @property
    def rejection(self) -> Rejection | None:
        """The rejection of the newest message, None while it was accepted."""
        return self._state[1]

    def take(self, msg: StateMessage, clock_ns: int, received: float, source_problem: str | None = None) -> Good:
        """Make ``msg`` the current state (``clock_ns`` the planner's clock, ``received`` the
        monotonic receipt time [s]); raises InputError naming the field, after recording it."""
        try:
            if source_problem:
                raise InputError(self.topic, source_problem)
            self._check_header(msg, clock_ns)
            good, key = self._assessed(msg, received)
            self._check_motion(msg)
        except InputError as exc:
            self.reject(received, exc.field, str(exc))
            raise
        self._state, self._key = (good, None), key
        self._remember_connections(msg)
        return good

    def reject(self, received: float, field_name: str, reason: str) -> Rejection:
        """Record a rejected message (also one the caller failed to take); the last good state stays."""
        previous = self.rejection
        rejection = Rejection(received, field_name, reason, 1 if previous is None else previous.count + 1)
        self._state = (self.latest, rejection)
        kind = kind_of(field_name)
        self.rejections[kind] = self.rejections.get(kind, 0) + 1
        return rejection

    def current(self, now: float) -> Good | Answer:
        """The latest state if requests can be planned from it at ``now`` (monotonic, s), else the
        answer: ERROR_INVALID_STATE (the newest message was rejected), ERROR_NOT_READY, ERROR_STALE_STATE."""
        latest, rejection = self._state
        if rejection is not None:
            return Answer(
                ErrorCode.INVALID_STATE,
                f"the last winch-state message ({now - rejection.time:.2f} s ago, {rejection.count} "
                f"rejected in a row) was rejected: {rejection.reason}",
            )
        if latest is None:
            return Answer(ErrorCode.NOT_READY, f"no winch state received on {self.topic} yet")
        age = now - latest.time
        if age > self.limits.state_timeout:
            return Answer(
                ErrorCode.STALE_STATE,
                f"the last winch state is {age:.2f} s old (state_timeout "
                f"{self.limits.state_timeout:g} s); is the cell publishing?",
            )
        return latest

    # -- the checks -----------------------------------------------------------------------------
    def _check_header(self, msg: StateMessage, clock_ns: int) -> None:
        lim = self.limits
        if msg.stamp_ns == 0:
            raise InputError("header.stamp", "is 0 (unset): a winch state must carry the time it was measured")
        ahead = (msg.stamp_ns - clock_ns) / 1e9
        if ahead > lim.max_stamp_lead:
            raise InputError(
                "header.stamp",
                f"{ahead:.3f} s ahead of the planner's clock (max_stamp_lead {lim.max_stamp_lead:g} s): "
                "a clock out of step, or not a live state",
            )
        if -ahead > lim.stamp_age:
            raise InputError(
                "header.stamp",
                f"{-ahead:.3f} s behind the planner's clock (max_stamp_age {lim.stamp_age:g} s): "
                "a late or recorded state, or a clock out of step",
            )
        latest = self.latest
        if latest is not None and msg.stamp_ns < latest.stamp_ns:
            raise InputError(
                "header.stamp",
                f"{(latest.stamp_ns - msg.stamp_ns) / 1e9:.3f} s before the last accepted state's: "
                "the stamps go backwards (two sources?)",
            )
        if msg.frame_id != lim.frame_id:
            raise InputError("header.frame_id", f"{msg.frame_id!r} is not the robot's frame {lim.frame_id!r}")

    def _assessed(self, msg: StateMessage, received: float) -> tuple[Good, object]:
        """The validated state of ``msg`` with its pose estimate, and what that is a function of:
        a message equal to the last accepted one (the winch fields, the remembered connections,
        the tolerances) keeps its assessment."""
        fields = msg.winches()
        tolerances = self.limits.equilibrium_tolerance, self.limits.length_residual_tolerance
        key = (fields, sorted(self.connections.items()), tolerances)
        previous = self.latest
        if previous is not None and key == self._key:
            assessment = previous.assessment
        else:
            state = measured_state(
                self.robot,
                msg.ids,
                msg.attached,
                msg.connections,
                msg.lengths,
                msg.tensions,
                msg.faults,
                self.connections,
            )
            if previous is not None:
                start = previous.assessment.estimate.position, previous.assessment.estimate.rotation
            else:  # first estimate: start from the centre of the frame box, level
                start = 0.5 * (self.robot.bounds_min + self.robot.bounds_max), np.eye(3)
            assessment = assess_checked(self.robot, state, *start, *tolerances)
        cables = {
            int(w): (_cable(c), float(length))
            for w, a, c, length in zip(msg.ids, msg.attached, msg.connections, msg.lengths, strict=True)
            if a
        }
        return Good(received, msg.stamp_ns, len(msg.ids), assessment, cables), key

    def _check_motion(self, msg: StateMessage) -> None:
        """Every attached cable whose connection is unchanged since the last accepted state moved
        at most as fast as ``max_cable_speed`` allows, with ``cable_length_slack``."""
        latest = self.latest
        if latest is None:
            return
        lim = self.limits
        dt = (msg.stamp_ns - latest.stamp_ns) / 1e9
        allowed = lim.max_cable_speed * dt + lim.cable_length_slack
        for i, (winch, attached, connection, length) in enumerate(
            zip(msg.ids, msg.attached, msg.connections, msg.lengths, strict=True)
        ):
            before = latest.cables.get(int(winch))
            if not attached or before is None or before[0] != _cable(connection):
                continue
            change = abs(float(length) - before[1])
            if change > allowed:
                a, b = before[0]
                raise InputError(
                    f"winches[{i}].cable_length",
                    f"winch {winch} ({a}:{b}) changed by {change:.4g} m in {dt:.3f} s since the last accepted "
                    f"state, more than max_cable_speed {lim.max_cable_speed:g} m/s allows (+ "
                    f"{lim.cable_length_slack:g} m): no motion does that (two sources?)",
                )

    def _remember_connections(self, msg: StateMessage) -> None:
        """The connection of every attached winch; a healthy detached one has none (a broken
        cable keeps the one it had, for the fault's message)."""
        for winch, attached, connection, fault in zip(msg.ids, msg.attached, msg.connections, msg.faults, strict=True):
            if attached:
                self.connections[int(winch)] = _cable(connection)
            elif fault == Fault.NONE:
                self.connections.pop(int(winch), None)


def _cable(connection: Sequence[int]) -> cfg.Cable:
    a, b = connection
    return int(a), int(b)
