"""Topological in-operation reconfiguration of cable-driven parallel robots.

The library, bottom up (numpy/scipy/trimesh, no ROS; each layer imports only those below it, and
``make lint`` checks it with import-linter):

* the base, at the top level: the model and its files (:mod:`.robot`, :mod:`.configuration`,
  :mod:`.scenario`, :mod:`.yamlfile`, :mod:`.schema`, :mod:`.choices`, :mod:`.budget`,
  :mod:`.share`), :mod:`.kinematics`, :mod:`.linalg`, :mod:`.scene`, and the shared words
  (:mod:`.names`, :mod:`.vocabulary`, :mod:`.errors`, :mod:`.numfmt`);
* :mod:`.stability`: the criterion and what it is made of, forward kinematics, workspaces;
* :mod:`.planning`: sequences, moves, the planner, auto-pose, a goal given as a pose, plans;
* :mod:`.cell`: the simulated cell: plant, winches, model error, set-points, execution, supervision;
* :mod:`.operation`: the live cell's state and requests, recovery, the provenance of plans and
  which plans a cell takes.

Above them :mod:`.bag` (rosbag2 MCAP), :mod:`.report` (review of a recorded run),
:mod:`.live_server` (the Foxglove WebSocket side of the live view), then the ROS 2 edge
:mod:`.nodes` and the command line :mod:`.cli`. Equation numbers refer to Trautwein, Dietrich,
Pott, Verl, "Strategy for Topological Reconfiguration of Cable-Driven Parallel Robots", ASME J.
Mechanisms Robotics (2024).
"""

__version__ = "0.1.0"
