# A reconfiguration plan: the cable attach/detach (and platform move) steps that take the robot
# from an initial configuration to a final one, with every intermediate configuration
# minimal-stable at its pose. Published on /cdpr/reconfiguration_plan (reliable, transient
# local, depth 1) and returned by the /cdpr/plan_reconfiguration service.

std_msgs/Header header                       # stamp: when the plan was made; frame_id: the robot's global frame K0
string plan_id                               # unique id of this plan (a cell executes a plan id at most once); '' on failure
bool success                                 # true if a plan was found (then `steps` is non-empty)
string message                               # human-readable summary or the reason no plan was found
string robot_name                            # name of the robot model the plan was made for
uint16 max_cables                            # number of available cables (m_max) used for planning
CableConnection[] initial_configuration      # cable set before the first step
geometry_msgs/Pose initial_pose              # platform pose of the initial configuration, K0 [m]
CableConnection[] final_configuration        # cable set after the last step
geometry_msgs/Pose final_pose                # platform pose after the last step, K0 [m]
ReconfigurationStep[] steps                  # steps[0] is ACTION_START; empty if success is false
float64 planning_time                        # wall-clock planning time [s]
