# States of all winches at one instant; published on /cdpr/winch_states by winch_sim_node.

std_msgs/Header header  # stamp: time of the state; frame_id: the robot's global frame K0
WinchState[] winches    # one entry per winch, ordered by winch_id
