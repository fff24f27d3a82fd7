"""A reconfiguration plan and its steps (the planner's answer; the routes it is expanded from
are in :mod:`.routes`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import configuration as cfg
from ..kinematics import Pose
from ..vocabulary import Action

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


def same_pose(a: Pose, b: Pose) -> bool:
    return np.allclose(a.position, b.position, atol=SAME_POSE) and np.allclose(
        a.orientation, b.orientation, atol=SAME_POSE
    )


def step_counts(steps) -> tuple[int, int]:
    """(cable steps, moves) of a plan's steps."""
    return sum(s.action in (ATTACH, DETACH) for s in steps), sum(s.action == MOVE for s in steps)
