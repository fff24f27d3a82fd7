"""The package's console scripts as a new user starts them, shared by the first-contact tests:
their paths in the venv, a bare environment (a fresh login shell's, nothing sourced, plus this
process's DDS isolation from conftest.py), and each script's start arguments and ready line."""

import os
import sys
from pathlib import Path

BIN = Path(sys.executable).parent
#: What a fresh login shell has, plus the DDS isolation of this test process (conftest.py).
BARE_VARS = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "FASTDDS_BUILTIN_TRANSPORTS", "ROS_LOG_DIR")

#: Each script's start: arguments and the line that says it is ready.
STARTS = {
    "planner_node": ([], "planner_node ready"),
    "winch_sim_node": ([], "winch_sim_node ready"),
    "cell_controller": ([], "waiting for a plan"),
    "cdpr-reconfig": (["bringup"], "bringup: planner_node and winch_sim_node ready"),
}


def bare_env() -> dict:
    """A fresh login shell's PATH and HOME plus ``BARE_VARS``: no ament index, no venv on PATH."""
    env = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/root")}
    env.update({name: os.environ[name] for name in BARE_VARS})
    return env
