"""The provenance rules of plans (library, no DDS): the planner's record answers what it issued,
unchanged, and how long ago; :func:`refusal` names the first rule a plan breaks, at each bound."""

from __future__ import annotations

import pytest

from cdpr_reconfig_ros.operation.provenance import RULES, Check, PlanRecord, Refusal, digest, refusal
from cdpr_reconfig_ros.vocabulary import Verdict

A, B = digest(b"plan a"), digest(b"plan b")


def test_the_digest_is_sha256_of_the_content():
    assert digest(b"") == "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
    assert A != B and len(A) == 64


def test_the_record_knows_what_it_issued_unchanged_and_its_age():
    record = PlanRecord()
    record.issue("p1", A, now=100.0)
    assert record.check("p1", A, now=102.5) == Check(Verdict.ISSUED, 2.5)
    assert record.check("p1", B, now=102.5) == Check(Verdict.ALTERED)
    assert record.check("p2", A, now=102.5) == Check(Verdict.UNKNOWN)
    assert record.check("", A, now=102.5) == Check(Verdict.UNKNOWN)  # no id is never issued
    assert record.check("p1", A, now=99.0).age == 0.0  # a clock read before the issue: no negative age


def test_the_record_forgets_the_oldest_beyond_its_capacity():
    record = PlanRecord(capacity=2)
    for i, t in enumerate((1.0, 2.0, 3.0)):
        record.issue(f"p{i}", A, t)
    assert len(record) == 2
    assert record.check("p0", A, 4.0).verdict == Verdict.UNKNOWN
    assert [record.check(p, A, 4.0).verdict for p in ("p1", "p2")] == [Verdict.ISSUED] * 2
    record.issue("p1", B, 5.0)  # issued again: the newest, with its new content
    record.issue("p3", A, 6.0)
    assert record.check("p2", A, 7.0).verdict == Verdict.UNKNOWN
    assert record.check("p1", B, 7.0) == Check(Verdict.ISSUED, 2.0)


def rule(*args, **kwargs) -> str | None:
    found = refusal(*args, **kwargs)
    return None if found is None else found.rule


ISSUED = Check(Verdict.ISSUED, 10.0)


def test_a_plan_its_planner_issued_recently_runs():
    assert refusal("copacabana", "copacabana", "p1", ISSUED, max_age=60.0) is None


@pytest.mark.parametrize(
    ("plan_robot", "plan_id", "check", "expected"),
    [
        ("otherbot", "p1", ISSUED, "foreign"),
        ("otherbot", "", None, "foreign"),  # the first rule broken names the refusal
        ("copacabana", "", ISSUED, "no_id"),
        ("copacabana", "p1", None, "unverified"),
        ("copacabana", "p1", Check(Verdict.UNKNOWN), "unknown"),
        ("copacabana", "p1", Check(Verdict.ALTERED), "altered"),
        ("copacabana", "p1", Check(Verdict.ISSUED, 60.001), "stale"),
    ],
)
def test_each_rule_refuses_in_order(plan_robot, plan_id, check, expected):
    assert rule("copacabana", plan_robot, plan_id, check, max_age=60.0) == expected
    assert expected in RULES


def test_the_age_bound_at_its_edge():
    assert rule("r", "r", "p", Check(Verdict.ISSUED, 60.0), max_age=60.0) is None
    assert rule("r", "r", "p", Check(Verdict.ISSUED, 60.0 + 1e-9), max_age=60.0) == "stale"


def test_a_drill_checks_the_robot_only():
    for plan_id, check in (("", None), ("p", None), ("p", Check(Verdict.UNKNOWN)), ("p", Check(Verdict.ALTERED))):
        assert refusal("r", "r", plan_id, check, max_age=1.0, drill=True) is None
    assert rule("r", "q", "p", ISSUED, max_age=1.0, drill=True) == "foreign"


def test_the_reasons_name_the_rule_and_what_to_do():
    unanswered = refusal("r", "r", "p", None, 60.0, unanswered="no planner serves /cdpr/verify_plan")
    assert str(unanswered).startswith("provenance rule 'unverified': no planner serves /cdpr/verify_plan")
    stale = refusal("r", "r", "p", Check(Verdict.ISSUED, 75.25), 60.0)
    assert isinstance(stale, Refusal) and "75.2 s ago (plan_max_age 60 s)" in stale.reason
    assert "request a new plan" in stale.reason
    foreign = refusal("copacabana", "otherbot", "p", ISSUED, 60.0)
    assert foreign is not None and "'otherbot'" in foreign.reason and "'copacabana'" in foreign.reason
