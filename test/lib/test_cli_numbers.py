"""The command line's numbers and errors: every number an argument takes is ASCII decimal notation
(Python's int()/float() also take ``1_6``, full-width and Arabic-Indic digits: refused, exit 2,
one line naming the argument and the value), and every argparse error is that one line too;
``--help`` is argparse's own."""

from __future__ import annotations

import argparse
import importlib
import subprocess
import sys
from pathlib import Path

import pytest
from physics_cases import C_INIT, ROBOT_FILE

from cdpr_reconfig_ros import cli
from cdpr_reconfig_ros import configuration as cfg
from cdpr_reconfig_ros.cli.common import decimal_float, decimal_int
from cdpr_reconfig_ros.errors import InputError

ROBOT = ["--robot", str(ROBOT_FILE)]
CABLES = cfg.format_cables(C_INIT)
cli_main = importlib.import_module("cdpr_reconfig_ros.cli.main")  # the module (cli.main is the function)
#: What int()/float() read as numbers though no ASCII decimal notation: an underscore, full-width,
#: Arabic-Indic and Devanagari digits, a no-break space
NOT_ASCII = ["1_6", "１６", "١٦", "१६", "\u00a016"]


def run(argv: list[str], capsys) -> tuple[int, str]:
    """Exit code and stderr of ``cdpr-reconfig ARGV`` in this process (argparse exits by SystemExit)."""
    try:
        code = cli.main(argv)
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err


def one_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, err
    return lines[0]


@pytest.mark.parametrize("text", NOT_ASCII)
def test_python_reads_these_as_numbers(text):
    """What the refusals below guard against: the built-in conversions accept them."""
    assert int(text) == 16 and float(text) == 16.0


@pytest.mark.parametrize("text", NOT_ASCII + ["", " ", "1e", "0x10", "1.2.3", "- 1", "ｉｎｆ", "1,5"])
def test_decimal_conversions_refuse_all_but_ascii_notation(text):
    with pytest.raises(ValueError):
        decimal_float(text)
    with pytest.raises(ValueError):
        decimal_int(text)


@pytest.mark.parametrize(
    "text, value",
    [("12", 12.0), ("-3", -3.0), ("+4", 4.0), ("1.5", 1.5), (".5", 0.5), ("5.", 5.0), ("1e-3", 1e-3), (" 2E3\t", 2e3)],
)
def test_decimal_float_takes_ascii_notation(text, value):
    assert decimal_float(text) == value


def test_decimal_int_takes_ascii_digits_and_floats_take_nan_and_inf():
    assert [decimal_int(t) for t in ("12", "-3", "+4", " 007 ")] == [12, -3, 4, 7]
    for text in ("1.5", "1e3"):
        with pytest.raises(ValueError):
            decimal_int(text)
    assert decimal_float("inf") == float("inf") and decimal_float("-Infinity") == float("-inf")
    assert decimal_float("NaN") != decimal_float("nan")  # left to each option's range check


@pytest.mark.parametrize("digits", ["１:１", "١:١", "1_6:1", "1:\u00a01", "\u30001:1"])
def test_cable_lists_take_ascii_ids_only(digits):
    with pytest.raises(InputError, match="ASCII digits") as exc:
        cfg.parse_cables(f"{digits},3:2")
    assert exc.value.field == "--cables" and repr(digits.strip()) in str(exc.value)
    assert cfg.parse_cables(" 1:1, 3 : 2,+4:3") == ((1, 1), (3, 2), (4, 3))


#: (arguments before the bad value, the option, a good value whose first number is replaced)
CASES = [
    (["check", *ROBOT, "--position", "1.35,2,1.83"], "--cables", CABLES),
    (["check", *ROBOT, "--cables", CABLES], "--position", "1,2,1.83"),
    (["check", *ROBOT, "--cables", CABLES, "--position", "1.35,2,1.83"], "--orientation", "0,0,0,1"),
    (["workspace", *ROBOT, "--cables", CABLES], "--start", "1,2,1.83"),
    (["workspace", *ROBOT, "--cables", CABLES], "--depth", "1"),
    (["workspace", *ROBOT, "--cables", CABLES], "--tolerance", "1"),
    (["plan", *ROBOT, "--final", CABLES, "--initial-position", "1.35,2,1.83", "--final-position", "1,2,1"],
     "--initial", CABLES),
    (["plan", *ROBOT, "--initial", CABLES, "--initial-position", "1.35,2,1.83", "--final-position", "1,2,1"],
     "--final", CABLES),
    (["plan", *ROBOT, "--initial", CABLES, "--final-position", "1,2,1"], "--initial-position", "1,2,1.83"),
    (["plan", *ROBOT, "--initial", CABLES, "--initial-position", "1.35,2,1.83", "--final-position", "1,2,1"],
     "--final-orientation", "0,0,0,1"),
    (["plan", *ROBOT, "--scenario", "experiment_1"], "--max-cables", "1"),
    (["plan", *ROBOT, "--scenario", "experiment_1"], "--budget-s", "1"),
    (["plan", *ROBOT, "--scenario", "experiment_1"], "--budget-evaluations", "1"),
    (["request"], "--goal", CABLES),
    (["request"], "--goal-position", "1,2,1.83"),
    (["request", "--goal-position", "1,2,1.83"], "--goal-orientation", "0,0,0,1"),
    (["request", "--goal", CABLES], "--max-cables", "1"),
    (["request", "--goal", CABLES], "--timeout", "1"),
    (["status"], "--timeout", "1"),
    (["execute"], "--timeout", "1"),
    (["live"], "--port", "1"),
    (["replay", "DIR"], "--rate", "1"),
    (["replay", "DIR"], "--start", "1"),
    (["bringup"], "--ready-timeout", "1"),
    (["bringup"], "--live", "1"),
]  # fmt: skip


@pytest.mark.parametrize("bad", ["１", "١", "1_1"])
@pytest.mark.parametrize("before, option, good", CASES, ids=[f"{c[0][0]} {c[1]}" for c in CASES])
def test_every_numeric_argument_refuses_non_ascii_numbers_in_one_line(before, option, good, bad, capsys):
    value = bad + good[1:]
    code, err = run([*before, f"{option}={value}"], capsys)
    line = one_line(err)
    assert code == 2 and line.startswith(f"cdpr-reconfig {before[0]}: error: {option}: "), line
    assert repr(value) in line or repr(f"{bad}{good[1:].split(',')[0]}") in line, line


@pytest.mark.parametrize(
    "argv, start",
    [
        (["plan", *ROBOT, "--max-cables", "x"], "cdpr-reconfig plan: error: --max-cables: invalid int value: 'x'"),
        (["check", *ROBOT], "cdpr-reconfig check: error: --cables, --position: required"),
        (["nosuch"], "cdpr-reconfig: error: command: invalid choice: 'nosuch' (choose from 'check', "),
        ([], "cdpr-reconfig: error: command: required"),
        (["check", *ROBOT, "--cables", CABLES, "--position", "1,2,1", "extra", "more"],
         "cdpr-reconfig check: error: extra: unrecognized argument; also more"),
        (["status", "--bogus"], "cdpr-reconfig status: error: --bogus: unrecognized argument"),
        (["workspace", *ROBOT, "--cables", CABLES, "--kind", "x"], "cdpr-reconfig workspace: error: --kind: invalid "),
        (["check", *ROBOT, "--cables"], "cdpr-reconfig check: error: --cables: expected one argument"),
        (["plan", *ROBOT, "--fin", "1:1"], "cdpr-reconfig plan: error: --fin: ambiguous option, could match --final"),
    ],
)  # fmt: skip
def test_argparse_errors_are_one_line_naming_the_argument(argv, start, capsys):
    code, err = run(argv, capsys)
    line = one_line(err)
    assert code == 2 and line.startswith(start), line
    assert "usage:" not in err


def test_the_console_script_prints_one_line_and_exits_2():
    script = Path(sys.executable).parent / "cdpr-reconfig"
    done = subprocess.run([str(script), "plan", *ROBOT, "--max-cables=١٢"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr == "cdpr-reconfig plan: error: --max-cables: invalid int value: '١٢'\n"


def commands_of(parser: argparse.ArgumentParser) -> dict:
    (action,) = (a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices


def test_help_is_argparse_s_own(monkeypatch, capsys):
    """Every --help text is what a plain argparse.ArgumentParser prints for the same definitions."""
    ours = cli_main.build_parser()
    monkeypatch.setattr(cli_main, "Parser", argparse.ArgumentParser)
    plain = cli_main.build_parser()
    assert type(plain) is argparse.ArgumentParser and type(ours) is not argparse.ArgumentParser
    assert ours.format_help() == plain.format_help()
    mine, theirs = commands_of(ours), commands_of(plain)
    assert list(mine) == list(theirs) and len(mine) == 12
    for name, parser in mine.items():
        assert type(parser) is type(ours) and parser.format_help() == theirs[name].format_help(), name
    with pytest.raises(SystemExit) as exc:
        cli.main(["plan", "--help"])
    assert exc.value.code == 0 and capsys.readouterr().out == mine["plan"].format_help()
