"""Property-based: random mutations of the reference robot file either load (and then ``check``
runs without a traceback or a numpy warning) or are refused with exit 2 and a reason naming the
file, never a traceback; likewise mutations of the scenarios file load or are refused with a
reason. Bounded and derandomized for CI."""

from __future__ import annotations

import copy
import io
import json
import tempfile
import warnings
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from physics_cases import ROBOT_FILE, reference_dict

from cdpr_reconfig_ros import cli
from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.robot import RobotModel, load_robot
from cdpr_reconfig_ros.scenario import load_scenario

CHECK = ["--cables", "1:1,3:2,4:3,8:4,9:5,11:6,12:7,16:8", "--position", "1.35,2,1.83", "--json"]
FUZZ = settings(max_examples=150, deadline=None, derandomize=True, database=None)


def _paths(node, prefix=()):
    """Every key path of the nested mappings and lists of ``node``."""
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, value in items:
        yield prefix + (key,)
        yield from _paths(value, prefix + (key,))


PATHS = sorted(_paths(reference_dict()), key=str)
SCALARS = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**20), 10**20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=6),
)
VALUES = st.one_of(
    SCALARS,
    st.lists(SCALARS, max_size=4),
    st.dictionaries(st.one_of(st.integers(-3, 30), st.text(max_size=4)), SCALARS, max_size=3),
)
MUTATION = st.tuples(st.sampled_from(("set", "delete", "add")), st.sampled_from(PATHS), VALUES)


def _has(node, key) -> bool:
    if isinstance(node, dict):
        return key in node
    return isinstance(node, list) and isinstance(key, int) and 0 <= key < len(node)


def _mutate(data, op: str, path: tuple, value) -> None:
    """Set, delete, or add an unknown key under, the value at ``path`` (if earlier mutations left it)."""
    *head, last = path
    node = data
    for key in head:
        if not _has(node, key):
            return
        node = node[key]
    if not _has(node, last):
        return
    if op == "set":
        node[last] = value
    elif op == "delete":
        del node[last]
    elif isinstance(node[last], dict):
        node[last]["extra_key"] = value


def _load_or_refuse(path: Path) -> RobotModel | None:
    """The robot, or None after checking the refusal names the file and has a reason."""
    try:
        return load_robot(path)
    except InputError as exc:
        assert exc.field and exc.message and str(path) in str(exc)
        return None


def _check_runs_cleanly(path: Path) -> None:
    """``check`` on a robot that loaded: exit 0 or 2, a JSON answer or one error line, no warning."""
    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(record=True) as caught, redirect_stdout(out), redirect_stderr(err):
        warnings.simplefilter("always")
        rc = cli.main(["check", "--robot", str(path), *CHECK])
    assert not caught, [str(w.message) for w in caught]
    if rc == 0:
        assert json.loads(out.getvalue())["classification"] in ("stable", "labile", "unstable", "infeasible")
    else:
        assert rc == 2 and err.getvalue().count("\n") == 1 and "error:" in err.getvalue()


@FUZZ
@given(mutations=st.lists(MUTATION, min_size=1, max_size=3))
def test_mutated_robot_files_load_or_exit_2(mutations):
    data = copy.deepcopy(reference_dict())
    for op, path, value in mutations:
        _mutate(data, op, path, value)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "robot.yaml"
        path.write_text(yaml.safe_dump(data))
        if _load_or_refuse(path) is not None:
            _check_runs_cleanly(path)


LINES = ROBOT_FILE.read_text().splitlines()


@FUZZ
@given(
    line=st.integers(0, len(LINES) - 1),
    edit=st.sampled_from(("delete", "duplicate", "insert")),
    text=st.text(alphabet=st.sampled_from(list(":-[]{}#&*!|>'\"%@` ,.1x\t")), max_size=4),
    column=st.integers(0, 40),
)
def test_edited_robot_text_loads_or_exits_2(line, edit, text, column):
    lines = list(LINES)
    if edit == "delete":
        del lines[line]
    elif edit == "duplicate":
        lines.insert(line, lines[line])
    else:
        lines[line] = lines[line][:column] + text + lines[line][column:]
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "robot.yaml"
        path.write_text("\n".join(lines) + "\n")
        if _load_or_refuse(path) is not None:
            _check_runs_cleanly(path)


SCENARIOS_FILE = ROBOT_FILE.with_name("scenarios.yaml")
SCENARIO_DATA = yaml.safe_load(SCENARIOS_FILE.read_text())
SCENARIO_MUTATION = st.tuples(
    st.sampled_from(("set", "delete", "add")), st.sampled_from(sorted(_paths(SCENARIO_DATA), key=str)), VALUES
)


@FUZZ
@given(mutations=st.lists(SCENARIO_MUTATION, min_size=1, max_size=3))
def test_mutated_scenario_files_load_or_exit_2(mutations):
    robot = load_robot(ROBOT_FILE)
    data = copy.deepcopy(SCENARIO_DATA)
    for op, path, value in mutations:
        _mutate(data, op, path, value)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scenarios.yaml"
        path.write_text(yaml.safe_dump(data))
        try:
            scenario = load_scenario(robot, path, "experiment_1")
        except InputError as exc:
            assert exc.field and exc.message and (str(path) in str(exc) or exc.field == "--scenario")
        else:
            assert all(
                robot.bounds_min[k] <= scenario.initial_pose.position[k] <= robot.bounds_max[k] for k in range(3)
            )
