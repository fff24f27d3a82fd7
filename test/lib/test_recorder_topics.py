"""What ``cdpr-reconfig record`` records by default (no DDS): the cell's topics, not the hidden
ones (an action's status) nor foreign ones (over DDS: ``test_bag_ros.py``)."""

from cdpr_reconfig_ros import names


def test_hidden_and_foreign_topics_are_not_recorded_by_default():
    from cdpr_reconfig_ros.nodes.recorder import default_topic

    assert default_topic(names.absolute(names.WINCH_STATES)) and default_topic(names.absolute("sim/state"))
    assert not default_topic(names.absolute(names.EXECUTE_RECONFIGURATION) + "/_action/status")
    assert not default_topic("/rosout") and not default_topic("/cdprx/thing")
