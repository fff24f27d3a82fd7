"""What the review report says about a run: where each plan step ended as measured, the step
table, and a one-line verdict on the execution (or why there is none)."""

from __future__ import annotations

from dataclasses import dataclass

from .. import configuration as cfg
from ..robot import RobotModel
from .run import PLAN_TOPIC, STATUS_TOPIC, RecordedPlan, RecordedRun, StatusSample

OK, WARNING, PROBLEM = "ok", "warning", "problem"  # severity of the verdict


@dataclass(frozen=True)
class StepEnd:
    """The first status reporting a step finished: the step's end as measured."""

    index: int  # plan step index
    time: float  # s since the bag's first message
    configuration: cfg.Configuration
    tensions: tuple[float, ...]  # measured [N], order of ``configuration``


@dataclass(frozen=True)
class StepRow:
    """One row of the step table."""

    index: int
    action: str
    cable: cfg.Cable | None
    cables: int  # number of cables attached after the step
    min_tension: float  # N, planned
    tension_margin: float | None  # N: smallest distance of a planned tension to f_min/f_max (None: no robot)
    min_eigenvalue: float  # N/m, N*m/rad
    classification: str
    end_time: float | None  # s; None when the step was not reported finished
    tension_difference: float | None  # N: largest |measured - planned| at the step's end (None: not measured)
    configuration_matches: bool | None  # the measured cable set is the planned one (None: not measured)


@dataclass(frozen=True)
class Verdict:
    severity: str  # ok | warning | problem
    text: str


def _plan_statuses(plan: RecordedPlan, statuses) -> list[StatusSample]:
    return [s for s in statuses if s.step_count == len(plan.steps)]


def step_ends(plan: RecordedPlan, statuses) -> dict[int, StepEnd]:
    """Step index -> its end, from the first status with each new ``steps_completed`` (a later
    execution of the same plan replaces an earlier one's)."""
    ends: dict[int, StepEnd] = {}
    done = 0
    for s in _plan_statuses(plan, statuses):
        if s.steps_completed < done:
            ends, done = {}, 0
        if s.steps_completed > done:
            k = s.steps_completed - 1
            ends[k] = StepEnd(k, s.time, s.configuration, s.tensions)
            done = s.steps_completed
    return ends


def tension_margin(robot: RobotModel, tensions) -> float:
    """Smallest distance [N] of a tension to f_min or f_max (negative: a limit is violated)."""
    return min(min(f - robot.force_min, robot.force_max - f) for f in tensions)


def step_rows(run: RecordedRun) -> list[StepRow]:
    """One row per plan step ([] without a plan)."""
    if run.plan is None:
        return []
    ends = step_ends(run.plan, run.statuses)
    rows = []
    for i, step in enumerate(run.plan.steps):
        end = ends.get(i)
        diff = matches = None
        if end is not None:
            measured = dict(zip(end.configuration, end.tensions, strict=False))
            matches = cfg.as_set(end.configuration) == cfg.as_set(step.configuration)
            diff = max(
                (abs(measured.get(c, 0.0) - f) for c, f in zip(step.configuration, step.tensions, strict=False)),
                default=0.0,
            )
        rows.append(
            StepRow(
                i,
                step.action,
                step.cable,
                len(step.configuration),
                min(step.tensions, default=0.0),
                None if run.robot is None else tension_margin(run.robot, step.tensions),
                step.min_eigenvalue,
                step.classification,
                None if end is None else end.time,
                diff,
                matches,
            )
        )
    return rows


def verdict(run: RecordedRun) -> Verdict:
    """What happened, for the top of the page."""
    plan = run.plan
    if plan is None:
        return Verdict(
            PROBLEM,
            f"No reconfiguration plan in this bag (nothing on {PLAN_TOPIC}): there are no "
            "step views and no step table; the recorded winch tensions and poses are shown.",
        )
    if not plan.success:
        return Verdict(PROBLEM, f"The planner found no plan: {plan.message}")
    n = len(plan.steps) - 1
    statuses = _plan_statuses(plan, run.statuses)
    if not statuses:
        return Verdict(
            WARNING, f"The plan ({n} steps after start) was not executed in this recording (no {STATUS_TOPIC} for it)."
        )
    refused = next((s for s in statuses if s.state == "refused"), None)
    last = refused or statuses[-1]
    done = max(last.steps_completed - 1, 0)
    final = run.statuses[-1]
    if refused is None and final.state == "fault" and final.time >= last.time:
        last = final  # a fault ends the execution; the cell then reports it without the plan
    if last.state == "refused":
        return Verdict(PROBLEM, f"Execution REFUSED after {done} of {n} steps: {last.message}")
    if last.state == "done":
        return Verdict(OK, f"Executed to the end: {done} of {n} steps. {last.message}")
    if last.state == "executing":
        return Verdict(WARNING, f"The recording ended during the execution, after {done} of {n} steps.")
    return Verdict(PROBLEM, f"Execution stopped ({last.state}) after {done} of {n} steps: {last.message}")
