"""The report's figures (matplotlib's object API on Agg canvases, no pyplot): a 3D view per plan
step, the cable tensions over time and the platform's pose error over time. Each writes one PNG."""

from __future__ import annotations

from itertools import product
from pathlib import Path
from typing import cast

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.image import imsave

from ..kinematics import quaternion_to_matrix
from ..robot import RobotModel
from .run import WINCH_TOPIC, PoseSeries, RecordedPlan, RecordedRun, WinchSeries
from .steps import StepEnd

DPI = 100
CMAP = colormaps["viridis"]


def _box_edges(lo: np.ndarray, hi: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """The 12 edges of the axis-aligned box [lo, hi] as pairs of corners."""
    corners = [np.array(c) for c in product(*zip(lo, hi, strict=False))]
    return [(a, b) for i, a in enumerate(corners) for b in corners[i + 1 :] if np.sum(a != b) == 1]


def _figure(**kwargs) -> Figure:
    """A figure on its own Agg canvas: no pyplot (no global figure registry to close, and none of
    its per-close garbage collection)."""
    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: Path) -> None:
    fig.savefig(path, dpi=DPI)


def tension_norm(plan: RecordedPlan) -> Normalize:
    """One colour scale [N] for the planned tensions of every step, so the views compare."""
    values = [f for s in plan.steps for f in s.tensions] or [0.0, 1.0]
    lo, hi = min(values), max(values)
    return Normalize(lo, hi if hi > lo else lo + 1.0)


class StepViews:
    """3D views of the plan steps on one figure: frame box, anchors, labels, axes and colour bar
    (the same in every view) are drawn once; each view restores that background and draws the
    platform box at the step's pose, the cables coloured by planned tension (the cable being
    attached thick, the one being detached dotted grey) and the title over it (Agg blitting,
    about ten times faster than a figure per step)."""

    def __init__(self, robot: RobotModel, plan: RecordedPlan, norm: Normalize):
        self.robot, self.plan, self.norm = robot, plan, norm
        self.fig = _figure(figsize=(7.5, 6.0), dpi=DPI)
        self.canvas = cast(FigureCanvasAgg, self.fig.canvas)
        ax = self.ax = self.fig.add_subplot(projection="3d")
        lo, hi = robot.frame_anchors.min(axis=0), robot.frame_anchors.max(axis=0)
        for a, b in _box_edges(lo, hi):
            ax.plot(*np.transpose([a, b]), color="0.55", linewidth=1.0)
        fa = robot.frame_anchors
        ax.scatter(fa[:, 0], fa[:, 1], fa[:, 2], color="black", s=12, depthshade=False)
        for anchor_id, p in zip(robot.frame_ids, fa, strict=False):
            ax.text(p[0], p[1], p[2] + 0.08, str(anchor_id), fontsize=7, color="0.25")
        ax.set_box_aspect(tuple(np.maximum(hi - lo, 1e-3)))
        ax.set(
            xlabel="x [m]",
            ylabel="y [m]",
            zlabel="z [m]",
            xlim=(lo[0], hi[0]),
            ylim=(lo[1], hi[1]),
            zlim=(lo[2], hi[2]),
        )
        ax.view_init(elev=22, azim=-62)
        bar = self.fig.colorbar(ScalarMappable(norm=norm, cmap=CMAP), ax=ax, shrink=0.6, pad=0.08)
        bar.set_label("planned cable tension [N]")
        self.title = ax.set_title("step\nplatform", fontsize=10, alpha=0.0)  # placed as a real one, unseen
        self.canvas.draw()  # fixes the projection the step artists are drawn with
        self.background = self.canvas.copy_from_bbox(self.fig.bbox)
        self.title.set_alpha(1.0)
        self.platform_box = _box_edges(robot.platform_anchors.min(axis=0), robot.platform_anchors.max(axis=0))

    def _lines(self, index: int) -> list:
        """The step's artists (not added to the axes' own draw list)."""
        step, robot, ax = self.plan.steps[index], self.robot, self.ax
        rot = quaternion_to_matrix(step.orientation)

        def line(a, b, **style):
            (artist,) = ax.plot(*np.transpose([a, b]), **style)
            artist.remove()  # drawn by hand over the background, then gone
            artist.axes, artist.figure = ax, self.fig
            return artist

        def ends(cable):
            return robot.frame_anchor(cable[0]), step.position + rot @ robot.platform_anchors[
                robot.platform_index(cable[1])
            ]

        lines = [
            line(step.position + rot @ a, step.position + rot @ b, color="tab:red", linewidth=1.5)
            for a, b in self.platform_box
        ]
        for cable, f in zip(step.configuration, step.tensions, strict=False):
            width = 3.2 if step.action == "attach" and cable == step.cable else 1.6
            lines.append(line(*ends(cable), color=CMAP(self.norm(f)), linewidth=width))
        if step.action == "detach":
            lines.append(line(*ends(step.cable), color="0.5", linewidth=1.4, linestyle=":"))
        return lines

    def save(self, index: int, path: Path) -> None:
        """Write the view of plan step ``index`` as a PNG."""
        step, p = self.plan.steps[index], self.plan.steps[index].position
        what = "" if step.cable is None else f" {step.cable[0]}:{step.cable[1]}"
        canvas = self.canvas
        canvas.restore_region(self.background)
        for artist in self._lines(index):
            self.ax.draw_artist(artist)
        self.title.set_text(
            f"step {index}: {step.action}{what} — {len(step.configuration)} cables, {step.classification}\n"
            f"platform at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m"
        )
        self.fig.draw_artist(self.title)
        imsave(path, np.asarray(canvas.buffer_rgba()))  # the pixels as drawn, one to one


def _ends_label(ends: dict[int, StepEnd]) -> str:
    return "; step ends grey" if ends else ""


def _mark_steps(ax, ends: dict[int, StepEnd]) -> None:
    """The step ends as grey vertical lines over the panel's height, one collection (an
    ``axvline`` each costs a line per step per panel; the x limits cover them either way)."""
    times = [end.time for end in ends.values()]
    ax.vlines(times, 0.0, 1.0, transform=ax.get_xaxis_transform(), colors="0.75", linewidth=0.7, zorder=0)


def _margins(fig, left: float, right: float, bottom: float, top: float, wspace: float, hspace: float) -> None:
    """Fixed subplot margins [inch] (spacing as a fraction of a panel): what ``tight_layout``
    finds for these panels, without its layout pass (a full draw of every panel)."""
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left / w, bottom / h, 1.0 - right / w, 1.0 - top / h, wspace, hspace)


def tension_figure(winches: WinchSeries, robot: RobotModel | None, ends: dict[int, StepEnd], path: Path) -> None:
    """One panel per cable (connection a:b): its measured tension over time, f_min and f_max
    dashed (when the robot model is known), the step ends as grey vertical lines."""
    cables = winches.cables()
    cols = 4 if len(cables) > 4 else max(len(cables), 1)
    rows = max(-(-len(cables) // cols), 1)
    fig = _figure(figsize=(3.2 * cols, 2.1 * rows + 0.6))
    axes = fig.subplots(rows, cols, sharex=True, sharey=True, squeeze=False)
    for ax, cable in zip(axes.flat, cables, strict=False):
        _mark_steps(ax, ends)
        ax.plot(winches.times, winches.cable_tension(cable), color="tab:blue", linewidth=1.2)
        if robot is not None:
            for f in (robot.force_min, robot.force_max):
                ax.axhline(f, color="tab:red", linestyle="--", linewidth=0.9)
        ax.set_title(f"cable {cable[0]}:{cable[1]}", fontsize=9)
        ax.tick_params(labelsize=7)
    for ax in axes.flat[len(cables) :]:
        ax.set_axis_off()
    for ax in axes[-1]:
        ax.set_xlabel("time [s]", fontsize=8)
    for ax in axes[:, 0]:
        ax.set_ylabel("tension [N]", fontsize=8)
    limits = "" if robot is None else f"; f_min {robot.force_min:g} N, f_max {robot.force_max:g} N dashed red"
    fig.suptitle(f"measured cable tensions ({WINCH_TOPIC}){limits}{_ends_label(ends)}", fontsize=10)
    _margins(fig, left=0.75, right=0.15, bottom=0.5, top=0.55, wspace=0.08, hspace=0.35)
    _save(fig, path)


def _rotation_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N,) angle [rad] between unit quaternions a and b, (N, 4) each."""
    dot = np.clip(np.abs(np.sum(a * b, axis=1)), 0.0, 1.0)
    return 2.0 * np.arccos(dot)


def _estimate_errors(estimated: PoseSeries, truth: PoseSeries) -> tuple[np.ndarray, np.ndarray]:
    """Position [m] and orientation [rad] error of the estimate against the simulated pose of the
    same tick: matched by header stamp (both carry the winch state's), interpolated in between
    (orientation: nearest sample). Receive times would pair poses a tick apart while moving."""
    order = np.argsort(truth.stamps, kind="stable")
    stamps, positions = truth.stamps[order], truth.positions[order]
    truth_p = np.column_stack([np.interp(estimated.stamps, stamps, positions[:, k]) for k in range(3)])
    nearest = order[np.clip(np.searchsorted(stamps, estimated.stamps), 0, len(stamps) - 1)]
    return (
        np.linalg.norm(estimated.positions - truth_p, axis=1),
        _rotation_angle(estimated.orientations, truth.orientations[nearest]),
    )


def has_pose_errors(run: RecordedRun) -> bool:
    return bool(run.statuses) or (run.estimated is not None and run.platform is not None)


def pose_error_figure(run: RecordedRun, ends: dict[int, StepEnd], path: Path) -> None:
    """Position [mm] and orientation [mrad] error over time: simulated vs planned (from the
    execution status) and, when recorded, estimated vs simulated."""
    fig = _figure(figsize=(9.0, 5.5))
    top, bottom = fig.subplots(2, 1, sharex=True)
    for ax in (top, bottom):
        _mark_steps(ax, ends)
    if run.statuses:
        t = [s.time for s in run.statuses]
        top.step(
            t,
            [s.position_error * 1e3 for s in run.statuses],
            where="post",
            color="tab:blue",
            label="simulated vs planned (execution status)",
        )
        bottom.step(
            t,
            [s.orientation_error * 1e3 for s in run.statuses],
            where="post",
            color="tab:blue",
            label="simulated vs planned (execution status)",
        )
    if run.estimated is not None and run.platform is not None:
        dp, dq = _estimate_errors(run.estimated, run.platform)
        top.plot(run.estimated.times, dp * 1e3, color="tab:orange", label="estimated vs simulated")
        bottom.plot(run.estimated.times, dq * 1e3, color="tab:orange", label="estimated vs simulated")
    top.set_ylabel("position error [mm]")
    bottom.set_ylabel("orientation error [mrad]")
    bottom.set_xlabel("time [s]")
    top.legend(fontsize=8, loc="upper right")
    top.set_title(f"platform pose error{_ends_label(ends)}", fontsize=10)
    _margins(fig, left=0.8, right=0.15, bottom=0.55, top=0.4, wspace=0.0, hspace=0.08)
    _save(fig, path)
