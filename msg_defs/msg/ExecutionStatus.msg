# Execution status of the winch cell; published on /cdpr/execution_status (reliable, transient
# local, depth 10) by winch_sim_node whenever it changes, at every completed step and at 2 Hz.

# state
uint8 STATE_IDLE = 0       # no plan being executed (none received yet, or cancelled)
uint8 STATE_EXECUTING = 1  # a plan is being executed
uint8 STATE_HOLDING = 2    # execution stopped on a limit (tension, pose error); the current state is held
uint8 STATE_REFUSED = 3    # a plan or one of its steps was refused before it changed anything (see message)
uint8 STATE_DONE = 4       # the last plan was executed to its end
uint8 STATE_FAULT = 5      # a fault (cable break, winch jam, platform lost) stopped the cell

std_msgs/Header header              # stamp: time of the status; frame_id: the robot's global frame K0
uint8 state                         # one of STATE_*
int32 step_index                    # index into the plan's steps of the step being (or last) executed; -1: none
uint32 step_count                   # number of steps of the plan (0: no plan)
string plan_id                      # ReconfigurationPlan.plan_id of the plan being (or last) executed; '' none
uint32 steps_completed              # steps of the plan finished so far (START counts as finished)
uint8 step_action                   # ReconfigurationStep.ACTION_* of step_index
float64 step_progress               # progress of the current step, 0..1
string message                      # what happens, or why a plan/step was refused or the cell stopped
CableConnection[] configuration     # attached cable set now
float64[] tensions                  # measured tensions [N], one per entry of `configuration`
float64[] planned_tensions          # the plan's set-point tensions [N] now (same order; empty when idle)
float64 position_error              # |r - r_planned| of the simulated platform [m] (0 when idle)
float64 orientation_error           # rotation angle between simulated and planned orientation [rad]
