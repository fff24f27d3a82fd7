"""The hull check after building a workspace, start-up imports, printing of tiny negatives."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings

import numpy as np
import pytest
import trimesh
from hull_cases import radial_workspace, unit
from physics_cases import C_INIT, ROBOT_FILE
from scipy.spatial import Delaunay

from cdpr_reconfig_ros import cli
from cdpr_reconfig_ros.numfmt import fixed, general
from cdpr_reconfig_ros.stability.hull_check import _vertex_faces, check_hull, hull_distance
from cdpr_reconfig_ros.stability.workspace import compute_workspace

TOP_ONLY = ((9, 1), (11, 2), (13, 3), (15, 4))
ROLL_30 = (np.sin(np.pi / 12), 0.0, 0.0, np.cos(np.pi / 12))


def test_hull_distance_agrees_with_the_mesh_inside_test(robot):
    ws = compute_workspace(robot, C_INIT, ROLL_30, depth=2)
    points = np.random.default_rng(5).uniform(*ws.mesh.bounds, size=(1500, 3))
    offset = points - ws.start
    radius = np.linalg.norm(offset, axis=1)
    mine = radius < hull_distance(ws, offset / radius[:, None])
    assert np.array_equal(mine, ws.mesh.contains(points)) and 0 < mine.sum() < len(points)


def test_star_shaped_workspace_passes(robot):
    hc = check_hull(robot, compute_workspace(robot, C_INIT))
    assert hc.inside_samples == 2000 and hc.inside_failing == 0 and hc.worst_depth == 0.0
    assert hc.rays_not_star_shaped == 0 and not hc.measure_zero and hc.warning is None


def test_rotated_workspace_not_star_shaped_is_reported(robot):
    """At a 30 deg roll the C_init workspace is not star-shaped from its start point: some rays
    leave and re-enter it, and inside samples fail deeper than the tolerance."""
    ws = compute_workspace(robot, C_INIT, ROLL_30, depth=4)
    hc = check_hull(robot, ws)
    assert hc.rays_not_star_shaped > 0 and hc.inside_failing > 0 and hc.worst_depth > ws.tolerance
    assert "not star-shaped from the start point" in hc.warning


def test_flat_workspace_is_explained_without_warnings(capsys):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rc = cli.main(
            ["workspace", "--robot", str(ROBOT_FILE), "--cables", "9:1,11:2,13:3,15:4", "--depth", "1", "--json"]
        )
    out = capsys.readouterr()
    hull = json.loads(out.out)["hull_check"]
    assert rc == 0 and out.err == "" and hull["measure_zero"]
    assert hull["warning"].startswith("the criterion holds only on a set of measure zero for this configuration")


def test_workspace_table_shows_the_hull_check(capsys):
    rc = cli.main(
        ["workspace", "--robot", str(ROBOT_FILE), "--cables", "1:1,3:2,4:3,8:4,9:5,11:6,12:7,16:8", "--depth", "1"]
    )
    assert rc == 0 and "hull check      0 of 2000 inside samples fail" in capsys.readouterr().out


def test_help_and_check_import_no_scipy_or_trimesh():
    code = (
        "import sys; from cdpr_reconfig_ros.cli import main; "
        "main(['check', '--robot', sys.argv[1], '--cables', '1:1,3:2,4:3,8:4,9:5,11:6,12:7,16:8', "
        "'--position', '1.35,2,1.83']); "
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('scipy', 'trimesh')))"
    )
    out = subprocess.run([sys.executable, "-c", code, str(ROBOT_FILE)], capture_output=True, text=True, check=True)
    assert out.stdout.strip().endswith("[]"), out.stdout[-300:]


@pytest.mark.parametrize(
    "x, text", [(-1e-13, "0.000"), (-0.0, "0.000"), (-0.0004, "0.000"), (-0.0006, "-0.001"), (2.5, "2.500")]
)
def test_tiny_negatives_print_as_zero(x, text):
    assert fixed(x) == text


def test_negative_zero_in_general_format():
    assert general(-0.0) == "0" and general(-1.5) == "-1.5" and general(None) == "-"


# --- hull_distance on synthetic radial hulls, against an independent computation ---------------


def _brute_force_distance(ws, probes):
    """Distance along each unit probe (N, 3) by searching every face: the face whose cone holds the
    probe v (cone coordinates c >= 0 from a linear solve), and on its flat triangle the point
    t v = sum_i b_i r_i u_i with sum_i b_i = 1, i.e. t = 1 / sum_i (c_i / r_i) (0 when a corner with
    c_i > 0 is at the start point)."""
    faces = np.asarray(ws.mesh.faces)
    cone = ws.directions[faces].transpose(0, 2, 1)  # (F, 3, 3) corner directions as columns
    c = np.linalg.solve(cone[None], np.atleast_2d(probes)[:, None, :, None])[..., 0]  # (N, F, 3)
    best = np.argmax(c.min(axis=2), axis=1)
    c = c[np.arange(len(c)), best]
    assert c.min() > -1e-9
    c, r = np.clip(c, 0.0, None), ws.distances[faces[best]]
    with np.errstate(divide="ignore", invalid="ignore"):  # c / 0 at a corner at the start
        inverse = np.where(c > 1e-12, c / r, 0.0)
    return np.where(np.isinf(inverse).any(axis=1), 0.0, 1.0 / inverse.sum(axis=1))


def test_hull_distance_of_a_bumpy_radial_hull_matches_a_search_of_every_face():
    sphere = trimesh.creation.icosphere(subdivisions=2)
    directions = unit(sphere.vertices)
    rng = np.random.default_rng(11)
    ws = radial_workspace(directions, sphere.faces, rng.uniform(0.4, 2.5, len(directions)))
    edges = unit(directions[sphere.edges_unique].sum(axis=1))  # on an edge between two faces
    probes = np.vstack([unit(rng.normal(size=(400, 3))), directions, edges])
    expected = _brute_force_distance(ws, probes)
    assert np.allclose(hull_distance(ws, probes), expected, rtol=1e-9, atol=0.0)
    assert np.allclose(hull_distance(ws, directions), ws.distances, rtol=1e-12)  # at a vertex: its radius


def test_vertex_faces_lists_every_face_around_each_vertex_once():
    sphere = trimesh.creation.icosphere(subdivisions=1)  # 12 vertices with 5 faces, 30 with 6
    table = _vertex_faces(sphere.faces, len(sphere.vertices))
    assert table.shape == (len(sphere.vertices), 6)
    for vertex, row in enumerate(table):
        around = sorted(np.flatnonzero((sphere.faces == vertex).any(axis=1)))
        assert sorted(row[row >= 0]) == around and np.all(row[len(around) :] == -1)


def test_a_direction_whose_nearest_vertices_miss_its_face_is_found_among_all_faces():
    """An octahedron whose face (+x, +y, -z) is split around three vertices just below the middle
    of its edge (+x, +y): a direction just above that edge lies in the face (+x, +y, +z), but its
    three nearest vertices are the three below, none a corner of that face."""
    octa = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0], [0, -1, 0], [0, 0, -1]], float)
    cluster = unit([[1.0, 1.0, -0.02], [1.02, 0.98, -0.04], [0.98, 1.02, -0.04]])
    directions = np.vstack([octa, cluster])
    split = [0, 1, 5, 6, 7, 8]  # the face (+x, +y, -z) and the three vertices inside it
    flat = directions[split] / (directions[split] @ np.array([1.0, 1.0, -1.0]))[:, None]  # onto x + y - z = 1
    inner = Delaunay(flat[:, :2]).simplices
    faces = [[split[i] for i in tri] for tri in inner]
    faces += [[1, 3, 2], [3, 4, 2], [4, 0, 2], [3, 1, 5], [4, 3, 5], [0, 4, 5], [0, 1, 2]]  # (+x, +y, +z) last
    faces = [f if np.linalg.det(directions[f]) > 0 else f[::-1] for f in faces]  # outward
    rng = np.random.default_rng(2)
    ws = radial_workspace(directions, faces, rng.uniform(0.5, 2.0, len(directions)))
    assert np.isclose(ws.mesh.area, trimesh.Trimesh(ws.mesh.vertices, faces).area) and ws.mesh.is_watertight
    v = unit([[1.0, 1.0, 0.005], [1.01, 0.99, 0.003]])
    nearest = np.argsort(np.linalg.norm(directions[None] - v[:, None], axis=2), axis=1)[:, :3]
    assert set(nearest.ravel()) == {6, 7, 8}  # the containing face (0, 1, 2) has none of them
    expected = _brute_force_distance(ws, v)
    assert np.allclose(hull_distance(ws, v), expected, rtol=1e-9)
    probes = np.vstack([v, unit(rng.normal(size=(300, 3)))])
    assert np.allclose(hull_distance(ws, probes), _brute_force_distance(ws, probes), rtol=1e-9)


def test_rays_in_faces_that_meet_the_start_point_have_distance_zero_without_warnings():
    """Rays that left the workspace at the start point (radius 0) make faces with a corner at the
    start: the hull there is at distance 0 (0 / 0 where the face has no area), quietly."""
    sphere = trimesh.creation.icosphere(subdivisions=2)
    directions = unit(sphere.vertices)
    radii = np.where(directions[:, 2] > 0.6, 0.0, 1.0 + 0.3 * directions[:, 0])
    ws = radial_workspace(directions, sphere.faces, radii)
    probes = np.vstack([unit(np.random.default_rng(4).normal(size=(600, 3))), directions[radii == 0.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = hull_distance(ws, probes)
    expected = _brute_force_distance(ws, probes)
    assert np.all(np.isfinite(got)) and np.allclose(got, expected, rtol=1e-9, atol=1e-12)
    assert np.sum(expected == 0.0) > 50 and np.sum(expected > 0.0) > 300
