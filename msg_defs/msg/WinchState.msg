# State of one winch (one cable) of the robot.

# fault of the winch (see /cdpr/sim/inject_fault)
uint8 FAULT_NONE = 0         # healthy
uint8 FAULT_CABLE_BREAK = 1  # the cable broke: carries no tension, detached from the platform
uint8 FAULT_WINCH_JAM = 2    # the drum is locked: the unstretched length can no longer change

uint16 winch_id             # winch id, 1-based
bool attached               # true if the winch's cable is attached to the platform
CableConnection connection  # the connection the cable forms; ANCHOR_NONE ids when not attached
float64 cable_length        # free cable length from frame anchor to platform anchor [m] (0 when not attached)
float64 cable_velocity      # rate of change of cable_length [m/s], positive = paying out
float64 tension             # cable tension [N] (0 when not attached)
float64 unstretched_length  # unstretched (paid-out) length l0 of the free cable [m] (0 when not attached)
uint8 fault                 # one of FAULT_*
