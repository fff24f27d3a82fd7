"""A reconfiguration plan: its steps, and the route (legs) the planner expands into them.

A route alternates *reconfigurations* at a pose (a :class:`.sequence.StepSequence`) and *moves*
in a fixed configuration along a straight path (a :class:`.motion.PathCheck`); :func:`steps_of`
expands it into :class:`PlanStep` s, each with the criterion values for which it was checked.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from . import configuration as cfg
from .kinematics import Pose
from .vocabulary import Action, Classification

if TYPE_CHECKING:  # types only: the search modules use the action labels
    from .motion import PathCheck
    from .sequence import StateInfo, StepSequence

START, ATTACH, DETACH, MOVE = (a.label for a in (Action.START, Action.ATTACH, Action.DETACH, Action.MOVE))
SAME_POSE = 1e-9  # m / quaternion component


@dataclass(frozen=True)
class PlanStep:
    """One step; ``configuration`` is the set after the step (canonical order) at ``pose``."""

    action: str
    cable: cfg.Cable | None
    pose: Pose
    configuration: cfg.Configuration
    tensions: tuple[float, ...]  # N, order of ``configuration``; the ones that were checked
    classification: str
    min_eigenvalue: float
    tension_margin: float  # N
    path_samples: int = 0  # moves: poses checked along the straight path (<= path_spacing apart)

    def cable_pair(self) -> cfg.Cable:
        """The cable this attach or detach step moves, as a tuple; ValueError for a step without one."""
        if self.cable is None:
            raise ValueError(f"a {self.action} step has no cable")
        a, b = self.cable
        return a, b

    def to_dict(self) -> dict:
        return {
            "action": self.action,
            "cable": None if self.cable is None else list(self.cable),
            "position": list(self.pose.position),
            "orientation": list(self.pose.orientation),
            "configuration": [list(c) for c in self.configuration],
            "tensions": list(self.tensions),
            "classification": self.classification,
            "min_eigenvalue": self.min_eigenvalue,
            "tension_margin": self.tension_margin,
            "path_checked": self.action == MOVE,
            "path_samples": self.path_samples,
        }


@dataclass(frozen=True)
class Plan:
    success: bool
    message: str
    max_cables: int
    initial: cfg.Configuration
    final: cfg.Configuration
    initial_pose: Pose
    final_pose: Pose
    objective: str
    auto_pose: bool
    transitions: tuple[cfg.Configuration, ...] = ()
    steps: tuple[PlanStep, ...] = ()
    bottleneck: float | None = None  # weakest margin of the plan (objective's unit)
    states_explored: int = 0
    planning_time_s: float = 0.0

    def to_dict(self) -> dict:
        """The JSON object of ``cdpr-reconfig plan`` (docs/contract.md)."""
        return {
            "success": self.success,
            "message": self.message,
            "max_cables": self.max_cables,
            "initial": [list(c) for c in self.initial],
            "final": [list(c) for c in self.final],
            "initial_position": list(self.initial_pose.position),
            "final_position": list(self.final_pose.position),
            "objective": self.objective,
            "auto_pose": self.auto_pose,
            "transitions": [[list(c) for c in t] for t in self.transitions],
            "bottleneck": self.bottleneck,
            "states_explored": self.states_explored,
            "planning_time_s": self.planning_time_s,
            "steps": [s.to_dict() for s in self.steps],
        }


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


def same_pose(a: Pose, b: Pose) -> bool:
    return np.allclose(a.position, b.position, atol=SAME_POSE) and np.allclose(
        a.orientation, b.orientation, atol=SAME_POSE
    )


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


def step_counts(steps) -> tuple[int, int]:
    """(cable steps, moves) of a plan's steps."""
    return sum(s.action in (ATTACH, DETACH) for s in steps), sum(s.action == MOVE for s in steps)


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
