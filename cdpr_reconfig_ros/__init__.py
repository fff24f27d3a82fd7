"""Topological in-operation reconfiguration of cable-driven parallel robots.

Pure library modules (numpy/scipy/trimesh, no ROS):

* model and files: :mod:`.robot`, :mod:`.configuration`, :mod:`.scenario`, :mod:`.yamlfile`,
  :mod:`.schema`, :mod:`.choices`, :mod:`.share` (installed data without the ament index);
* the criterion: :mod:`.kinematics`, :mod:`.solvability`, :mod:`.forces`, :mod:`.stiffness`,
  :mod:`.linalg`, :mod:`.criterion`; workspaces: :mod:`.stability.workspace`, :mod:`.hull_check`;
* planning: :mod:`.transition`, :mod:`.sequence`, :mod:`.motion`, :mod:`.budget`, :mod:`.planner`,
  :mod:`.auto_pose`, :mod:`.goal_pose` (a goal given as a pose), :mod:`.plans` (the plan and its
  steps), :mod:`.request` (a request against the current state);
* the simulated cell: :mod:`.plant`, :mod:`.winch_sim`, :mod:`.execution` (the state machine),
  :mod:`.setpoints`, :mod:`.forward_kinematics`, :mod:`.current_state`, :mod:`.state_input` (a
  winch-state message checked), :mod:`.scene`;
* shared words: :mod:`.names` (ROS names), :mod:`.vocabulary` (message codes), :mod:`.errors`,
  :mod:`.numfmt`;
* :mod:`.bag` (rosbag2 MCAP), :mod:`.report` (review of a recorded run) and :mod:`.live_server`
  (the Foxglove WebSocket side of the live view).

The ROS 2 edge is :mod:`.nodes`, the command line :mod:`.cli`. Equation numbers refer to
Trautwein, Dietrich, Pott, Verl, "Strategy for Topological Reconfiguration of Cable-Driven
Parallel Robots", ASME J. Mechanisms Robotics (2024).
"""

__version__ = "0.1.0"
