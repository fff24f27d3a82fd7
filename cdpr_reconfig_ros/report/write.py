"""Writing the review report of a bag: OUT/index.html and its PNGs, with a progress bar."""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from .page import Figure, page
from .run import WINCH_TOPIC, RecordedRun, read_run
from .steps import StepRow, Verdict, step_ends, step_rows, verdict

OUTPUT = "--output"
INDEX = "index.html"
TENSIONS_PNG = "tensions.png"
POSE_ERROR_PNG = "pose_error.png"
STEP_PREFIX = "step_"


@dataclass(frozen=True)
class Report:
    index: Path  # OUT/index.html
    images: tuple[str, ...]  # PNG names in OUT, in page order
    step_images: tuple[str, ...]  # one per plan step
    verdict: Verdict
    rows: tuple[StepRow, ...]
    notes: tuple[str, ...]  # what the report leaves out and why


def _report_files(out: Path) -> list[Path]:
    return [
        p
        for p in out.iterdir()
        if p.name == INDEX
        or (p.suffix == ".png" and (p.name.startswith(STEP_PREFIX) or p.name in (TENSIONS_PNG, POSE_ERROR_PNG)))
    ]


def prepare_output(out: str | Path, force: bool) -> Path:
    """Create ``out``; a non-empty ``out`` is refused unless ``force``, which removes a previous
    report's index.html and PNGs (other files stay). InputError naming ``--output``."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(OUTPUT, f"{out} exists and is not a directory")
    if out.is_dir() and any(out.iterdir()):
        if not force:
            raise InputError(
                OUTPUT, f"{out} is not empty; choose a new directory or pass --force to replace the report in it"
            )
        for p in _report_files(out):
            p.unlink()
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise InputError(OUTPUT, f"cannot write to {out}: {exc.strerror or exc}") from None
    return out


def _tasks(run: RecordedRun, out: Path) -> tuple[list, list[Figure], list[Figure], list[str]]:
    """The figures to render (callables writing one PNG each), their captions, and notes."""
    from . import figures as fig

    ends = step_ends(run.plan, run.statuses) if run.plan is not None else {}
    tasks: list[Callable[[], None]] = []
    steps: list[Figure] = []
    plots: list[Figure] = []
    notes: list[str] = []
    winches, robot = run.winches, run.robot
    if winches is not None:
        tasks.append(lambda: fig.tension_figure(winches, robot, ends, out / TENSIONS_PNG))
        plots.append(Figure(TENSIONS_PNG, "cable tensions over time"))
    else:
        notes.append(f"no {WINCH_TOPIC} in the bag: no tension plot")
    if fig.has_pose_errors(run):
        tasks.append(lambda: fig.pose_error_figure(run, ends, out / POSE_ERROR_PNG))
        plots.append(Figure(POSE_ERROR_PNG, "platform pose error over time"))
    else:
        notes.append("no execution status and no estimated pose in the bag: no pose error plot")
    plan = run.plan
    if plan is not None and plan.steps:
        if robot is None:
            notes.append("no robot model (/cdpr/robot_description) in the bag: no 3D step views, no tension margins")
        else:
            views = functools.cache(lambda: fig.StepViews(robot, plan, fig.tension_norm(plan)))

            def view(index: int, path: Path) -> None:  # the figure is made by the first view rendered
                views().save(index, path)

            width = len(str(len(plan.steps) - 1))
            for i, step in enumerate(plan.steps):
                name = f"{STEP_PREFIX}{i:0{width}d}.png"
                tasks.append(functools.partial(view, i, out / name))
                what = "" if step.cable is None else f" {step.cable[0]}:{step.cable[1]}"
                steps.append(Figure(name, f"step {i}: {step.action}{what}"))
    return tasks, steps, plots, notes


def write_report(bag_dir: str | Path, out: str | Path, force: bool = False, progress: bool = True) -> Report:
    """Read the bag, render the figures (progress bar on stderr) and write ``out``/index.html."""
    from tqdm import tqdm

    run = read_run(bag_dir)
    out = prepare_output(out, force)
    tasks, steps, plots, notes = _tasks(run, out)
    for task in tqdm(tasks, desc="rendering report", unit="figure", file=sys.stderr, disable=not progress):
        task()
    rows = step_rows(run)
    v = verdict(run)
    index = out / INDEX
    index.write_text(page(run, v, rows, steps, plots, notes), encoding="utf-8")
    return Report(
        index, tuple(f.file for f in plots + steps), tuple(f.file for f in steps), v, tuple(rows), tuple(notes)
    )
