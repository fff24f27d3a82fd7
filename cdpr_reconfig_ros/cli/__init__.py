"""``cdpr-reconfig``, the command line: ``cdpr-reconfig --help`` describes its conventions."""

from .main import build_parser, main

__all__ = ["build_parser", "main"]
