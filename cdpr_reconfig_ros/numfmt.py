"""Number formatting for messages and tables: a value that rounds to zero prints as 0, never -0."""

from __future__ import annotations


def fixed(x: float, digits: int = 3) -> str:
    """``x`` with ``digits`` decimals; -1e-13 prints as 0.000, not -0.000."""
    text = f"{x:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0.0 else text


def general(x: float | None, digits: int = 6) -> str:
    """``x`` with ``digits`` significant digits ("-" for None); -0.0 prints as 0."""
    if x is None:
        return "-"
    return f"{x + 0.0:.{digits}g}"  # + 0.0 turns -0.0 into 0.0
