"""The check of a move's end state before the move starts (no ROS): it is solved from the move's
end pose, not from the platform's pose now, which may be metres away."""

from execution_cases import new_cell, run

from cdpr_reconfig_ros.cell import plant
from cdpr_reconfig_ros.cell.execution import DONE


def test_the_end_state_of_a_long_move_is_solved_from_the_moves_end(robot, experiment_1, monkeypatch):
    """Experiment 1's move is 2.7 m; with the plant limited to 8 Newton steps of at most
    MAX_STEP (0.25 m: 2 m in all) a solve warm-started before the move cannot reach its end, one
    at the end converges at once, and every tick's solve starts a tick away."""
    assert 8 * plant.MAX_STEP < 2.7
    monkeypatch.setattr(plant, "MAX_ITERATIONS", 8)
    cell = new_cell(robot)
    ex = cell.execute(experiment_1.steps)
    assert run(cell) == DONE, ex.message
