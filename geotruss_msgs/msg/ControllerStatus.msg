# Controller diagnostics, one per 50 Hz cycle.
uint8 FAULT_NONE = 0
uint8 FAULT_STALE_STATE = 1      # truss state older than 3 control periods: actuators stopped
uint8 FAULT_NO_PLAN = 2          # no valid plan received yet: actuators stopped
uint8 FAULT_BAD_PLAN = 3         # last plan rejected (wrong shape or non-finite); previous plan kept
uint8 FAULT_QP = 4               # QP solver failed this cycle: actuators stopped
uint8 FAULT_BAD_STATE = 5        # truss state malformed or non-finite: actuators stopped

std_msgs/Header header
string controller                # "pg" | "ps" | "rf"
uint8 contact_phase              # TrussState.PHASE_* selected by the sequencer
uint8 plan_phase                 # index of the plan phase being tracked (0..4), 5 when finished
float64 progress                 # semantic progress s within the plan phase, [0, 1]
float64 qp_setup_ms              # time to build / update the QP this cycle [ms]
float64 qp_solve_ms              # time inside the QP solver this cycle [ms]
uint32 qp_iterations             # solver iterations this cycle
float64 slack_norm               # ||xi||_2 of the support-constraint slack [-]
float64 e_perp_ratio             # E_perp/E: member-command energy outside span(B), this cycle [-]
float64 tracking_error           # ||l - l_ref(s, H)||_inf [m]
bool[25] saturated               # input at its bound: 21 member rates then 4 wheel speeds
uint8 fault_code                 # FAULT_*
string fault_text                # human-readable fault description, empty when FAULT_NONE
string note                      # why the sequencer holds, waits or settles ("holding at knot 12:
                                 # required contact not established: ..."), "plan finished" when
                                 # done, empty while it tracks normally; never a fault (fault_text
                                 # stays empty under FAULT_NONE)
