"""First contact without DDS: every console script of the package has a start test (over DDS:
``test_script_starts.py``), ``--help`` with nothing sourced (no ament index, no venv on PATH)
exits 0, a node with a bad kernel choice exits 2 naming the variable before it is ready. Also the
share-directory look-up behind that (:mod:`cdpr_reconfig_ros.share`) without $AMENT_PREFIX_PATH."""

import os
import subprocess
import sys
from importlib.metadata import distribution
from pathlib import Path

import pytest
from bare_scripts import BIN, STARTS, bare_env

from cdpr_reconfig_ros import share
from cdpr_reconfig_ros.bag import definitions
from cdpr_reconfig_ros.errors import InputError

HELP = {
    "cdpr-reconfig": "usage: cdpr-reconfig",
    "cell_controller": "usage: cell_controller",
    "planner_node": "usage: planner_node",
    "winch_sim_node": "usage: winch_sim_node",
}
#: The ways a node is asked for its help: before --ros-args, after it, between ROS arguments.
NODE_HELP = (["--help"], ["-h"], ["--ros-args", "--help"], ["--ros-args", "-p", "rate:=5.0", "-h", "-r", "__ns:=/x"])


def no_ament_prefix(monkeypatch) -> None:
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)


def test_every_console_script_has_a_start_test():
    scripts = {e.name for e in distribution("cdpr_reconfig_ros").entry_points if e.group == "console_scripts"}
    assert scripts == set(STARTS)


@pytest.mark.parametrize("script", ["planner_node", "winch_sim_node"])
def test_a_node_with_a_bad_kernel_choice_exits_2_naming_the_variable(script):
    env = {**bare_env(), "CDPR_RECONFIG_KERNEL": "fast"}
    res = subprocess.run([BIN / script], env=env, capture_output=True, text=True, timeout=60)
    assert res.returncode == 2, res.stdout + res.stderr
    assert res.stderr.strip() == f"{script}: CDPR_RECONFIG_KERNEL: expected one of auto, compiled, numpy, got 'fast'"
    assert "ready" not in res.stdout + res.stderr


@pytest.mark.parametrize("script", sorted(HELP))
def test_help_with_nothing_sourced_exits_0(script):
    done = subprocess.run([BIN / script, "--help"], env=bare_env(), capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr
    assert HELP[script] in done.stdout and "Traceback" not in done.stdout + done.stderr


@pytest.mark.parametrize("args", NODE_HELP, ids=" ".join)
@pytest.mark.parametrize("script", ["planner_node", "winch_sim_node"])
def test_a_nodes_help_is_its_parameter_rows_and_starts_no_node(script, args):
    from cdpr_reconfig_ros.nodes import api, planner_api, winch_sim_api

    specs = {
        "planner_node": planner_api.PARAMETERS,
        "winch_sim_node": [*winch_sim_api.PARAMETERS, *winch_sim_api.default_start_specs()],
    }
    done = subprocess.run([BIN / script, *args], env=bare_env(), capture_output=True, text=True, timeout=60)
    assert (done.returncode, done.stderr) == (0, ""), done.stdout + done.stderr
    assert done.stdout == api.help_text(script, api.parameter_rows(specs[script])) + "\n"  # nothing else: no ROS log


def test_the_default_robot_file_is_found_without_the_ament_index(monkeypatch):
    from cdpr_reconfig_ros.nodes.parameters import default_robot_file

    no_ament_prefix(monkeypatch)
    path = Path(default_robot_file())
    assert path.is_file() and path.name == "copacabana.yaml"
    assert "name:" in path.read_text()


def test_message_definitions_are_found_without_the_ament_index(monkeypatch):
    no_ament_prefix(monkeypatch)
    assert definitions.msg_file("std_msgs/msg/String").read_text().strip().endswith("\nstring data")
    text = definitions.full_text("cdpr_reconfig_interfaces/msg/ReconfigurationPlan")
    assert "MSG: geometry_msgs/Pose" in text


def test_the_ament_index_comes_first(monkeypatch, tmp_path):
    (tmp_path / share.PACKAGES).mkdir(parents=True)
    (tmp_path / share.PACKAGES / "std_msgs").write_text("")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path))
    assert share.share_directory("std_msgs") == tmp_path / "share" / "std_msgs"
    assert share.share_directory("rclpy") == Path(sys.prefix) / "share" / "rclpy"  # not in the index: the venv


def test_the_search_order_is_the_index_then_this_interpreter(monkeypatch, tmp_path):
    monkeypatch.setenv("AMENT_PREFIX_PATH", os.pathsep.join([str(tmp_path / "a"), str(tmp_path / "b")]))
    assert share.prefixes()[:3] == [tmp_path / "a", tmp_path / "b", Path(sys.prefix)]


def test_nothing_installed_is_one_clear_error(monkeypatch, tmp_path):
    from cdpr_reconfig_ros.nodes.parameters import default_robot_file

    monkeypatch.setattr(share, "prefixes", lambda: [tmp_path])
    monkeypatch.setattr(share, "SOURCE_TREE", tmp_path / "src")
    with pytest.raises(share.NotInstalled, match=f"'no_such_pkg' not found in {tmp_path}$"):
        share.share_directory("no_such_pkg")
    with pytest.raises(InputError) as err:
        default_robot_file()
    assert err.value.field == "parameter robot_file" and str(tmp_path / "src" / "config" / "copacabana.yaml") in str(
        err.value
    )
    assert "\n" not in str(err.value)
