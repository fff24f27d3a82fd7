"""``bringup``'s restart policy (issue 26) in the library: a doubling, capped back-off, a limit per
node, exit code 2 never restarted, bad respawn options refused naming them. The launch file
(``launch`` has no wheel here) is run against stand-ins of the launch classes that take only the
arguments Jazzy's take (over DDS: ``test_bringup_respawn.py``)."""

import math
import sys
import types

import pytest
from physics_cases import ROOT

from cdpr_reconfig_ros.errors import InputError
from cdpr_reconfig_ros.nodes.bringup import MAX_RESPAWN_DELAY, Respawn, restart_line


# -- the policy ------------------------------------------------------------------------------------
def test_the_back_off_doubles_up_to_its_cap():
    assert [Respawn(delay=1.0).delay_before(k) for k in range(1, 8)] == [1, 2, 4, 8, 16, 30, 30]
    assert MAX_RESPAWN_DELAY == 30.0
    assert Respawn(delay=0.0).delay_before(3) == 0.0
    assert Respawn(delay=45.0).delay_before(3) == 45.0  # a first delay above the cap is kept, not shortened
    assert Respawn(limit=10**6).delay_before(5000) == 30.0  # no overflow on a long run


def test_exit_code_2_and_the_limit_end_the_restarts_with_the_reason():
    policy = Respawn(limit=2)
    assert policy.refusal(-9, 0) is None and policy.refusal(1, 1) is None and policy.refusal(0, 1) is None
    assert "its limit of 2 restarts reached" == policy.refusal(-9, 2)
    assert "a restart cannot fix" in policy.refusal(2, 0)
    assert Respawn(limit=1).refusal(-11, 1) == "its limit of 1 restart reached"
    assert "--no-respawn" in Respawn(limit=0).refusal(-9, 0)
    assert restart_line("planner_node", -9, 1.0, 1, 5) == (
        "planner_node exited with code -9; restarting it in 1 s (restart 1 of 5)"
    )


@pytest.mark.parametrize(
    ("limit", "delay", "field"),
    [
        (-1, 1.0, "--respawn-limit"),
        (True, 1.0, "--respawn-limit"),
        (5, math.nan, "--respawn-delay"),
        (5, -0.5, "--respawn-delay"),
    ],
)
def test_a_bad_respawn_option_is_refused_naming_it(limit, delay, field):
    with pytest.raises(InputError) as err:
        Respawn(limit=limit, delay=delay)
    assert err.value.field == field


# -- the launch file, against stand-ins of launch's classes -----------------------------------------
#: the keyword arguments of Jazzy's launch_ros Node / launch ExecuteLocal (launch 3.4) the file may use
NODE_KEYWORDS = {
    "package", "executable", "name", "namespace", "parameters", "output", "respawn", "respawn_delay",
    "respawn_max_retries", "on_exit", "sigterm_timeout", "sigkill_timeout",
}  # fmt: skip


class Entity:
    """A launch entity stand-in: records its arguments; ``allowed`` keyword names (None: any)."""

    allowed: set[str] | None = None

    def __init__(self, *args, **kwargs):
        assert self.allowed is None or set(kwargs) <= self.allowed, set(kwargs) - self.allowed
        self.args, self.kwargs = args, kwargs


class Node(Entity):
    allowed = NODE_KEYWORDS


class LogInfo(Entity):
    allowed = {"msg"}


class Shutdown(Entity):
    allowed = {"reason"}


def load_launch_file(monkeypatch):
    stand_ins = {
        "launch": {"LaunchDescription": type("LaunchDescription", (Entity,), {})},
        "launch.actions": {
            "DeclareLaunchArgument": type("DeclareLaunchArgument", (Entity,), {}),
            "LogInfo": LogInfo,
            "Shutdown": Shutdown,
        },
        "launch.substitutions": {"LaunchConfiguration": type("LaunchConfiguration", (Entity,), {})},
        "launch_ros": {},
        "launch_ros.actions": {"Node": Node},
        "ament_index_python.packages": {"get_package_share_directory": lambda package: f"/opt/share/{package}"},
    }
    for name, attributes in stand_ins.items():
        monkeypatch.setitem(sys.modules, name, types.SimpleNamespace(**attributes))
    path = ROOT / "launch" / "reconfiguration.launch.py"
    module = types.ModuleType("reconfiguration_launch")
    exec(compile(path.read_text(), str(path), "exec"), module.__dict__)
    return module


def test_the_launch_file_respawns_both_nodes_as_bringup_does(monkeypatch):
    description = load_launch_file(monkeypatch).generate_launch_description()
    nodes = {e.kwargs["executable"]: e.kwargs for e in description.args[0] if isinstance(e, Node)}
    assert set(nodes) == {"planner_node", "winch_sim_node"}
    for kwargs in nodes.values():
        assert kwargs["respawn"] is True
        assert (kwargs["respawn_delay"], kwargs["respawn_max_retries"]) == (Respawn().delay, Respawn().limit) == (1, 5)
    assert float(nodes["winch_sim_node"]["sigterm_timeout"]) == 10.0  # the time bringup gives the simulation


def test_the_launch_file_says_each_restart_and_shuts_down_when_a_node_is_not_restarted(monkeypatch):
    on_exit = load_launch_file(monkeypatch).on_exit
    running, stopping = types.SimpleNamespace(is_shutdown=False), types.SimpleNamespace(is_shutdown=True)
    handle = on_exit("planner_node")
    for k in range(1, 6):
        (said,) = handle(types.SimpleNamespace(returncode=-9), running)
        assert isinstance(said, LogInfo) and said.kwargs["msg"] == restart_line("planner_node", -9, 1.0, k, 5)
    said, shutdown = handle(types.SimpleNamespace(returncode=-9), running)
    assert isinstance(shutdown, Shutdown) and shutdown.kwargs["reason"] == said.kwargs["msg"]
    assert (
        shutdown.kwargs["reason"] == "planner_node exited with code -9; not restarted: its limit of 5 restarts reached"
    )

    bad = on_exit("winch_sim_node")(types.SimpleNamespace(returncode=2), running)
    assert isinstance(bad[-1], Shutdown) and "winch_sim_node exited with code 2" in bad[-1].kwargs["reason"]
    assert on_exit("winch_sim_node")(types.SimpleNamespace(returncode=0), stopping) is None  # launch's own stop
