"""``cdpr-reconfig report``: the review report (HTML page with PNGs) of a recorded run."""

from __future__ import annotations

import argparse

JSON_KEYS = (
    "--json keys: index (path of index.html), images (PNG names in the output directory), step_images "
    "(one per plan step), verdict {severity: ok | warning | problem, text}, notes (what the report "
    "leaves out and why), steps (one object per plan step: index, action, cable, cables, min_tension, "
    "tension_margin, min_eigenvalue, classification, end_time, tension_difference, configuration_matches)."
)


def add_parser(sub) -> None:
    p: argparse.ArgumentParser = sub.add_parser(
        "report",
        help="review report (HTML + PNGs) of a recorded rosbag2 MCAP run",
        epilog=JSON_KEYS,
        description="Writes OUT/index.html with a 3D view per plan step, the cable tensions and the platform pose "
        "error over time and the step table, from the bag alone (the robot model comes from "
        "/cdpr/robot_description).",
    )
    p.add_argument("bag", metavar="DIR", help="rosbag2 bag directory (metadata.yaml + .mcap)")
    p.add_argument(
        "--output",
        required=True,
        metavar="OUT",
        help="directory to write index.html and the PNGs to (created; must be empty unless --force)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="write into a non-empty OUT, replacing a previous report's index.html and PNGs (other files stay)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.set_defaults(handler=run)


def format_report(report) -> str:
    from ..report.page import COLUMNS, row_cells

    lines = [f"verdict         {report.verdict.severity}: {report.verdict.text}"]
    lines += [f"note            {n}" for n in report.notes]
    if report.rows:
        cells = [list(COLUMNS[:-1]) + ["|measured - planned| [N]"]] + [row_cells(r) for r in report.rows]
        widths = [max(len(row[k]) for row in cells) for k in range(len(cells[0]))]
        lines += ["  ".join(c.rjust(w) for c, w in zip(row, widths, strict=False)) for row in cells]
    lines.append(f"report          {report.index} ({len(report.images)} images)")
    return "\n".join(lines)


def run(args) -> tuple[dict, str]:
    from dataclasses import asdict

    from ..report.write import write_report

    report = write_report(args.bag, args.output, force=args.force)
    payload = {
        "index": str(report.index),
        "images": list(report.images),
        "step_images": list(report.step_images),
        "verdict": asdict(report.verdict),
        "notes": list(report.notes),
        "steps": [{**asdict(r), "cable": None if r.cable is None else list(r.cable)} for r in report.rows],
    }
    return payload, format_report(report)
