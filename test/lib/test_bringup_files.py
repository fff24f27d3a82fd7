"""The bring-up files agree with the nodes: every parameter in config/nodes.yaml and
config/demo_nodes.yaml is one the node declares (with a value of the declared type), under a key
that matches the node in any namespace (``/**/NAME``), and the launch file starts both console
scripts with that parameter file in the /cdpr namespace (``launch`` has no wheel here, so the file
is checked as Python source)."""

import ast
from pathlib import Path

import pytest
import yaml
from physics_cases import ROOT, reference_robot

from cdpr_reconfig_ros.nodes.planner_api import PARAMETERS as PLANNER
from cdpr_reconfig_ros.nodes.winch_sim_api import PARAMETERS as SIM
from cdpr_reconfig_ros.nodes.winch_sim_api import start_specs
from cdpr_reconfig_ros.scenario import load_scenario

SPECS = {
    "planner_node": PLANNER,
    "winch_sim_node": SIM
    + start_specs(load_scenario(reference_robot(), ROOT / "config" / "scenarios.yaml", "experiment_1")),
}


def by_node(name: str) -> dict:
    """A parameter file's sections by node name; every key must be ``/**/NAME`` (any namespace)."""
    data = yaml.safe_load((ROOT / "config" / name).read_text())
    assert all(key.startswith("/**/") for key in data), f"{name}: {list(data)} do not match the namespaced nodes"
    return {key.removeprefix("/**/"): section for key, section in data.items()}


@pytest.mark.parametrize("name", ["nodes.yaml", "demo_nodes.yaml"])
def test_parameter_files_name_declared_parameters(name):
    data = by_node(name)
    assert set(data) == set(SPECS)
    for node, section in data.items():
        declared = {s.name: s for s in SPECS[node]}
        for key, value in section["ros__parameters"].items():
            assert key in declared, f"{name}: {node}.{key} is not a parameter of {node}"
            spec = declared[key]
            assert type(value) is type(spec.default), f"{name}: {node}.{key} = {value!r} is not a {type(spec.default)}"
            assert spec.problem(value) is None, f"{name}: {node}.{key}: {spec.problem(value)}"


def test_nodes_yaml_lists_every_settable_parameter_with_its_default():
    data = by_node("nodes.yaml")
    for node, specs in (("planner_node", PLANNER), ("winch_sim_node", SIM)):
        assert data[node]["ros__parameters"] == {s.name: s.default for s in specs}


def test_launch_file_starts_both_nodes_with_the_parameter_file():
    source = (ROOT / "launch" / "reconfiguration.launch.py").read_text()
    tree = ast.parse(source)
    nodes = [c for c in ast.walk(tree) if isinstance(c, ast.Call) and getattr(c.func, "id", "") == "Node"]
    executables = {kw.value.value for c in nodes for kw in c.keywords if kw.arg == "executable"}
    assert executables == {"planner_node", "winch_sim_node"}
    assert all(any(kw.arg == "parameters" for kw in c.keywords) for c in nodes)
    assert all(any(kw.arg == "namespace" for kw in c.keywords) for c in nodes)
    assert "default_value=names.NAMESPACE" in source
    assert '"nodes.yaml"' in source and "generate_launch_description" in source
    assert Path(ROOT / "config" / "nodes.yaml").is_file()


@pytest.mark.parametrize(
    ("key", "matches"),
    [
        ("/**/winch_sim_node", True),
        ("/**", True),
        ("/cdpr/winch_sim_node", True),
        ("/*/winch_sim_node", True),
        ("winch_sim_node", False),  # the root namespace: rcl would silently ignore the section
        ("/other/winch_sim_node", False),
        ("/**/winch_sim", False),
    ],
)
def test_parameter_file_sections_match_the_namespaced_node_as_rcl_does(key, matches):
    from cdpr_reconfig_ros.nodes.bringup import section_matches

    assert section_matches(key, "/cdpr/winch_sim_node") is matches


def test_a_parameter_file_section_that_matches_no_node_is_refused_naming_it(tmp_path):
    from cdpr_reconfig_ros.errors import InputError
    from cdpr_reconfig_ros.nodes.bringup import check_params_file

    for name in ("nodes.yaml", "demo_nodes.yaml"):
        check_params_file(str(ROOT / "config" / name))
    stale = tmp_path / "old.yaml"
    stale.write_text(
        "/**/planner_node:\n  ros__parameters: {}\nwinch_sim_node:\n  ros__parameters:\n    auto_execute: false\n"
    )
    with pytest.raises(InputError, match=r"section 'winch_sim_node' matches neither .* write /\*\*/winch_sim_node"):
        check_params_file(str(stale))
