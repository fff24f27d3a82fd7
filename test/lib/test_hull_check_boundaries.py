"""The hull check's rules that flag a workspace hull, each at its boundary (no ROS).

* Flat (measure zero): a hull whose mean thickness volume / area is at most the boundary
  tolerance. The C_init hull (depth 1) is 0.4516 m thick: with exactly that as its tolerance it is
  flat (volume == tolerance * area holds exactly in floating point), one ulp less and it is not.
* Not star-shaped from the start point: a ray with one failing sample between the start and its
  vertex. C_init rolled 13.10 deg has none; at 13.11 deg two rays (to the box, 2.61 m) cross a gap
  in the workspace at one of their 9 samples. On an analytic ball (criterion replaced) a gap at
  one ray's half-way sample is one such ray; the same gap between two samples is none.
* Inside samples failing deeper than the tolerance (the boundary curves between directions): C_init
  rolled 10 deg at depth 2 has one sample failing 41 um below the hull, inside its 1 mm tolerance.
  With the tolerance at exactly that depth the hull passes, one ulp less and it is flagged.
"""

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest
import trimesh
from hull_cases import radial_workspace, unit
from physics_cases import C_INIT

from cdpr_reconfig_ros.stability import hull_check
from cdpr_reconfig_ros.stability.hull_check import INSIDE_SAMPLES, check_hull
from cdpr_reconfig_ros.stability.workspace import compute_workspace


def roll(degrees: float) -> tuple:
    half = math.radians(degrees) / 2
    return (math.sin(half), 0.0, 0.0, math.cos(half))


def with_tolerance(ws, tolerance: float):
    return dataclasses.replace(ws, tolerance=tolerance)


# -- flat ----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def c_init_hull(robot):
    return compute_workspace(robot, C_INIT, depth=1)


def test_a_hull_as_thin_as_its_tolerance_is_flat(robot, c_init_hull):
    ws = c_init_hull
    thickness = ws.volume / ws.area
    assert thickness * ws.area == ws.volume and 0.45 < thickness < 0.46
    hc = check_hull(robot, with_tolerance(ws, thickness))
    assert hc.measure_zero and (hc.inside_samples, hc.face_samples) == (0, 0)
    assert hc.warning == (
        f"the criterion holds only on a set of measure zero for this configuration: the hull is flat "
        f"(volume {ws.volume:.3g} m^3), 0 of 42 rays left the workspace within the {thickness:g} m "
        f"tolerance of the start point"
    )


def test_a_hull_one_ulp_thicker_than_its_tolerance_is_not_flat(robot, c_init_hull):
    ws = c_init_hull
    tolerance = math.nextafter(ws.volume / ws.area, 0.0)
    hc = check_hull(robot, with_tolerance(ws, tolerance))
    assert not hc.measure_zero and hc.inside_samples == INSIDE_SAMPLES and hc.warning is None
    assert hc.inside_failing == 0 and hc.rays_not_star_shaped == 0


# -- not star-shaped -------------------------------------------------------------------------------
@pytest.mark.parametrize(("degrees", "rays"), [(13.10, 0), (13.11, 2)])
def test_the_workspace_stops_being_star_shaped_as_the_platform_rolls(robot, degrees, rays):
    ws = compute_workspace(robot, C_INIT, roll(degrees), depth=3)
    hc = check_hull(robot, ws)
    assert hc.rays_not_star_shaped == rays and not hc.measure_zero
    if rays == 0:
        assert hc.warning is None and hc.inside_failing == 0
        return
    assert hc.warning == (
        f"the workspace is not star-shaped from the start point (2 of 642 rays leave and re-enter it); "
        f"{hc.inside_failing} of {INSIDE_SAMPLES} points sampled inside the hull fail the criterion, up to "
        f"{hc.worst_depth:.3g} m deep: the hull may hold poses outside the workspace"
    )
    gaps = ws.hit_box & (ws.distances > 2.6)  # the two rays that run through the gap to the box
    assert int(gaps.sum()) == 2


def analytic_check(monkeypatch, ws, holds):
    """check_hull with the criterion replaced by ``holds(points)`` (N,) bool."""

    def evaluate(robot, cables, points, orientation=None):
        ok = holds(np.asarray(points, dtype=float))
        return SimpleNamespace(stable=ok, minimal_stable=ok)

    monkeypatch.setattr(hull_check, "evaluate_poses", evaluate)
    return check_hull(None, ws)


@pytest.mark.parametrize(("fraction", "rays"), [(0.5, 1), (0.55, 0)], ids=["on a sample", "between samples"])
def test_one_failing_sample_on_one_ray_makes_the_hull_not_star_shaped(monkeypatch, fraction, rays):
    """A ball of 642 rays of 1 m (9 samples per ray, at 10 % to 90 %); the criterion fails only
    within 1 um of one point on ray 100."""
    sphere = trimesh.creation.icosphere(subdivisions=3)
    ws = radial_workspace(unit(sphere.vertices), sphere.faces, np.ones(len(sphere.vertices)))
    gap = ws.start + fraction * ws.directions[100]

    def holds(points):
        r = np.linalg.norm(points - ws.start, axis=1)
        return (r <= 1.0 + 1e-9) & (np.linalg.norm(points - gap, axis=1) > 1e-6)

    hc = analytic_check(monkeypatch, ws, holds)
    assert hc.rays_not_star_shaped == rays and hc.inside_failing == 0 and hc.face_failing == 0
    if rays:
        assert hc.warning == (
            "the workspace is not star-shaped from the start point (1 of 642 rays leave and re-enter it); "
            "0 of 2000 points sampled inside the hull fail the criterion, up to 0 m deep: "
            "the hull may hold poses outside the workspace"
        )
    else:
        assert hc.warning is None


# -- inside samples deeper than the tolerance -----------------------------------------------------------
@pytest.fixture(scope="module")
def rolled_hull(robot):
    """C_init rolled 10 deg, depth 2, and its check at the workspace's own 1 mm tolerance."""
    ws = compute_workspace(robot, C_INIT, roll(10.0), depth=2)
    return ws, check_hull(robot, ws)


def test_a_sample_failing_within_the_tolerance_below_the_hull_passes(robot, rolled_hull):
    ws, hc = rolled_hull
    assert ws.tolerance == 1e-3 and hc.rays_not_star_shaped == 0
    assert hc.inside_failing == 1 and 4e-5 < hc.worst_depth < 4.2e-5
    assert hc.warning is None
    at = check_hull(robot, with_tolerance(ws, hc.worst_depth))
    assert at.worst_depth == hc.worst_depth and at.warning is None  # exactly as deep as tolerated


def test_a_sample_failing_one_ulp_deeper_than_the_tolerance_is_flagged(robot, rolled_hull):
    ws, hc = rolled_hull
    tolerance = math.nextafter(hc.worst_depth, 0.0)
    flagged = check_hull(robot, with_tolerance(ws, tolerance))
    assert flagged.worst_depth == hc.worst_depth and not flagged.measure_zero
    assert flagged.warning == (
        f"1 of {INSIDE_SAMPLES} points sampled inside the hull fail the criterion, up to {hc.worst_depth:.3g} m deep, "
        f"more than the {tolerance:g} m tolerance: the boundary curves between neighbouring directions "
        f"(a larger depth resolves it)"
    )
