"""The parser of ``cdpr-reconfig`` and the dispatch to one module per group of commands.

Each command module (:mod:`.check`, :mod:`.workspace`, :mod:`.plan`) adds its sub-parser and
imports the heavy library modules only when its command runs, so ``--help`` and ``check`` start
fast. A new group of commands is a new module listed in ``COMMAND_MODULES``.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable

from ..errors import BagError, InputError, NoAnswer
from . import bag, bringup, check, live, operate, plan, report, workspace
from .common import Parser

COMMAND_MODULES = (check, workspace, plan, operate, bringup, report, bag, live)

DESCRIPTION = "Stability-checked cable reconfiguration planning for cable-driven parallel robots."

EPILOG = """\
conventions:
  cables      a:b,... (frame anchor id : platform anchor id), e.g. 1:1,3:2,4:3
  positions   x,y,z [m] of the platform origin in the global frame K0, inside the robot
              file's frame.bounds; write negatives as --position=-1,2,3
  orientation qx,qy,qz,qw, a unit quaternion (default 0,0,0,1)
  output      a readable table, or one JSON object with --json
  exit codes  0 the command ran (also for "not stable" or "no plan"), 2 bad input (the
              message on stderr names the argument, or the file, key and value), 130
              interrupted (Ctrl-C); the ROS commands request/status/execute: 0 answered,
              3 refused (an error code, or an execution refused/stopped/cancelled), 4 no
              service, action or topic answered within --timeout (execute then cancels
              its goal); bringup: 0 stopped, 4 a node not ready in time, 5 a node exited
              and was not restarted; record and replay stop with 0 on Ctrl-C or SIGTERM
              (the bag finalised), record with 2 when the bag cannot be written; execute
              treats SIGTERM as Ctrl-C (130); status exits 4 when a node is missing; any command whose
              output pipe closes (| head) stops quietly with 141
The robot and scenario file formats and the JSON keys of every command are documented in
docs/contract.md of the cdpr_reconfig_ros repository; `cdpr-reconfig COMMAND --help` lists
the options of one command."""


def build_parser() -> argparse.ArgumentParser:
    """The parser; its errors are one line naming the argument, its numbers ASCII (:class:`.common.Parser`)."""
    parser = Parser(
        prog="cdpr-reconfig",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for module in COMMAND_MODULES:
        module.add_parser(sub)
    return parser


NO_ANSWER = 4  # the ROS commands: no service, action or topic answered within --timeout
BROKEN_PIPE = 141  # 128 + SIGPIPE, what a shell reports for a writer whose reader went away


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns the exit code (0 ran, 2 bad input, 130 interrupted, 141 the
    output pipe closed; the ROS commands add 3 refused and 4 no answer, see :mod:`.operate` and
    :mod:`.bringup`)."""
    try:
        try:
            code = _run(argv)
        finally:  # also for argparse's SystemExit after --help
            sys.stdout.flush()
    except BrokenPipeError:
        # The reader of stdout is gone (``| head``): no traceback, and no second error when the
        # interpreter flushes stdout at exit (the recipe of the Python docs, signal module).
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return BROKEN_PIPE
    return code


def _run(argv: list[str] | None) -> int:
    from .common import dumps

    try:
        args = build_parser().parse_args(argv)
        handler: Callable = args.handler
        payload, table, *code = handler(args)
    except InputError as exc:
        print(f"cdpr-reconfig {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BagError as exc:  # a bag found unreadable while it is read (replay): the bag argument
        print(f"cdpr-reconfig {args.command}: error: DIR: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("cdpr-reconfig: interrupted", file=sys.stderr)
        return 130
    except NoAnswer as exc:
        print(f"cdpr-reconfig {args.command}: no answer: {exc}", file=sys.stderr)
        return NO_ANSWER
    print(dumps(payload) if args.json else table)
    return code[0] if code else 0
