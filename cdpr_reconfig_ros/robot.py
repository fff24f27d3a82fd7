"""Robot model (anchor sets A and B of Eq. 5, mass, limits, cable properties) and its YAML loader.

Units: m, kg, N, Pa. Frame anchors are given in the global frame K0, platform anchors and the
centre of mass in the platform frame KP. Every value a user can set lives in the YAML file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .budget import MAX_BUDGET_S
from .choices import FORCE_METHODS, OBJECTIVES
from .errors import InputError
from .schema import Section, integer, show, vector
from .yamlfile import load_yaml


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
    budget_s: float = 8.0  # s: wall time of one planning call before it gives up (see .budget)
    budget_evaluations: int = 300_000  # criterion evaluations of one planning call (about 1.3 kB each are kept)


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

    def require_inside(self, position, field: str) -> None:
        """InputError naming ``field`` and the bound unless ``position`` [m] (3,) is finite and
        inside the frame box ``frame.bounds`` (which bounds every pose)."""
        p = np.asarray(position, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise InputError(field, f"expected a finite position x, y, z [m], got {p.tolist()}")
        for k, axis in enumerate("xyz"):
            if p[k] < self.bounds_min[k]:
                raise InputError(
                    field,
                    f"{axis} = {p[k]:g} m is below frame.bounds.min {axis} = "
                    f"{self.bounds_min[k]:g} m (poses lie inside the frame box)",
                )
            if p[k] > self.bounds_max[k]:
                raise InputError(
                    field,
                    f"{axis} = {p[k]:g} m is above frame.bounds.max {axis} = "
                    f"{self.bounds_max[k]:g} m (poses lie inside the frame box)",
                )


# Sanity ranges of the robot file: they keep every product of the criterion finite in float64.
MAX_COORDINATE = 1e4  # m: anchors, bounds, centre of mass
MAX_FORCE = 1e9  # N
MAX_ANCHOR_ID = 65535  # uint16 of CableConnection
MAX_TOLERANCE = 1e-3  # relative rank and eigenvalue tolerances lie in (0, 1e-3]
MAX_PATH_SAMPLES = 20_000  # poses along the frame box diagonal at planner.path_spacing (one batch)
MAX_GRID_POINTS = 1_000_000  # auto-pose lattice over the frame box (+ radius) at auto_pose_spacing
TOP_KEYS = ("name", "gravity", "frame", "platform", "cables", "criterion", "planner")
CABLE_KEYS = ("force_min", "force_max", "youngs_modulus", "diameter", "max_cables")
CRITERION_KEYS = ("force_method", "reference_tension", "rank_tolerance", "eigenvalue_tolerance")


def _anchors(value, path: str) -> tuple[tuple[int, ...], np.ndarray]:
    """Anchor mapping id -> [x, y, z] [m], sorted by id."""
    if not isinstance(value, dict) or not value:
        raise InputError(path, f"expected a non-empty mapping id -> [x, y, z], got {show(value)}")
    items = sorted((integer(key, f"{path}.{key}", 1, MAX_ANCHOR_ID), point) for key, point in value.items())
    ids = tuple(i for i, _ in items)
    points = np.array([vector(point, f"{path}.{i}", 3, MAX_COORDINATE) for i, point in items])
    return ids, points


def _bounds(frame: Section, anchors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The frame box [m]; default: the bounding box of the frame anchors."""
    if frame.data.get("bounds") is None:
        lo, hi, where = anchors.min(axis=0), anchors.max(axis=0), "frame.anchors (give frame.bounds)"
    else:
        box = frame.section("bounds", ("min", "max"), ("min", "max"))
        lo = np.array(box.vector("min", bound=MAX_COORDINATE))
        hi = np.array(box.vector("max", bound=MAX_COORDINATE))
        where = "frame.bounds"
    if np.any(lo >= hi):
        raise InputError(where, f"min must be < max in every axis, got min {lo.tolist()}, max {hi.tolist()}")
    return lo, hi


def _criterion_settings(crit: Section, f_min: float, f_max: float) -> CriterionSettings:
    ref = crit.data.get("reference_tension")
    ref = float("nan") if ref is None else crit.number("reference_tension", low=f_min, high=f_max)
    return CriterionSettings(
        force_method=crit.choice("force_method", FORCE_METHODS, "nearest-feasible"),
        reference_tension=ref,
        rank_tolerance=crit.number("rank_tolerance", 1e-9, 0.0, MAX_TOLERANCE, open_low=True),
        eigenvalue_tolerance=crit.number("eigenvalue_tolerance", 1e-9, 0.0, MAX_TOLERANCE, open_low=True),
    )


def robot_from_dict(data) -> RobotModel:
    """Build and validate a :class:`RobotModel`; raises :class:`InputError` naming the bad key and value."""
    top = Section(data, "", TOP_KEYS, ("frame", "platform", "cables"))
    frame = top.section("frame", ("anchors", "bounds"), ("anchors",))
    platform = top.section("platform", ("mass", "center_of_mass", "anchors"), ("mass", "anchors"))
    cables = top.section("cables", CABLE_KEYS, CABLE_KEYS)
    frame_ids, frame_anchors = _anchors(frame.get("anchors"), "frame.anchors")
    platform_ids, platform_anchors = _anchors(platform.get("anchors"), "platform.anchors")
    f_min = cables.number("force_min", low=0.0, high=MAX_FORCE)
    f_max = cables.number("force_max", low=0.0, high=MAX_FORCE, open_low=True)
    if f_min >= f_max:
        raise InputError("cables.force_min", f"must be < cables.force_max ({f_min:g} >= {f_max:g})")
    lo, hi = _bounds(frame, frame_anchors)
    return RobotModel(
        name=top.string("name", "robot"),
        frame_ids=frame_ids,
        frame_anchors=frame_anchors,
        platform_ids=platform_ids,
        platform_anchors=platform_anchors,
        mass=platform.number("mass", low=0.0, high=1e6, open_low=True),
        center_of_mass=np.array(platform.vector("center_of_mass", [0.0, 0.0, 0.0], bound=MAX_COORDINATE)),
        gravity=np.array(top.vector("gravity", [0.0, 0.0, -9.81], bound=1e3)),
        force_min=f_min,
        force_max=f_max,
        youngs_modulus=cables.number("youngs_modulus", low=0.0, high=1e13, open_low=True),
        diameter=cables.number("diameter", low=0.0, high=1.0, open_low=True),
        max_cables=cables.integer("max_cables", low=1, high=MAX_ANCHOR_ID),
        bounds_min=lo,
        bounds_max=hi,
        criterion=_criterion_settings(top.section("criterion", CRITERION_KEYS, optional=True), f_min, f_max),
        planner=_planner_settings(top.section("planner", PlannerSettings.__dataclass_fields__, optional=True), lo, hi),
    )


def _planner_settings(section: Section, lo: np.ndarray, hi: np.ndarray) -> PlannerSettings:
    d = PlannerSettings()
    length = float(np.linalg.norm(hi - lo))
    settings = PlannerSettings(
        objective=section.choice("objective", OBJECTIVES, d.objective),
        path_spacing=section.number("path_spacing", d.path_spacing, 0.0, length, open_low=True),
        one_cable_per_frame_anchor=section.flag("one_cable_per_frame_anchor", d.one_cable_per_frame_anchor),
        seed=section.integer("seed", d.seed, 0, 2**32 - 1),
        max_transition_candidates=section.integer("max_transition_candidates", d.max_transition_candidates, 1),
        max_transition_depth=section.integer("max_transition_depth", d.max_transition_depth, 0, 8),
        auto_pose_spacing=section.number("auto_pose_spacing", d.auto_pose_spacing, 0.0, length, open_low=True),
        auto_pose_radius=section.number("auto_pose_radius", d.auto_pose_radius, 0.0, length, open_low=True),
        auto_pose_candidates=section.integer("auto_pose_candidates", d.auto_pose_candidates, 1),
        auto_pose_keep=section.integer("auto_pose_keep", d.auto_pose_keep, 1),
        budget_s=section.number("budget_s", d.budget_s, 0.0, MAX_BUDGET_S, open_low=True),
        budget_evaluations=section.integer("budget_evaluations", d.budget_evaluations, 1),
    )
    samples = length / settings.path_spacing
    if samples > MAX_PATH_SAMPLES:
        raise InputError(
            "planner.path_spacing",
            f"{settings.path_spacing:g} m makes {samples:.3g} samples along the "
            f"frame box diagonal (at most {MAX_PATH_SAMPLES}); use >= "
            f"{length / MAX_PATH_SAMPLES:.3g} m",
        )
    reach = (hi - lo) + 2.0 * settings.auto_pose_radius
    points = float(np.prod(np.floor(reach / settings.auto_pose_spacing) + 1.0))
    if points > MAX_GRID_POINTS:
        raise InputError(
            "planner.auto_pose_spacing",
            f"{settings.auto_pose_spacing:g} m with auto_pose_radius {settings.auto_pose_radius:g} m "
            f"makes up to {points:.3g} candidate poses (at most {MAX_GRID_POINTS}); use a larger spacing",
        )
    return settings


def load_robot(path: str | Path) -> RobotModel:
    """Load and validate a robot YAML file (see ``config/copacabana.yaml``); InputError names the
    key path, the value and the file."""
    data = load_yaml(path, "--robot")
    try:
        return robot_from_dict(data)
    except InputError as exc:
        raise InputError(exc.field, f"{exc.message} (in {path})") from None
