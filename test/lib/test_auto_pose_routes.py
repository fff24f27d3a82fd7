"""The auto-pose search's choices with the planner replaced by a recording fake (paths, searches,
segments and transitions with results the tests choose) and the grid margins by a function of the
cable set and the position: which candidate poses are searched in which waves, which pairs make
the route, its legs and score, the failure reasons, and the ranking of the grid."""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
from physics_cases import C_INIT

from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros.budget import Budget
from cdpr_reconfig_ros.kinematics import Pose
from cdpr_reconfig_ros.planning import auto_pose
from cdpr_reconfig_ros.planning.auto_pose import AutoPose
from cdpr_reconfig_ros.planning.routes import Move, Reconfigure

CA = C_INIT
CB = tuple(c for c in C_INIT if c != (16, 8)) + ((15, 8),)
T = ((1, 1), (3, 2), (5, 3), (7, 4), (9, 5), (11, 6), (13, 7), (15, 8))
YA, YB = Pose.of((1.35, 2.0, 1.83)), Pose.of((1.65, 2.0, 1.83))
Y = [Pose.of((1.0 + 0.1 * i, 1.5, 1.0)) for i in range(10)]  # candidate poses y0..y9 in rank order
Q = (0.0, 0.0, float(np.sin(0.05)), float(np.cos(0.05)))


def key(cables):
    return frozenset(cables)


class FakePlanner:
    """Paths succeed with bottleneck 100 unless listed in ``failing`` (then -inf) or ``path_margins``;
    searches find a sequence where ``found`` says (None: everywhere), bottleneck 100 unless in
    ``seq_margins``. ``waves`` records every lockstep search, ``depths`` every segment call."""

    def __init__(self, robot, objective="tension-margin", keep=3, tries=16):
        self.robot = robot
        self.settings = dataclasses.replace(
            robot.planner, auto_pose_keep=keep, auto_pose_candidates=tries, auto_pose_radius=0.1
        )
        self.objective, self.max_cables = objective, 12
        self.budget = Budget(seconds=1e6, evaluations=10**9)
        self.pose_evaluations = 0
        self.failing, self.path_margins = set(), {}
        self.found, self.seq_margins = None, {}
        self.waves, self.depths = [], []

    def path(self, cables, a, b):
        k = (key(cables), a.position, b.position)
        if k in self.failing:
            return SimpleNamespace(ok=False, bottleneck=-np.inf)
        return SimpleNamespace(ok=True, bottleneck=self.path_margins.get(k, 100.0))

    def _sequence(self, start, goal, y):
        k = (key(start), key(goal), y.position)
        found = self.found is None or k in self.found
        return SimpleNamespace(found=found, bottleneck=self.seq_margins.get(k, 100.0), goal=key(goal))

    def searches(self, start, goal, poses, best=None):
        self.waves.append((key(start), key(goal), [Y.index(y) for y in poses], best))
        return [self._sequence(start, goal, y) for y in poses]

    def search(self, start, goal, pose, best=None):
        return self._sequence(start, goal, pose)

    def segment(self, ca, ya, cb, yb, depth):
        self.depths.append(depth)
        return None, ["no direct route"]

    def transitions(self, a, b):
        return [T]


def auto(robot, ranked=None, **kwargs):
    """An AutoPose on the fake planner whose ranked candidates for (start, goal) are ``ranked``'s
    indices into Y (default all of Y), cut to the ``keep`` asked for."""
    planner = FakePlanner(robot, **kwargs)
    ap = AutoPose(planner, YA, YB)
    ranked = ranked or {}
    ap._ranked = lambda orientation, start, goal, keep: [
        Y[i] for i in ranked.get((key(start), key(goal)), range(len(Y)))
    ][:keep]
    return ap, planner


def found_at(start, goal, *indices):
    return {(key(start), key(goal), Y[i].position) for i in indices}


# --- _reconfiguration_poses ---------------------------------------------------------------------


def test_candidates_are_searched_in_doubling_waves_among_those_reachable_from_ya(robot):
    ap, p = auto(robot)
    p.found = found_at(CA, CB, 5, 8)
    p.failing = {(key(CA), YA.position, Y[3].position)}
    assert ap._reconfiguration_poses(YA.orientation, CA, CB, YA, None, 1, 9) == [Y[5]]
    assert [w[2] for w in p.waves] == [[0], [1, 2], [4, 5, 6, 7]]


def test_candidates_are_searched_among_those_that_reach_yb_and_kept_in_rank_order(robot):
    ap, p = auto(robot)
    p.found = found_at(CA, CB, 1, 4, 6)
    p.failing = {(key(CB), Y[3].position, YB.position)}
    assert ap._reconfiguration_poses(YA.orientation, CA, CB, None, YB, 2, 9) == [Y[1], Y[4]]
    assert [w[2] for w in p.waves] == [[0, 1], [2, 4, 5, 6]]


def test_no_candidate_beyond_the_tries_is_searched(robot):
    ap, p = auto(robot)
    p.found = found_at(CA, CB, 6)
    assert ap._reconfiguration_poses(YA.orientation, CA, CB, YA, None, 1, 4) == []
    assert [w[2] for w in p.waves] == [[0], [1, 2], [3]]


@pytest.mark.parametrize(
    "found",
    [
        found_at(CA, CB, 6),  # the one pose: only beyond the tries
        found_at(CA, T, 6) | found_at(T, CB, 0),  # the first pose only beyond the tries
        found_at(CA, T, 0) | found_at(T, CB, 6),  # the second pose only beyond the tries
    ],
)
def test_routes_use_only_the_tries_best_candidates(robot, found):
    ap, p = auto(robot, tries=4)
    p.found = found
    assert ap._via(CA, None, CB) is None and ap._via(CA, T, CB) is None


# --- _via and _route_by --------------------------------------------------------------------------


def test_the_one_pose_route_is_reachable_from_ya(robot):
    """Objective "any": the first candidate reachable from ya in C_a."""
    ap, p = auto(robot, objective="any")
    p.failing = {(key(CA), YA.position, Y[0].position)}
    route = ap._via(CA, None, CB)
    y = Y[1]
    assert route.legs == [
        Move(cfg.canonical(CA), YA, y, p.path(CA, YA, y)),
        Reconfigure(y, p.search(CA, CB, y)),
        Move(cfg.canonical(CB), y, YB, p.path(CB, y, YB)),
    ]
    assert route.legs[1].sequence.goal == key(CB) and route.transitions == [] and route.score == 100.0


@pytest.mark.parametrize("objective", ["any", "tension-margin"])
def test_the_one_pose_route_reaches_yb_in_c_b(robot, objective):
    """The final move in C_b from the reconfiguration pose to yb is checked like the first one:
    candidates whose move fails are skipped, and with none left there is no one-pose route (it
    was once returned with that move failing and score -inf)."""
    ap, p = auto(robot, objective=objective)
    p.failing = {(key(CB), y.position, YB.position) for y in Y[:2]}
    route = ap._via(CA, None, CB)
    assert route.legs[1].pose == Y[2] and all(leg.path.ok for leg in route.legs[::2]) and route.score == 100.0
    ap, p = auto(robot, objective=objective)
    p.failing = {(key(CB), y.position, YB.position) for y in Y}
    assert ap._via(CA, None, CB) is None


def two_pose_planner(robot, objective):
    """Firsts (C_a -> T): y1 (y0 unreachable from ya), seconds (T -> C_b): y5, y6, y7 (y4 does not
    reach yb); the middle move y1 -> y5 fails."""
    ap, p = auto(robot, {(key(CA), key(T)): [0, 1], (key(T), key(CB)): [4, 5, 6, 7]}, objective=objective)
    p.failing = {
        (key(CA), YA.position, Y[0].position),
        (key(CB), Y[4].position, YB.position),
        (key(T), Y[1].position, Y[5].position),
    }
    return ap, p


def test_objective_any_takes_the_first_pair_in_rank_order_whose_middle_move_holds(robot):
    ap, p = two_pose_planner(robot, "any")
    p.seq_margins[(key(T), key(CB), Y[6].position)] = 50.0  # (y1, y7) would score more
    route = ap._via(CA, T, CB)
    y1, y6 = Y[1], Y[6]
    assert route.legs == [
        Move(cfg.canonical(CA), YA, y1, p.path(CA, YA, y1)),
        Reconfigure(y1, p.search(CA, T, y1)),
        Move(cfg.canonical(T), y1, y6, p.path(T, y1, y6)),
        Reconfigure(y6, p.search(T, CB, y6)),
        Move(cfg.canonical(CB), y6, YB, p.path(CB, y6, YB)),
    ]
    assert route.score == 50.0 and route.transitions == [cfg.canonical(T)]


def test_a_margin_objective_takes_the_best_route_after_its_middle_move(robot):
    """Bounds 100 (y1, y5), 90 (y1, y6), 70 (y1, y7); middle moves 30 and 80: (y1, y6) with 80,
    and (y1, y7) is not checked (its bound 70 cannot beat 80)."""
    ap, p = two_pose_planner(robot, "tension-margin")
    p.failing.discard((key(T), Y[1].position, Y[5].position))
    p.seq_margins[(key(T), key(CB), Y[6].position)] = 90.0
    p.seq_margins[(key(T), key(CB), Y[7].position)] = 70.0
    p.path_margins[(key(T), Y[1].position, Y[5].position)] = 30.0
    p.path_margins[(key(T), Y[1].position, Y[6].position)] = 80.0
    route = ap._via(CA, T, CB)
    assert route.score == 80.0 and route.legs[3].pose == Y[6]
    # a tie, the bound of (y1, y7) 20: the earlier pair (y1, y5) stays
    ap, p2 = two_pose_planner(robot, "tension-margin")
    p2.failing, p2.seq_margins, p2.path_margins = p.failing, p.seq_margins, p.path_margins
    p2.path_margins[(key(T), Y[1].position, Y[6].position)] = 30.0
    p2.seq_margins[(key(T), key(CB), Y[7].position)] = 20.0
    route = ap._via(CA, T, CB)
    assert route.score == 30.0 and route.legs[3].pose == Y[5]


# --- route ---------------------------------------------------------------------------------------


def test_a_failed_route_names_every_option(robot):
    ap, p = auto(robot)
    p.found = set()
    route, failures = ap.route(CA, CB)
    assert route is None and p.depths == []
    assert failures == [
        "no reconfiguration poses found for the final configuration (one reconfiguration pose)",
        f"no reconfiguration poses found for the transition configuration {cfg.format_cables(T)}",
    ]
    route, failures = ap.route(CA, CA)  # the direct segment first, from the top level
    assert route is None and p.depths == [0] and len(failures) == 2


# --- _ranked and _grid_margins -------------------------------------------------------------------


def level(p):
    """A margin level 0..3 of a position, with many ties."""
    n = np.round(np.asarray(p) * 10).astype(int)
    return (7 * n[:, 0] + 3 * n[:, 1] + n[:, 2]) % 4


class Margins:
    """evaluate_pairs replaced: "eigenvalue-margin" 10 * level(p) + 1, other objectives 40 - that
    (its reverse); the start and goal fail where the level is 0, every first step fails where it
    is 1 (the attach step succeeds elsewhere with 1000). Records the orientations."""

    def __init__(self, start, goal):
        self.sets = {key(start): "end", key(goal): "end"}
        self.orientations = []

    def __call__(self, robot, configurations, which, positions, orientation=None):
        self.orientations.append(orientation)
        lev = level(positions)
        kinds = [
            self.sets.get(key(configurations[w]), "attach" if len(configurations[w]) > 8 else "detach") for w in which
        ]

        def margin(objective):
            base = 10.0 * lev + 1 if objective == "eigenvalue-margin" else 40.0 - 10.0 * lev
            out = np.where([k == "end" for k in kinds], base, 1000.0)
            out[(lev == 0) & np.array([k == "end" for k in kinds])] = -np.inf
            out[
                np.array([k == "detach" for k in kinds]) | ((lev == 1) & np.array([k == "attach" for k in kinds]))
            ] = -np.inf
            return out

        return SimpleNamespace(margin=margin)


@pytest.mark.parametrize("objective", ["eigenvalue-margin", "tension-margin"])
def test_the_grid_is_ranked_by_the_weakest_margin_ties_in_grid_order(monkeypatch, robot, objective):
    margins = Margins(CA, CB)
    monkeypatch.setattr(auto_pose, "evaluate_pairs", margins)
    planner = FakePlanner(robot, objective=objective)
    planner.settings = dataclasses.replace(planner.settings, auto_pose_radius=0.3)
    ap = AutoPose(planner, Pose.of(YA.position, Q), Pose.of(YB.position, Q))
    lev = level(ap.grid)
    assert len(ap.grid) > 100
    score = 10.0 * lev + 1 if objective == "eigenvalue-margin" else 40.0 - 10.0 * lev
    expected = sorted((i for i in range(len(ap.grid)) if lev[i] >= 2), key=lambda i: -score[i])
    ranked = ap._ranked(Q, CA, CB, 40)
    assert [y.position for y in ranked] == [tuple(ap.grid[i]) for i in expected[:40]]
    assert all(y.orientation == pytest.approx(Q) for y in ranked)
    assert margins.orientations and all(o == Q for o in margins.orientations)
    everything = ap._ranked(Q, CA, CB, len(ap.grid))
    assert len(everything) == len(expected)  # none where every first step fails


def test_with_no_step_to_make_the_grid_is_ranked_by_the_set_alone(monkeypatch, robot):
    monkeypatch.setattr(auto_pose, "evaluate_pairs", Margins(CA, CA))
    planner = FakePlanner(robot, objective="eigenvalue-margin")
    ap = AutoPose(planner, YA, YB)
    lev = level(ap.grid)
    expected = sorted((i for i in range(len(ap.grid)) if lev[i] >= 1), key=lambda i: -lev[i])
    assert [y.position for y in ap._ranked(YA.orientation, CA, CA, 5)] == [tuple(ap.grid[i]) for i in expected[:5]]
