"""The workspace search (start point, bisection, hull assembly and argument checks) with the
criterion replaced by regions of the position: balls, slabs and cells of the start grid, whose
boundaries along every ray, most central grid cell and evaluation counts the tests compute
themselves. A box with corners off the origin (1, 2, 0.5)..(4, 5, 2.5) m tells hi - lo from hi + lo."""

import dataclasses
import json
import math
import time
import warnings
from types import SimpleNamespace

import numpy as np
import pytest
from physics_cases import C_FIN, C_INIT

from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.stability import workspace
from cdpr_reconfig_ros.stability.workspace import box_exit_distance, compute_workspace, find_start, satisfies

LO, HI = np.array([1.0, 2.0, 0.5]), np.array([4.0, 5.0, 2.5])
CENTROID = np.array([1.35, 2.0, 1.83])  # of C_INIT's frame anchors, inside [LO, HI]
N = 11  # START_GRID
Q = (0.0, 0.0, float(np.sin(0.2)), float(np.cos(0.2)))  # a yaw of 0.4 rad


@pytest.fixture
def box_robot(robot):
    return dataclasses.replace(robot, bounds_min=LO.copy(), bounds_max=HI.copy())


class Criterion:
    """``evaluate_poses`` replaced by regions: ``minimal_stable(p, rotated)`` and ``stable(p, rotated)``
    of positions p (N, 3), ``rotated`` whether the orientation is Q (None and the identity are not).
    Records every position and orientation it is asked about."""

    def __init__(self, minimal_stable, stable=None):
        self.ms, self.st = minimal_stable, stable or minimal_stable
        self.points, self.orientations = [], []

    def __call__(self, robot, cables, points, orientation=None):
        p = np.atleast_2d(np.asarray(points, dtype=float))
        self.points.append(p)
        self.orientations.append(orientation)
        if orientation is None or np.allclose(orientation, (0, 0, 0, 1)):
            rotated = False
        else:
            assert np.allclose(orientation, Q), orientation
            rotated = True
        return SimpleNamespace(minimal_stable=self.ms(p, rotated), stable=self.st(p, rotated))

    @property
    def evaluated(self) -> np.ndarray:
        return np.vstack(self.points)


def ball(centre, radius):
    centre = np.asarray(centre, dtype=float)
    return lambda p, rotated=False: np.linalg.norm(p - centre, axis=1) <= radius


def install(monkeypatch, criterion: Criterion) -> Criterion:
    monkeypatch.setattr(workspace, "evaluate_poses", criterion)
    return criterion


def cell_centres(lo, hi):
    """The START_GRID^3 cell centres, x slowest, z fastest."""
    axes = [np.linspace(lo[k], hi[k], 2 * N + 1)[1::2] for k in range(3)]
    return np.array([(x, y, z) for x in axes[0] for y in axes[1] for z in axes[2]])


def most_central(lo, hi, good, centroid):
    """find_start's rule written out: of the satisfying cell centres the one farthest from every
    failing centre and from the box faces (to 1e-9 m), ties to the nearest to the centroid."""
    cells = cell_centres(lo, hi)
    ok = good(cells)
    best, best_key = None, None
    for c in cells[ok]:
        clearance = min(min(c - lo), min(hi - c), min(np.linalg.norm(cells[~ok] - c, axis=1), default=np.inf))
        key = (-round(clearance, 9), math.dist(c, centroid))
        if best_key is None or key < best_key:
            best, best_key = c, key
    return best


def cell(index, lo=LO, hi=HI):
    return lo + (np.asarray(index) + 0.5) * (hi - lo) / N


def ray_to_sphere(start, directions, centre, radius):
    """Distance along each unit direction from ``start`` (inside the ball) to the sphere."""
    s = start - np.asarray(centre)
    b = directions @ s
    return -b + np.sqrt(b * b - (s @ s - radius**2))


def exit_distance(start, directions, lo, hi):
    """Distance to the box [lo, hi] along each direction, axis by axis."""
    out = []
    for d in directions:
        ts = [(hi[k] - start[k]) / d[k] if d[k] > 0 else (lo[k] - start[k]) / d[k] for k in range(3) if d[k] != 0]
        out.append(min(ts))
    return np.array(out)


def bisection_steps(width, tolerance):
    n = 0
    while width > tolerance:
        width, n = width / 2, n + 1
    return n


# --- find_start ---------------------------------------------------------------------------------

REGIONS = {
    "a cube of 27 cells": lambda p: np.all(np.abs(p - cell((2, 7, 5))) <= 1.5 * (HI - LO) / N + 1e-9, axis=1),
    "the bottom 4 layers": lambda p: p[:, 2] < LO[2] + 4 * (HI[2] - LO[2]) / N,
    "a ball near a corner": lambda p: np.linalg.norm(p - (1.5, 4.5, 0.8), axis=1) < 0.9,
    "the first cell": lambda p: np.linalg.norm(p - cell((0, 0, 0)), axis=1) < 0.05,
    "the last cell": lambda p: np.linalg.norm(p - cell((10, 10, 10)), axis=1) < 0.05,
    "a ball near the top corner": lambda p: np.linalg.norm(p - (3.6, 4.6, 2.3), axis=1) < 0.9,
}
CABLES = {"C_INIT": (C_INIT, CENTROID), "C_FIN": (C_FIN, np.array([4.0, 2.0, 1.83]))}  # C_FIN's: (4.05, 2, 1.83)


@pytest.mark.parametrize("cables", CABLES)
@pytest.mark.parametrize("region", REGIONS)
def test_the_start_is_the_most_central_grid_cell_when_the_centroid_fails(monkeypatch, box_robot, region, cables):
    good = REGIONS[region]
    config, centroid = CABLES[cables]
    crit = install(monkeypatch, Criterion(lambda p, rotated: good(p)))
    assert not good(centroid[None])[0]
    start, evaluations = find_start(box_robot, config)
    np.testing.assert_allclose(start, most_central(LO, HI, good, centroid), atol=1e-12)
    assert evaluations == 1 + N**3 == len(crit.evaluated)
    np.testing.assert_allclose(crit.evaluated[0], centroid)
    np.testing.assert_allclose(np.sort(crit.evaluated[1:], axis=0), np.sort(cell_centres(LO, HI), axis=0), atol=1e-12)


def test_the_centroid_is_clipped_to_the_frame_box(monkeypatch, robot):
    """C_INIT's anchor centroid (1.35, 2.0, 1.83) lies left of a box x >= 2 and beyond y <= 1.5."""
    lo, hi = np.array([2.0, 0.5, 0.5]), np.array([4.0, 1.5, 2.5])
    box = dataclasses.replace(robot, bounds_min=lo, bounds_max=hi)
    crit = install(monkeypatch, Criterion(lambda p, rotated: np.ones(len(p), bool)))
    start, evaluations = find_start(box, C_INIT)
    assert start.tolist() == [2.0, 1.5, 1.83] and evaluations == 1 == len(crit.evaluated)


def test_no_satisfying_start_names_the_default_kind(monkeypatch, box_robot):
    install(monkeypatch, Criterion(lambda p, rotated: np.zeros(len(p), bool)))
    with pytest.raises(InputError) as info:
        find_start(box_robot, C_INIT)
    assert info.value.field == "start"
    assert info.value.message.startswith("no minimal-stable pose found for ")
    assert info.value.message.endswith(
        "at the anchor centroid or on a 11^3 grid over the frame box; give a start point"
    )


def test_a_stable_start_is_stable_at_the_centroid_and_on_the_grid(monkeypatch, box_robot):
    """Everything is minimal-stable, only one cell stable: the centroid is refused, the grid's
    one stable cell chosen."""
    target = cell((8, 3, 6))
    install(monkeypatch, Criterion(lambda p, rotated: np.ones(len(p), bool), ball(target, 0.05)))
    start, evaluations = find_start(box_robot, C_INIT, kind="stable")
    np.testing.assert_allclose(start, target, atol=1e-12)
    assert evaluations == 1 + N**3
    start, evaluations = find_start(box_robot, C_INIT, kind="minimal-stable")
    np.testing.assert_allclose(start, CENTROID)
    assert evaluations == 1


def test_the_start_is_searched_at_the_given_orientation(monkeypatch, box_robot):
    """At Q only one cell satisfies the criterion, at the identity every position."""
    target = cell((4, 9, 2))
    crit = install(
        monkeypatch, Criterion(lambda p, rotated: ball(target, 0.05)(p) if rotated else np.ones(len(p), bool))
    )
    start, evaluations = find_start(box_robot, C_INIT, Q)
    np.testing.assert_allclose(start, target, atol=1e-12)
    assert evaluations == 1 + N**3 and crit.orientations == [Q, Q]


# --- compute_workspace: the hull ---------------------------------------------------------------

MS_CENTRE, MS_RADIUS = np.array([2.6, 3.4, 1.4]), 1.2  # reaches beyond both z faces of the box
S_CENTRE, S_RADIUS = np.array([3.1, 3.9, 1.5]), 0.4  # inside the first, off its centre


def check_ball_hull(ws, centre, radius, lo=LO, hi=HI):
    """Each vertex is within the tolerance inside the ball's sphere along its ray (the satisfying
    end of the bracket), or on the box where the sphere lies beyond it."""
    assert len(ws.mesh.vertices) == len(ws.directions) == 10 * 4**ws.depth + 2
    np.testing.assert_allclose(ws.mesh.vertices, ws.start + ws.distances[:, None] * ws.directions, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(ws.directions, axis=1), 1.0, atol=1e-12)
    t_ball = ray_to_sphere(ws.start, ws.directions, centre, radius)
    t_box = exit_distance(ws.start, ws.directions, lo, hi)
    assert np.array_equal(ws.hit_box, t_ball >= t_box)
    assert 0 < ws.hit_box.sum() < len(ws.hit_box) or radius < 1.0
    free = ~ws.hit_box
    assert np.all(ws.distances[free] <= t_ball[free] + 1e-12)
    assert np.all(ws.distances[free] >= t_ball[free] - ws.tolerance)
    np.testing.assert_allclose(ws.distances[ws.hit_box], t_box[ws.hit_box], atol=1e-12)
    return t_box


def expected_evaluations(ws, t_box, start_evaluations):
    steps = sum(bisection_steps(t, ws.tolerance) for t in t_box[~ws.hit_box])
    return start_evaluations + len(ws.directions) + steps


def test_the_hull_of_a_ball_brackets_its_sphere_on_every_ray(monkeypatch, box_robot):
    crit = install(monkeypatch, Criterion(lambda p, rotated: ball(MS_CENTRE, MS_RADIUS)(p)))
    before = time.perf_counter()
    ws = compute_workspace(box_robot, C_INIT, tolerance=2e-3)
    after = time.perf_counter()
    assert ws.depth == 3 and ws.kind == "minimal-stable" and ws.orientation == (0.0, 0.0, 0.0, 1.0)
    np.testing.assert_allclose(ws.start, most_central(LO, HI, ball(MS_CENTRE, MS_RADIUS), CENTROID), atol=1e-12)
    t_box = check_ball_hull(ws, MS_CENTRE, MS_RADIUS)
    assert ws.evaluations == len(crit.evaluated) == expected_evaluations(ws, t_box, 1 + N**3)
    assert len(np.unique(crit.evaluated, axis=0)) == len(crit.evaluated)  # no pose evaluated twice
    assert 0 <= ws.time_s <= after - before


def test_a_stable_hull_is_searched_with_the_stable_criterion(monkeypatch, box_robot):
    """The stable ball lies off the centre of the minimal-stable one: the start and the rays
    follow the stable one."""
    crit = install(
        monkeypatch, Criterion(lambda p, r: ball(MS_CENTRE, MS_RADIUS)(p), lambda p, r: ball(S_CENTRE, S_RADIUS)(p))
    )
    ms_start, _ = find_start(box_robot, C_INIT)
    assert not ball(S_CENTRE, S_RADIUS)(ms_start[None])[0]
    crit.points.clear()
    ws = compute_workspace(box_robot, C_INIT, kind="stable", depth=2)
    assert ws.kind == "stable" and ball(S_CENTRE, S_RADIUS)(ws.start[None])[0]
    t_box = check_ball_hull(ws, S_CENTRE, S_RADIUS)
    assert not ws.hit_box.any()
    assert ws.evaluations == len(crit.evaluated) == expected_evaluations(ws, t_box, 1 + N**3)


def test_a_rotated_hull_is_searched_at_its_orientation(monkeypatch, box_robot):
    """At Q the minimal-stable ball is another one, apart from the identity's."""
    other = np.array([1.9, 2.8, 1.2])
    crit = install(monkeypatch, Criterion(lambda p, rotated: ball(other if rotated else MS_CENTRE, 0.6)(p)))
    ws = compute_workspace(box_robot, C_INIT, orientation=Q, depth=1)
    assert ws.orientation == pytest.approx(Q)
    assert ball(other, 0.6)(ws.start[None])[0]
    check_ball_hull(ws, other, 0.6)
    assert all(o is not None and np.allclose(o, Q) for o in crit.orientations)


def test_a_given_start_is_used_as_a_position_in_metres(monkeypatch, box_robot):
    crit = install(monkeypatch, Criterion(lambda p, rotated: ball(MS_CENTRE, MS_RADIUS)(p)))
    ws = compute_workspace(box_robot, C_INIT, depth=1, start=(3, 3, 1))
    assert ws.start.dtype == float and json.dumps(ws.to_dict()["start_point"]) == "[3.0, 3.0, 1.0]"
    t_box = check_ball_hull(ws, MS_CENTRE, MS_RADIUS)
    assert ws.evaluations == len(crit.evaluated) == expected_evaluations(ws, t_box, 1)


def test_everywhere_satisfying_gives_the_frame_box_from_a_corner(monkeypatch, box_robot):
    """Starts at either corner of the box are inside it; every ray ends on the box (those leaving
    at once at the corner itself), with one evaluation per ray and none at the start's check more."""
    install(monkeypatch, Criterion(lambda p, rotated: np.ones(len(p), bool)))
    for corner in (LO, HI):
        ws = compute_workspace(box_robot, C_INIT, depth=2, start=corner)
        assert ws.hit_box.all() and ws.evaluations == 1 + len(ws.directions)
        np.testing.assert_allclose(ws.distances, exit_distance(corner, ws.directions, LO, HI), atol=1e-12)
        assert len(ws.mesh.vertices) == len(ws.directions)


def test_a_hull_that_stays_at_its_start_keeps_one_vertex_per_ray(monkeypatch, box_robot):
    """Only positions within 0.1 mm of the start satisfy the criterion: every distance is 0 and
    the mesh keeps all of its vertices on the start (not merged into one) with the sphere's faces."""
    start = np.array([2.0, 3.0, 1.5])
    install(monkeypatch, Criterion(lambda p, rotated: ball(start, 1e-4)(p)))
    ws = compute_workspace(box_robot, C_INIT, depth=1, start=start)
    assert np.all(ws.distances == 0.0) and not ws.hit_box.any()
    assert len(ws.mesh.vertices) == 42 and len(ws.mesh.faces) == 80
    assert np.all(ws.mesh.vertices == start) and ws.volume == 0.0


def test_rays_leaving_the_box_within_the_tolerance_are_not_bisected(monkeypatch, box_robot):
    """A start 0.5 mm above the floor of the box, a criterion holding within 0.3 mm of it: the rays
    whose box exit fails within the 1 mm tolerance keep the bracket [0, exit] unevaluated."""
    start = np.array([2.0, 3.0, LO[2] + 5e-4])
    crit = install(monkeypatch, Criterion(lambda p, rotated: ball(start, 3e-4)(p)))
    ws = compute_workspace(box_robot, C_INIT, depth=2, tolerance=1e-3, start=start)
    t_box = exit_distance(start, ws.directions, LO, HI)
    short = t_box <= 1e-3
    assert short.sum() > 10 and not ws.hit_box.any()
    assert np.all(ws.distances == 0.0)
    assert ws.evaluations == len(crit.evaluated) == expected_evaluations(ws, t_box, 1)


def test_the_deepest_sphere_is_allowed(monkeypatch, box_robot):
    install(monkeypatch, Criterion(lambda p, rotated: ball(MS_CENTRE, 0.3)(p)))
    ws = compute_workspace(box_robot, C_INIT, depth=6, tolerance=0.05, start=MS_CENTRE)
    assert ws.depth == 6 and len(ws.directions) == 40962


# --- compute_workspace: the argument checks ----------------------------------------------------


def refusal(robot, **kwargs) -> InputError:
    with pytest.raises(InputError) as info:
        compute_workspace(robot, C_INIT, **kwargs)
    return info.value


def test_bad_kind_and_depth_are_refused_with_the_allowed_values(monkeypatch, box_robot):
    install(monkeypatch, Criterion(lambda p, rotated: np.ones(len(p), bool)))
    err = refusal(box_robot, kind="labile")
    assert (err.field, err.message) == ("kind", "must be one of minimal-stable, stable, got 'labile'")
    err = refusal(box_robot, depth=7)
    assert (err.field, err.message) == ("depth", "must be an integer in 0..6, got 7")


@pytest.mark.parametrize("tolerance", [2.0, 2.5, True, "0.01", -1e-3])
def test_a_tolerance_must_be_a_length_below_the_box_size(monkeypatch, box_robot, tolerance):
    """The box's smallest extent is 2 m (z); its largest |hi + lo| would be 3 m."""
    install(monkeypatch, Criterion(lambda p, rotated: np.ones(len(p), bool)))
    err = refusal(box_robot, tolerance=tolerance)
    assert (err.field, err.message) == ("tolerance", f"must be a length in (0, 2) m, got {tolerance!r}")


def test_a_tolerance_just_below_the_box_size_is_accepted(monkeypatch, box_robot):
    install(monkeypatch, Criterion(lambda p, rotated: np.ones(len(p), bool)))
    ws = compute_workspace(box_robot, C_INIT, depth=0, tolerance=1.999, start=(2.0, 3.0, 1.5))
    assert ws.tolerance == 1.999


@pytest.mark.parametrize(
    "start, message",
    [
        ((1.0, 2.0), "expected a position x,y,z [m], got [1.0, 2.0]"),
        ((1.0, 2.0, 3.0, 4.0), "expected a position x,y,z [m], got [1.0, 2.0, 3.0, 4.0]"),
        ((2.0, float("nan"), 1.0), "expected a position x,y,z [m], got [2.0, nan, 1.0]"),
        ((0.9, 3.0, 1.0), "[0.9, 3.0, 1.0] is outside the frame box [1.0, 2.0, 0.5]..[4.0, 5.0, 2.5]"),
        ((2.0, 3.0, 2.6), "[2.0, 3.0, 2.6] is outside the frame box [1.0, 2.0, 0.5]..[4.0, 5.0, 2.5]"),
    ],
)
def test_a_bad_start_is_refused_by_name(monkeypatch, box_robot, start, message):
    install(monkeypatch, Criterion(lambda p, rotated: np.ones(len(p), bool)))
    err = refusal(box_robot, depth=0, start=start)
    assert (err.field, err.message) == ("start", message)


# --- the helpers --------------------------------------------------------------------------------


def test_satisfies_reads_the_flag_of_its_kind():
    batch = SimpleNamespace(stable=np.array([True, False]), minimal_stable=np.array([False, True]))
    assert satisfies("stable", batch).tolist() == [True, False]
    assert satisfies("minimal-stable", batch).tolist() == [False, True]


def test_box_exit_distance_from_a_corner_is_quiet():
    """From the corner lo the axis directions leave at hi or at once; the zero components divide
    0 by 0 without a warning."""
    directions = np.vstack([np.eye(3), -np.eye(3), [[0.6, 0.0, 0.8]]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        t = box_exit_distance(LO, directions, LO, HI)
    np.testing.assert_allclose(t, [3.0, 3.0, 2.0, 0.0, 0.0, 0.0, 2.5])
