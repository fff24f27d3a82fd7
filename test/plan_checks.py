"""An independent checker of plans in their JSON form (``cdpr-reconfig plan --json``), shared by
the planner's tests, the planner_node tests and ``bench/bench_goal_pose.py`` (no ROS): bookkeeping
of every step and the physics from first principles (:mod:`physics_cases`)."""

import numpy as np
from physics_cases import structure_matrix
from scipy.spatial.transform import Rotation, Slerp

from cdpr_reconfig_ros.stability.criterion import evaluate_configurations, evaluate_poses


def _equilibrium_residual(robot, cables, position, orientation, tensions):
    """|A^T f + w| from first principles (Eq. 3), no project code."""
    at = structure_matrix(robot, cables, position, Rotation.from_quat(orientation).as_matrix())
    w = np.concatenate([robot.mass * robot.gravity, np.zeros(3)])
    return np.linalg.norm(at @ np.asarray(tensions) + w)


def verify(robot, result: dict, initial, final, y_init, y_fin, m_max):
    """Apply the JSON plan to ``initial``; every state must hold the platform at its pose."""
    assert result["success"], result["message"]
    steps = result["steps"]
    assert steps[0]["action"] == "start" and steps[0]["cable"] is None
    state = set(map(tuple, initial))
    pose, quat = tuple(y_init), tuple(steps[0]["orientation"])
    for step in steps:
        cable = None if step["cable"] is None else tuple(step["cable"])
        if step["action"] == "attach":
            assert cable not in state and pose == tuple(step["position"])
            state.add(cable)
        elif step["action"] == "detach":
            assert cable in state and pose == tuple(step["position"])
            state.remove(cable)
        elif step["action"] == "move":
            assert cable is None and step["path_checked"]
            start, end = np.array(pose), np.array(step["position"])
            n = int(np.ceil(np.linalg.norm(end - start) / 0.01)) + 1
            s = np.linspace(0, 1, n)
            samples = start + s[:, None] * (end - start)
            quats = Slerp([0, 1], Rotation.from_quat([quat, step["orientation"]]))(s).as_quat()
            assert step["path_samples"] >= n
            assert evaluate_poses(robot, tuple(sorted(state)), samples, quats).minimal_stable.all()
            pose, quat = tuple(step["position"]), tuple(step["orientation"])
        else:
            assert step["action"] == "start"
        config = [tuple(c) for c in step["configuration"]]
        assert set(config) == state and len(config) <= m_max
        assert len({a for a, _ in config}) == len(config)  # one cable per frame anchor
        f = np.array(step["tensions"])
        assert np.all(f >= robot.force_min - 1e-6) and np.all(f <= robot.force_max + 1e-6)
        assert tuple(step["orientation"]) == quat
        assert _equilibrium_residual(robot, config, pose, quat, f) < 1e-5
        assert step["classification"] in ("stable", "labile")
        ev = evaluate_configurations(robot, [tuple(config)], pose, quat)
        assert ev.minimal_stable[0]
        np.testing.assert_allclose(ev.tensions[0], f, rtol=1e-9, atol=1e-9)
    assert state == set(map(tuple, final)) and pose == tuple(y_fin)
