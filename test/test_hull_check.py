"""The hull check after building a workspace, start-up imports, printing of tiny negatives."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings

import numpy as np
import pytest
from physics_cases import C_INIT, ROBOT_FILE

from cdpr_reconfig_ros import cli
from cdpr_reconfig_ros.hull_check import check_hull, hull_distance
from cdpr_reconfig_ros.numfmt import fixed, general
from cdpr_reconfig_ros.workspace import compute_workspace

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
