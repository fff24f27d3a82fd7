"""The cell's plan admission and supervision rules (library, no DDS), each at its boundary: a plan
id is taken once, a latched plan of an earlier run is not auto-executed (one stamped a nanosecond
after the start is), the planner is asked only when the earlier rules pass, the watchdog trips
just past its timeout and not at it, and a goal's client is gone only when none of its endpoints
is left."""

from __future__ import annotations

import pytest
from execution_cases import experiment_1_plan, new_cell

from cdpr_reconfig_ros.cell.supervision import ClientWatch, Watchdog
from cdpr_reconfig_ros.operation.admission import PlanAdmission
from cdpr_reconfig_ros.operation.provenance import Check
from cdpr_reconfig_ros.vocabulary import Verdict

START_NS = 1_800_000_000 * 10**9


@pytest.fixture
def admission():
    return PlanAdmission("copacabana", START_NS)


def test_a_plan_id_is_taken_once_and_names_what_became_of_it(admission, robot):
    assert admission.not_startable("run-1") is None
    execution = new_cell(robot).execute(experiment_1_plan(robot).steps)
    admission.take("run-1", execution)
    admission.take("", execution)  # a plan without an id is not remembered
    assert set(admission.taken) == {"run-1"}
    why = admission.not_startable("run-1")
    assert why == f"this cell took it before ({execution.message}); a plan is executed at most once"
    assert admission.not_startable("run-2") is None


def test_a_duplicate_node_and_a_stop_refuse_every_plan(admission):
    assert admission.not_startable("p", duplicate="/cdpr/winch_sim_node (pid 7)") == (
        "/cdpr/winch_sim_node (pid 7) (both would execute it)"
    )
    assert admission.not_startable("p", stopping="winch_sim_node is stopping (SIGTERM received)") == (
        "winch_sim_node is stopping (SIGTERM received)"
    )


def test_the_auto_execute_rule_at_the_start_stamp(admission):
    assert admission.not_auto_executed("p", START_NS) is None  # made at the start: not before it
    assert admission.not_auto_executed("p", START_NS + 1) is None
    before = admission.not_auto_executed("p", START_NS - 1)
    assert before is not None and "before this node started" in before
    assert "0.0 s before" in before
    assert "5.4 s before" in str(admission.not_auto_executed("p", START_NS - 5_400_000_000))
    assert "no plan_id" in str(admission.not_auto_executed("", START_NS + 1))
    latched = PlanAdmission("copacabana", START_NS, latched_on_start=True)
    assert latched.not_auto_executed("p", START_NS - 10**12) is None
    assert "no plan_id" in str(latched.not_auto_executed("", START_NS))


def test_the_planner_is_asked_only_when_it_can_decide(admission):
    assert admission.asks_planner("copacabana", "p")
    assert not admission.asks_planner("otherbot", "p")  # foreign: refused without asking
    assert not admission.asks_planner("copacabana", "")  # no id: refused without asking
    drill = PlanAdmission("copacabana", START_NS, drill=True)
    assert not drill.asks_planner("copacabana", "p")
    assert drill.provenance("copacabana", "p", None, 60.0) is None
    assert drill.provenance("otherbot", "p", None, 60.0).rule == "foreign"
    unanswered = admission.provenance("copacabana", "p", None, 60.0, "no planner serves /cdpr/verify_plan")
    assert unanswered.rule == "unverified" and "no planner serves" in unanswered.reason
    assert admission.provenance("copacabana", "p", Check(Verdict.ISSUED, 59.9), 60.0) is None
    assert admission.provenance("copacabana", "p", Check(Verdict.ISSUED, 60.1), 60.0).rule == "stale"


def test_the_watchdog_trips_just_past_its_timeout():
    dog = Watchdog(timeout=1.0)
    assert dog.tick(100.0) is None  # the first tick has nothing to compare with
    assert dog.tick(101.0) is None  # exactly the timeout: still within
    assert dog.tick(102.000001) == pytest.approx(1.000001)
    assert dog.tick(102.02) is None  # the loop runs on: each gap is judged alone
    dog.timeout = 0.01  # a changed parameter applies from the next tick
    assert dog.tick(102.04) == pytest.approx(0.02)


def test_a_goal_client_is_gone_only_when_none_of_its_endpoints_is_left():
    watch = ClientWatch({b"a", b"b"})
    assert not watch.gone({b"a", b"b", b"c"})
    assert not watch.gone({b"b"})  # one of them left: still watched
    assert watch.gone({b"c"})  # a newcomer is not the goal's client
    assert watch.gone(set())


def test_a_watch_that_saw_no_endpoint_yet_takes_the_first_it_sees():
    watch = ClientWatch()
    assert not watch.gone(set())  # nothing seen yet: not gone
    assert not watch.gone({b"x"})  # discovery caught up: x is the watcher
    assert watch.watchers == {b"x"}
    assert watch.gone(set())
