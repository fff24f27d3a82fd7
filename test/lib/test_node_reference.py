"""The node reference docs/nodes.md is what its generator makes of the nodes' endpoint tables and
parameter specs (no DDS: the page is made in memory); the page read back says what the nodes do
(over DDS, against started nodes: ``test/ros/test_node_reference_graph.py``)."""

import difflib

import pytest
from node_pages import PAGE, endpoints, tables
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from cdpr_reconfig_ros import names
from cdpr_reconfig_ros.nodes import api, planner_api, reference, winch_sim_api


@pytest.fixture(scope="module")
def generated() -> str:
    return reference.page(reference.nodes())


@pytest.fixture(scope="module")
def page() -> dict:
    return tables(PAGE.read_text(encoding="utf-8"))


def test_the_page_is_what_the_generator_makes(generated):
    committed = PAGE.read_text(encoding="utf-8")
    diff = "".join(difflib.unified_diff(committed.splitlines(True), generated.splitlines(True), "docs/nodes.md", "now"))
    assert committed == generated, f"docs/nodes.md is stale: run make node-reference\n{diff[:3000]}"


def test_the_generator_writes_the_page(tmp_path, generated, capsys):
    out = tmp_path / "nodes.md"
    assert reference.main([str(out)]) == 0
    assert out.read_text(encoding="utf-8") == generated and capsys.readouterr().out == f"wrote {out}\n"


def test_the_page_has_one_title_and_a_section_per_node(generated):
    titles = [line for line in generated.splitlines() if line.startswith("# ")]
    assert titles == ["# Node reference"]
    assert [line for line in generated.splitlines() if line.startswith("## ")] == [
        "## planner_node",
        "## winch_sim_node",
    ]


def test_each_endpoint_of_a_node_is_one_row_in_the_default_namespace(page):
    for module, node in ((planner_api, names.PLANNER_NODE), (winch_sim_api, names.WINCH_SIM_NODE)):
        table = module.Endpoints.all()
        listed = endpoints(page, node)
        assert sum(len(rows) for rows in listed.values()) == len(table)
        for e in table:
            key = "actions" if e.kind == api.ACTION else e.direction
            assert (f"/cdpr/{e.name}", e.type_name) in listed[key], e


def test_the_rows_say_what_each_node_does_with_the_plan_and_its_verification(page):
    plan = ("/cdpr/reconfiguration_plan", "cdpr_reconfig_interfaces/msg/ReconfigurationPlan")
    verify = ("/cdpr/verify_plan", "cdpr_reconfig_interfaces/srv/VerifyPlan")
    planner, sim = endpoints(page, "planner_node"), endpoints(page, "winch_sim_node")
    assert plan in planner["publishes"] and plan in sim["subscribes"]
    assert verify in planner["serves"] and verify in sim["calls"] and not sim["serves"] & {verify}
    assert endpoints(page, "planner_node")["actions"] == set()
    assert sim["actions"] == {
        ("/cdpr/execute_reconfiguration", "cdpr_reconfig_interfaces/action/ExecuteReconfiguration")
    }
    qos = {row["topic"]: row["QoS"] for row in page["planner_node topics"]}
    assert qos["/cdpr/reconfiguration_plan"] == "reliable, transient local, depth 1"
    assert qos["/cdpr/estimated_pose"] == "reliable, volatile, depth 10"
    services = {row["service"]: row["QoS"] for row in page["winch_sim_node services"]}
    assert services == {
        "/cdpr/sim/inject_fault": "reliable, volatile, depth 10",
        "/cdpr/verify_plan": "reliable, volatile, depth 1000",
    }
    assert page["winch_sim_node actions"][0]["QoS of the feedback"] == "reliable, volatile, depth 100"


def test_each_parameter_is_one_row_with_its_spec(page):
    specs = {
        "planner_node": planner_api.PARAMETERS,
        "winch_sim_node": [*winch_sim_api.PARAMETERS, *winch_sim_api.default_start_specs()],
    }
    for node, node_specs in specs.items():
        rows = page[f"{node} parameters"]
        assert [r["name"] for r in rows] == [s.name for s in node_specs]
        for row, spec in zip(rows, node_specs, strict=True):
            assert row["meaning"] == spec.description  # also with pipes in it: objective's choices
            assert row["read-only"] == ("yes" if spec.read_only else "no")
    planner = {r["name"]: r for r in page["planner_node parameters"]}
    assert planner["objective"]["meaning"].startswith("planner objective: any | tension-margin | ")
    assert (planner["queue_depth"]["type"], planner["queue_depth"]["default"], planner["queue_depth"]["range"]) == (
        "integer",
        "8",
        "[0, 1000]",
    )
    assert (planner["frame_id"]["default"], planner["frame_id"]["range"]) == ("'world'", "")
    sim = {r["name"]: r for r in page["winch_sim_node parameters"]}
    assert (sim["auto_execute"]["type"], sim["auto_execute"]["default"]) == ("bool", "true")
    assert sim["initial_configuration"]["default"] == "'1:1,3:2,4:3,8:4,9:5,11:6,12:7,16:8'"  # experiment_1's
    assert (sim["initial_position"]["type"], sim["initial_position"]["default"]) == (
        "double array",
        "[1.35, 2.0, 1.83]",
    )
    assert sim["model_error_seed"]["range"] == "[0, 2147483647]"


def test_qos_in_words():
    assert (
        api.qos_words(QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT))
        == "best effort, volatile, depth 5"
    )
    latched = QoSProfile(
        history=HistoryPolicy.KEEP_ALL,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    assert api.qos_words(latched) == "reliable, transient local, keep all"


def test_the_help_of_a_node_is_its_parameter_rows():
    rows = api.parameter_rows(planner_api.PARAMETERS)
    text = api.help_text("planner_node", rows)
    assert text.startswith("usage: planner_node [-h] [--ros-args ")
    for row in rows:
        assert f"\n  {row.name} = {row.default}  ({row.type}" in text
    assert "\n  max_cables = 0  (integer in [0, 64])\n      default m_max for requests" in text
    assert "\n  robot_file = ''  (string, read-only)\n" in text
    sim = api.help_text("winch_sim_node", api.parameter_rows(winch_sim_api.default_start_specs()))
    assert max(len(line) for line in f"{text}\n{sim}".splitlines()) <= api.HELP_WIDTH
