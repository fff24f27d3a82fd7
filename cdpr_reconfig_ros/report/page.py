"""The report's HTML page: the verdict at the top, the step table, the figures."""

from __future__ import annotations

from dataclasses import dataclass
from html import escape

from ..numfmt import general
from .run import RecordedRun
from .steps import StepRow, Verdict

COLUMNS = (
    "step",
    "action",
    "cable",
    "cables",
    "min tension [N]",
    "tension margin [N]",
    "min eigenvalue",
    "classification",
    "end [s]",
    "measured vs planned: largest |diff| [N]",
)
TEXT_COLUMNS = (1, 2, 7, 9)  # left-aligned: action, cable, classification, measured vs planned

STYLE = """
body { font-family: sans-serif; margin: 1.5em; color: #222; }
.verdict { padding: 0.8em 1em; border-radius: 4px; font-size: 1.15em; margin-bottom: 1em; }
.ok { background: #e3f4e3; border: 1px solid #5a5; }
.warning { background: #fdf3d8; border: 1px solid #c90; }
.problem { background: #fbe1e1; border: 1px solid #c33; }
table { border-collapse: collapse; margin: 1em 0; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; }
th { background: #eee; }
td.text { text-align: left; }
img { max-width: 100%; border: 1px solid #ddd; margin: 0.3em 0; }
figure { display: inline-block; margin: 0.5em; vertical-align: top; }
"""


@dataclass(frozen=True)
class Figure:
    file: str  # PNG name inside the output directory
    caption: str


def _fmt(x: float | None, digits: int = 6) -> str:
    return general(x, digits)


def row_cells(row: StepRow) -> list[str]:
    """The table cells of a row, as text (also the CLI's table)."""
    cable = "-" if row.cable is None else f"{row.cable[0]}:{row.cable[1]}"
    if row.tension_difference is None:
        diff = "not executed"
    else:
        diff = _fmt(row.tension_difference, 4) + ("" if row.configuration_matches else " (other cable set)")
    return [
        str(row.index),
        row.action,
        cable,
        str(row.cables),
        _fmt(row.min_tension),
        _fmt(row.tension_margin),
        _fmt(row.min_eigenvalue, 4),
        row.classification,
        "-" if row.end_time is None else f"{row.end_time:.2f}",
        diff,
    ]


def _table(rows: list[StepRow]) -> str:
    head = "".join(f"<th>{escape(c)}</th>" for c in COLUMNS)
    body = []
    for row in rows:
        cells = row_cells(row)
        body.append(
            "<tr>"
            + "".join(
                f'<td class="text">{escape(c)}</td>' if k in TEXT_COLUMNS else f"<td>{escape(c)}</td>"
                for k, c in enumerate(cells)
            )
            + "</tr>"
        )
    return f'<table id="steps"><tr>{head}</tr>\n' + "\n".join(body) + "\n</table>"


def _figures(figures: list[Figure]) -> str:
    return "\n".join(
        f'<figure><img src="{escape(f.file)}" alt="{escape(f.caption)}">'
        f"<figcaption>{escape(f.caption)}</figcaption></figure>"
        for f in figures
    )


def page(
    run: RecordedRun, verdict: Verdict, rows: list[StepRow], steps: list[Figure], plots: list[Figure], notes: list[str]
) -> str:
    """The whole index.html."""
    plan = run.plan
    facts = [f"bag: {run.bag}", "topics: " + (", ".join(run.topics) or "none of the report's topics")]
    if run.robot is not None:
        facts.append(f"robot: {run.robot.name}, f_min {run.robot.force_min:g} N, f_max {run.robot.force_max:g} N")
    if plan is not None:
        facts.append(
            f"plan: {plan.message}" + (f" ({run.plans} plans recorded; this is the last)" if run.plans > 1 else "")
        )
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        "<title>Reconfiguration run review</title>",
        f"<style>{STYLE}</style></head><body>",
        "<h1>Reconfiguration run review</h1>",
        f'<div class="verdict {verdict.severity}" id="verdict">{escape(verdict.text)}</div>',
        "<ul>" + "".join(f"<li>{escape(f)}</li>" for f in facts + notes) + "</ul>",
    ]
    if rows:
        parts += ["<h2>Steps</h2>", _table(rows)]
    if plots:
        parts += ["<h2>Over time</h2>", _figures(plots)]
    if steps:
        parts += ["<h2>Plan steps (3D)</h2>", _figures(steps)]
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
