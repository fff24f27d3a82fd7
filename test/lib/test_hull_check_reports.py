"""What the hull check reports (no ROS): every field of a flat, a star-shaped and a non-star-shaped
hull, the warnings built from those fields, and the same samples for the same seed."""

import dataclasses
from types import SimpleNamespace

import numpy as np
import trimesh
from hull_cases import radial_workspace, unit
from physics_cases import C_INIT

from cdpr_reconfig_ros.stability import hull_check
from cdpr_reconfig_ros.stability.hull_check import FACE_SAMPLES, INSIDE_SAMPLES, check_hull
from cdpr_reconfig_ros.stability.workspace import compute_workspace

TOP_ONLY = ((9, 1), (11, 2), (13, 3), (15, 4))
ROLL_30 = (np.sin(np.pi / 12), 0.0, 0.0, np.cos(np.pi / 12))
FIELDS = ("inside_samples", "inside_failing", "worst_depth", "face_samples", "face_failing")


def test_a_flat_hull_samples_nothing_and_says_how_many_rays_stayed_at_the_start(robot):
    ws = compute_workspace(robot, TOP_ONLY, depth=1)
    hc = check_hull(robot, ws)
    assert hc.measure_zero and [getattr(hc, f) for f in FIELDS] == [0, 0, 0.0, 0, 0]
    short = int(np.sum(ws.distances <= ws.tolerance))
    assert hc.warning == (
        f"the criterion holds only on a set of measure zero for this configuration: the hull is flat "
        f"(volume {ws.volume:.3g} m^3), {short} of {len(ws.directions)} rays left the workspace within "
        f"the {ws.tolerance:g} m tolerance of the start point"
    )
    assert hc.to_dict() == {**{f: getattr(hc, f) for f in FIELDS}, **_rest(hc)}


def test_a_star_shaped_hull_reports_all_its_samples_passing(robot):
    hc = check_hull(robot, compute_workspace(robot, C_INIT))
    assert [getattr(hc, f) for f in FIELDS[:4]] == [INSIDE_SAMPLES, 0, 0.0, FACE_SAMPLES]
    assert 0 <= hc.face_failing < FACE_SAMPLES // 10  # faces lie on the boundary: some fail
    assert hc.to_dict() == {**{f: getattr(hc, f) for f in FIELDS}, **_rest(hc)}


def test_a_hull_that_is_not_star_shaped_warns_with_its_counts_and_repeats_with_its_seed(robot):
    ws = compute_workspace(robot, C_INIT, ROLL_30, depth=4)
    hc = check_hull(robot, ws, seed=3)
    found = (
        f"{hc.inside_failing} of {hc.inside_samples} points sampled inside the hull fail the criterion, "
        f"up to {hc.worst_depth:.3g} m deep"
    )
    assert hc.warning == (
        f"the workspace is not star-shaped from the start point ({hc.rays_not_star_shaped} of "
        f"{len(ws.directions)} rays leave and re-enter it); {found}: the hull may hold poses outside the workspace"
    )
    assert check_hull(robot, ws, seed=3) == hc


def _rest(hc):
    return {"rays_not_star_shaped": hc.rays_not_star_shaped, "measure_zero": hc.measure_zero, "warning": hc.warning}


# --- check_hull on synthetic radial hulls with an analytic criterion ----------------------------
# The criterion is replaced by a function of the position relative to the start point: "stable"
# where ``holds``, minimal-stable exactly where it does not (the hulls are of kind "stable", so a
# check of the wrong kind fails everything), and every call's cables and orientation recorded.


def _analytic_check(monkeypatch, ws, holds, seed=0):
    calls = []

    def evaluate(robot, cables, points, orientation=None):
        calls.append((cables, orientation))
        offset = np.asarray(points, dtype=float) - ws.start
        with np.errstate(divide="ignore", invalid="ignore"):
            ok = holds(np.linalg.norm(offset, axis=1), offset / np.linalg.norm(offset, axis=1)[:, None])
        return SimpleNamespace(stable=ok, minimal_stable=~ok)

    monkeypatch.setattr(hull_check, "evaluate_poses", evaluate)
    hc = check_hull(None, ws, seed=seed)
    assert calls and all(c == (ws.cables, ws.orientation) for c in calls)
    return hc


def _sphere_workspace(depth, radius, tolerance=1e-3):
    sphere = trimesh.creation.icosphere(subdivisions=depth)
    directions = unit(sphere.vertices)
    ws = radial_workspace(directions, sphere.faces, np.full(len(directions), radius), kind="stable")
    return dataclasses.replace(ws, tolerance=tolerance, cables=C_INIT, orientation=ROLL_30)


def test_each_ray_is_sampled_at_nine_fractions_from_10_to_90_percent_of_its_length(monkeypatch):
    """642 rays of 1.5 m in a ball of 1.5 m: the criterion fails only 0.5 +- 0.001 of the way out
    in the directions with z > 0.3; the sample half-way catches exactly those rays (10 or 50
    samples would step over the gap)."""
    ws = _sphere_workspace(3, 1.5)
    up = ws.directions[:, 2] > 0.3

    def holds(r, u):
        return (r <= 1.5 + 1e-9) & ~((np.abs(r - 0.75) < 1.5e-3) & (u[:, 2] > 0.3))

    hc = _analytic_check(monkeypatch, ws, holds)
    assert hc.rays_not_star_shaped == int(up.sum()) and 0 < up.sum() < len(up)
    assert (hc.inside_samples, hc.face_samples, hc.face_failing) == (INSIDE_SAMPLES, FACE_SAMPLES, 0)
    assert not hc.measure_zero
    assert hc.warning.startswith(f"the workspace is not star-shaped from the start point ({up.sum()} of 642 rays")


def test_with_many_directions_each_ray_is_sampled_at_10_and_90_percent_only(monkeypatch):
    """10242 rays (RAY_SAMPLES // 10242 = 2 per ray): a gap half-way out on every ray goes unseen,
    one 90 % of the way out where z > 0.3 is seen on exactly those rays."""
    ws = _sphere_workspace(5, 1.0)
    up = ws.directions[:, 2] > 0.3
    hc = _analytic_check(
        monkeypatch,
        ws,
        lambda r, u: (r <= 1.0 + 1e-9) & (np.abs(r - 0.5) > 1e-3) & ~((np.abs(r - 0.9) < 1e-3) & (u[:, 2] > 0.3)),
    )
    assert hc.rays_not_star_shaped == int(up.sum()) and 0 < up.sum() < len(up)


def test_a_void_between_the_rays_is_found_by_the_inside_samples_and_warned_about(monkeypatch):
    """An icosahedron (12 rays of 1 m) around a criterion that fails in a ball of radius 0.2 m
    half-way to the centre of a face: no ray meets it (0.30 m away from each), the inside samples
    do, the deepest at most 0.4947 m below that face (inradius 0.7947 m, minus 0.3 m)."""
    ws = _sphere_workspace(0, 1.0)
    centre = 0.5 * unit(ws.directions[ws.mesh.faces[0]].sum(axis=0))
    hc = _analytic_check(
        monkeypatch, ws, lambda r, u: (r <= 1.0 + 1e-9) & (np.linalg.norm(r[:, None] * u - centre, axis=1) > 0.2)
    )
    assert hc.rays_not_star_shaped == 0 and hc.inside_samples == INSIDE_SAMPLES and hc.face_failing == 0
    fraction = (4 / 3 * np.pi * 0.2**3) / ws.volume  # of the hull's volume
    assert 0.5 * fraction < hc.inside_failing / hc.inside_samples < 1.5 * fraction
    assert 0.3 < hc.worst_depth <= 0.7947 - 0.3 + 1e-4
    assert hc.warning == (
        f"{hc.inside_failing} of {INSIDE_SAMPLES} points sampled inside the hull fail the criterion, up to "
        f"{hc.worst_depth:.3g} m deep, more than the 0.001 m tolerance: the boundary curves between "
        f"neighbouring directions (a larger depth resolves it)"
    )


def test_a_flat_hull_still_counts_the_rays_that_leave_and_reenter(monkeypatch):
    """642 rays of 0.1 mm (tolerance 1 mm: flat) failing half-way out where z > 0.3."""
    ws = _sphere_workspace(3, 1e-4)
    up = ws.directions[:, 2] > 0.3
    hc = _analytic_check(monkeypatch, ws, lambda r, u: ~((np.abs(r - 5e-5) < 1e-7) & (u[:, 2] > 0.3)))
    assert hc.measure_zero and hc.rays_not_star_shaped == int(up.sum()) > 0
    assert hc.warning.endswith(", 642 of 642 rays left the workspace within the 0.001 m tolerance of the start point")


def test_a_hull_too_thin_to_draw_points_inside_reports_no_inside_samples(monkeypatch):
    """Three 1 m spikes on a 0.1 mm ball (volume ~1e-8 m^3 in a ~1 m^3 box, not flat at a 1 um
    tolerance): 20 rounds of 4000 draws find no point inside, which is reported as such."""
    ws = _sphere_workspace(1, 1e-4, tolerance=1e-6)
    spikes = [int(np.argmax(ws.directions @ axis)) for axis in np.eye(3)]
    radii = ws.distances.copy()
    radii[spikes] = 1.0
    ws = dataclasses.replace(
        radial_workspace(ws.directions, ws.mesh.faces, radii, kind="stable"),
        tolerance=1e-6,
        cables=C_INIT,
        orientation=ROLL_30,
    )
    assert ws.volume > ws.tolerance * ws.area
    hc = _analytic_check(monkeypatch, ws, lambda r, u: r <= 1.0 + 1e-9)
    assert (hc.inside_samples, hc.inside_failing, hc.worst_depth, hc.measure_zero) == (0, 0, 0.0, False)
    assert hc.face_samples == FACE_SAMPLES and hc.face_failing == 0 and hc.warning is None
