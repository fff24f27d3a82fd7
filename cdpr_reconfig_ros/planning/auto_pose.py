"""Automatic reconfiguration poses (the paper's future work): chosen on a grid around the path.

For C_a at y_a -> C_b at y_b the platform moves in C_a to a reconfiguration pose y1, reconfigures
there (to C_b, or to a transition set M and again at y2 to C_b), and moves in C_b to y_b. The
candidate poses form a lattice within ``auto_pose_radius`` of the straight path (inside the frame
box, plus both end positions), ranked by the margins of the sets involved; the margins on the grid
are cached per (cable set, orientation), evaluated in one criterion call per CHUNK pairs with the
budget charged before each, and the sequences of candidate poses searched in lockstep waves.
Moves and sequences go through the :class:`.search.Planner` that owns this search (its caches,
its budget, its count of evaluated poses).
"""

from __future__ import annotations

import itertools

import numpy as np

from .. import configuration as cfg
from ..budget import CHUNK
from ..kinematics import Pose
from ..robot import PlannerSettings, RobotModel
from ..stability.criterion import evaluate_pairs
from .routes import Move, Reconfigure, Route
from .search import Planner
from .sequence import next_states


def grid(robot: RobotModel, settings: PlannerSettings, ya: Pose, yb: Pose) -> np.ndarray:
    """Candidate positions (n, 3) [m]: a lattice within auto_pose_radius of the straight path,
    inside the frame box, plus both end positions."""
    p0, p1 = np.asarray(ya.position), np.asarray(yb.position)
    lo, hi = np.minimum(p0, p1) - settings.auto_pose_radius, np.maximum(p0, p1) + settings.auto_pose_radius
    ticks = [np.arange(lo[k], hi[k] + 1e-12, settings.auto_pose_spacing) for k in range(3)]
    pts = np.stack(np.meshgrid(*ticks, indexing="ij"), axis=-1).reshape(-1, 3)
    d = p1 - p0
    t = np.clip(((pts - p0) @ d) / max(d @ d, 1e-12), 0.0, 1.0)
    near = np.linalg.norm(pts - (p0 + t[:, None] * d), axis=1) <= settings.auto_pose_radius + 1e-9
    inside = np.all((pts > robot.bounds_min) & (pts < robot.bounds_max), axis=1)
    return np.vstack([p0, p1, pts[near & inside]])


class AutoPose:
    """The auto-pose search of one planning call from y_a to y_b: its grid and its grid margins."""

    def __init__(self, planner: Planner, ya: Pose, yb: Pose):
        self.planner, self.ya, self.yb = planner, ya, yb
        self.grid = grid(planner.robot, planner.settings, ya, yb)  # candidate positions [m]
        self._margins: dict = {}  # (set, orientation) -> margins (len(grid),), NaN: not yet

    def route(self, ca, cb) -> tuple[Route | None, list[str]]:
        """Best route C_a at y_a -> C_b at y_b with reconfiguration poses from the grid, or None with
        the failure reasons; with the same set at both ends the direct move comes first (a detour
        only when it fails)."""
        p, ya, yb = self.planner, self.ya, self.yb
        if frozenset(ca) == frozenset(cb):
            route, _ = p.segment(ca, ya, cb, yb, 0)
            if route is not None:
                return route, []
        failures = []
        options: list[tuple[str, cfg.Configuration | None]] = [("final configuration (one reconfiguration pose)", None)]
        options += [(f"transition configuration {cfg.format_cables(t)}", t) for t in p.transitions(ca, cb)]
        for label, moving in options:
            route = self._via(ca, moving, cb)
            if route is not None:
                return route, []
            failures.append(f"no reconfiguration poses found for the {label}")
        return None, failures

    def _via(self, ca, moving, cb) -> Route | None:
        """Best route with reconfiguration poses from the grid; ``moving`` None: one pose for all.

        Pose pairs are tried by their bound from the sequences and the moves in C_a and C_b (all
        known from choosing the poses), so the move in ``moving`` between them is checked only
        while a pair can beat the best route (objective "any": in order, the first route wins).
        """
        p, ya, yb = self.planner, self.ya, self.yb
        keep, tries = p.settings.auto_pose_keep, p.settings.auto_pose_candidates
        if moving is None:
            pairs = [(y, y) for y in self._reconfiguration_poses(ya.orientation, ca, cb, ya, yb, keep, tries)]
        else:
            firsts = self._reconfiguration_poses(ya.orientation, ca, moving, ya, None, keep, tries)
            seconds = self._reconfiguration_poses(yb.orientation, moving, cb, None, yb, keep, tries)
            pairs = [(y1, y2) for y1 in firsts for y2 in seconds]
        routes = [self._route_by(ca, moving, cb, y1, y2) for y1, y2 in pairs]
        order = list(range(len(routes)))
        if p.objective != "any":
            order.sort(key=lambda i: -routes[i].score)
        best = None
        for i in order:
            route = routes[i]
            if best is not None and route.score <= best.score:
                break
            if moving is not None:
                y1, y2 = pairs[i]
                middle = p.path(moving, y1, y2)
                if not middle.ok:
                    continue
                route.legs[2:2] = [Move(cfg.canonical(moving), y1, y2, middle)]
                route.score = min(route.score, middle.bottleneck)
            if p.objective == "any":
                return route
            if best is None or route.score > best.score:
                best = route
        return best

    def _route_by(self, ca, moving, cb, y1: Pose, y2: Pose) -> Route:
        """The route C_a: y_a -> y1, reconfigure to ``moving`` (or C_b), [at y2 to C_b], C_b: y2 -> y_b,
        without the move y1 -> y2 (added by the caller); its score so far."""
        p = self.planner
        lead, tail = p.path(ca, self.ya, y1), p.path(cb, y2, self.yb)
        first = p.search(ca, cb if moving is None else moving, y1)
        legs = [Move(cfg.canonical(ca), self.ya, y1, lead), Reconfigure(y1, first)]
        scores = [lead.bottleneck, first.bottleneck, tail.bottleneck]
        if moving is not None:
            second = p.search(moving, cb, y2)
            legs.append(Reconfigure(y2, second))
            scores.append(second.bottleneck)
        legs.append(Move(cfg.canonical(cb), y2, self.yb, tail))
        return Route(legs, min(scores), [] if moving is None else [cfg.canonical(moving)])

    def _reconfiguration_poses(self, orientation, start, goal, come_from, go_to, keep, tries) -> list[Pose]:
        """Up to ``keep`` grid poses (best margins of start and goal first, ``tries`` at most) where
        start -> goal has a sequence and the platform can come from / go to the given pose in
        start / goal. The searches run in waves in lockstep, the first of ``keep`` poses, each
        further one twice as large (failing searches are common near symmetric poses); the poses
        found are the first ones in rank order."""
        p = self.planner
        reachable = (
            y
            for y in self._ranked(orientation, start, goal, tries)
            if (come_from is None or p.path(start, come_from, y).ok) and (go_to is None or p.path(goal, y, go_to).ok)
        )
        found: list[Pose] = []
        size = keep
        while len(found) < keep and (wave := list(itertools.islice(reachable, size))):
            found += [y for y, seq in zip(wave, p.searches(start, goal, wave, best=True), strict=False) if seq.found]
            size *= 2
        return found[:keep]

    def _ranked(self, orientation, start, goal, keep: int) -> list[Pose]:
        """Up to ``keep`` grid poses by the weakest of: the margins of start and goal, and the best
        first step start -> goal; poses where every first step fails are left out (no sequence
        starts there; common at symmetric poses)."""
        p = self.planner
        steps = next_states(frozenset(start), frozenset(goal), p.max_cables, p.settings.one_cable_per_frame_anchor)
        idx = np.arange(len(self.grid))
        score = self._grid_margins([start, goal], orientation, idx).min(axis=0)
        idx, score = idx[score > -np.inf], score[score > -np.inf]  # the workspace intersection
        if steps and len(idx):
            score = np.minimum(score, self._grid_margins([k for _, _, k in steps], orientation, idx).max(axis=0))
        order = [i for i in np.argsort(-score, kind="stable") if score[i] > -np.inf][:keep]
        return [Pose.of(self.grid[idx[i]], orientation) for i in order]

    def _grid_margins(self, sets, orientation, idx: np.ndarray) -> np.ndarray:
        """Margins (len(sets), len(idx)) of cable sets at the grid positions ``idx``; every
        (set, position) is evaluated once per plan, the missing pairs in one criterion call per
        CHUNK, the budget charged before each. The planner's only criterion calls besides its
        sequences and paths."""
        p = self.planner
        keys = [(frozenset(c), tuple(orientation)) for c in sets]
        missing = []
        for key in dict.fromkeys(keys):
            known = self._margins.setdefault(key, np.full(len(self.grid), np.nan))
            missing += [(key, j) for j in idx[np.isnan(known[idx])]]
        for start in range(0, len(missing), CHUNK):  # chunks: the budget is charged between them
            part = missing[start : start + CHUNK]
            p.budget.charge(len(part))
            unique = list(dict.fromkeys(key for key, _ in part))
            which = [unique.index(key) for key, _ in part]
            batch = evaluate_pairs(
                p.robot, [cfg.canonical(k[0]) for k in unique], which, self.grid[[j for _, j in part]], orientation
            )
            p.pose_evaluations += len(part)
            for (key, j), margin in zip(part, batch.margin(p.objective), strict=False):
                self._margins[key][j] = margin
        return np.array([self._margins[key][idx] for key in keys])
