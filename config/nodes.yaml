# ROS 2 parameter file of the two nodes (ros2 launch cdpr_reconfig_ros reconfiguration.launch.py,
# or cdpr-reconfig bringup [--params FILE]). Every parameter is listed with its default; see the
# node reference (docs/nodes.md) for units and meaning. An empty robot_file means the installed copacabana.yaml.
# The nodes run in the namespace /cdpr: "/**/NAME" matches the node in any namespace.
/**/planner_node:
  ros__parameters:
    robot_file: ""
    max_cables: 0              # default m_max of requests with max_cables 0 (0: the robot file's)
    objective: ""              # any | tension-margin | eigenvalue-margin ("" : the robot file's)
    frame_id: world
    state_timeout: 1.0         # s: an older winch state is stale
    planning_budget: 0.0       # s per request (0: the robot file's planner.budget_s)
    equilibrium_tolerance: 2.0 # N (and N m per m): residual of the measured tensions' wrench
    length_residual_tolerance: 0.005  # m rms: a winch state no pose fits better is rejected
    max_stamp_lead: 0.5        # s: a winch state stamped further ahead of the planner's clock is rejected
    max_stamp_age: 0.0         # s: ... further behind it (0: state_timeout)
    max_cable_speed: 2.5       # m/s: a cable faster than this between two states is rejected ...
    cable_length_slack: 0.04   # m: ... beyond this slack (one control tick of the fastest cable)
    single_instance_wait: 1.5  # s: exit 2 if another /cdpr/planner_node runs in the domain (0: off)
    queue_depth: 8             # requests waiting while one is planned; more: ERROR_BUSY
/**/winch_sim_node:
  ros__parameters:
    robot_file: ""
    scenarios_file: ""
    scenario: experiment_1     # start state: the scenario's initial configuration and pose
    max_cables: 0              # number of winches (0: the robot file's max_cables)
    frame_id: world
    rate: 50.0                 # Hz
    marker_rate: 10.0          # Hz of /cdpr/markers (0: off)
    ramp_time: 1.0             # s per attach/detach ramp
    move_speed: 0.5            # m/s
    move_angular_speed: 0.5    # rad/s
    max_pose_error: 0.005      # m
    max_orientation_error: 0.01  # rad
    auto_execute: true         # execute a plan from /cdpr/reconfiguration_plan once: it needs a plan_id not
                               # taken before and a header.stamp after this node started, unless ...
    execute_latched_on_start: false  # ... true: also the latched plan of an earlier run
    plan_max_age: 60.0         # s: a plan its planner issued longer ago is refused (stale)
    verify_timeout: 2.0        # s: for the planner to vouch for a plan on /cdpr/verify_plan
    drill_accept_unverified_plans: false  # drills only: run plans no planner vouches for (robot_name still checked)
    watchdog_timeout: 1.0      # s: a control loop that misses its ticks this long holds the execution
    single_instance_wait: 1.5  # s: exit 2 if another /cdpr/winch_sim_node runs in the domain (0: off)
    model_error_anchor: 0.0    # m: sigma of each frame anchor coordinate of the simulated "true" cell (0: exact)
    model_error_platform_anchor: 0.0  # m: the same for the platform anchors
    model_error_mass: 0.0      # relative sigma of the platform mass
    model_error_stiffness: 0.0 # relative sigma of the cables' E*A
    model_error_length_offset: 0.0  # m: sigma of each winch's encoder offset
    model_error_seed: 0        # seed of the model error's draw
