"""Reconfiguration scenarios from YAML (``config/scenarios.yaml``): C_init, C_fin, poses, m_max.

The whole file is validated against the robot (every scenario, not only the one asked for):
names are strings, cables are pairs of integer anchor ids, poses are finite, inside the frame box
and unit quaternions, ``max_cables`` an integer >= 1. Errors name the key path, value and file.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from . import configuration as cfg
from .errors import InputError
from .kinematics import Pose, unit_quaternion
from .robot import MAX_ANCHOR_ID, RobotModel
from .schema import Section, show
from .yamlfile import load_yaml

KEYS = ("description", "initial", "final", "initial_pose", "final_pose", "max_cables")


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    initial: cfg.Configuration
    final: cfg.Configuration
    initial_pose: Pose
    final_pose: Pose
    max_cables: int | None  # None: the robot's m_max


def _pose(robot: RobotModel, section: Section, key: str) -> Pose:
    pose = section.section(key, ("position", "orientation"), ("position",))
    position = pose.vector("position")
    robot.require_inside(position, pose.at("position"))
    orientation = pose.data.get("orientation")
    if orientation is not None:
        orientation = unit_quaternion(pose.vector("orientation", size=4), pose.at("orientation"))
    return Pose.of(position, orientation)


def _cables(robot: RobotModel, section: Section, key: str) -> cfg.Configuration:
    value, field = section.get(key), section.at(key)
    if not isinstance(value, list) or not value:
        raise InputError(field, f"expected a list of [frame anchor, platform anchor] pairs, got {show(value)}")
    cables = cfg.validate(robot, value, field)
    cfg.require_one_cable_per_frame_anchor(robot, cables, field)
    return cables


def scenario_from_dict(robot: RobotModel, name, data) -> Scenario:
    """One validated scenario; ``name`` is its key in the file."""
    if not isinstance(name, str):
        raise InputError(f"scenarios.{name}", f"scenario names must be strings, got {show(name)}")
    section = Section(data, f"scenarios.{name}", KEYS, ("initial", "final", "initial_pose", "final_pose"))
    m_max = None if data.get("max_cables") is None else section.integer("max_cables", low=1, high=MAX_ANCHOR_ID)
    return Scenario(
        name=name,
        description=section.string("description", ""),
        initial=_cables(robot, section, "initial"),
        final=_cables(robot, section, "final"),
        initial_pose=_pose(robot, section, "initial_pose"),
        final_pose=_pose(robot, section, "final_pose"),
        max_cables=m_max,
    )


def scenarios_from_dict(robot: RobotModel, data) -> dict[str, Scenario]:
    """Every scenario of a scenarios file's data ({scenarios: {name: {...}}})."""
    top = Section(data, "", ("scenarios",), ("scenarios",))
    scenarios = top.get("scenarios")
    if not isinstance(scenarios, dict) or not scenarios:
        raise InputError("scenarios", f"expected a non-empty mapping name -> scenario, got {show(scenarios)}")
    return {name: scenario_from_dict(robot, name, value) for name, value in scenarios.items()}


def load_scenario(robot: RobotModel, path: str | Path, name: str) -> Scenario:
    """Scenario ``name`` of a scenarios file, the whole file validated against ``robot``."""
    data = load_yaml(path, "--scenarios")
    try:
        scenarios = scenarios_from_dict(robot, data)
    except InputError as exc:
        raise InputError(exc.field, f"{exc.message} (in {path})") from None
    if name not in scenarios:
        raise InputError("--scenario", f"unknown scenario {name!r} (in {path}: {', '.join(sorted(scenarios))})")
    return scenarios[name]
