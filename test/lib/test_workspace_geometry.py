"""Workspace hulls as meshes: overlap (Eq. 19) of analytic boxes, the JSON object and the export
errors, without evaluating the criterion."""

import numpy as np
import pytest
import trimesh

from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.stability.workspace import Workspace, export_path


def _hull(lo, hi) -> Workspace:
    """A Workspace whose mesh is the box [lo, hi] (the other fields are placeholders)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    mesh = trimesh.creation.box(bounds=[lo, hi])
    return Workspace(
        mesh=mesh,
        kind="stable",
        cables=((1, 1), (2, 2)),
        orientation=(0.0, 0.0, 0.0, 1.0),
        start=(lo + hi) / 2,
        depth=0,
        tolerance=0.001,
        directions=np.eye(3),
        distances=np.ones(3),
        hit_box=np.array([True, False, True]),
        evaluations=7,
        time_s=0.5,
    )


def test_nested_boxes_overlap_in_either_order():
    """A box inside another: the inner one's vertices are inside the outer (only in that
    direction), no edge crosses a face."""
    outer, inner = _hull([0, 0, 0], [2, 2, 2]), _hull([0.5, 0.5, 0.5], [1, 1, 1])
    assert outer.contains(inner.mesh.vertices).all() and not inner.contains(outer.mesh.vertices).any()
    assert outer.intersects(inner) and inner.intersects(outer)


def test_crossing_bars_overlap_through_their_edges_only():
    """Two 1 m bars crossing like a plus sign, the second one thicker: no vertex of either lies in
    the other, the first bar's 1 m edges cross the second's faces (and not the other way)."""
    a = _hull([-0.5, -0.05, -0.05], [0.5, 0.05, 0.05])
    b = _hull([-0.1, -0.5, -0.2], [0.1, 0.5, 0.2])
    assert not a.contains(b.mesh.vertices).any() and not b.contains(a.mesh.vertices).any()
    assert a.intersects(b) and b.intersects(a)


def test_boxes_apart_do_not_overlap():
    """A bar pointing at a box 0.1 m beyond its end: the edges' rays hit the box only past the
    edges' ends."""
    a = _hull([-0.5, -0.05, -0.05], [0.5, 0.05, 0.05])
    b = _hull([0.6, -0.2, -0.2], [0.8, 0.2, 0.2])
    assert not a.intersects(b) and not b.intersects(a)


def test_the_json_object_names_every_field():
    ws = _hull([0, 0, 0], [1, 2, 3])
    ws.output = "hull.stl"
    assert ws.to_dict() == {
        "kind": "stable",
        "cables": [[1, 1], [2, 2]],
        "orientation": [0.0, 0.0, 0.0, 1.0],
        "volume": pytest.approx(6.0),
        "area": pytest.approx(22.0),
        "start_point": [0.5, 1.0, 1.5],
        "depth": 0,
        "directions": 3,
        "tolerance": 0.001,
        "rays_on_frame_box": 2,
        "evaluations": 7,
        "time_s": 0.5,
        "output": "hull.stl",
    }


def test_export_errors_name_the_output_and_the_reason(tmp_path):
    with pytest.raises(InputError) as info:
        export_path(tmp_path / "hull.obj")
    assert (info.value.field, info.value.message) == ("output", "unsupported suffix '.obj' (use .stl, .ply, .glb)")
    target = tmp_path / "missing" / "hull.stl"
    ws = _hull([0, 0, 0], [1, 1, 1])
    with pytest.raises(InputError) as info:
        ws.export(target)
    assert info.value.field == "output"
    assert info.value.message == f"cannot write {target}: No such file or directory"
    assert ws.output is None
    assert ws.export(tmp_path / "hull.stl") == tmp_path / "hull.stl" and ws.output == str(tmp_path / "hull.stl")


def test_a_rotated_workspace_is_evaluated_at_its_orientation(robot):
    """Every vertex of a hull at a rotated orientation that did not end on the frame box satisfies
    the criterion at that orientation, and the pose 2 tolerances beyond it does not (the
    bisection's bracket); the same cables at the identity give another hull."""
    from physics_cases import C_INIT, R_INIT

    from cdpr_reconfig_ros.stability.criterion import evaluate_poses
    from cdpr_reconfig_ros.stability.workspace import compute_workspace

    q = (0.0, 0.0, float(np.sin(0.1)), float(np.cos(0.1)))
    ws = compute_workspace(robot, C_INIT, q, "minimal-stable", depth=1, tolerance=1e-3, start=R_INIT)
    assert ws.orientation == q
    inner = ~ws.hit_box
    assert inner.sum() > 10
    at = ws.start + ws.distances[inner, None] * ws.directions[inner]
    beyond = ws.start + (ws.distances[inner, None] + 2e-3) * ws.directions[inner]
    assert evaluate_poses(robot, C_INIT, at, q).minimal_stable.all()
    assert not evaluate_poses(robot, C_INIT, beyond, q).minimal_stable.any()
    identity = compute_workspace(robot, C_INIT, None, "minimal-stable", depth=1, tolerance=1e-3, start=R_INIT)
    assert np.abs(identity.distances - ws.distances).max() > 0.01


def test_a_short_bar_through_a_plate_overlaps_through_the_bar_edges_alone():
    """A 0.8 m bar pierces a 2 m plate away from the plate's face diagonals: no vertex of either
    lies in the other, the bar's edges (none 1 m long) cross the plate's faces, no plate edge
    crosses the bar's faces; the overlap is found from either side."""
    from cdpr_reconfig_ros.stability.workspace import _edges_cross

    bar = _hull([0.3, 0.5, -0.4], [0.4, 0.6, 0.4])
    plate = _hull([-1.0, -1.0, -0.05], [1.0, 1.0, 0.05])
    assert np.linalg.norm(np.diff(bar.mesh.vertices[bar.mesh.edges_unique], axis=1), axis=2).max() < 1.0
    assert not bar.contains(plate.mesh.vertices).any() and not plate.contains(bar.mesh.vertices).any()
    assert _edges_cross(bar.mesh, plate.mesh) and not _edges_cross(plate.mesh, bar.mesh)
    assert bar.intersects(plate) and plate.intersects(bar)
