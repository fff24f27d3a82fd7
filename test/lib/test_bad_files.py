"""Every class of bad robot or scenario file content: exit 2 naming the file, the key path and
the value, never a traceback, a truncation or a wrong verdict (generated files, table-driven)."""

from __future__ import annotations

import pytest
import yaml
from physics_cases import ROBOT_FILE, reference_dict, with_value

from cdpr_reconfig_ros import cli

SCENARIOS_FILE = ROBOT_FILE.with_name("scenarios.yaml")
CHECK = ["--cables", "1:1,3:2,4:3,8:4,9:5,11:6,12:7,16:8", "--position", "1.35,2,1.83"]


def _run(capsys, argv) -> tuple[int, str]:
    rc = cli.main(argv)
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err + captured.out
    return rc, captured.err


# (path in the robot file, bad value, key path named, text of the value or reason named)
ROBOT_CASES = [
    (("frame",), None, "frame", "null"),
    (("cables",), 3, "cables", "3"),
    (("criterion",), [1, 2], "criterion", "[1, 2]"),
    (("frame", "bounds"), 5, "frame.bounds", "5"),
    (("planner",), "fast", "planner", "'fast'"),
    (("frame", "anchors", 4), [True, 2, 1.83], "frame.anchors.4", "true"),
    (("frame", "anchors", 4), [float("nan"), 2, 1.83], "frame.anchors.4", "nan"),
    (("frame", "anchors", 4), [1e308, 2, 1.83], "frame.anchors.4", "1e+308"),
    (("frame", "anchors", 4), ["2.7", 4, 0], "frame.anchors.4", "'2.7'"),
    (("frame", "anchors", 4), [2.7, 4], "frame.anchors.4", "[2.7, 4]"),
    (("frame", "anchors"), {1.5: [0, 0, 0]}, "frame.anchors.1.5", "1.5"),
    (("frame", "anchors"), {0: [0, 0, 0]}, "frame.anchors.0", "0"),
    (("platform", "mass"), "heavy", "platform.mass", "'heavy'"),
    (("platform", "mass"), True, "platform.mass", "true"),
    (("platform", "mass"), 0, "platform.mass", "0"),
    (("platform", "mass"), KeyError, "platform.mass", "missing"),
    (("platform", "center_of_mass"), [0, 0, float("inf")], "platform.center_of_mass", "inf"),
    (("criterion", "rank_tolerance"), 10, "criterion.rank_tolerance", "10"),
    (("criterion", "eigenvalue_tolerance"), 5, "criterion.eigenvalue_tolerance", "5"),
    (("criterion", "rank_tolerance"), 0.0, "criterion.rank_tolerance", "0.0"),
    (("criterion", "eigenvalue_tolerance"), 2e-3, "criterion.eigenvalue_tolerance", "0.002"),
    (("criterion", "reference_tension"), 2000.0, "criterion.reference_tension", "2000.0"),
    (("criterion", "force_method"), 3, "criterion.force_method", "3"),
    (("cables", "youngs_modulus"), 0.0, "cables.youngs_modulus", "0.0"),
    (("cables", "youngs_modulus"), "strong", "cables.youngs_modulus", "'strong'"),
    (("cables", "diameter"), -0.006, "cables.diameter", "-0.006"),
    (("cables", "force_max"), float("-inf"), "cables.force_max", "-inf"),
    (("cables", "max_cables"), 2.5, "cables.max_cables", "2.5"),
    (("cables", "max_cables"), True, "cables.max_cables", "true"),
    (("cables", "winches"), 8, "cables.winches", "unknown key"),
    (("planner", "path_spacing"), 1e-7, "planner.path_spacing", "1e-07"),
    (("planner", "path_spacing"), 0, "planner.path_spacing", "0"),
    (("planner", "auto_pose_spacing"), 0.01, "planner.auto_pose_spacing", "0.01"),
    (("planner", "auto_pose_keep"), 1.0, "planner.auto_pose_keep", "1.0"),
    (("planner", "one_cable_per_frame_anchor"), "yes", "planner.one_cable_per_frame_anchor", "'yes'"),
    (("planner", "budget_s"), -1, "planner.budget_s", "-1"),
    (("planner", "budget_evaluations"), 0, "planner.budget_evaluations", "0"),
    (("gravity",), [0, 0], "gravity", "[0, 0]"),
    (("name",), 7, "name", "7"),
]


@pytest.mark.parametrize(
    "path, value, key, shown", ROBOT_CASES, ids=[".".join(map(str, c[0])) + f"={c[1]!r}" for c in ROBOT_CASES]
)
def test_bad_robot_content_exits_2_naming_file_key_and_value(tmp_path, capsys, path, value, key, shown):
    bad = tmp_path / "robot.yaml"
    bad.write_text(yaml.safe_dump(with_value(reference_dict(), path, value)))
    rc, err = _run(capsys, ["check", "--robot", str(bad), *CHECK])
    assert rc == 2
    assert f"{key}:" in err and shown in err and str(bad) in err


# Files that are not a YAML mapping of the schema at all: (content bytes, text named)
RAW_ROBOT_CASES = [
    (b"name: \xff\xfe robot\n", "not UTF-8 text: byte 0xff at offset 6"),
    (b"frame: [unclosed\n", "not valid YAML"),
    (b"", "top level: expected a mapping, got null"),
    (b"- 1\n- 2\n", "top level: expected a mapping"),
    (b"42\n", "top level: expected a mapping, got 42"),
    (b"frame:\n  anchors:\n    1: [0, 0, 0]\n    1: [1, 1, 1]\n", "duplicate key 1"),
    (b"name: a\nname: b\n", "duplicate key 'name'"),
]


@pytest.mark.parametrize("content, shown", RAW_ROBOT_CASES, ids=[c[1][:30] for c in RAW_ROBOT_CASES])
def test_unreadable_robot_files_exit_2(tmp_path, capsys, content, shown):
    bad = tmp_path / "robot.yaml"
    bad.write_bytes(content)
    rc, err = _run(capsys, ["check", "--robot", str(bad), *CHECK])
    assert rc == 2 and shown in err and str(bad) in err


def test_duplicate_anchor_in_the_reference_file_is_refused(tmp_path, capsys):
    """The reference file with anchor 5 given twice (PyYAML alone would keep the second)."""
    text = ROBOT_FILE.read_text().replace("    6:  [5.4, 2.0, 0.0]", "    5:  [5.4, 2.0, 0.0]")
    bad = tmp_path / "robot.yaml"
    bad.write_text(text)
    rc, err = _run(capsys, ["check", "--robot", str(bad), *CHECK])
    assert rc == 2 and "duplicate key 5 (first at line" in err


SC = ("scenarios", "experiment_1")

# (path in the scenarios file, bad value, key path named, text of the value or reason named)
SCENARIO_CASES = [
    (SC + ("initial", 0), [1.5, 1], "scenarios.experiment_1.initial", "[1.5, 1]"),
    (SC + ("initial", 0), [True, 1], "scenarios.experiment_1.initial", "[true, 1]"),
    (SC + ("initial", 0), ["1", 1], "scenarios.experiment_1.initial", "['1', 1]"),
    (SC + ("initial", 0), [1, 1, 1], "scenarios.experiment_1.initial", "[1, 1, 1]"),
    (SC + ("initial",), 3, "scenarios.experiment_1.initial", "3"),
    (SC + ("initial", 1), [1, 2], "scenarios.experiment_1.initial", "frame anchor 1 is used twice"),
    (SC + ("final", 0), [21, 1], "scenarios.experiment_1.final", "unknown frame anchor 21"),
    (SC + ("initial_pose", "position"), [float("nan"), 2, 1.83], "initial_pose.position", "nan"),
    (SC + ("initial_pose", "position"), ["x", 2, 1.83], "initial_pose.position", "'x'"),
    (SC + ("initial_pose", "position"), [True, 2, 1.83], "initial_pose.position", "true"),
    (SC + ("initial_pose", "position"), [1e308, 2, 1.83], "initial_pose.position", "frame.bounds.max x"),
    (SC + ("final_pose", "position"), [4.05, 2, -1.0], "final_pose.position", "z = -1 m is below frame.bounds"),
    (SC + ("final_pose", "position"), [4.05, 2], "final_pose.position", "[4.05, 2]"),
    (SC + ("final_pose", "orientation"), [0, 0, 0, 3], "final_pose.orientation", "unit quaternion"),
    (SC + ("final_pose", "orientation"), [0, 0, 1], "final_pose.orientation", "[0, 0, 1]"),
    (SC + ("final_pose",), None, "scenarios.experiment_1.final_pose", "null"),
    (SC + ("max_cables",), 0, "scenarios.experiment_1.max_cables", "0"),
    (SC + ("max_cables",), "12", "scenarios.experiment_1.max_cables", "'12'"),
    (SC + ("description",), 5, "scenarios.experiment_1.description", "5"),
    (SC + ("speed",), 1, "scenarios.experiment_1.speed", "unknown key"),
    (("scenarios", 5), {}, "scenarios.5", "must be strings, got 5"),
    (("scenarios",), None, "scenarios", "null"),
    (("scenario",), {}, "scenario", "unknown key"),
]


@pytest.mark.parametrize(
    "path, value, key, shown", SCENARIO_CASES, ids=[".".join(map(str, c[0][1:])) + f"={c[1]!r}" for c in SCENARIO_CASES]
)
def test_bad_scenario_content_exits_2_naming_file_key_and_value(tmp_path, capsys, path, value, key, shown):
    bad = tmp_path / "scenarios.yaml"
    bad.write_text(yaml.safe_dump(with_value(yaml.safe_load(SCENARIOS_FILE.read_text()), path, value)))
    rc, err = _run(capsys, ["plan", "--robot", str(ROBOT_FILE), "--scenarios", str(bad), "--scenario", "experiment_2"])
    assert rc == 2
    assert key in err and shown in err and str(bad) in err


def test_non_utf8_scenarios_file_exits_2(tmp_path, capsys):
    bad = tmp_path / "scenarios.yaml"
    bad.write_bytes(SCENARIOS_FILE.read_bytes().replace(b"Paper", b"P\xe4per"))
    rc, err = _run(capsys, ["plan", "--robot", str(ROBOT_FILE), "--scenarios", str(bad), "--scenario", "experiment_1"])
    assert rc == 2 and "--scenarios" in err and "not UTF-8" in err
