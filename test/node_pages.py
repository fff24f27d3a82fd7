"""docs/nodes.md read back as data, shared by the tests of the node reference (the page against
the generator, ``test/lib``; the page against started nodes on the graph, ``test/ros``)."""

import re
from pathlib import Path

PAGE = Path(__file__).resolve().parent.parent / "docs" / "nodes.md"


def cells(line: str) -> list[str]:
    """The cells of a pipe-table row: escaped pipes and code marks undone."""
    return [c.strip().replace("\\|", "|").strip("`") for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]


def tables(text: str) -> dict[str, list[dict[str, str]]]:
    """Each ``###`` section's table as rows of {column: cell}; [] for a section without one.
    Raises AssertionError for a row whose cells do not match its header's."""
    found: dict[str, list[dict[str, str]]] = {}
    heading, header = None, None
    for line in text.splitlines():
        if line.startswith("#"):
            heading, header = (line[4:] if line.startswith("### ") else None), None
            if heading is not None:
                found[heading] = []
        elif heading is not None and line.startswith("|"):
            row = cells(line)
            if header is None:
                header = row
            elif not set(line) <= set("|-"):
                assert len(row) == len(header), f"{heading}: {len(row)} cells for {len(header)} columns: {line}"
                found[heading].append(dict(zip(header, row, strict=True)))
    return found


def endpoints(page: dict, node: str) -> dict[str, set[tuple[str, str]]]:
    """{direction or 'actions': {(absolute name, type)}} of one node as the page lists them."""
    listed: dict[str, set[tuple[str, str]]] = {"publishes": set(), "subscribes": set(), "serves": set(), "calls": set()}
    for kind in ("topic", "service"):
        for row in page[f"{node} {kind}s"]:
            listed[row["direction"]].add((row[kind], row["type"]))
    listed["actions"] = {(row["action"], row["type"]) for row in page[f"{node} actions"]}
    return listed
