"""Workspace hulls (Sec. 3.5, Eqs. 16-17) and their intersection (Eq. 19)."""

import dataclasses
import json

import numpy as np
import pytest
import trimesh
from physics_cases import C_FIN, C_INIT, R_FIN, R_INIT, ROBOT_FILE

from cdpr_reconfig_ros import cli
from cdpr_reconfig_ros.configuration import format_cables
from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.stability.criterion import evaluate_poses
from cdpr_reconfig_ros.stability.workspace import compute_workspace

ONLY_BOTTOM = ((1, 1), (3, 2), (5, 3), (7, 4))  # top of the platform to the floor: only pulls down


@pytest.fixture(scope="module")
def w_init(robot):
    return compute_workspace(robot, C_INIT, depth=3, tolerance=1e-3)


@pytest.fixture(scope="module")
def w_fin(robot):
    return compute_workspace(robot, C_FIN, depth=3, tolerance=1e-3)


def mirror_index(directions: np.ndarray, axis: int) -> np.ndarray:
    """Index j of the direction that is direction i mirrored in ``axis``."""
    mirrored = directions.copy()
    mirrored[:, axis] *= -1
    dist = np.linalg.norm(mirrored[:, None] - directions[None], axis=2)
    j = dist.argmin(axis=1)
    assert np.all(dist[np.arange(len(j)), j] < 1e-9)
    return j


def test_hull_is_closed_and_inside_the_frame_box(robot, w_init):
    assert len(w_init.directions) == 642 and w_init.mesh.is_watertight and w_init.volume > 0
    v = w_init.mesh.vertices
    assert np.all(v >= robot.bounds_min - 1e-12) and np.all(v <= robot.bounds_max + 1e-12)
    np.testing.assert_allclose(w_init.start, R_INIT)  # centroid of C_init's frame anchors
    assert 0 < w_init.hit_box.sum() < len(w_init.hit_box)
    assert w_init.evaluations > len(w_init.directions)


def test_vertices_bracket_the_criterion_boundary(robot, w_init):
    """1 mm toward the start still satisfies Eq. (17), 1 mm beyond fails, where no box was hit."""
    free = ~w_init.hit_box
    v, d = w_init.mesh.vertices[free], w_init.directions[free]
    inside = evaluate_poses(robot, C_INIT, v - 1e-3 * d).minimal_stable
    beyond = evaluate_poses(robot, C_INIT, v + 1e-3 * d).minimal_stable
    assert inside.all() and not beyond.any()
    boxed = w_init.mesh.vertices[w_init.hit_box]
    assert evaluate_poses(robot, C_INIT, boxed).minimal_stable.all()
    on_box = np.isclose(boxed, robot.bounds_min) | np.isclose(boxed, robot.bounds_max)
    assert on_box.any(axis=1).all()


def test_mirror_symmetric_configuration_gives_a_mirror_symmetric_hull(w_init, w_fin):
    """C_init is symmetric about y = 2 (start on it); C_fin is C_init mirrored in x = 2.7."""
    tol = w_init.tolerance
    j = mirror_index(w_init.directions, axis=1)
    np.testing.assert_allclose(w_init.distances[j], w_init.distances, atol=tol)
    k = mirror_index(w_init.directions, axis=0)
    np.testing.assert_allclose(w_fin.start, [5.4 - R_INIT[0], R_INIT[1], R_INIT[2]])
    np.testing.assert_allclose(w_fin.distances[k], w_init.distances, atol=tol)
    assert w_fin.volume == pytest.approx(w_init.volume, rel=1e-3)


def test_volume_converges_with_depth(robot, w_init):
    volumes = [compute_workspace(robot, C_INIT, depth=d).volume for d in (1, 2)]
    volumes += [w_init.volume, compute_workspace(robot, C_INIT, depth=4).volume]
    steps = np.abs(np.diff(volumes))
    assert np.all(np.diff(steps) < 0), volumes
    assert steps[-1] < 0.03 * volumes[-1]


def test_stable_workspace_lies_in_the_minimal_stable_one(robot, w_init):
    w_s = compute_workspace(robot, C_INIT, kind="stable", depth=2)
    assert w_s.kind == "stable" and w_init.contains(w_s.mesh.vertices - 1e-3 * w_s.directions).all()
    assert evaluate_poses(robot, C_INIT, w_s.mesh.vertices).stable.all()


def test_paper_scenario_workspaces_do_not_intersect(w_init, w_fin):
    """Sec. 5: W(C_init) and W(C_fin) are disjoint (Eq. 19), hence a transition configuration."""
    assert w_init.contains(R_INIT).tolist() == [True] and w_fin.contains(R_FIN).tolist() == [True]
    assert not w_init.contains(R_FIN)[0] and not w_fin.contains(R_INIT)[0]
    assert not w_init.intersects(w_fin) and not w_fin.intersects(w_init)
    assert w_init.intersects(w_init)


def test_intersection_finds_crossings_without_contained_vertices(w_init):
    """Two crossing bars: no vertex of one inside the other, yet they overlap."""
    bar_x = dataclasses.replace(w_init, mesh=trimesh.creation.box(extents=(2.0, 0.2, 0.2)))
    bar_y = dataclasses.replace(w_init, mesh=trimesh.creation.box(extents=(0.2, 2.0, 0.2)))
    assert not bar_x.contains(bar_y.mesh.vertices).any() and not bar_y.contains(bar_x.mesh.vertices).any()
    assert bar_x.intersects(bar_y) and bar_y.intersects(bar_x)
    far = dataclasses.replace(bar_y, mesh=bar_y.mesh.copy().apply_translation((3.0, 0.0, 0.0)))
    assert not bar_x.intersects(far)


def test_given_start_point_and_its_validation(robot, w_init):
    w = compute_workspace(robot, C_INIT, depth=1, start=(1.2, 1.8, 1.5))
    assert w.contains(R_INIT)[0] and w.evaluations > 1
    with pytest.raises(InputError, match="not minimal-stable") as exc:
        compute_workspace(robot, C_INIT, depth=1, start=R_FIN)
    assert exc.value.field == "start"
    with pytest.raises(InputError, match="outside the frame box"):
        compute_workspace(robot, C_INIT, depth=1, start=(1.0, 2.0, 5.0))


def test_no_satisfying_pose_is_a_clear_error(robot):
    with pytest.raises(InputError, match="no minimal-stable pose found") as exc:
        compute_workspace(robot, ONLY_BOTTOM, depth=0)
    assert exc.value.field == "start"


def test_start_search_falls_back_to_the_grid(robot):
    """Four ceiling cables: their centroid on the ceiling fails; only the vertical centre line holds."""
    cables = ((9, 1), (11, 2), (13, 3), (15, 4))
    assert not evaluate_poses(robot, cables, (2.7, 2.0, 3.66)).minimal_stable[0]
    w = compute_workspace(robot, cables, depth=1)
    assert evaluate_poses(robot, cables, w.start).minimal_stable[0]
    np.testing.assert_allclose(w.start[:2], (2.7, 2.0))
    vertical = np.isclose(np.abs(w.directions[:, 2]), 1.0)
    assert np.all(w.distances[~vertical] < 1e-3) and np.all(w.distances[vertical] > 0.1)  # just the line


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"depth": -1}, "depth"),
        ({"depth": 7}, "depth"),
        ({"depth": 2.0}, "depth"),
        ({"tolerance": 0.0}, "tolerance"),
        ({"tolerance": float("nan")}, "tolerance"),
        ({"tolerance": 5.0}, "tolerance"),
        ({"kind": "labile"}, "kind"),
        ({"orientation": (0, 0, 0, 2)}, "orientation"),
    ],
)
def test_bad_arguments_name_the_argument(robot, kwargs, field):
    with pytest.raises(InputError) as exc:
        compute_workspace(robot, C_INIT, **kwargs)
    assert exc.value.field == field


@pytest.mark.parametrize("suffix", [".stl", ".ply", ".glb"])
def test_export_round_trip(w_init, tmp_path, suffix):
    path = w_init.export(tmp_path / f"w{suffix}")
    back = trimesh.load(path, force="mesh")
    assert back.is_watertight and back.volume == pytest.approx(w_init.volume, rel=1e-5)
    assert w_init.to_dict()["output"] == str(path)


def test_export_rejects_other_formats(w_init, tmp_path):
    with pytest.raises(InputError, match="unsupported suffix"):
        w_init.export(tmp_path / "w.obj")


def test_cli_workspace_json(capsys, tmp_path):
    out = tmp_path / "w_init.stl"
    code = cli.main(
        [
            "workspace",
            "--robot",
            str(ROBOT_FILE),
            "--cables",
            format_cables(C_INIT),
            "--depth",
            "1",
            "--tolerance",
            "0.002",
            "--output",
            str(out),
            "--json",
        ]
    )
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert data["kind"] == "minimal-stable" and data["directions"] == 42 and data["depth"] == 1
    assert data["tolerance"] == 0.002 and data["start_point"] == list(R_INIT)
    assert data["evaluations"] > 42 and data["time_s"] > 0 and data["output"] == str(out)
    assert data["volume"] == pytest.approx(trimesh.load(out, force="mesh").volume, rel=1e-5)
    assert data["area"] > 0


def test_cli_workspace_table(capsys):
    code = cli.main(
        [
            "workspace",
            "--robot",
            str(ROBOT_FILE),
            "--cables",
            format_cables(C_FIN),
            "--depth",
            "0",
            "--kind",
            "stable",
            "--start",
            "4.05,2,1.83",
        ]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert "volume" in text and "stable" in text and "4.05" in text


@pytest.mark.parametrize(
    "extra, name",
    [
        (["--depth", "-1"], "--depth"),
        (["--depth", "7"], "--depth"),
        (["--depth", "x"], "--depth"),
        (["--tolerance", "0"], "--tolerance"),
        (["--tolerance", "abc"], "--tolerance"),
        (["--kind", "labile"], "--kind"),
        (["--start", "4.05,2,1.83"], "--start"),
        (["--start", "1,2"], "--start"),
        (["--output", "w.obj"], "--output"),
        (["--orientation", "0,0,0,2"], "--orientation"),
    ],
)
def test_cli_workspace_bad_input_exits_2(capsys, extra, name):
    argv = ["workspace", "--robot", str(ROBOT_FILE), "--cables", format_cables(C_INIT), "--depth", "0", "--json"]
    try:
        code = cli.main(argv + extra)
    except SystemExit as exc:  # argparse rejects types and choices itself
        code = exc.code
    assert code == 2
    assert name in capsys.readouterr().err


def test_cli_workspace_without_satisfying_pose_exits_2(capsys):
    code = cli.main(["workspace", "--robot", str(ROBOT_FILE), "--cables", format_cables(ONLY_BOTTOM), "--json"])
    assert code == 2 and "no minimal-stable pose found" in capsys.readouterr().err
