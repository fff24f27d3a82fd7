"""Robot model (anchor sets A and B of Eq. 5, mass, limits, cable properties) and its YAML loader.

Units: m, kg, N, Pa. Frame anchors are given in the global frame K0, platform anchors and the
centre of mass in the platform frame KP. Every value a user can set lives in the YAML file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from .errors import InputError

FORCE_METHODS = ("nearest-feasible", "closed-form")
OBJECTIVES = ("any", "tension-margin", "eigenvalue-margin")


@dataclass(frozen=True)
class CriterionSettings:
    """Numerical settings of the criterion (Eqs. 10, 13-17)."""

    force_method: str = "nearest-feasible"
    reference_tension: float = float("nan")  # N; NaN means (f_min + f_max) / 2
    rank_tolerance: float = 1e-9  # relative to the largest singular value
    eigenvalue_tolerance: float = 1e-9  # relative to the largest |eigenvalue|
    exact: bool = False  # the reference path: SVD ranks for every system (tests, benchmarks; not in YAML)


@dataclass(frozen=True)
class PlannerSettings:
    """Settings of the reconfiguration planner (Sec. 4)."""

    objective: str = "tension-margin"  # "any" (first sequence found) or the margin to maximise
    path_spacing: float = 0.01  # m: moves are checked at poses at most this far apart
    one_cable_per_frame_anchor: bool = True  # every state, not only C_tra (Sec. 4.2.1)
    seed: int = 0  # tie-breaking of Eq. (26)
    max_transition_candidates: int = 16  # tie-break variants of C_tra tried
    max_transition_depth: int = 2  # recursive path splits with further transition configurations
    auto_pose_spacing: float = 0.1  # m: candidate reconfiguration poses around the straight path
    auto_pose_radius: float = 0.3  # m: how far from the straight path candidates reach
    auto_pose_candidates: int = 16  # grid poses tried per reconfiguration pose, best ranked first
    auto_pose_keep: int = 3  # poses with a sequence kept per reconfiguration pose (pairs are combined)


@dataclass(frozen=True)
class RobotModel:
    """A CDPR with all possible attachment points (Eq. 5).

    ``frame_anchors[i]`` is the position [m] in K0 of frame anchor ``frame_ids[i]``;
    ``platform_anchors[j]`` the position [m] in KP of platform anchor ``platform_ids[j]``.
    """

    name: str
    frame_ids: tuple[int, ...]
    frame_anchors: np.ndarray  # (j_a, 3) m, K0
    platform_ids: tuple[int, ...]
    platform_anchors: np.ndarray  # (j_b, 3) m, KP
    mass: float  # kg
    center_of_mass: np.ndarray  # (3,) m, KP
    gravity: np.ndarray  # (3,) m/s^2, K0
    force_min: float  # N
    force_max: float  # N
    youngs_modulus: float  # Pa
    diameter: float  # m
    max_cables: int  # m_max
    bounds_min: np.ndarray  # (3,) m, K0: box bounding every pose
    bounds_max: np.ndarray  # (3,) m
    criterion: CriterionSettings
    planner: PlannerSettings

    @property
    def cable_area(self) -> float:
        """Cross-section A = pi d^2 / 4 [m^2]."""
        return math.pi * self.diameter**2 / 4.0

    @property
    def axial_stiffness(self) -> float:
        """E*A [N]; a cable of length l has k = E*A/l [N/m]."""
        return self.youngs_modulus * self.cable_area

    @property
    def reference_tension(self) -> float:
        """Reference tension f_ref [N] of the force distribution."""
        ref = self.criterion.reference_tension
        return 0.5 * (self.force_min + self.force_max) if math.isnan(ref) else ref

    def gravity_wrench(self) -> np.ndarray:
        """Gravity force m_p*g [N] in K0 (its moment depends on the orientation)."""
        return self.mass * self.gravity

    def frame_index(self, anchor_id: int) -> int:
        return self.frame_ids.index(anchor_id)

    def platform_index(self, anchor_id: int) -> int:
        return self.platform_ids.index(anchor_id)

    def frame_anchor(self, anchor_id: int) -> np.ndarray:
        return self.frame_anchors[self.frame_index(anchor_id)]


def _vector(value, field: str, size: int = 3) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(field, f"expected {size} numbers, got {value!r}") from None
    if arr.shape != (size,):
        raise InputError(field, f"expected {size} numbers, got {value!r}")
    if not np.all(np.isfinite(arr)):
        raise InputError(field, f"must be finite, got {value!r}")
    return arr


def _number(value, field: str, positive: bool = False, nonnegative: bool = False) -> float:
    if isinstance(value, str):  # YAML 1.1 reads 9.0e10 (no sign in the exponent) as a string
        try:
            value = float(value)
        except ValueError:
            raise InputError(field, f"expected a number, got {value!r}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(field, f"expected a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise InputError(field, f"must be finite, got {value!r}")
    if positive and x <= 0.0:
        raise InputError(field, f"must be > 0, got {value!r}")
    if nonnegative and x < 0.0:
        raise InputError(field, f"must be >= 0, got {value!r}")
    return x


def _require(mapping, key: str, path: str):
    if not isinstance(mapping, dict):
        raise InputError(path, "expected a mapping")
    if key not in mapping:
        raise InputError(f"{path}.{key}" if path else key, "missing")
    return mapping[key]


def _check_keys(mapping: dict, allowed: set[str], path: str) -> None:
    unknown = sorted(set(mapping) - allowed)
    if unknown:
        where = f"{path}.{unknown[0]}" if path else unknown[0]
        raise InputError(where, f"unknown key (allowed: {', '.join(sorted(allowed))})")


def _anchors(mapping, path: str) -> tuple[tuple[int, ...], np.ndarray]:
    if not isinstance(mapping, dict) or not mapping:
        raise InputError(path, "expected a non-empty mapping id -> [x, y, z]")
    ids, points = [], []
    for key, value in mapping.items():
        if isinstance(key, bool) or not isinstance(key, int) or key < 1:
            raise InputError(f"{path}.{key}", "anchor ids must be integers >= 1")
        ids.append(key)
        points.append(_vector(value, f"{path}.{key}"))
    order = np.argsort(ids)
    return tuple(int(ids[i]) for i in order), np.array([points[i] for i in order])


def robot_from_dict(data: dict) -> RobotModel:
    """Build and validate a :class:`RobotModel`; raises :class:`InputError` naming the bad key."""
    if not isinstance(data, dict):
        raise InputError("robot", "expected a mapping at the top level")
    _check_keys(data, {"name", "gravity", "frame", "platform", "cables", "criterion", "planner"}, "")
    frame = _require(data, "frame", "")
    _check_keys(frame, {"anchors", "bounds"}, "frame")
    platform = _require(data, "platform", "")
    _check_keys(platform, {"mass", "center_of_mass", "anchors"}, "platform")
    cables = _require(data, "cables", "")
    _check_keys(cables, {"force_min", "force_max", "youngs_modulus", "diameter", "max_cables"}, "cables")

    frame_ids, frame_anchors = _anchors(_require(frame, "anchors", "frame"), "frame.anchors")
    platform_ids, platform_anchors = _anchors(_require(platform, "anchors", "platform"), "platform.anchors")
    mass = _number(_require(platform, "mass", "platform"), "platform.mass", positive=True)
    com = _vector(platform.get("center_of_mass", [0.0, 0.0, 0.0]), "platform.center_of_mass")
    gravity = _vector(data.get("gravity", [0.0, 0.0, -9.81]), "gravity")

    f_min = _number(_require(cables, "force_min", "cables"), "cables.force_min", nonnegative=True)
    f_max = _number(_require(cables, "force_max", "cables"), "cables.force_max", positive=True)
    if f_min >= f_max:
        raise InputError("cables.force_min", f"must be < cables.force_max ({f_min} >= {f_max})")
    modulus = _number(_require(cables, "youngs_modulus", "cables"), "cables.youngs_modulus", positive=True)
    diameter = _number(_require(cables, "diameter", "cables"), "cables.diameter", positive=True)
    m_max = _require(cables, "max_cables", "cables")
    if isinstance(m_max, bool) or not isinstance(m_max, int) or m_max < 1:
        raise InputError("cables.max_cables", f"must be an integer >= 1, got {m_max!r}")

    bounds = frame.get("bounds")
    if bounds is None:
        lo, hi = frame_anchors.min(axis=0), frame_anchors.max(axis=0)
    else:
        _check_keys(bounds, {"min", "max"}, "frame.bounds")
        lo = _vector(_require(bounds, "min", "frame.bounds"), "frame.bounds.min")
        hi = _vector(_require(bounds, "max", "frame.bounds"), "frame.bounds.max")
    if np.any(lo >= hi):
        raise InputError("frame.bounds", f"min must be < max in every axis ({lo} vs {hi})")

    crit = data.get("criterion") or {}
    _check_keys(crit, {"force_method", "reference_tension", "rank_tolerance", "eigenvalue_tolerance"}, "criterion")
    method = crit.get("force_method", "nearest-feasible")
    if method not in FORCE_METHODS:
        raise InputError("criterion.force_method", f"must be one of {', '.join(FORCE_METHODS)}, got {method!r}")
    ref = crit.get("reference_tension")
    ref = float("nan") if ref is None else _number(ref, "criterion.reference_tension")
    if not math.isnan(ref) and not f_min <= ref <= f_max:
        raise InputError("criterion.reference_tension", f"must lie in [force_min, force_max], got {ref}")
    settings = CriterionSettings(
        force_method=method,
        reference_tension=ref,
        rank_tolerance=_number(crit.get("rank_tolerance", 1e-9), "criterion.rank_tolerance", positive=True),
        eigenvalue_tolerance=_number(
            crit.get("eigenvalue_tolerance", 1e-9), "criterion.eigenvalue_tolerance", positive=True
        ),
    )
    planner = _planner_settings(data.get("planner") or {})
    name = data.get("name", "robot")
    if not isinstance(name, str):
        raise InputError("name", f"expected a string, got {name!r}")
    return RobotModel(
        name=name,
        frame_ids=frame_ids,
        frame_anchors=frame_anchors,
        platform_ids=platform_ids,
        platform_anchors=platform_anchors,
        mass=mass,
        center_of_mass=com,
        gravity=gravity,
        force_min=f_min,
        force_max=f_max,
        youngs_modulus=modulus,
        diameter=diameter,
        max_cables=m_max,
        bounds_min=lo,
        bounds_max=hi,
        criterion=settings,
        planner=planner,
    )


def _planner_settings(section: dict) -> PlannerSettings:
    defaults = PlannerSettings()
    _check_keys(section, set(PlannerSettings.__dataclass_fields__), "planner")
    objective = section.get("objective", defaults.objective)
    if objective not in OBJECTIVES:
        raise InputError("planner.objective", f"must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    flag = section.get("one_cable_per_frame_anchor", defaults.one_cable_per_frame_anchor)
    if not isinstance(flag, bool):
        raise InputError("planner.one_cable_per_frame_anchor", f"expected true or false, got {flag!r}")
    ints = {}
    minimum = {"seed": 0, "max_transition_candidates": 1, "max_transition_depth": 0, "auto_pose_candidates": 1,
               "auto_pose_keep": 1}
    for key, low in minimum.items():
        value = section.get(key, getattr(defaults, key))
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise InputError(f"planner.{key}", f"must be an integer >= {low}, got {value!r}")
        ints[key] = value
    floats = {
        key: _number(section.get(key, getattr(defaults, key)), f"planner.{key}", positive=True)
        for key in ("path_spacing", "auto_pose_spacing", "auto_pose_radius")
    }
    return PlannerSettings(objective=objective, one_cable_per_frame_anchor=flag, **ints, **floats)


def load_robot(path: str | Path) -> RobotModel:
    """Load a robot YAML file (see ``config/copacabana.yaml``)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError("--robot", f"cannot read {path}: {exc.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise InputError("--robot", f"{path} is not valid YAML: {exc}") from None
    try:
        return robot_from_dict(data)
    except InputError as exc:
        raise InputError(exc.field, f"{exc.message} (in {path})") from None
