# One step of a reconfiguration plan. The first step of a plan is ACTION_START (the initial
# state); every other step attaches or detaches one cable, or moves the platform with the
# configuration unchanged. Applying the steps in order to the initial configuration yields the
# final one. All fields describe the state AFTER the step, at `pose`.

# action
uint8 ACTION_START = 0   # initial state; `cable` unset
uint8 ACTION_ATTACH = 1  # `cable` is attached
uint8 ACTION_DETACH = 2  # `cable` is detached
uint8 ACTION_MOVE = 3    # platform moves to `pose`, configuration unchanged; `cable` unset

# classification of `configuration` at `pose` (paper Eqs. 10, 13-17)
uint8 CLASSIFICATION_STABLE = 0      # solvable, tensions within limits, all stiffness eigenvalues > 0
uint8 CLASSIFICATION_LABILE = 1      # as stable, but the smallest eigenvalue is zero (within tolerance)
uint8 CLASSIFICATION_UNSTABLE = 2    # solvable with feasible tensions, a negative eigenvalue
uint8 CLASSIFICATION_INFEASIBLE = 3  # wrench not reachable, or tensions outside [f_min, f_max]

uint8 action                         # one of ACTION_*
CableConnection cable                # the cable attached/detached; ANCHOR_NONE ids for START/MOVE
geometry_msgs/Pose pose              # platform pose after the step in K0: position [m], orientation unit quaternion
CableConnection[] configuration      # the cable set after the step
float64[] tensions                   # cable tensions [N], one per entry of `configuration`, same order
uint8 classification                 # one of CLASSIFICATION_*, for `configuration` at `pose`
float64 min_eigenvalue               # smallest eigenvalue of the 6x6 stiffness matrix (SI: N/m, N*m/rad)
bool path_checked                    # MOVE only: true if the whole path from the previous pose was checked to stay minimal-stable
