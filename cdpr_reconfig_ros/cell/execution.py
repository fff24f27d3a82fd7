"""Step-by-step execution of a reconfiguration plan on the simulated cell, one control tick at a time.

The way a cell tensions cables rather than teleporting them (every tick re-solves the plant):

* attach: connect the cable at zero tension (l0 = l), then ramp all attached tensions linearly
  from the previous step's planned values to this step's, f(s) = (1-s) f_prev + s f_step, by
  paying out l0 = E*A l* / (E*A + f(s)) with l* the lengths at the planned pose;
* detach: the same ramp with the cable's target 0 N, then release it;
* move: the straight path (position linear, orientation slerp) at ``move_speed`` /
  ``move_angular_speed``, l0 from inverse kinematics and the library's force distribution at
  each intermediate pose.

Both end points of a ramp balance the wrench at the same pose, so every f(s) does too and the
platform stays put.

The controller knows only the robot file and what the winches measure (encoder lengths l_meas,
load-cell tensions f_meas); the cell may differ from the file (:mod:`.model_error`). Every tick,
with the set-point (pose y_j, tensions f_j) and the measured pose y_est (what forward kinematics
reads from l_meas, less the jumps of that estimate when a cable is attached or released: with an
inexact model a new set of lengths reads another pose though the platform did not move; a jump
is taken out by a share dt / ramp_time per tick, so the platform is brought back smoothly and no
offset accumulates over the steps), each winch is commanded

    l0 = E*A l / (E*A + f_j) + c,    l = l_meas + l*(y_j) - l*(y_est)

(l* the file's lengths: a pose correction that moves the estimate to the set-point, and a
tension set-point at the lengths as measured, so encoder offsets cancel), and after the plant
has settled the trim c integrates the self-balanced part of the tension error,
c += N N^T (f_meas - f_j) l0 / (E*A), N a basis of the null space of A^T at y_est (a change of
the internal forces that moves no wrench). With an exact model l_meas = l*(y_est), c stays 0 and
l0 is the feed-forward E*A l*(y_j) / (E*A + f_j). At the start of a plan c is set so that the
law commands the winches' present l0 at the measured state (c = l0 - E*A l_meas / (E*A + f_meas)),
which takes up an error of E*A at once.

Safety: before each step the state after it is solved in the file's physics (planned l0,
jammed winches as they are) and must be held minimal-stably (Hessian >= 0) with tensions in
[f_min, f_max] within ``max_pose_error`` of the planned pose, else the step is refused and the
current state held. During a step the cell holds when a measured tension leaves its limits (the
cable being attached or detached [0, f_max], the attached one [f_min, f_max] at the end of its
ramp) or the estimated pose is off the set-point beyond the limits; a lost or unstable platform
is a fault, and so is a plan that ran to its end while a winch faulted (a jam that tripped no limit).
The set-points and the checks are the functions of :mod:`.setpoints`; :class:`PlanExecution` is
the state machine.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .. import configuration as cfg
from ..errors import InputError
from ..kinematics import Pose, matrix_to_rotation_vector, quaternion_to_matrix, rotation_vector_matrix
from ..planning.plans import ATTACH, DETACH, MOVE, START, PlanStep
from ..stability.forward_kinematics import PoseEstimate
from ..vocabulary import ExecutionState
from .plant import CableSet, Load, solve_equilibrium, unstretched_for
from .setpoints import (
    ExecutionSettings,
    Segment,
    closed_loop,
    estimate,
    internal_trim,
    move,
    off_pose,
    orientation_error,
    pose_errors,
    precheck,
    ramp,
    tension_violation,
    ticks,
    unstretched,
    violation,
)
from .winch_sim import CABLE_BREAK, NO_FAULT, WINCH_JAM, WinchSimulation

IDLE, EXECUTING, HOLDING, REFUSED, DONE, FAULT = (
    s.label
    for s in (
        ExecutionState.IDLE,
        ExecutionState.EXECUTING,
        ExecutionState.HOLDING,
        ExecutionState.REFUSED,
        ExecutionState.DONE,
        ExecutionState.FAULT,
    )
)


@dataclass(frozen=True)
class StepReport:
    """A finished step as measured at its end."""

    index: int
    action: str
    configuration: cfg.Configuration
    tensions: tuple[float, ...]  # measured [N], order of ``configuration``
    planned_tensions: tuple[float, ...]  # the plan's [N]
    position_error: float  # m, estimated pose (forward kinematics) from the planned one
    orientation_error: float  # rad


@dataclass(frozen=True)
class Status:
    """What /cdpr/execution_status reports."""

    state: str
    step_index: int  # -1: none
    step_count: int
    steps_completed: int
    action: str
    progress: float  # 0..1 within the step
    message: str
    configuration: cfg.Configuration
    tensions: tuple[float, ...]
    planned_tensions: tuple[float, ...]
    position_error: float
    orientation_error: float


class PlanExecution:
    """One plan on one :class:`WinchSimulation`; advance with :meth:`tick` every control period."""

    def __init__(self, sim: WinchSimulation, steps: Sequence[PlanStep], settings: ExecutionSettings, dt: float):
        self.sim, self.steps, self.settings, self.dt = sim, list(steps), settings, dt
        self.state, self.message = EXECUTING, "executing"
        self.index, self.tick_in_step, self.completed = 0, 0, 0
        self.reports: list[StepReport] = []
        self.stop_request: tuple[str, str] | None = None  # (state, why) to stop in at the end of the step
        self.segment: Segment | None = None
        self._planned: dict[cfg.Cable, float] = {}
        eq = sim.equilibrium  # only the warm start of the first estimate
        self.estimate = PoseEstimate(eq.position, eq.rotation, np.zeros(0), 0, 0, False)
        self._jump = np.zeros(6)  # of the estimate at cable-set changes, not yet taken out [m, rotation vector rad]
        self._measured: tuple[cfg.Configuration, np.ndarray] = ((), np.zeros(0))  # cables, their lengths [m]
        self._trim = self._initial_trim()
        self._faults = {w.winch_id: w.fault for w in sim.winches}  # the ones the plan was made with
        why = self._start_mismatch()
        if why:
            self.state, self.message = REFUSED, why

    # -- checks ---------------------------------------------------------------------------------
    def _start_mismatch(self) -> str | None:
        if not self.steps or self.steps[0].action != START:
            return "plan refused: its first step must be START (the initial state)"
        first, have = self.steps[0], self.sim.configuration()
        if cfg.as_set(first.configuration) != cfg.as_set(have):
            return (
                f"plan refused: its initial configuration {cfg.format_cables(cfg.canonical(first.configuration))} "
                f"is not the simulated one {cfg.format_cables(have)}"
            )
        dp, dq = self._pose_errors(first.pose)
        if off_pose(self.settings, dp, dq):
            measured = Pose.of_matrix(*self.measured_pose)
            return (
                f"plan refused: its initial pose {_fmt_pose(first.pose)} is not the measured pose "
                f"{_fmt_pose(measured)} (error {dp * 1000:.2f} mm, {math.degrees(dq):.3f} deg; "
                f"max_pose_error {self.settings.max_pose_error * 1000:g} mm)"
            )
        for i, step in enumerate(self.steps[1:], 1):
            if len(step.tensions) != len(step.configuration) or step.action not in (ATTACH, DETACH, MOVE):
                return (
                    f"plan refused: step {i} is malformed ({step.action}, {len(step.configuration)} cables, "
                    f"{len(step.tensions)} tensions)"
                )
        return None

    def _pose_errors(self, pose: Pose) -> tuple[float, float]:
        """Error of the measured pose from ``pose`` [m, rad]."""
        return pose_errors(pose, *self.measured_pose)

    @property
    def measured_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The estimate (position [m], rotation matrix) less the part of its jumps at cable-set
        changes not yet taken out."""
        est = self.estimate
        return est.position - self._jump[:3], rotation_vector_matrix(-self._jump[3:]) @ est.rotation

    def _remeasure(self) -> None:
        """Measure after the cable set changed: the estimate's jump is the new set of lengths, not a
        motion; the pose loop takes it out gradually (:meth:`_bleed`)."""
        old = self.estimate
        self._measure(self.sim.configuration())
        turn = matrix_to_rotation_vector(self.estimate.rotation @ old.rotation.T)
        self._jump = self._jump + np.concatenate([self.estimate.position - old.position, turn])

    def _bleed(self) -> None:
        """Take out a share dt / ramp_time of the remaining jump (all of it within about a ramp time)."""
        self._jump = self._jump * max(0.0, 1.0 - self.dt / self.settings.ramp_time)

    def _measure(self, cables) -> None:
        """Read the encoder lengths [m] of ``cables`` and update the pose estimate from them."""
        lengths = self.sim.lengths(cables)
        est = self.estimate
        self.estimate = estimate(self.sim.robot, cables, lengths, est.position, est.rotation)
        self._measured = (tuple(cables), lengths)

    def _initial_trim(self) -> dict[int, float]:
        """Trims c [m] with which the law's command at the measured state is the winches' l0 now:
        the model's stiffness error as measured (0 with an exact model)."""
        have = self.sim.configuration()
        self._measure(have)
        explained = unstretched_for(self._measured[1], self.sim.tensions(have), self.sim.robot.axial_stiffness)
        winches = [self.sim.winch_of(c) for c in have]
        return {w.winch_id: w.unstretched - float(x) for w, x in zip(winches, explained, strict=False)}

    def _lengths(self, cables) -> np.ndarray:
        """The last measured lengths [m] of ``cables`` (measured now if those were of other cables)."""
        if self._measured[0] != tuple(cables):
            self._measure(cables)
        return self._measured[1]

    def _structure(self, step: PlanStep) -> str | None:
        """Bookkeeping of the step against the simulated set; None when consistent."""
        have = cfg.as_set(self.sim.configuration())
        after = cfg.as_set(step.configuration)
        expected, cable = have, None
        if step.action != MOVE:
            if step.cable is None:
                return f"the {step.action} step names no cable"
            cable = step.cable_pair()
            why = self._cable_problem(step.action, cable, have)
            if why:
                return why
            expected = have | {cable} if step.action == ATTACH else have - {cable}
        if after != expected:
            return (
                f"its configuration {cfg.format_cables(cfg.canonical(after))} does not follow from "
                f"{cfg.format_cables(cfg.canonical(have))}"
            )
        if step.action == ATTACH and cable is not None:
            if not any(w.connection is None and w.fault == NO_FAULT for w in self.sim.winches):
                return f"no free winch for {cable[0]}:{cable[1]}"
        return None

    def _cable_problem(self, action: str, cable: cfg.Cable, have: frozenset[cfg.Cable]) -> str | None:
        """Why ``cable`` cannot be attached (``action`` ATTACH) or detached now, or None."""
        if action == ATTACH and cable in have:
            return f"cable {cable[0]}:{cable[1]} is already attached"
        if action == DETACH and cable not in have:
            return f"cable {cable[0]}:{cable[1]} is not attached"
        winch = self.sim.winch_of(cable) if action == DETACH else None
        if winch is not None and winch.fault == WINCH_JAM:
            return f"cable {cable[0]}:{cable[1]} is on jammed winch {winch.winch_id}: its tension cannot ramp to 0 N"
        return None

    def _physics(self, step: PlanStep) -> str | None:
        """Solve the state after the step in the file's physics (jammed winches as they are); None
        when it is held as planned (:func:`.setpoints.precheck`)."""
        robot = self.sim.robot
        cables = cfg.as_cables(step.configuration)
        l0 = unstretched(robot, cables, step.pose.position, quaternion_to_matrix(step.pose.orientation), step.tensions)
        jammed = {w.connection: w.unstretched for w in self.sim.attached() if w.fault == WINCH_JAM}
        for i, cable in enumerate(cables):  # a jammed winch cannot follow its set-point
            if cable in jammed:
                l0[i] = jammed[cable]
        # warm start at the estimated pose; a move's at its end pose (the current one may be metres away)
        position, rotation = self.estimate.position, self.estimate.rotation
        if step.action == MOVE:
            position, rotation = (
                np.asarray(step.pose.position, dtype=float),
                quaternion_to_matrix(step.pose.orientation),
            )
        eq = solve_equilibrium(
            CableSet(*cfg.anchor_arrays(robot, cables), l0, robot.axial_stiffness),
            Load(robot.gravity_wrench(), robot.center_of_mass),
            position,
            rotation,
            self.sim.bounds(),
        )
        return precheck(robot, step, eq, self.settings, self._slack())

    def _slack(self) -> float:
        """How far [N] the planned state before this step lies outside the limits (0 but after a
        fault: a recovery plan starts from the measured state): no state may be worse."""
        return violation(self.sim.robot, self._planned.values())

    def _segment(self, step: PlanStep) -> Segment:
        if step.action == MOVE:  # the planned path starts at the previous step's pose
            return move(self.sim.robot, self.steps[self.index - 1].pose, step, self.settings, self.dt)
        n = ticks(self.settings.ramp_time, self.dt)
        return ramp(step, self._planned, self.sim.configuration(), n)

    # -- the control loop -----------------------------------------------------------------------
    def tick(self) -> None:
        """Advance one control period: start the next step or apply the next set-point."""
        if self.state != EXECUTING:
            return
        if self.index == 0:  # the first tick reports the checked start state
            self._finish(self.steps[0])
            return
        step = self.steps[self.index]
        seg = self.segment if self.segment is not None else self._begin(step)
        if seg is None:
            return
        robot = self.sim.robot
        j = self.tick_in_step
        ids = [self.sim.winch_of(c).winch_id for c in seg.cables]
        lengths = self._lengths(seg.cables)
        l0 = closed_loop(
            robot, seg.cables, seg.positions[j], seg.rotations[j], seg.tensions[j], lengths, self.measured_pose
        )
        l0 += np.array([self._trim.get(i, 0.0) for i in ids])
        eq = self.sim.command(dict(zip(ids, l0, strict=False)))
        self.tick_in_step += 1
        if not eq.held:
            self._stop(FAULT, f"step {self.index} ({_describe(step)}): {eq.status} platform: {eq.message}")
            return
        measured = self.sim.tensions(seg.cables)
        self._measure(seg.cables)
        self._bleed()
        pose = self.measured_pose
        trim = internal_trim(robot, seg.cables, pose, l0, measured - seg.tensions[j])
        self._trim = {i: self._trim.get(i, 0.0) + float(c) for i, c in zip(ids, trim, strict=False)}
        ending = self.tick_in_step == len(seg) and step.action == ATTACH  # the attached cable must be in limits
        ramping = None if ending else seg.ramping
        bad = tension_violation(robot, seg.cables, measured, ramping, self.settings.tension_tolerance, self._slack())
        dp = float(np.linalg.norm(pose[0] - seg.positions[j]))
        dq = orientation_error(seg.rotations[j], pose[1])
        if bad or off_pose(self.settings, dp, dq):
            why = bad or f"platform {dp * 1000:.2f} mm / {math.degrees(dq):.3f} deg from the planned pose"
            self._stop(HOLDING, f"holding in step {self.index} ({_describe(step)}): {why}")
            return
        if self.tick_in_step == len(seg):
            self._finish(step)

    def _begin(self, step: PlanStep) -> Segment | None:
        """Check the step and start it: its set-points, or None when it is refused (the execution stops)."""
        why = self._structure(step)
        segment = None
        if why is None:
            segment = self._segment(step)
            why = "the library's criterion fails along its path" if not segment.feasible else self._physics(step)
        if why or segment is None:
            self._stop(REFUSED, f"step {self.index} ({_describe(step)}) refused, holding the current state: {why}")
            return None
        if step.action == ATTACH:
            self.sim.connect(step.cable_pair())
            self._remeasure()
        self.segment, self.tick_in_step = segment, 0
        return segment

    def _finish(self, step: PlanStep) -> None:
        if step.action == DETACH:
            self._trim.pop(self.sim.winch_of(step.cable_pair()).winch_id, None)
            self.sim.release(step.cable_pair())
            self._remeasure()
        self._record(self.index, step)
        self.segment = None
        self.index += 1
        if self.index == len(self.steps):
            done = (
                f"plan executed: {len(self.steps) - 1} steps after START, configuration "
                f"{cfg.format_cables(self.sim.configuration())}"
            )
            struck = self._new_faults()
            if struck:  # a jam that tripped no limit: the cell reports the fault, so the plan is not DONE
                self._stop(FAULT, f"{done}, but {struck}")
            else:
                self._stop(DONE, done)
        elif self.stop_request is not None:
            state, why = self.stop_request
            self._stop(state, f"{why} after step {self.index - 1} of {len(self.steps) - 1}")

    def _new_faults(self) -> str | None:
        """The winches that faulted since the plan started, worded; None when none did."""
        new = [w for w in self.sim.winches if w.fault != self._faults.get(w.winch_id, NO_FAULT)]
        cables = [f" ({w.connection[0]}:{w.connection[1]})" if w.connection else "" for w in new]
        named = [f"winch {w.winch_id}{c} reports {w.fault}" for w, c in zip(new, cables, strict=True)]
        return f"{', '.join(named)} since the plan started" if named else None

    def _record(self, index: int, step: PlanStep) -> None:
        cables = cfg.as_cables(step.configuration)
        self._planned = dict(zip(cables, step.tensions, strict=False))
        dp, dq = self._pose_errors(step.pose)
        self.reports.append(
            StepReport(index, step.action, cables, tuple(self.sim.tensions(cables)), tuple(step.tensions), dp, dq)
        )
        self.completed = index + 1

    def _stop(self, state: str, message: str) -> None:
        self.state, self.message = state, message

    def cancel(self) -> None:
        """Stop at the end of the current step (a checked state), idle."""
        self.stop_at_step_end(IDLE, "cancelled")

    def stop_at_step_end(self, state: str, why: str) -> None:
        """Stop in ``state`` (IDLE or HOLDING) at the end of the current step, saying ``why``; the
        first request counts."""
        if self.stop_request is None:
            self.stop_request = (state, why)
        if self.state == EXECUTING and self.segment is None:
            self._stop(state, f"{why} before step {self.index} of {len(self.steps) - 1}")

    def hold(self, message: str) -> None:
        """Hold in place now: the winches keep their last set-point, a state between two checked
        ones (a ramp's tensions balance the same pose all along, a move's path was checked)."""
        if self.state == EXECUTING:
            self._stop(HOLDING, message)

    def fault(self, message: str) -> None:
        if self.state == EXECUTING:
            self._stop(FAULT, message)

    # -- reporting ------------------------------------------------------------------------------
    def status(self) -> Status:
        step = self.steps[min(self.index, len(self.steps) - 1)] if self.steps else None
        seg = self.segment
        have = self.sim.configuration()
        planned = self._planned
        dp = dq = 0.0
        if seg is not None and self.tick_in_step > 0:
            j = self.tick_in_step - 1
            planned = dict(zip(seg.cables, seg.tensions[j], strict=False))
            position, rotation = self.measured_pose
            dp = float(np.linalg.norm(position - seg.positions[j]))
            dq = orientation_error(seg.rotations[j], rotation)
        elif step is not None:
            dp, dq = self._pose_errors(self.steps[max(self.completed - 1, 0)].pose)
        return Status(
            state=self.state,
            step_index=min(self.index, len(self.steps) - 1) if self.steps else -1,
            step_count=len(self.steps),
            steps_completed=self.completed,
            action=step.action if step else START,
            progress=0.0 if seg is None else self.tick_in_step / len(seg),
            message=self.message,
            configuration=have,
            tensions=tuple(self.sim.tensions(have)),
            planned_tensions=tuple(planned.get(c, 0.0) for c in have),
            position_error=dp,
            orientation_error=dq,
        )


def _describe(step: PlanStep) -> str:
    if step.cable is None:
        return f"{step.action} to {_fmt_pose(step.pose)}"
    return f"{step.action} {step.cable[0]}:{step.cable[1]}"


def _fmt_pose(pose: Pose) -> str:
    p, q = pose.position, pose.orientation
    return f"({p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}) m, q = ({q[0]:.4f}, {q[1]:.4f}, {q[2]:.4f}, {q[3]:.4f})"


@dataclass
class Cell:
    """The simulated cell as a node serves it: the winches and at most one execution at a time."""

    sim: WinchSimulation
    settings: ExecutionSettings
    dt: float  # control period [s]
    execution: PlanExecution | None = None
    idle_message: str = "idle: no plan received yet"
    fault_state: str | None = None  # the last injected fault, reported while no plan executes

    @property
    def running(self) -> PlanExecution | None:
        """The execution in progress, else None."""
        ex = self.execution
        return ex if ex is not None and ex.state == EXECUTING else None

    @property
    def busy(self) -> bool:
        return self.running is not None

    def execute(self, steps: Sequence[PlanStep]) -> PlanExecution:
        """Start executing ``steps``; raises InputError while another plan executes."""
        ex = self.running
        if ex is not None:
            raise InputError(
                "plan",
                f"another plan is executing (step {ex.index} of {len(ex.steps) - 1}); cancel it or wait until it ends",
            )
        self.execution = PlanExecution(self.sim, steps, self.settings, self.dt)
        self.fault_state = None
        return self.execution

    def tick(self) -> None:
        if self.execution is not None:
            self.execution.tick()
        if not self.busy and self.sim.equilibrium.held:
            self.sim.settle()  # kept while the winches are unchanged; a lost platform stays lost until commanded

    def inject(self, winch_id: int, fault: str) -> str:
        """Inject a fault; returns what the physics made of it."""
        winch = next((w for w in self.sim.winches if w.winch_id == winch_id), None)
        cable = None if winch is None else winch.connection
        eq = self.sim.inject(winch_id, fault)
        what = f"{fault} on winch {winch_id}" + (f" ({cable[0]}:{cable[1]})" if cable else "")
        if eq.held:
            p = eq.position
            msg = f"{what}: platform settled at ({p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}) m, {eq.status}"
        else:
            msg = f"{what}: {eq.status} platform: {eq.message}"
        running = self.running
        if running is not None and fault == CABLE_BREAK:  # the tension drop is detected: the cell stops
            running.fault(f"execution stopped: {msg}")
        self.fault_state = msg  # a jam goes unnoticed until its consequences trip a limit
        return msg

    def status(self) -> Status:
        if self.fault_state and not self.busy:
            return dataclasses.replace(self._idle_status(), state=FAULT, message=self.fault_state)
        if self.execution is None:
            return self._idle_status()
        return self.execution.status()

    def _idle_status(self) -> Status:
        have = self.sim.configuration()
        return Status(IDLE, -1, 0, 0, START, 0.0, self.idle_message, have, tuple(self.sim.tensions(have)), (), 0.0, 0.0)
