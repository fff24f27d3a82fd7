# State of one winch (one cable) of the robot.

uint16 winch_id             # winch id, 1-based
bool attached               # true if the winch's cable is attached to the platform
CableConnection connection  # the connection the cable forms; ANCHOR_NONE ids when not attached
float64 cable_length        # free cable length from frame anchor to platform anchor [m] (0 when not attached)
float64 cable_velocity      # rate of change of cable_length [m/s], positive = paying out
float64 tension             # cable tension [N] (0 when not attached)
