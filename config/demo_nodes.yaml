# Parameters of `make demo`'s ROS part: the simulation waits for `cdpr-reconfig execute` (the
# action, with per-step progress) instead of executing every published plan, and ramps faster.
/**/planner_node:
  ros__parameters:
    state_timeout: 1.0
/**/winch_sim_node:
  ros__parameters:
    scenario: experiment_1
    auto_execute: false
    ramp_time: 0.4             # s per attach/detach ramp
    move_speed: 0.5            # m/s
