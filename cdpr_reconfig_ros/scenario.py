"""Reconfiguration scenarios from YAML (``config/scenarios.yaml``): C_init, C_fin, poses, m_max."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml

from . import configuration as cfg
from .errors import InputError
from .kinematics import Pose
from .robot import RobotModel

KEYS = {"description", "initial", "final", "initial_pose", "final_pose", "max_cables"}


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    initial: cfg.Configuration
    final: cfg.Configuration
    initial_pose: Pose
    final_pose: Pose
    max_cables: int | None  # None: the robot's m_max


def _pose(value, field: str) -> Pose:
    if not isinstance(value, dict) or "position" not in value:
        raise InputError(field, "expected {position: [x, y, z], orientation: [x, y, z, w]}")
    unknown = sorted(set(value) - {"position", "orientation"})
    if unknown:
        raise InputError(f"{field}.{unknown[0]}", "unknown key (allowed: orientation, position)")
    position = value["position"]
    if not (isinstance(position, list) and len(position) == 3 and all(isinstance(x, (int, float)) for x in position)):
        raise InputError(f"{field}.position", f"expected [x, y, z] in m, got {position!r}")
    orientation = value.get("orientation")
    if orientation is not None and not (isinstance(orientation, list) and len(orientation) == 4):
        raise InputError(f"{field}.orientation", f"expected [x, y, z, w], got {orientation!r}")
    try:
        return Pose.of(position, orientation)
    except InputError as exc:
        raise InputError(f"{field}.orientation", exc.message) from None


def _cables(robot: RobotModel, value, field: str) -> cfg.Configuration:
    if not isinstance(value, list) or not all(isinstance(c, list) and len(c) == 2 for c in value):
        raise InputError(field, f"expected a list of [frame anchor, platform anchor] pairs, got {value!r}")
    return cfg.validate(robot, [tuple(c) for c in value], field)


def scenario_from_dict(robot: RobotModel, name: str, data) -> Scenario:
    path = f"scenarios.{name}"
    if not isinstance(data, dict):
        raise InputError(path, "expected a mapping")
    unknown = sorted(set(data) - KEYS)
    if unknown:
        raise InputError(f"{path}.{unknown[0]}", f"unknown key (allowed: {', '.join(sorted(KEYS))})")
    for key in ("initial", "final", "initial_pose", "final_pose"):
        if key not in data:
            raise InputError(f"{path}.{key}", "missing")
    m_max = data.get("max_cables")
    if m_max is not None and (isinstance(m_max, bool) or not isinstance(m_max, int) or m_max < 1):
        raise InputError(f"{path}.max_cables", f"must be an integer >= 1, got {m_max!r}")
    return Scenario(
        name=name,
        description=str(data.get("description", "")),
        initial=_cables(robot, data["initial"], f"{path}.initial"),
        final=_cables(robot, data["final"], f"{path}.final"),
        initial_pose=_pose(data["initial_pose"], f"{path}.initial_pose"),
        final_pose=_pose(data["final_pose"], f"{path}.final_pose"),
        max_cables=m_max,
    )


def load_scenario(robot: RobotModel, path: str | Path, name: str) -> Scenario:
    """Scenario ``name`` of a scenarios file, validated against ``robot``."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise InputError("--scenarios", f"cannot read {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise InputError("--scenarios", f"{path} is not valid YAML: {exc}") from None
    scenarios = data.get("scenarios") if isinstance(data, dict) else None
    if not isinstance(scenarios, dict):
        raise InputError("--scenarios", f"{path} has no 'scenarios' mapping")
    if name not in scenarios:
        raise InputError("--scenario", f"unknown scenario {name!r} (in {path}: {', '.join(sorted(scenarios))})")
    return scenario_from_dict(robot, name, scenarios[name])
