"""The route (legs) the planner finds and expands into a plan's steps.

A route alternates *reconfigurations* at a pose (a :class:`.sequence.StepSequence`) and *moves*
in a fixed configuration along a straight path (a :class:`.motion.PathCheck`); :func:`steps_of`
expands it into :class:`.plans.PlanStep` s, each with the criterion values for which it was checked.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .. import configuration as cfg
from ..kinematics import Pose
from ..vocabulary import Classification
from .motion import PathCheck
from .plans import ATTACH, DETACH, MOVE, START, PlanStep, same_pose
from .sequence import StateInfo, StepSequence


@dataclass(frozen=True)
class Reconfigure:
    """A leg of a route: the cable steps of ``sequence`` at ``pose``."""

    pose: Pose
    sequence: StepSequence


@dataclass(frozen=True)
class Move:
    """A leg of a route: ``cables`` along the straight path start -> end, checked as ``path``."""

    cables: cfg.Configuration
    start: Pose
    end: Pose
    path: PathCheck


@dataclass
class Route:
    """Legs (:class:`Reconfigure`, :class:`Move`), their weakest margin and the transition sets."""

    legs: list
    score: float
    transitions: list = field(default_factory=list)


def state_step(action: str, cable: cfg.Cable | None, pose: Pose, info: StateInfo) -> PlanStep:
    """The step into the set of ``info`` at ``pose``."""
    return PlanStep(
        action, cable, pose, info.cables, info.tensions, info.classification, info.min_eigenvalue, info.tension_margin
    )


def move_step(move: Move) -> PlanStep:
    """The step of a move, with the criterion at its end pose (the path's last sample)."""
    b = move.path.batch
    return PlanStep(
        MOVE,
        None,
        move.end,
        move.cables,
        tuple(float(x) for x in b.tensions[-1]),
        Classification(int(b.code[-1])).label,
        float(b.min_eigenvalue[-1]),
        float(b.tension_margin[-1]),
        move.path.samples,
    )


def steps_of(start: StateInfo, initial_pose: Pose, legs: list) -> list[PlanStep]:
    """Expand a route's legs into steps after START (the set of ``start`` at ``initial_pose``);
    a move that does not leave its pose is no step."""
    steps = [state_step(START, None, initial_pose, start)]
    for leg in legs:
        if isinstance(leg, Move):
            if not same_pose(leg.start, leg.end):
                steps.append(move_step(leg))
            continue
        states = leg.sequence.states
        for before, after in zip(states, states[1:], strict=False):
            added, removed = set(after.cables) - set(before.cables), set(before.cables) - set(after.cables)
            action, (cable,) = (ATTACH, added) if added else (DETACH, removed)
            steps.append(state_step(action, cable, leg.pose, after))
    return steps
