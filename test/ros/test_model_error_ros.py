"""Model error over DDS: both nodes brought up with winch_sim_node's cell differing from the robot
file, experiment 1 requested from the live winch states and executed to C_fin; bad model-error
parameters refused at start (exit 2, one line)."""

import json
import subprocess
import sys
from functools import partial
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli
from physics_cases import C_FIN, C_INIT, R_INIT

from cdpr_reconfig_ros import configuration as cfg

BIN = Path(sys.executable).parent
CLI = str(BIN / "cdpr-reconfig")
PARAMS = """\
/**/planner_node:
  ros__parameters:
    equilibrium_tolerance: 50.0   # N: the measured tensions balance the true, not the file's, platform
/**/winch_sim_node:
  ros__parameters:
    auto_execute: false
    ramp_time: 0.05
    move_speed: 2.0
    model_error_anchor: 0.002
    model_error_platform_anchor: 0.002
    model_error_mass: 0.02
    model_error_stiffness: 0.05
    model_error_length_offset: 0.002
    model_error_seed: 3
"""


cli = partial(run_cli, timeout=120)


def test_experiment_1_is_planned_and_executed_to_c_fin_on_a_cell_that_is_not_its_model(ros_process, ros_env, tmp_path):
    params = tmp_path / "nodes.yaml"
    params.write_text(PARAMS)
    ros_process(
        [CLI, "bringup", "--params", str(params)],
        ready="bringup: planner_node and winch_sim_node ready",
        timeout_sec=60,
    )
    status = cli(ros_env, "status", "--json", "--timeout", "30")
    assert status.returncode == 0, status.stderr
    snap = json.loads(status.stdout)
    assert {tuple(w["connection"]) for w in snap["winches"] if w["attached"]} == set(C_INIT)
    np.testing.assert_allclose(snap["estimated_position"], R_INIT, atol=1e-6)  # what the encoders read
    assert np.linalg.norm(np.subtract(snap["platform_position"], R_INIT)) > 1e-3  # the truth differs

    goal = cfg.format_cables(C_FIN)
    answered = cli(ros_env, "request", "--goal", goal, "--goal-position", "4.05,2,1.83", "--max-cables", "12")
    assert answered.returncode == 0, answered.stdout + answered.stderr
    executed = cli(ros_env, "execute", "--json")
    assert executed.returncode == 0, executed.stdout + executed.stderr
    result = json.loads(executed.stdout)
    assert result["success"] and set(map(tuple, result["final_configuration"])) == set(C_FIN)
    assert result["max_position_error"] < 1e-3  # measured pose against the plan's
    assert 1.0 < result["max_tension_error"] < 60.0  # not the plan to 1e-7 N, but held close to it

    after = json.loads(cli(ros_env, "status", "--json", "--timeout", "30").stdout)
    assert after["execution"]["state"] == "done"
    assert 1e-4 < np.linalg.norm(np.subtract(after["platform_position"], (4.05, 2.0, 1.83))) < 0.01


@pytest.mark.parametrize(
    "setting, named",
    [
        ("model_error_anchor:=-0.001", "parameter model_error_anchor: must be in [0, 1], got -0.001"),
        ("model_error_mass:=.nan", "parameter model_error_mass: must be a finite number, got nan"),
        ("model_error_anchor:=0.5", "model_error: the true cell is not minimal-stable at the start"),
    ],
)
def test_a_bad_model_error_parameter_is_refused_at_start(ros_env, setting, named):
    proc = subprocess.run(
        [str(BIN / "winch_sim_node"), "--ros-args", "-p", setting, "-p", "single_instance_wait:=0.0"],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
        stdin=subprocess.DEVNULL,
    )
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert named in lines[0] and "Traceback" not in proc.stdout + proc.stderr
