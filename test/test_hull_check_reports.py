"""What the hull check reports (no ROS): every field of a flat, a star-shaped and a non-star-shaped
hull, the warnings built from those fields, and the same samples for the same seed."""

import numpy as np
from physics_cases import C_INIT

from cdpr_reconfig_ros.hull_check import FACE_SAMPLES, INSIDE_SAMPLES, check_hull
from cdpr_reconfig_ros.workspace import compute_workspace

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
