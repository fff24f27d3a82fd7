"""Robot YAML validation (bad key named) and ``cdpr-reconfig check`` (docs/contract.md)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from cli_contract import CHECK_KEYS
from physics_cases import C_INIT, ROBOT_FILE, reference_dict, reference_robot, with_value

from cdpr_reconfig_ros import cli
from cdpr_reconfig_ros.configuration import parse_cables, validate
from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.robot import load_robot, robot_from_dict


def _broken(path, value):
    return with_value(reference_dict(), path, value)


@pytest.mark.parametrize(
    "path, value, field",
    [
        (("platform", "mass"), 0.0, "platform.mass"),
        (("platform", "mass"), -3, "platform.mass"),
        (("platform", "mass"), KeyError, "platform.mass"),
        (("cables", "force_min"), 1600.0, "cables.force_min"),
        (("cables", "force_max"), float("nan"), "cables.force_max"),
        (("frame", "anchors", 3), [0, float("nan"), 0], "frame.anchors.3"),
        (("frame", "anchors", 3), [0, 1], "frame.anchors.3"),
        (("cables", "max_cables"), 0, "cables.max_cables"),
        (("cables", "stiffnes"), 1.0, "cables.stiffnes"),
        (("criterion", "force_method"), "magic", "criterion.force_method"),
        (("planner", "objective"), "fastest", "planner.objective"),
        (("planner", "path_spacing"), -0.01, "planner.path_spacing"),
    ],
)
def test_bad_robot_values_name_the_key(path, value, field):
    with pytest.raises(InputError) as err:
        robot_from_dict(_broken(path, value))
    assert err.value.field == field


def test_reference_robot_loads_the_documented_values():
    robot = reference_robot()
    assert robot.frame_ids == tuple(range(1, 21)) and robot.platform_ids == tuple(range(1, 9))
    assert robot.frame_anchor(13).tolist() == [5.4, 4.0, 3.66]
    assert robot.axial_stiffness == pytest.approx(9e10 * 3.141592653589793 * 0.003**2)
    assert robot.reference_tension == pytest.approx(802.5)


@pytest.mark.parametrize(
    "text, message",
    [
        ("1:1,1:1", "duplicate cable 1:1"),
        ("21:1", "unknown frame anchor 21"),
        ("1:9", "unknown platform anchor 9"),
        ("1-1", "not a pair"),
        ("a:1", "integers"),
        ("", "comma-separated"),
    ],
)
def test_bad_configurations(text, message):
    robot = reference_robot()
    with pytest.raises(InputError) as err:
        validate(robot, parse_cables(text))
    assert err.value.field == "--cables" and message in err.value.message


def test_check_json_contract(capsys):
    rc = cli.main(
        [
            "check",
            "--robot",
            str(ROBOT_FILE),
            "--cables",
            "1:1,3:2,4:3,8:4,9:5,11:6,12:7,16:8",
            "--position=1.35,2,1.83",
            "--json",
        ]
    )
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and all(k in out for k in CHECK_KEYS)
    assert out["cables"] == [list(c) for c in C_INIT] and out["classification"] == "stable"
    assert len(out["tensions"]) == 8 and len(out["eigenvalues"]) == 6 and out["reason"] is None


def test_check_table_and_infeasible_answer_exit_zero(capsys):
    rc = cli.main(
        [
            "check",
            "--robot",
            str(ROBOT_FILE),
            "--cables",
            "1:1,3:2,4:3,8:4,9:5,11:6,12:7,16:8",
            "--position",
            "4.05,2,1.83",
        ]
    )
    out = capsys.readouterr().out
    assert rc == 0 and "infeasible" in out and "f_min" in out


@pytest.mark.parametrize(
    "args, field",
    [
        (["--cables", "1:1,99:2", "--position", "1,2,1"], "--cables"),
        (["--cables", "1:1", "--position", "1,2"], "--position"),
        (["--cables", "1:1", "--position", "1,2,x"], "--position"),
        (["--cables", "1:1", "--position", "1,2,1", "--orientation", "0,0,0,3"], "--orientation"),
    ],
)
def test_check_bad_input_exits_2_naming_the_argument(args, field, capsys):
    rc = cli.main(["check", "--robot", str(ROBOT_FILE), *args])
    assert rc == 2 and field in capsys.readouterr().err


def test_bad_robot_file_exits_2(tmp_path, capsys):
    bad = tmp_path / "robot.yaml"
    bad.write_text(yaml.safe_dump(_broken(("platform", "mass"), -1.0)))
    rc = cli.main(["check", "--robot", str(bad), "--cables", "1:1", "--position", "1,2,1"])
    err = capsys.readouterr().err
    assert rc == 2 and "platform.mass" in err and str(bad) in err
    with pytest.raises(InputError):
        load_robot(tmp_path / "missing.yaml")


def test_installed_console_script_runs():
    """The console script of setup.py, as a user runs it (exit code and JSON on stdout)."""
    script = Path(sys.executable).with_name("cdpr-reconfig")
    proc = subprocess.run(
        [str(script), "check", "--robot", str(ROBOT_FILE), "--cables", "1:1", "--position", "1,2,1", "--json"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["classification"] == "infeasible"
